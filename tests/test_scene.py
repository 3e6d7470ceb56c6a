"""Scene loading: every error branch gives a SceneError naming the key (and exit 2, one line)."""

import pytest

from sim.cli.main import main
from sim.errors import SceneError
from sim.model.chain import build_chain
from sim.scene import load_scene
from sim.scene.load import scene_from_dict

BASE = ["wheat-model-bin-thesis"]


@pytest.mark.parametrize("override,match", [
    ("material.bulk_densty=800", "did you mean `material.bulk_density`"),
    ("material.bulk_density=-5", r"`material.bulk_density` must be in \(0, inf\] kg/m\^3, got -5"),
    ("material.friction_angle=nan", "must be finite"),
    ("material.structure_angle=95", r"`material.structure_angle` must be in \(0, 90\) deg, got 95"),
    ("material.structure_angle=90", r"must be in \(0, 90\) deg, got 90"),
    ("layers.count=0", r"`layers.count` must be in \[1, 1e\+07\], got 0"),
    ("material.bulk_density=1500", "must be below `material.particle_density`"),
    ("excitation.type=\"sin\"", "did you mean `sine`"),
    ("run.dt=\"fast\"", '"auto" or a number'),
    ("model.damping_ratio=\"high\"", "must be a number"),
])
def test_bad_override_is_a_scene_error(override, match):
    with pytest.raises(SceneError, match=match):
        load_scene(BASE[0], [override])


def test_missing_required_key():
    with pytest.raises(SceneError, match="missing required key `material.bulk_density`"):
        scene_from_dict({"bin": {"height": 0.2}, "material": {"particle_density": 1439.0,
                                                            "unit_area_rigidity": 6.6e5},
                         "layers": {"count": 5}, "run": {"duration": 1.0}})


def test_unknown_top_level_key():
    with pytest.raises(SceneError, match="unknown key `materail`"):
        scene_from_dict({"materail": {}, "run": {"duration": 1.0}})


def test_density_ratio_outside_eq_4_26():
    sc = scene_from_dict({"bin": {"height": 0.2}, "layers": {"count": 5}, "run": {"duration": 1.0},
                          "material": {"particle_density": 1439.0, "bulk_density": 400.0,
                                       "unit_area_rigidity": 6.6e5}})
    with pytest.raises(SceneError, match=r"ratio must be in \[1.5714, 2.6748\]"):
        build_chain(sc)


def test_only_needed_keys_are_required():
    # no friction angle needed without friction; no particle density when theta is given
    sc = scene_from_dict({"bin": {"height": 0.2}, "layers": {"count": 5}, "run": {"duration": 1.0},
                          "material": {"bulk_density": 800.0, "unit_area_rigidity": 6.6e5,
                                       "structure_angle": 57.8}})
    assert build_chain(sc).n == 5


def test_set_overrides_and_round_trip():
    sc = load_scene("wheat-model-bin-thesis", ["excitation.frequency=48", "layers.count=30"])
    assert sc.get("excitation.frequency") == 48.0 and build_chain(sc).n == 30
    again = load_scene(sc.source, ["excitation.frequency=48", "layers.count=30"])
    assert again.to_toml() == sc.to_toml()


@pytest.mark.parametrize("args", [
    ["run", "--set", "material.bulk_density=-1", "-o", "{tmp}/x.h5"],
    ["run", "no-such-scene", "-o", "{tmp}/x.h5"],
    ["run", "--set", "run.dt=0.1", "-o", "{tmp}/x.h5"],
])
def test_cli_bad_input_exit_2_one_line_no_file(args, tmp_path, capsys):
    argv = [a.format(tmp=tmp_path) for a in args]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("sim run: error:")
    assert not (tmp_path / "x.h5").exists()


def test_named_scenes_all_load():
    from sim.scene import named_scenes

    names = named_scenes()
    assert "wheat-model-bin-thesis" in names
    for name in names:
        build_chain(load_scene(name))


@pytest.mark.parametrize("overrides", [
    ['excitation.applied_at="floor"'],
    ['excitation.type="sweep"', "excitation.f_start=20", "excitation.f_end=40", "excitation.amplitude=1e-4"],
])
def test_appendix_a_friction_needs_a_top_prescribed_sine_or_steps(overrides):
    from sim.integrate import Simulation

    with pytest.raises(SceneError, match="appendix-a"):
        Simulation(load_scene("wheat-protocol-30hz-thesis", overrides))
