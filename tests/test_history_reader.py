"""Tests of sim.history.reader on small files written here in the documented layout.

``write_history`` and the fixture constants are also used by test_compare and
test_info.
"""

import os
import random
import struct
import subprocess
import sys

import h5py
import numpy as np
import pytest

import sim
from sim.errors import HistoryError
from sim.history import History, open_history
from sim.history import reader

N_LAYERS = 4
DT_RECORD = 1e-3  # s
SCENE_TOML = 'name = "three-dof"\n[layers]\ncount = 4\n'
RUN_STATS = {"steps": 4000, "dt": 2.5e-4, "wall_time": 0.5, "layer_steps_per_s": 3.2e4}
#: a /protocol table of two amplitude steps (SI), as ``sim run`` writes for a steps scene
PROTOCOL = {"amplitude": ([2e-4, 4e-4], "m"), "floor_amplitude": ([2.1e-4, 4.1e-4], "m"),
            "top_amplitude": ([3e-4, 6e-4], "m"), "settlement": ([1e-4, 3e-4], "m"), "t_end": ([0.5, 1.0], "s")}
PROTOCOL_ATTRS = {"applied_at": "floor", "frequency": 30.0, "settlement_limit": 5e-4,
                  "max_settlement_amplitude": 6e-4}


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
    """Write a history in the documented layout (README, "History files") and return its path.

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


def add_checkpoint(path, step=2000, dt=2.5e-4, n_records=501):
    """Give a history a complete checkpoint slot, as the writer leaves one (t = step * dt)."""
    with h5py.File(path, "a") as f:
        cp = f.require_group("checkpoint")
        cp.require_group("slot0").attrs.update({"step": step, "dt": dt, "n_records": n_records, "wall_time": 0.2})
        cp.attrs.update({"current": 0, "n_records": n_records})
    return path


def add_protocol(path, columns=PROTOCOL, attrs=PROTOCOL_ATTRS):
    """Write a /protocol table (one 1-D dataset per column, attr unit), replacing any."""
    with h5py.File(path, "a") as f:
        if "protocol" in f:
            del f["protocol"]
        group = f.create_group("protocol")
        for name, (data, unit) in columns.items():
            group.create_dataset(name, data=np.asarray(data, dtype=np.float64)).attrs["unit"] = unit
        group.attrs.update(attrs)
    return path


def damaged_copy(source, target, offset, fill, size=4096):
    """Copy of ``source`` with ``size`` bytes from ``offset`` zeroed (fill "zero") or random (seeded)."""
    data = bytearray(source.read_bytes())
    end = min(offset + size, len(data))
    rng = random.Random(offset)
    data[offset:end] = bytes(end - offset) if fill == "zero" else bytes(rng.getrandbits(8) for _ in range(end - offset))
    target.write_bytes(bytes(data))
    return target


def offsets(path, stride=2048):
    """Byte offsets every ``stride`` bytes of a file (damage of 4 KiB there overlaps the next one)."""
    return range(0, path.stat().st_size, stride)


def read_everything(path):
    """Touch every part of a history through the reader API (what info and compare read, and more)."""
    with open_history(path) as h:
        for name in h.names:
            h.time(name), h.step(name), h.value(name), h.unit(name), h.shape(name)
        for name in h.model:
            h.model_unit(name)
        return h.time_span, h.n_records, h.groups, h.protocol, h.checkpoint, h.attrs, h.run_stats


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
    "truncated": (_truncated, r"damaged or truncated history: .*truncated file"),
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


# -- damaged files: every access gives one HistoryError line ------------------------------

DAMAGE = "damaged or truncated history: "


def _assert_one_line_error(error, path):
    assert str(error).startswith(f"{path}: ") and "\n" not in str(error)


def outcome(path):
    """What reading everything in a damaged file gives: "read", or the error's type and text."""
    try:
        read_everything(path)
    except Exception as exc:  # the scan classifies outcomes; the test asserts which are allowed
        return f"{type(exc).__name__}: {exc}"
    return "read"


@pytest.mark.parametrize("fill", ["zero", "random"])
def test_damage_anywhere_reads_or_raises_one_history_error(tmp_path, fill):
    good = write_history(tmp_path / "good.h5")
    add_protocol(add_checkpoint(good))
    path = tmp_path / "dam.h5"
    seen = {offset: outcome(damaged_copy(good, path, offset, fill)) for offset in offsets(good)}
    wrong = {offset: text for offset, text in seen.items()
             if text != "read" and not (text.startswith(f"HistoryError: {path}: ") and "\n" not in text)}
    assert wrong == {}
    assert any(text != "read" for text in seen.values())  # the damage did hit the structure


