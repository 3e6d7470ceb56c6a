"""The YADE scripts' history writer and the package agree on the history format.

The format constants live in ``sim/history/format.py``; ``yade_scripts/dem_history.py``
(which runs under Debian's Python and cannot import ``sim``) loads that very file by
path. Here, under the project's own Python and h5py: the constants are the same
objects' values, the stored DEM runs follow them, and a history written by
``dem_history`` reads with ``sim.open_history`` and compares with ``sim compare``.
"""

import ast
import glob
import json
import os
import sys
import tomllib

import numpy as np
import pytest

h5py = pytest.importorskip("h5py")

import sim  # noqa: E402
from sim.cli.main import main as sim_main  # noqa: E402
from sim.history import format as fmt  # noqa: E402
from sim.history import reader, writer  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "yade_scripts"))
import dem_history  # noqa: E402
import dem_measure  # noqa: E402
import dem_params  # noqa: E402

STORED = sorted(glob.glob(os.path.join(ROOT, "validation", "data", "yade", "*.h5")))


def constants(module):
    return {k: v for k, v in vars(module).items() if k.isupper()}


def test_format_module_imports_nothing():
    """Loaded by path under Debian's Python, it must not import anything (not even sim)."""
    tree = ast.parse(open(fmt.__file__).read())
    assert [type(n).__name__ for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom))] == []


def test_yade_writer_uses_the_package_format_file():
    assert os.path.samefile(dem_history.FORMAT_FILE, fmt.__file__)
    assert os.path.samefile(dem_history.fmt.__file__, fmt.__file__)
    assert constants(dem_history.fmt) == constants(fmt)
    assert constants(fmt)["FORMAT"] == "sim-history" and fmt.FORMAT_VERSION == 1


def test_package_reader_and_writer_agree_with_the_format():
    assert reader.FORMAT == writer.FORMAT == fmt.FORMAT
    assert reader.FORMAT_VERSION == writer.FORMAT_VERSION == fmt.FORMAT_VERSION
    assert tuple(reader.TRIPLET) == fmt.TRIPLET


def test_observable_names():
    assert dem_history.observable_names(deposit=True) == list(fmt.YADE_OBSERVABLES)
    assert dem_history.observable_names() == [n for n in fmt.YADE_OBSERVABLES
                                              if n not in fmt.YADE_DEPOSIT_ONLY]
    assert set(fmt.YADE_DEPOSIT_ONLY) <= set(fmt.YADE_OBSERVABLES)
    assert fmt.SHARED_OWNER in fmt.YADE_OBSERVABLES


def check_layout(path, deposit):
    """A history file against the constants: root attrs, triplets, dtypes, units, links."""
    with h5py.File(path, "r") as f:
        assert set(fmt.ROOT_ATTRS) <= set(f.attrs)
        assert f.attrs["format"] == fmt.FORMAT and int(f.attrs["format_version"]) == fmt.FORMAT_VERSION
        assert f.attrs["status"] in fmt.STATUSES
        assert set(fmt.SCENE_ATTRS) <= set(f[fmt.SCENE_GROUP].attrs)
        obs = f[fmt.OBSERVABLES_GROUP]
        assert sorted(obs) == sorted(dem_history.observable_names(deposit))
        owner = obs[fmt.SHARED_OWNER]
        for name, g in obs.items():
            assert sorted(g) == sorted(fmt.TRIPLET)
            step, time, value = (g[k] for k in fmt.TRIPLET)
            assert step.dtype == np.dtype(fmt.STEP_DTYPE) and time.dtype == np.dtype(fmt.TIME_DTYPE)
            assert value.dtype == np.dtype(fmt.VALUE_DTYPE)
            assert value.attrs[fmt.UNIT_ATTR] == fmt.YADE_OBSERVABLES[name]
            assert time.attrs[fmt.UNIT_ATTR] == fmt.TIME_UNIT
            assert step == owner["step"] and time == owner["time"]    # hard links to one pair
        assert fmt.YADE_GROUP in f


