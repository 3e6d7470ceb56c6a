"""``sim sweep``: points, the index, executors (serial, local pool, Dask), faults, resume."""

import json
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import sim_process
from sim.cli.main import main
from sim.errors import InputError
from sim.history.compare import compare
from sim.runner import run_to_file
from sim.scene.load import scene_from_text
from sim.sweep import build_points, read_sweep, sweep
from sim.sweep.index import is_sweep
from sim.sweep.points import parse_dist, parse_grid, resolve

SHORT = ["run.duration=0.3"]


def identical(a, b, rtol=0.0, atol=0.0):
    """``sim compare --rtol 0 --atol 0``: every dataset of the two histories equal."""
    r = compare(a, b, rtol=rtol, atol=atol)
    return r["match"] and not r["only_in_a"] and not r["only_in_b"]


# ----------------------------------------------------------------------------- points
def test_grid_is_every_combination_last_key_fastest():
    pts = build_points([("a.x", [1, 2]), ("b.y", [10.0, 20.0, 30.0])])
    assert pts == [{"a.x": 1, "b.y": 10.0}, {"a.x": 1, "b.y": 20.0}, {"a.x": 1, "b.y": 30.0},
                   {"a.x": 2, "b.y": 10.0}, {"a.x": 2, "b.y": 20.0}, {"a.x": 2, "b.y": 30.0}]


def test_zip_takes_lists_side_by_side_and_needs_one_length():
    assert build_points([("a", [1, 2]), ("b", [3, 4])], zipped=True) == [{"a": 1, "b": 3}, {"a": 2, "b": 4}]
    with pytest.raises(InputError, match="one length"):
        build_points([("a", [1, 2]), ("b", [3])], zipped=True)


def test_samples_are_seeded_and_follow_their_distribution():
    d = [parse_dist("k=normal:10,2"), parse_dist("u=uniform:1,3")]
    a = build_points(samples=4000, dists=d, seed=7)
    assert a == build_points(samples=4000, dists=d, seed=7)
    k = np.array([p["k"] for p in a])
    u = np.array([p["u"] for p in a])
    assert abs(k.mean() - 10) < 0.15 and abs(k.std() - 2) < 0.1
    assert u.min() >= 1 and u.max() <= 3 and abs(u.mean() - 2) < 0.05


@pytest.mark.parametrize("spec,match", [("excitation.amplitude=", "empty"), ("=1,2", "no key"),
                                        ("excitation.amplitude", "KEY=V1"), ("excitation.amplitude=1,,2", "empty")])
def test_bad_grid_specs(spec, match):
    with pytest.raises(InputError, match=match):
        parse_grid(spec)


@pytest.mark.parametrize("spec,match", [("k=gamma:1,2", "one of"), ("k=normal:1", "MEAN,SD"),
                                        ("k=uniform:3,1", "LO < HI"), ("k=normal:a,b", "numbers")])
def test_bad_dist_specs(spec, match):
    with pytest.raises(InputError, match=match):
        parse_dist(spec)


def test_every_point_is_checked_before_any_run():
    with pytest.raises(Exception, match=r"point 1 \(excitation.amplitude=-1\)"):
        resolve("wheat-model-bin-thesis", SHORT, [{"excitation.amplitude": 1e-4}, {"excitation.amplitude": -1}])