def break_root_group(source, target):
    """Copy of ``source`` with the root group's B-tree zeroed: HDF5 says ``wrong B-tree signature``.

    Superblock version 0 (what h5py writes by default): the root symbol table entry's
    scratch pad, at byte 80, holds the B-tree address.
    """
    data = bytearray(source.read_bytes())
    assert data[8] == 0
    btree = struct.unpack("<Q", data[80:88])[0]
    data[btree:btree + 64] = bytes(64)
    target.write_bytes(bytes(data))
    return target


def test_wrong_b_tree_signature(tmp_path):
    """The reported case: the root group's B-tree overwritten by a second writer."""
    path = break_root_group(write_history(tmp_path / "run.h5"), tmp_path / "dam.h5")
    with pytest.raises(HistoryError, match=DAMAGE + ".*wrong B-tree signature") as info:
        open_history(path)
    _assert_one_line_error(info.value, path)


def cut_datasets(tmp_path, **history):
    """Superblock and groups fine, but the datasets' last chunks lie past the (patched) end of file.

    The history gets 3000 more records appended after it was written (their chunks go
    to the end of the file), then the file is cut in the middle of those chunks and the
    superblock's end-of-file address set to the new length, so HDF5 opens it normally.
    """
    path = write_history(tmp_path / "cut.h5", **history)
    with h5py.File(path, "a") as f:
        n = 4001
        for name, shape in (("settlement", (n,)), ("displacement", (n, N_LAYERS))):
            f[f"observables/{name}/value"].resize(shape)
            f[f"observables/{name}/value"][1001:] = 1.0
        f["observables/settlement/time"].resize((n,))
        f["observables/settlement/time"][1001:] = np.arange(1001, n) * DT_RECORD
        f["observables/settlement/step"].resize((n,))
        f["observables/settlement/step"][1001:] = np.arange(1001, n) * 4
    data = bytearray(path.read_bytes())
    assert data[8] == 0  # superblock version 0: end-of-file address at byte 40
    cut = len(data) * 2 // 3
    data = data[:cut]
    data[40:48] = struct.pack("<Q", cut)
    path.write_bytes(bytes(data))
    return path


def test_datasets_cut_past_the_end_of_file(tmp_path):
    path = cut_datasets(tmp_path)
    with open_history(path) as h:  # opens: the structure is intact
        assert h.names == ["displacement", "settlement"]
        with pytest.raises(HistoryError, match=DAMAGE + r"observables/displacement/value: .*addr overflow"):
            h.value("displacement")


def test_time_going_backwards_is_damage(tmp_path):
    """Zeroed records of an uncompressed time dataset read without an HDF5 error: the reader checks."""
    path = write_history(tmp_path / "zeroed.h5")
    with h5py.File(path, "a") as f:
        f["observables/settlement/time"][600:] = 0.0
    with open_history(path) as h, pytest.raises(
            HistoryError, match=DAMAGE + r"observables/settlement/time is not increasing at record 600 "
                                         r"\(0.599 s, then 0 s\)"):
        h.time("settlement")


@pytest.mark.parametrize("key, bad, shown", [("step", "repeat", "36, then 36"), ("time", "repeat", "0.009 s, then 0.009 s"),
                                            ("time", np.nan, "0.009 s, then nan s")])
def test_repeated_or_nan_time_or_step_is_damage(tmp_path, key, bad, shown):
    path = write_history(tmp_path / "bad.h5")
    with h5py.File(path, "a") as f:
        dataset = f[f"observables/settlement/{key}"]
        dataset[10] = dataset[9] if bad == "repeat" else bad
    read = {"step": History.step, "time": History.time}[key]
    with open_history(path) as h, pytest.raises(
            HistoryError, match=f"{key} is not increasing at record 10 \\({shown}\\)"):
        read(h, "settlement")


def spliced(head, tail, at, target):
    """``head``'s bytes up to ``at``, then ``tail``'s from ``at`` on (two writers of one file)."""
    data = head.read_bytes()[:at]
    target.write_bytes(data + tail.read_bytes()[len(data):])
    return target


