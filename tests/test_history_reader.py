"""Tests of sim.history.reader on small files written here in the documented layout.

``write_history`` and the fixture constants are also used by test_compare and
test_info.
"""

import h5py
import numpy as np
import pytest

import sim
from sim.errors import HistoryError
from sim.history import History, open_history

N_LAYERS = 4
DT_RECORD = 1e-3  # s
SCENE_TOML = 'name = "three-dof"\n[layers]\ncount = 4\n'
RUN_STATS = {"steps": 4000, "dt": 2.5e-4, "wall_time": 0.5, "layer_steps_per_s": 3.2e4}


def f_settlement(t):
    """A smooth settlement-like signal, m."""
    return 1e-3 * (1.0 - np.exp(-t / 0.2)) + 1e-4 * np.sin(2 * np.pi * 5.0 * t)


def f_displacement(t, n_layers=N_LAYERS):
    """A smooth per-layer signal, m, shape (T, n_layers)."""
    return 1e-4 * np.outer(np.sin(2 * np.pi * 5.0 * t), np.arange(1, n_layers + 1))


def default_model(n_layers=N_LAYERS):
    return {
        "mass": (np.full(n_layers, 3.5), "kg/m^2"),
        "stiffness": (np.linspace(6e5, 7e5, n_layers), "N/m/m^2"),
        "height": (np.linspace(0.25, 0.0, n_layers), "m"),
    }


def sim_time(duration=1.0, dt=DT_RECORD):
    """Record times k*dt (products, not sums: a dt/4 grid then contains the dt grid exactly)."""
    return np.arange(int(round(duration / dt)) + 1) * dt


def write_history(path, time=None, observables=None, model="default", shared=True, root=None,
                  scene=SCENE_TOML, run=RUN_STATS, groups=("checkpoint", "protocol")):
    """Write a history in the layout of DESIGN.md and return its path.

    Parameters
    ----------
    time : ndarray, shape (T,) s; default 0..1 s every 1 ms
    observables : dict name -> (value, unit) or (value, unit, own_time)
        Default: ``settlement`` (T,) and ``displacement`` (T, N_LAYERS).
    model : dict name -> (array, unit), "default" or None (no /model group)
    shared : bool
        Observables without their own time share the first one's step/time
        datasets as HDF5 hard links (what the writer does).
    root : dict of root attrs overriding the defaults; a None value deletes one.
    """
    time = sim_time() if time is None else np.asarray(time, dtype=np.float64)
    if observables is None:
        observables = {"settlement": (f_settlement(time), "m"), "displacement": (f_displacement(time), "m")}
    if isinstance(model, str):
        model = default_model()
    attrs = {"format": "sim-history", "format_version": 1, "creator": "sim 0.1.0",
             "created": "2026-01-02T03:04:05Z", "status": "complete", "complete": True}
    attrs.update(root or {})
    with h5py.File(path, "w") as f:
        for key, value in attrs.items():
            if value is not None:
                f.attrs[key] = value
        if scene is not None:
            f.create_group("scene").attrs.update({"toml": scene, "source": "three-dof"})
        for name, (array, unit) in (model or {}).items():
            f.create_dataset(f"model/{name}", data=array).attrs["unit"] = unit
        first = None
        for name, (value, unit, *own) in observables.items():
            group = f.require_group("observables").create_group(name)
            if own or not shared or first is None:
                t = np.asarray(own[0] if own else time, dtype=np.float64)
                group.create_dataset("step", data=np.arange(len(t), dtype=np.int64) * 4, maxshape=(None,))
                group.create_dataset("time", data=t, maxshape=(None,))
                first = group if first is None else first
            else:
                group["step"], group["time"] = first["step"], first["time"]
            group.create_dataset("value", data=value, maxshape=(None,) + np.shape(value)[1:]).attrs["unit"] = unit
        if run is not None:
            f.create_group("run").attrs.update(run)
        for name in groups:
            f.create_group(name)
    return path


def write_yade_history(path):
    """A YADE-like history: some observables with their own times, a /yade group, no model."""
    t = sim_time(0.5, 2e-3)
    return write_history(
        path, time=t, observables={"settlement": (f_settlement(t), "m"), "top_displacement": (f_settlement(t), "m")},
        model=None, shared=False, scene=None, run=None, groups=("yade",),
        root={"creator": "yade 2023.02a"},
    )


@pytest.fixture
def history_path(tmp_path):
    return write_history(tmp_path / "run.h5")


def test_observables_shapes_units_and_dtypes(history_path):
    t = sim_time()
    with open_history(history_path) as h:
        assert isinstance(h, History)
        assert h.names == ["displacement", "settlement"]
        assert h.time("settlement").dtype == np.float64
        assert h.step("settlement").dtype == np.int64
        np.testing.assert_array_equal(h.time("displacement"), t)
        np.testing.assert_array_equal(h.step("settlement"), np.arange(len(t)) * 4)
        np.testing.assert_array_equal(h.value("settlement"), f_settlement(t))
        assert h.value("displacement").shape == (len(t), N_LAYERS)
        assert h.shape("displacement") == (len(t), N_LAYERS)
        assert h.shape("settlement") == (len(t),)
        assert h.unit("settlement") == "m"
        assert h.n_records == len(t)
        assert h.t_start == 0.0
        assert h.t_end == pytest.approx(1.0)