# ----------------------------------------------------------------------------- CLI input errors
@pytest.mark.parametrize("grid,match", [
    ("excitation.amplitud=1e-4,2e-4", "unknown key `excitation.amplitud`"),
    ("excitation.amplitude=", "list of values is empty"),
    ("excitation.amplitude=1e-4,abc", "must be a number"),
    ("layers.count=10,2.5", "layers.count"),
])
def test_bad_sweep_exits_2_with_one_line_before_running(tmp_path, capsys, grid, match):
    out = tmp_path / "s.h5"
    assert main(["sweep", "wheat-model-bin-thesis", "--grid", grid, "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and match in err[0]
    assert not out.exists() and not (tmp_path / "s.points").exists()


@pytest.mark.parametrize("executor", ["serial", "local"])
def test_zero_workers_exit_2_for_every_executor(tmp_path, capsys, executor):
    """--workers 0 was taken by the serial executor (and by the pool's default) without a word."""
    out = tmp_path / "s.h5"
    assert main(["sweep", "wheat-model-bin-thesis", "--grid", "excitation.amplitude=1e-4", "--executor", executor,
                 "--workers", "0", "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--workers must be >= 1, got 0" in err[0] and not out.exists()


def test_unreachable_scheduler_exits_2(tmp_path, capsys):
    """Refused with one line (how fast is the executor's connect timeout, not asserted here)."""
    code = main(["sweep", "wheat-model-bin-thesis", "--grid", "excitation.amplitude=1e-4", "--set", "run.duration=0.1",
                 "--executor", "dask", "--scheduler", "tcp://127.0.0.1:9", "-o", str(tmp_path / "s.h5")])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no Dask scheduler answered" in err[0]
    assert not (tmp_path / "s.h5").exists()


def test_an_existing_file_is_never_overwritten(tmp_path, capsys):
    out = tmp_path / "mine.h5"
    out.write_bytes(b"my data")
    assert main(["sweep", "wheat-model-bin-thesis", "--grid", "excitation.amplitude=1e-4", "-o", str(out)]) == 2
    assert "not a sweep index" in capsys.readouterr().err
    assert out.read_bytes() == b"my data"


# ----------------------------------------------------------------------------- serial sweep, resume, failures
def _grid():
    return [("excitation.amplitude", [1e-4, 3e-4]), ("excitation.frequency", [20.0, 30.0])]


def test_serial_points_equal_standalone_runs(tmp_path):
    res = sweep("wheat-model-bin-thesis", tmp_path / "s.h5", grids=_grid(), sets=SHORT)
    assert [p["status"] for p in res["points"]] == ["complete"] * 4
    _, texts = resolve("wheat-model-bin-thesis", SHORT, [p["parameters"] for p in res["points"]])
    for p, text in zip(res["points"], texts):
        alone = tmp_path / f"alone-{len(os.listdir(tmp_path))}.h5"
        summary = run_to_file(scene_from_text(text, "wheat-model-bin-thesis"), str(alone), quiet=True)
        assert p["settlement"] == summary["settlement"]
        assert identical(p["history"], str(alone))


def test_rerun_resumes_and_another_sweep_is_refused(tmp_path, capsys):
    out = tmp_path / "s.h5"
    first = sweep("wheat-model-bin-thesis", out, grids=_grid(), sets=SHORT)
    import h5py

    with h5py.File(out, "r+") as f:  # as an interrupted sweep leaves it: two points not finished
        f["points/status"][1] = "pending"
        f["points/status"][3] = "pending"
        f.attrs["status"] = "interrupted"
    again = sweep("wheat-model-bin-thesis", out, grids=_grid(), sets=SHORT)
    assert again["run"] == 2 and again["skipped"] == 2
    assert [p["settlement"] for p in again["points"]] == [p["settlement"] for p in first["points"]]
    assert read_sweep(out)["attrs"]["status"] == "complete"
    code = main(["sweep", "wheat-model-bin-thesis", "--grid", "excitation.amplitude=1e-4", "-o", str(out)])
    assert code == 2 and "index of another sweep" in capsys.readouterr().err


def test_a_failing_point_is_recorded_and_the_sweep_goes_on(tmp_path, capsys):
    out = tmp_path / "s.h5"
    code = main(["sweep", "wheat-model-bin-thesis", "--grid", "run.memory_limit=10.0,1e-9,10.0", "--set", "run.duration=0.3",
                 "-o", str(out), "-q"])
    assert code == 3
    t = read_sweep(out)
    assert list(t["status"]) == ["complete", "error", "complete"]
    assert t["exit_class"][1] == 2 and "memory" in t["error"][1]
    assert np.isfinite(t["settlement"][[0, 2]]).all() and np.isnan(t["settlement"][1])


def test_json_lists_every_point(tmp_path, capsys):
    out = tmp_path / "s.h5"
    assert main(["sweep", "wheat-model-bin-thesis", "--grid", "excitation.amplitude=1e-4,2e-4", "--set", "run.duration=0.3",
                 "--set", "excitation.frequency=25", "-o", str(out), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert [p["parameters"] for p in d["points"]] == [{"excitation.amplitude": 1e-4}, {"excitation.amplitude": 2e-4}]
    assert {"status", "settlement", "max_settlement_amplitude", "wall_time"} <= set(d["points"][0])
    assert d["wall_time"] > 0
    # --set applies to every point: the stored scenes say 25 Hz
    from sim.history.reader import open_history

    for p in d["points"]:
        with open_history(p["history"]) as h:
            assert "frequency = 25.0" in h.scene_toml


def test_info_and_plot_read_the_index(tmp_path, capsys):
    out = tmp_path / "s.h5"
    sweep("wheat-model-bin-thesis", out, grids=_grid(), sets=SHORT)
    assert is_sweep(out)
    assert main(["info", str(out), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["counts"]["complete"] == 4 and info["keys"] == ["excitation.amplitude", "excitation.frequency"]
    assert main(["plot", str(out), "-o", str(tmp_path / "m.png"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["panels"][0]["kind"] == "sweep-map"
    assert (tmp_path / "m.png").stat().st_size > 0


def test_local_pool_equals_serial(tmp_path):
    a = sweep("wheat-model-bin-thesis", tmp_path / "a.h5", grids=_grid(), sets=SHORT)
    b = sweep("wheat-model-bin-thesis", tmp_path / "b.h5", grids=_grid(), sets=SHORT, executor="local", workers=2)
    for p, q in zip(a["points"], b["points"]):
        assert identical(p["history"], q["history"], rtol=0.0, atol=0.0)


# ----------------------------------------------------------------------------- killed workers
def _descendants(pid):
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        for task in os.listdir(f"/proc/{p}/task"):
            try:
                with open(f"/proc/{p}/task/{task}/children") as fh:
                    kids = [int(k) for k in fh.read().split()]
            except OSError:
                kids = []
            out += kids
            todo += kids
    return out


def _cmdline(pid):
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as fh:
            return fh.read().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def _workers(pid, executor):
    """Worker processes of a running sweep: the pool's, or the Dask workers (children of nannies)."""
    procs = [p for p in _descendants(pid) if "resource_tracker" not in _cmdline(p)]
    if executor == "local":
        return [p for p in procs if "multiprocessing" in _cmdline(p)]
    # Dask: worker processes are the leaves (a nanny's child); the nannies have children
    return [p for p in procs if not _descendants(p) and "multiprocessing" in _cmdline(p)]


@pytest.mark.parametrize("executor", ["local", "dask"])
def test_a_killed_worker_loses_only_its_point(tmp_path, executor):
    grid = "excitation.amplitude=1e-4,2e-4,3e-4,4e-4,5e-4,6e-4"
    sets = ["--set", "run.duration=40"]
    out = tmp_path / "k.h5"
    cmd = [sys.executable, "-m", "sim.cli.main", "sweep", "wheat-model-bin-thesis", "--grid", grid, *sets, "-o", str(out),
           "--executor", executor, "--workers", "2", "-q"]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    points = tmp_path / "k.points"
    deadline = time.time() + 900
    killed = None
    while time.time() < deadline and killed is None:  # a point is under way: a history is being written
        time.sleep(0.2)
        if points.is_dir() and any(points.iterdir()):
            workers = _workers(p.pid, executor)
            if len(workers) >= 2:
                killed = workers[0]
                os.kill(killed, signal.SIGKILL)
    assert killed is not None, "no worker to kill"
    stdout, stderr = p.communicate(timeout=300)
    assert p.returncode == 0, stderr
    t = read_sweep(out)
    assert list(t["status"]) == ["complete"] * 6
    if executor == "local":  # the pool knows which point the dead worker held: that one ran twice
        assert sorted(t["attempts"]) == [1, 1, 1, 1, 1, 2]
    ref = sweep("wheat-model-bin-thesis", tmp_path / "serial.h5", grids=[parse_grid(grid)], sets=["run.duration=40"])
    for i, q in enumerate(ref["points"]):
        assert identical(t["history"][i], q["history"], rtol=0.0, atol=0.0), i


def _dies_in_mid_message(index, delay):
    """A pool task (run in a worker): point ``index`` after ``delay`` s. Point 0's worker dies as a worker
    killed in the middle of sending its rows does: it writes the start of a message (a length, then part of
    the bytes) on every pipe it can write to, then ends at once. The pipes are found among the process's
    objects: the test must tear the message that the pool itself would send."""
    import gc
    import struct
    from multiprocessing.connection import Connection

    time.sleep(delay)
    if index == 0:
        for obj in gc.get_objects():
            if isinstance(obj, Connection) and not obj.closed and obj.writable and not obj.readable:
                obj._send(struct.pack("!i", 1000) + b"torn")
        os._exit(9)
    return [{"index": index, "status": "complete"}]


def test_a_worker_that_dies_in_mid_message_does_not_stop_the_others():
    """With one result queue shared by the pool, a worker killed while it was sending left the queue's lock
    held: no other worker's rows arrived and the sweep hung (a flaky test found it). Each worker now has a
    pipe of its own: the torn message ends that pipe only, the point is run again (and given up after its
    retries), and the other points' rows arrive."""
    import threading

    from sim.sweep.executors import LocalExecutor

    ex = LocalExecutor(workers=2)
    rows, error = [], []

    def run():
        try:
            ex.run(_dies_in_mid_message, [((0,), (0, 0.0)), ((1,), (1, 1.0)), ((2,), (2, 1.0))],
                   on_start=lambda index: None, on_result=rows.append, retries=1)
        except BaseException as exc:  # noqa: BLE001 - reported below
            error.append(exc)

    t = threading.Thread(target=run, daemon=True)
    t.start()
    t.join(timeout=120)
    hung = t.is_alive()
    ex.close()
    assert not hung, "the pool hung after a worker died in the middle of a message"
    assert not error, error
    by = {r["index"]: r for r in rows}
    assert sorted(by) == [0, 1, 2] and by[1]["status"] == by[2]["status"] == "complete"
    assert by[0]["status"] == "error" and "its worker died 2 times (last exit code 9)" in by[0]["error"]


@pytest.mark.parametrize("executor,sig", [("local", signal.SIGINT), ("serial", signal.SIGINT),
                                          ("serial", signal.SIGTERM), ("local", signal.SIGTERM)])
def test_a_signal_stops_the_sweep_and_leaves_a_consistent_index_that_resumes(tmp_path, executor, sig):
    """SIGINT (Ctrl-C, to the whole process group) or SIGTERM (to the sweep's process, as a job
    manager sends it) during a sweep: the sweep stops (exit 130 / 143, one line naming the signal and
    what it kept, no traceback), the index readable and marked interrupted, its finished rows complete,
    the point under way pending, none run after the signal; the same command then finishes the rest.
    In the serial sweep the point under way takes the signal itself (its run saves its history)."""
    grid = "excitation.amplitude=1e-4,2e-4,3e-4,4e-4,5e-4,6e-4,7e-4,8e-4"
    out = tmp_path / "c.h5"
    # the default handling of Ctrl-C, as a terminal gives it (conftest.sim_process)
    args = ["sweep", "wheat-model-bin-thesis", "--grid", grid, "--set", "run.duration=20", "-o", str(out),
            "--executor", executor, "--workers", "2", "-q"]
    p = sim_process(args, start_new_session=True)
    deadline = time.time() + 900
    while time.time() < deadline:
        time.sleep(0.2)
        if out.exists() and len(list((tmp_path / "c.points").glob("*.h5"))) >= 3:
            break
    if sig == signal.SIGINT:
        os.killpg(p.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the whole process group
    else:
        os.kill(p.pid, signal.SIGTERM)
    _, stderr = p.communicate(timeout=900)
    assert p.returncode == 128 + sig, stderr
    assert "Traceback" not in stderr
    t = read_sweep(out)
    assert t["attrs"]["status"] == "interrupted"
    done = t["status"] == "complete"
    assert np.isfinite(t["settlement"][done]).all()
    assert set(t["status"]) <= {"complete", "pending"} and not done.all()
    assert re.search(rf"interrupted by {sig.name}: {int(done.sum())} of 8 points complete", stderr), stderr
    if executor == "serial":  # one point at a time: the points after the one under way never started
        first = int(np.argmin(done))
        assert done[:first].all() and not done[first:].any() and (t["attempts"][first + 1:] == 0).all()
    again = subprocess.run([sys.executable, "-m", "sim.cli.main", *args], capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    t2 = read_sweep(out)
    assert list(t2["status"]) == ["complete"] * 8 and t2["attrs"]["status"] == "complete"
    assert np.array_equal(t2["settlement"][done], t["settlement"][done])