@pytest.mark.skipif(not STORED, reason="no stored YADE runs")
@pytest.mark.parametrize("path", STORED, ids=os.path.basename)
def test_stored_yade_runs_follow_the_format(path):
    check_layout(path, deposit=path.endswith("_rest.h5"))


# ----------------------------------------------------------------------------- writing
def write(path, settlement, p, names=None):
    """A YADE-format history of a made-up run: 120 samples and one measured state."""
    names = names or dem_history.observable_names()
    h = dem_history.History(str(path), p, "test", names, dem_history.creator("test"))
    h.set_attrs({"script": "test", "frequency": 30.0, "amplitudes": [1e-4, 2e-4]})
    for k in range(120):
        t = k * 0.005
        h.append(k * 350, t, {"settlement": settlement(t), "floor_displacement": 1e-4 * (1 - np.cos(60 * np.pi * t)),
                              "surface_height": 0.04 - settlement(t), "solid_fraction": 0.58 + 0.1 * settlement(t),
                              "structure_angle_mean": 35.0, "coordination_number": 4.5})
    sc = {"surface_height": 0.04, "solid_fraction": 0.6, "weight": 2.0}
    h.write_state("after", sc, {"wall_pressure": (np.array([10.0, 20.0]), "Pa")})
    h.close("complete")


@pytest.fixture
def params():
    return dem_params.resolve({"bin.diameter": 0.04, "dem.seed": 3})


def test_written_history_reads_with_sim(tmp_path, params):
    path = tmp_path / "a.h5"
    write(path, lambda t: 0.01 * t, params)
    check_layout(path, deposit=False)
    with sim.open_history(path) as h:
        assert h.complete and h.status == "complete"
        assert h.attrs["creator"] == "yade test via yade_scripts"
        assert h.names == sorted(dem_history.observable_names())
        assert h.unit("settlement") == "m" and h.unit("structure_angle_mean") == "deg"
        t = h.time("settlement")
        np.testing.assert_allclose(t, np.arange(120) * 0.005)
        np.testing.assert_array_equal(h.step("solid_fraction"), np.arange(120) * 350)
        np.testing.assert_allclose(h.value("settlement"), 0.01 * t)
        assert np.isnan(h.value("energy_kinetic")).all()        # not given: NaN
        assert tomllib.loads(h.scene_toml)["bin"]["diameter"] == 0.04
        assert h.scene_source == "test"
        assert "yade" in h.groups
    with h5py.File(path, "r") as f:
        units = json.loads(f["yade/after"].attrs["scalar_units"])
        assert units == {k: dem_measure.STATE_UNITS[k] for k in ("surface_height", "solid_fraction", "weight")}


def test_written_histories_compare_with_sim(tmp_path, params, capsys):
    a, b, c = tmp_path / "a.h5", tmp_path / "b.h5", tmp_path / "c.h5"
    write(a, lambda t: 0.01 * t, params)
    write(b, lambda t: 0.01 * t, params)
    write(c, lambda t: 0.01 * t * (1 + 1e-3), params)
    capsys.readouterr()
    assert sim_main(["compare", str(a), str(b), "--json"]) == 0
    same = json.loads(capsys.readouterr().out)
    assert same["match"] and sorted(same["datasets"]) == sorted(dem_history.observable_names())
    assert same["only_in_a"] == [] and same["only_in_b"] == []
    assert sim_main(["compare", str(c), str(a), "--json"]) == 1
    differs = json.loads(capsys.readouterr().out)
    assert not differs["datasets"]["settlement"]["ok"] and differs["datasets"]["floor_displacement"]["ok"]