def test_shared_time_is_a_hard_link_and_reads_per_observable(history_path):
    with h5py.File(history_path, "r") as f:
        assert f["observables/settlement/time"].id == f["observables/displacement/time"].id
    with open_history(history_path) as h:
        np.testing.assert_array_equal(h.time("settlement"), h.time("displacement"))


def test_metadata_model_and_groups(history_path):
    with open_history(history_path) as h:
        assert h.attrs == {"complete": True, "created": "2026-01-02T03:04:05Z", "creator": "sim 0.1.0",
                           "format": "sim-history", "format_version": 1, "status": "complete"}
        assert type(h.attrs["format_version"]) is int and type(h.attrs["complete"]) is bool
        assert (h.status, h.complete) == ("complete", True)
        assert h.scene_toml == SCENE_TOML and h.scene_source == "three-dof"
        assert h.run_stats == RUN_STATS
        assert h.groups == ["checkpoint", "model", "observables", "protocol", "run", "scene"]
        assert sorted(h.model) == ["height", "mass", "stiffness"]
        np.testing.assert_array_equal(h.model["mass"], np.full(N_LAYERS, 3.5))
        assert h.model_unit("stiffness") == "N/m/m^2"


def test_yade_history_without_model_scene_or_run(tmp_path):
    with open_history(write_yade_history(tmp_path / "yade.h5")) as h:
        assert h.names == ["settlement", "top_displacement"]
        assert h.attrs["creator"] == "yade 2023.02a"
        assert h.model == {} and h.run_stats == {}
        assert h.scene_toml is None and h.scene_source is None
        assert h.groups == ["observables", "yade"]
        assert h.t_end == pytest.approx(0.5)


def test_killed_run_reads_the_common_prefix(tmp_path):
    path = write_history(tmp_path / "killed.h5", root={"status": "running", "complete": False})
    with h5py.File(path, "a") as f:  # killed between growing value and growing time
        value = f["observables/settlement/value"]
        value.resize((value.shape[0] + 1,))
    with open_history(path) as h:
        assert (h.status, h.complete) == ("running", False)
        assert h.shape("settlement") == h.time("settlement").shape == h.value("settlement").shape


def test_empty_history_has_no_time_span(tmp_path):
    t = np.zeros(0)
    path = write_history(tmp_path / "empty.h5", time=t,
                         observables={"settlement": (t, "m")}, root={"status": "running", "complete": False})
    with open_history(path) as h:
        assert h.n_records == 0 and h.t_start is None and h.t_end is None


def test_package_level_open_history(history_path):
    h = sim.open_history(history_path)
    assert h.names == ["displacement", "settlement"]
    h.close()


def _missing(tmp_path):
    return tmp_path / "nope.h5"


def _text(tmp_path):
    path = tmp_path / "notes.h5"
    path.write_text("settlement = 1\n")
    return path


def _truncated(tmp_path):
    path = write_history(tmp_path / "cut.h5")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    return path


def _with_root(**attrs):
    return lambda tmp_path: write_history(tmp_path / "other.h5", root=attrs)


def _lacking_value(tmp_path):
    path = write_history(tmp_path / "novalue.h5")
    with h5py.File(path, "a") as f:
        del f["observables/settlement/value"]
    return path


#: a way to make a bad file -> what the HistoryError says
BAD_FILES = {
    "missing": (_missing, "no such file"),
    "text": (_text, "not an HDF5 file"),
    "truncated": (_truncated, r"truncated or corrupt.*truncated file"),
    "no-format": (_with_root(format=None), "not a sim history .no 'format' attribute"),
    "other-format": (_with_root(format="h5md"), "not a sim history .format 'h5md'"),
    "future-version": (_with_root(format_version=2),
                       r"format_version 2 is newer than this sim reads \(1\); upgrade sim"),
    "no-version": (_with_root(format_version=None), "format_version must be an integer"),
    "lacking-value": (_lacking_value, "observable 'settlement' lacks value"),
}


@pytest.mark.parametrize("kind", BAD_FILES)
def test_bad_file_raises_one_line_history_error(tmp_path, kind):
    make, message = BAD_FILES[kind]
    path = make(tmp_path)
    with pytest.raises(HistoryError, match=message) as info:
        open_history(path)
    assert str(info.value).startswith(f"{path}: ")
    assert "\n" not in str(info.value)
    assert info.value.path == str(path)


@pytest.mark.parametrize("call", [lambda h: h.value("velocity"), lambda h: h.shape("velocity"),
                                  lambda h: h.model_unit("damping")])
def test_unknown_name_lists_the_available_ones(history_path, call):
    with open_history(history_path) as h, pytest.raises(HistoryError, match="available: "):
        call(h)
