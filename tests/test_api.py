"""The Python API (sim.load_scene, sim.run, sim.open_history): the same runs as the CLI."""

import json

import numpy as np
import pytest

import sim
from sim.cli.main import main
from sim.errors import HistoryError, NumericalError, SceneError


def test_load_scene_overrides_by_keyword_and_dict():
    a = sim.load_scene("wheat-model-bin-thesis", run__duration=0.5, overrides={"layers.count": 30})
    assert a.get("run.duration") == 0.5 and a.get("layers.count") == 30
    b = sim.load_scene(a, excitation__frequency=23.0)
    assert b.get("excitation.frequency") == 23.0 and b.get("run.duration") == 0.5
    c = sim.load_scene(a.data)
    assert c.to_toml() == a.to_toml()


@pytest.mark.parametrize("kw,needle", [({"run__duration": -1.0}, "run.duration"),
                                       ({"run__durashun": 1.0}, "did you mean `run.duration`")])
def test_load_scene_refuses_bad_keys(kw, needle):
    with pytest.raises(SceneError, match=needle):
        sim.load_scene("wheat-model-bin-thesis", **kw)


def test_run_in_memory_equals_the_cli_history(tmp_path, capsys):
    scene = sim.load_scene("wheat-model-bin", run__duration=0.3, run__record=["displacement"])
    mem = sim.run(scene)
    assert mem.path is None and mem.status == "complete"
    out = tmp_path / "cli.h5"
    assert main(["run", "-o", str(out), "--json", "--quiet", "--set", "run.duration=0.3",
                 "--set", 'run.record=["displacement"]']) == 0
    cli = json.loads(capsys.readouterr().out)
    assert mem.settlement == cli["settlement"]
    with sim.open_history(out) as h:
        for name in h.names:
            assert np.array_equal(mem.values[name], h.value(name)), name
            assert mem.units[name] == h.unit(name)
        assert np.array_equal(mem.time, h.time("settlement"))
        assert np.array_equal(mem.model["mass"], h.model["mass"])
    assert mem.values["displacement"].shape == (301, 60) and mem.units["settlement"] == "m"
    assert mem.time[-1] == pytest.approx(0.3) and mem.values["settlement"][-1] == mem.settlement


def test_run_to_a_file_and_refusal_of_an_existing_one(tmp_path):
    path = tmp_path / "a.h5"
    r = sim.run("wheat-model-bin-thesis", path, run__duration=0.2)
    assert r.path == str(path) and r.values["settlement"][-1] == r.settlement
    with pytest.raises(HistoryError, match="exists"):
        sim.run("wheat-model-bin-thesis", path, run__duration=0.2)
    assert sim.run("wheat-model-bin-thesis", path, force=True, run__duration=0.1).summary["duration"] == pytest.approx(0.1)


def test_protocol_table_in_memory():
    r = sim.run("wheat-protocol-30hz", excitation__amplitudes=[1e-4, 2e-4], excitation__hold=0.1,
                run__duration=0.4)
    assert list(r.protocol["amplitude"]) == [1e-4, 2e-4]
    assert r.protocol["settlement"][-1] <= r.settlement + 1e-15


def test_blow_up_raises_with_what_was_recorded():
    with pytest.raises(NumericalError, match="unstable") as info:
        sim.run("three-dof", run__dt=0.05, excitation__type="sine", excitation__frequency=1.0,
                excitation__amplitude=1e-3, run__duration=200.0, run__record_interval=0.05, allow_unstable=True)
    assert info.value.result.status == "failed" and info.value.result.values["settlement"].size > 0


# -- errors a Python caller catches by the built-in classes, worded in arguments -----------


@pytest.mark.parametrize("call, builtin, needle", [
    (lambda tmp: sim.load_scene("wheat-model-bin-thesis", run__durashun=1.0), KeyError, "did you mean `run.duration`"),
    (lambda tmp: sim.load_scene("wheat-model-bin-thesis", run__duration=-1.0), ValueError, "`run.duration` must be"),
    (lambda tmp: sim.load_scene(str(tmp / "none.toml")), FileNotFoundError, "cannot read scene file: No such file"),
    (lambda tmp: sim.load_scene("no-such-scene"), FileNotFoundError, "no scene file or named scene"),
    (lambda tmp: sim.open_history(tmp / "none.h5"), FileNotFoundError, "none.h5: no such file"),
])
def test_errors_are_the_matching_builtins(tmp_path, call, builtin, needle):
    with pytest.raises(builtin) as info:
        call(tmp_path)
    assert needle in str(info.value) and not str(info.value).startswith("'")  # the text, not a KeyError repr
    assert isinstance(info.value, sim.errors.SimError)


def test_unknown_observable_is_a_key_error(tmp_path):
    path = tmp_path / "a.h5"
    sim.run("three-dof", path, run__duration=0.05)
    with sim.open_history(path) as h, pytest.raises(KeyError) as info:
        h.value("velocity")
    assert str(info.value) == f"{path}: no observable 'velocity' (available: {', '.join(h.names)})"


def test_an_existing_output_speaks_of_arguments_from_python_and_of_options_from_the_cli(tmp_path, capsys):
    path = tmp_path / "a.h5"
    sim.run("three-dof", path, run__duration=0.05)
    with pytest.raises(FileExistsError) as info:
        sim.run("three-dof", path, run__duration=0.05)
    assert str(info.value) == f"{path}: exists; use force=True to overwrite it, or choose another path"
    assert main(["run", "three-dof", "-o", str(path), "--set", "run.duration=0.05"]) == 2
    assert capsys.readouterr().err == f"sim run: error: {path}: exists; use --force to overwrite it, or choose " \
                                      "another -o\n"


def test_save_figure_refusal_speaks_of_force(tmp_path):
    from sim.history.plot import plot, save_figure

    path = tmp_path / "a.h5"
    sim.run("three-dof", path, run__duration=0.05)
    figure = tmp_path / "f.png"
    figure.write_bytes(b"")
    with pytest.raises(FileExistsError, match=r"exists; use force=True to overwrite$"):
        save_figure(plot(str(path)), figure)


def test_plot_takes_one_path_string(tmp_path):
    """``plot("run.h5")`` is the history at that path (not a list of one-letter paths)."""
    from sim.history.plot import plot

    path = tmp_path / "a.h5"
    sim.run("three-dof", path, run__duration=0.05)
    one = plot(str(path))
    assert [ax.get_ylabel() for ax in one.axes] == [ax.get_ylabel() for ax in plot([path]).axes]
    assert [ax.get_ylabel() for ax in plot(str(path), "settlement").axes] == ["settlement [mm]"]