@pytest.mark.skipif(not STORED, reason="no stored YADE runs")
def test_rewriting_a_stored_run_reproduces_it(tmp_path, capsys):
    """A stored DEM run, written again sample by sample through dem_history, compares
    equal (rtol 0) with the file YADE wrote, and holds the same /yade metadata."""
    stored = next(p for p in STORED if not p.endswith("_rest.h5"))
    out = tmp_path / "again.h5"
    with sim.open_history(stored) as h:
        p = dem_params.resolve(dem_params.flatten_toml(tomllib.loads(h.scene_toml)))
        source, names, creator = h.scene_source, h.names, h.attrs["creator"]
        steps, times = h.step("settlement"), h.time("settlement")
        values = {n: h.value(n) for n in names}
    hist = dem_history.History(str(out), p, source, names, creator)
    for k, (step, t) in enumerate(zip(steps, times)):
        hist.append(int(step), float(t), {n: v[k] for n, v in values.items()})
    with h5py.File(stored, "r") as f:
        for name, state in f["yade"].items():
            hist.write_state(name, {k: v for k, v in state.attrs.items() if k != "scalar_units"},
                             {k: (ds[()], ds.attrs["unit"]) for k, ds in state.items()})
        hist.set_attrs(dict(f["yade"].attrs))
    hist.close("complete")
    capsys.readouterr()
    assert sim_main(["compare", str(out), stored, "--rtol", "0", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["match"] and result["only_in_a"] == [] and result["only_in_b"] == []
    assert all(d["max_abs"] == 0 for d in result["datasets"].values())
    with h5py.File(out, "r") as a, h5py.File(stored, "r") as b:
        assert a["scene"].attrs["toml"] == b["scene"].attrs["toml"]
        for name in b["yade"]:
            assert json.loads(a["yade"][name].attrs["scalar_units"]) == json.loads(b["yade"][name].attrs["scalar_units"])


def test_bad_status_and_names(tmp_path, params):
    with pytest.raises(ValueError, match="unknown observables nope"):
        dem_history.History(str(tmp_path / "x.h5"), params, "test", ["settlement", "nope"], "c")
    h = dem_history.History(str(tmp_path / "y.h5"), params, "test", ["settlement"], "c")
    with pytest.raises(ValueError, match="status must be one of running, complete"):
        h.close("done")
    h.close("interrupted")
    with sim.open_history(tmp_path / "y.h5") as r:
        assert r.status == "interrupted" and not r.complete


def test_a_flags_amplitude_replaces_the_scenes_gamma_and_both_flags_are_refused():
    """vibrate.py --scene S --amplitude A: the scene gives Gamma, the flag the amplitude; the flag wins
    (the fixed-amplitude runs of the general campaign); both on one layer stay an error."""
    scene = os.path.join(ROOT, "yade_scripts", "scenes", "wheat-bin-r20.toml")
    assert dem_params.read_scene(scene)[0].get("excitation.gamma") is not None

    def parsed(*argv):
        ap = dem_params.OneLineParser("test")
        ap.add("--amplitude", "excitation.amplitude")
        ap.add("--gamma", "excitation.gamma")
        return ap.parse(list(argv))[1]

    over = parsed("--scene", scene, "--amplitude", "0.414e-3")
    assert over["excitation.amplitude"] == [0.414e-3] and "excitation.gamma" not in over
    p = dem_params.resolve(over)
    assert p["excitation.amplitude"] == [0.414e-3] and p["excitation.gamma"] is None
    over = parsed("--scene", scene, "--set", "excitation.gamma=[2.0]")
    assert over["excitation.gamma"] == [2.0]
    with pytest.raises(dem_params.UsageError, match="not both"):
        dem_params.resolve(parsed("--amplitude", "0.4e-3", "--gamma", "1.5"))


def test_every_key_of_a_dem_scene_is_a_key_of_the_package():
    """A DEM run's scene (every key the YADE scripts resolve, as its history stores it) is a scene the
    package reads: the compaction page builds each run's twin from it, so a key new to the scripts must
    be known to sim.scene.schema too (a YADE-only key is accepted and ignored by the layered model)."""
    from sim.scene.schema import ALL_KEYS

    resolved = dem_params.resolve({})
    missing = sorted(k for k in resolved if k in dem_params.SCHEMA and k != "name" and k not in ALL_KEYS)
    assert missing == []