def test_second_writer_over_the_first(tmp_path):
    """A second writer truncated the file and wrote a fresh history; the first one went on writing.

    Where the first writer's later bytes land inside the second's structures, the file
    is damaged (or, by luck, still reads); the second's bytes alone over the first's
    tail read as the second history.
    """
    first = write_history(tmp_path / "first.h5", time=sim_time(3.0))
    second = write_history(tmp_path / "second.h5", time=sim_time(0.5), root={"status": "running", "complete": False})
    path = tmp_path / "both.h5"
    size = second.stat().st_size
    with open_history(spliced(second, first, size, path)) as h:
        assert h.attrs["status"] == "running" and h.n_records == 501
    seen = {at: outcome(spliced(second, first, at, path)) for at in range(0, size, 1024)}
    wrong = {at: text for at, text in seen.items()
             if text != "read" and not (text.startswith(f"HistoryError: {path}: ") and "\n" not in text)}
    assert wrong == {}
    assert any(text.startswith(f"HistoryError: {path}: {DAMAGE}") for text in seen.values())


def test_scene_text_that_is_not_text_is_damage(tmp_path):
    path = write_history(tmp_path / "run.h5")
    with h5py.File(path, "a") as f:
        f["scene"].attrs["toml"] = np.arange(3)
    with pytest.raises(HistoryError, match=DAMAGE + "scene attr toml is list, not text"):
        open_history(path)


def test_close_after_damage_does_not_raise(tmp_path):
    path = cut_datasets(tmp_path)
    h = open_history(path)
    with pytest.raises(HistoryError):
        h.value("displacement")
    h.close()


# -- checkpoint, protocol and the writer's file lock -------------------------------------

def test_checkpoint_and_protocol(tmp_path):
    path = add_protocol(add_checkpoint(write_history(tmp_path / "run.h5")))
    with open_history(path) as h:
        assert h.checkpoint == {"n_records": 501, "step": 2000, "time": pytest.approx(0.5), "wall_time": 0.2,
                                "checksum": None}  # a hand-made slot stores no checksum
        table = h.protocol
        assert list(table.columns) == ["amplitude", "floor_amplitude", "top_amplitude", "settlement", "t_end"]
        np.testing.assert_array_equal(table.columns["settlement"], [1e-4, 3e-4])
        assert table.units["t_end"] == "s" and table.attrs == PROTOCOL_ATTRS


def test_no_checkpoint_slot_or_protocol(tmp_path):
    """The fixture's empty /checkpoint group holds no complete slot: nothing to resume from."""
    with open_history(write_history(tmp_path / "run.h5", groups=("checkpoint",))) as h:
        assert h.checkpoint is None and h.protocol is None


HOLD_OPEN = "import sys, time, h5py; f = h5py.File(sys.argv[1], 'r+'); print('open', flush=True); time.sleep(60)"


@pytest.fixture
def held_open(tmp_path):
    """A history that another process holds open for writing (the HDF5 file lock)."""
    path = write_history(tmp_path / "held.h5", root={"status": "running", "complete": False})
    env = {k: v for k, v in os.environ.items() if k != "HDF5_USE_FILE_LOCKING"}
    proc = subprocess.Popen([sys.executable, "-c", HOLD_OPEN, str(path)], stdout=subprocess.PIPE, text=True, env=env)
    assert proc.stdout.readline() == "open\n"
    yield path, proc
    proc.kill()
    proc.wait()


def test_writer_holds_lock(held_open, monkeypatch):
    path, proc = held_open
    monkeypatch.delenv("HDF5_USE_FILE_LOCKING", raising=False)
    assert reader.writer_holds_lock(path) is True
    proc.kill()
    proc.wait()
    assert reader.writer_holds_lock(path) is False


@pytest.mark.parametrize("value", ["FALSE", "0"])
def test_lock_cannot_tell_when_locking_is_disabled(history_path, monkeypatch, value):
    monkeypatch.setenv("HDF5_USE_FILE_LOCKING", value)
    assert reader.writer_holds_lock(history_path) is None


def test_lock_cannot_tell_while_open_here(history_path, monkeypatch):
    monkeypatch.delenv("HDF5_USE_FILE_LOCKING", raising=False)
    with open_history(history_path):
        assert reader.writer_holds_lock(history_path) is None
