"""Tests of ``sim info`` (text report and --json) on histories written here."""

import json
import os
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

from conftest import cli_runner
from sim.cli.info import scene_name
from sim.cli.main import main
from sim.errors import HistoryError
from sim.history import open_history
from test_history_reader import (BAD_FILES, N_LAYERS, PROTOCOL_ATTRS, RUN_STATS, add_checkpoint, add_protocol,
                                 cut_datasets, f_settlement, held_open, sim_time, write_history, write_yade_history)

assert held_open  # a fixture, imported for the lock tests


run_cli = cli_runner("info")

@pytest.fixture
def history_path(tmp_path):
    return write_history(tmp_path / "run.h5")


def test_text_report(capsys, history_path):
    code, out, err = run_cli(capsys, history_path)
    assert code == 0 and err == ""
    lines = out.splitlines()
    assert f"file:      {history_path}" in lines
    assert "scene:     three-dof (source: three-dof)" in lines
    assert "creator:   sim 0.1.0, created 2026-01-02T03:04:05Z" in lines
    assert "status:    complete" in lines
    assert "time:      0 .. 1 s (1 s simulated)" in lines
    assert "records:   1001" in lines
    assert any(line.split() == ["displacement", f"(1001,{N_LAYERS})", "m"] for line in lines)
    assert any(line.split() == ["settlement", "(1001,)", "m"] for line in lines)
    assert any(line.split() == ["mass", f"({N_LAYERS},)", "kg/m^2"] for line in lines)
    for line in ("  steps = 4000", "  dt = 0.00025 s", "  wall_time = 0.5 s", "  layer_steps_per_s = 32000 1/s"):
        assert line in lines
    assert "groups:    checkpoint, model, observables, protocol, run, scene" in lines


def test_json_report(capsys, history_path):
    code, out, _ = run_cli(capsys, history_path, "--json")
    info = json.loads(out)
    assert code == 0
    assert info["scene"] == {"name": "three-dof", "source": "three-dof"}
    assert (info["creator"], info["status"], info["complete"], info["format_version"]) == \
        ("sim 0.1.0", "complete", True, 1)
    assert info["time"] == {"start": 0.0, "end": pytest.approx(1.0), "span": pytest.approx(1.0), "unreadable": None}
    assert info["n_records"] == 1001
    assert info["observables"] == {"displacement": {"shape": [1001, N_LAYERS], "unit": "m"},
                                   "settlement": {"shape": [1001], "unit": "m"}}
    assert info["model"]["stiffness"] == {"shape": [N_LAYERS], "unit": "N/m/m^2"}
    assert info["run"] == RUN_STATS
    assert info["groups"] == ["checkpoint", "model", "observables", "protocol", "run", "scene"]


def test_yade_history_without_scene_model_or_run(capsys, tmp_path):
    code, out, _ = run_cli(capsys, write_yade_history(tmp_path / "yade.h5"))
    assert code == 0
    for line in ("scene:     - (source: -)", "creator:   yade 2023.02a, created 2026-01-02T03:04:05Z",
                 "model: none", "run: no statistics", "groups:    observables, yade"):
        assert line in out.splitlines()


def test_killed_run_before_the_first_record(capsys, tmp_path):
    t = np.zeros(0)
    path = write_history(tmp_path / "killed.h5", time=t, observables={"settlement": (t, "m")},
                         root={"status": "running", "complete": False})
    code, out, _ = run_cli(capsys, path)
    assert code == 0
    assert "time:      nothing recorded" in out
    assert ("status:    interrupted or killed (the writer did not finish and no process holds the file; "
            "no checkpoint: not resumable)") in out
    info = json.loads(run_cli(capsys, path, "--json")[1])
    assert info["time"] == {"start": None, "end": None, "span": None, "unreadable": None} and info["n_records"] == 0


@pytest.mark.parametrize("text, name", [
    ('name = "hao-bin"\n[bin]\nheight = 1.0\n', "hao-bin"),
    ("[bin]\nheight = 1.0\n", None),
    ("name = \n", None),
    ("name = 3\n", None),
    (None, None),
])
def test_scene_name(text, name):
    assert scene_name(text) == name


@pytest.mark.parametrize("kind", ["missing", "text", "truncated", "future-version"])
def test_unreadable_file_exits_2(capsys, tmp_path, kind):
    make, message = BAD_FILES[kind]
    path = make(tmp_path)
    code, out, err = run_cli(capsys, path)
    assert code == 2 and out == "" and err.count("\n") == 1
    assert err.startswith(f"sim info: error: {path}: ")


# -- status: one coherent line --------------------------------------------------------------

def _status_line(capsys, path):
    code, out, err = run_cli(capsys, path)
    assert code == 0 and err == ""
    return next(line for line in out.splitlines() if line.startswith("status:")).removeprefix("status:").strip()


def _json(capsys, path):
    code, out, _ = run_cli(capsys, path, "--json")
    assert code == 0
    return json.loads(out)


#: case -> (root attrs, run stats, checkpoint?, status text with {path}, resumable: what ``sim run
#: --resume`` accepts; a failed run with a checkpoint is, e.g. after a full disk was cleared)
STATUSES = {
    "complete": ({}, RUN_STATS, True, "complete", False),
    "interrupted": ({"status": "interrupted", "complete": False},
                    {**RUN_STATS, "message": "interrupted by SIGINT at t = 0.5 s"}, True,
                    "interrupted (resumable with sim run --resume {path})", True),
    "interrupted-no-checkpoint": ({"status": "interrupted", "complete": False}, RUN_STATS, False,
                                  "interrupted (no checkpoint: not resumable)", False),
    "failed-message": ({"status": "failed", "complete": False},
                       {**RUN_STATS, "message": "blow-up at t = 0.31 s: energy grew 1e6-fold"}, True,
                       "failed: blow-up at t = 0.31 s: energy grew 1e6-fold", True),
    "failed-error": ({"status": "failed", "complete": False}, {"error": "write error: [Errno 28] No space left"},
                     True, "failed: write error: [Errno 28] No space left", True),
    "failed-silent": ({"status": "failed", "complete": False}, None, False, "failed (no message stored)", False),
    "killed": ({"status": "running", "complete": False}, None, True,
               "interrupted or killed (the writer did not finish and no process holds the file; "
               "resumable with sim run --resume {path})", True),
    "incoherent": ({"status": "complete", "complete": False}, RUN_STATS, False,
                   "complete? (status 'complete' but complete = false: the writer did not finish)", False),
    "no-status": ({"status": None, "complete": None}, None, False, "unknown (no status attribute)", False),
}


@pytest.mark.parametrize("case", STATUSES)
def test_status_is_one_coherent_line(capsys, tmp_path, monkeypatch, case):
    monkeypatch.delenv("HDF5_USE_FILE_LOCKING", raising=False)
    root, run, checkpoint, text, resumable = STATUSES[case]
    path = write_history(tmp_path / "run.h5", root=root, run=run)
    if checkpoint:
        add_checkpoint(path)
    assert _status_line(capsys, path) == text.format(path=path)
    info = _json(capsys, path)
    assert info["status_text"] == text.format(path=path) and info["resumable"] is resumable


def test_running_while_a_writer_holds_the_file(capsys, held_open, monkeypatch):
    path, proc = held_open
    monkeypatch.delenv("HDF5_USE_FILE_LOCKING", raising=False)
    assert _status_line(capsys, path) == "running (a writer holds the file)"
    assert _json(capsys, path)["writer_holds_lock"] is True
    proc.kill()
    proc.wait()
    assert _status_line(capsys, path).startswith("interrupted or killed (the writer did not finish")
    assert _json(capsys, path)["writer_holds_lock"] is False


def test_running_when_locking_is_off_says_it_cannot_tell(capsys, tmp_path, monkeypatch):
    monkeypatch.setenv("HDF5_USE_FILE_LOCKING", "FALSE")
    path = add_checkpoint(write_history(tmp_path / "run.h5", root={"status": "running", "complete": False}))
    assert _status_line(capsys, path) == (
        "running or killed (the writer did not finish; cannot tell whether it still runs: HDF5 file locking "
        f"is off; resumable with sim run --resume {path})")
    assert _json(capsys, path)["writer_holds_lock"] is None


def _wait_for_checkpoint(path, proc, timeout=900.0):
    """Poll a running ``sim run`` until its history holds a checkpoint (reads may race the writer)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.stderr.read()
        if path.exists():
            try:
                with open_history(path) as h:
                    if h.checkpoint is not None:
                        return
            except HistoryError:
                pass  # the writer is between two flushes
        time.sleep(0.2)
    raise AssertionError("no checkpoint appeared")


def test_killed_real_run(capsys, tmp_path, monkeypatch):
    """``sim run`` killed with SIGKILL: running while it runs, then interrupted or killed, resumable."""
    monkeypatch.delenv("HDF5_USE_FILE_LOCKING", raising=False)
    path = tmp_path / "killed.h5"
    env = {k: v for k, v in os.environ.items() if k != "HDF5_USE_FILE_LOCKING"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "sim.cli.main", "run", "wheat-model-bin-thesis", "--set", "run.duration=1000",
         "--set", "run.flush_interval=0.05", "-o", str(path), "--quiet"],
        stderr=subprocess.PIPE, text=True, env=env)
    try:
        _wait_for_checkpoint(path, proc)
        assert _status_line(capsys, path) == "running (a writer holds the file)"
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert _status_line(capsys, path) == (
        "interrupted or killed (the writer did not finish and no process holds the file; "
        f"resumable with sim run --resume {path})")
    info = _json(capsys, path)
    assert info["status"] == "running" and info["resumable"] is True and info["writer_holds_lock"] is False


# -- units, protocol, final settlement ------------------------------------------------------

def test_run_statistics_carry_units(capsys, tmp_path):
    stats = {"steps": 2000, "dt": 1e-4, "dt_limit": 3.3e-4, "duration": 0.2, "wall_time": 1.25,
             "compile_time": 0.06, "layer_steps_per_s": 1.5e6, "settlement": 6e-5, "n_layers": 60,
             "integrator": "central-difference", "max_settlement_amplitude": 6e-4}
    path = write_history(tmp_path / "run.h5", run=stats)
    _, out, _ = run_cli(capsys, path)
    lines = out.splitlines()
    for line in ("  steps = 2000", "  dt = 0.0001 s", "  dt_limit = 0.00033 s", "  duration = 0.2 s",
                 "  wall_time = 1.25 s", "  compile_time = 0.06 s", "  layer_steps_per_s = 1.5e+06 1/s",
                 "  settlement = 6e-05 m (0.06 mm)", "  n_layers = 60", "  integrator = central-difference",
                 "  max_settlement_amplitude = 0.0006 m (0.6 mm)"):
        assert line in lines
    assert "time:      0 .. 1 s (1 s simulated)" in lines
    info = _json(capsys, path)
    assert info["run"] == stats  # SI numbers, unchanged
    assert info["run_units"] == {"steps": "", "dt": "s", "dt_limit": "s", "duration": "s", "wall_time": "s",
                                 "compile_time": "s", "layer_steps_per_s": "1/s", "settlement": "m",
                                 "n_layers": "", "integrator": "", "max_settlement_amplitude": "m"}


def test_protocol_table(capsys, tmp_path):
    path = add_protocol(write_history(tmp_path / "run.h5"))
    _, out, _ = run_cli(capsys, path)
    lines = out.splitlines()
    start = lines.index("protocol (applied at floor, 30 Hz): 2 steps")
    assert lines[start + 1].split() == ["amplitude", "floor_amplitude", "top_amplitude", "settlement", "t_end"]
    assert lines[start + 2].split() == ["mm", "mm", "mm", "mm", "s"]
    assert lines[start + 3].split() == ["0.2", "0.21", "0.3", "0.1", "0.5"]
    assert lines[start + 4].split() == ["0.4", "0.41", "0.6", "0.3", "1"]
    assert "  max_settlement_amplitude = 0.0006 m (0.6 mm)" in lines
    info = _json(capsys, path)
    assert info["protocol"] == [
        {"amplitude": 2e-4, "floor_amplitude": 2.1e-4, "top_amplitude": 3e-4, "settlement": 1e-4, "t_end": 0.5},
        {"amplitude": 4e-4, "floor_amplitude": 4.1e-4, "top_amplitude": 6e-4, "settlement": 3e-4, "t_end": 1.0}]
    assert info["protocol_attrs"] == PROTOCOL_ATTRS


def test_no_protocol(capsys, tmp_path):
    path = write_history(tmp_path / "run.h5", groups=())
    _, out, _ = run_cli(capsys, path)
    assert not [line for line in out.splitlines() if line.startswith("protocol")]
    info = _json(capsys, path)
    assert info["protocol"] is None and info["protocol_attrs"] is None


T_END = 1.0  # s, last record of the fixture histories
S_END = float(f_settlement(sim_time())[-1])  # m


def _final_lines(capsys, path):
    _, out, _ = run_cli(capsys, path)
    lines = out.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("settlement:"))
    return lines[start:start + 2]


#: case -> (run stats beyond RUN_STATS, the lines after "settlement:", at_final_time, agree)
FINAL = {
    "recorded": ({"duration": 1.0, "settlement": S_END},
                 [f"settlement: {S_END:.6g} m ({S_END * 1e3:.6g} mm) at t = 1 s (last record = final state)"],
                 True, True),
    "not-recorded": ({"duration": 1.0005, "settlement": S_END + 1e-7},
                     [f"settlement: last record {S_END:.6g} m ({S_END * 1e3:.6g} mm) at t = 1 s; final state "
                      f"{S_END + 1e-7:.6g} m ({(S_END + 1e-7) * 1e3:.6g} mm) at t = 1.0005 s (run statistics)",
                      "  note: the last record is 0.0005 s before the final time: the final state is not recorded"],
                     False, None),
    "mismatch": ({"duration": 1.0, "settlement": S_END + 1e-7},
                 [f"settlement: last record {S_END:.6g} m ({S_END * 1e3:.6g} mm) at t = 1 s; final state "
                  f"{S_END + 1e-7:.6g} m ({(S_END + 1e-7) * 1e3:.6g} mm) at t = 1 s (run statistics)",
                  "  MISMATCH: the last record is at the final time but differs from the final state by 1e-07 m"],
                 True, False),
}


@pytest.mark.parametrize("case", FINAL)
def test_final_settlement_against_the_last_record(capsys, tmp_path, case):
    extra, lines, at_final, agree = FINAL[case]
    path = write_history(tmp_path / "run.h5", run={**RUN_STATS, **extra})
    assert _final_lines(capsys, path)[:len(lines)] == lines
    final = _json(capsys, path)["final_settlement"]
    assert final == {"recorded": S_END, "recorded_time": pytest.approx(T_END), "final": extra["settlement"],
                     "final_time": extra["duration"], "at_final_time": at_final, "agree": agree,
                     "tolerance": None if agree is None else pytest.approx(1e-9 * max(S_END, extra["settlement"])),
                     "unreadable": None}


#: a short compaction protocol: 15 steps of 0.5 s holds, records every 0.25 s
COMPACTION = ("wheat-protocol-30hz-compaction", "excitation.hold=0.5", "run.duration=9.0", "run.record_interval=0.25")


def test_compaction_run_last_record_is_the_final_state_one_step_on(capsys, tmp_path):
    """No false MISMATCH: the record of the last step holds that step's compaction increment.

    The independent reference: the same run one step longer ends on exactly the state
    the shorter run's last record holds.
    """
    from conftest import make_history

    short = make_history(tmp_path / "short.h5", *COMPACTION)
    with h5py.File(short, "r") as f:
        dt, steps = float(f["run"].attrs["dt"]), int(f["run"].attrs["steps"])
        recorded = float(f["observables/settlement/value"][-1])
        final = float(f["run"].attrs["settlement"])
    longer = make_history(tmp_path / "longer.h5", *COMPACTION[:3], f"run.dt={dt!r}",
                          f"run.duration={(steps + 1) * dt!r}", "run.record_interval=0.25")
    with h5py.File(longer, "r") as f:
        assert int(f["run"].attrs["steps"]) == steps + 1
        assert float(f["run"].attrs["settlement"]) == pytest.approx(recorded, rel=1e-12, abs=0)
    assert recorded != final  # the one step's increment is really there
    capsys.readouterr()
    info = _json(capsys, short)["final_settlement"]
    assert info["at_final_time"] is True and info["agree"] is True
    assert abs(recorded - final) < info["tolerance"] < 10 * abs(recorded - final)
    line = _final_lines(capsys, short)[0]
    assert "MISMATCH" not in "\n".join(_final_lines(capsys, short))
    assert "(last record = final state to within one step of the compaction law: " in line


def test_final_settlement_without_run_statistics(capsys, tmp_path):
    path = write_history(tmp_path / "run.h5", run=None, root={"status": "running", "complete": False})
    assert _final_lines(capsys, path)[0] == (
        f"settlement: last record {S_END:.6g} m ({S_END * 1e3:.6g} mm) at t = 1 s (no final state stored)")
    final = _json(capsys, path)["final_settlement"]
    assert final["final"] is None and final["at_final_time"] is None and final["recorded"] == S_END


def test_final_settlement_of_a_real_run(capsys, tmp_path):
    path = tmp_path / "s.h5"
    assert main(["run", "wheat-model-bin-thesis", "--set", "run.duration=0.2", "-o", str(path), "--quiet"]) == 0
    capsys.readouterr()
    final = _json(capsys, path)["final_settlement"]
    with h5py.File(path, "r") as f:
        last_t = float(f["observables/settlement/time"][-1])
        assert final["recorded"] == float(f["observables/settlement/value"][-1])
        assert final["final"] == float(f["run"].attrs["settlement"])
    assert final["final_time"] == pytest.approx(0.2) and final["recorded_time"] == last_t
    assert final["at_final_time"] is (abs(last_t - 0.2) < 1e-9)
    lines = _final_lines(capsys, path)
    assert ("note: the last record is" in lines[-1]) is (not final["at_final_time"])


def test_torn_last_chunk_of_a_killed_run_is_reported(capsys, tmp_path, monkeypatch):
    """A killed writer may leave its last chunk unreadable: info still tells the status."""
    monkeypatch.delenv("HDF5_USE_FILE_LOCKING", raising=False)
    path = add_checkpoint(cut_datasets(tmp_path, root={"status": "running", "complete": False}, run=None))
    code, out, err = run_cli(capsys, path)
    assert code == 0 and err == ""
    lines = out.splitlines()
    assert f"status:    interrupted or killed (the writer did not finish and no process holds the file; " \
           f"resumable with sim run --resume {path})" in lines
    assert any(line.startswith("time:      unreadable (damaged or truncated history: observables/") for line in lines)
    line = next(line for line in lines if line.startswith("settlement:"))
    assert line.startswith("settlement: last record unreadable (damaged or truncated history: observables/")
    assert line.endswith("sim run --resume cuts it back to the checkpoint")
    info = _json(capsys, path)
    assert info["final_settlement"]["unreadable"].startswith("damaged or truncated history: ")
    assert info["time"]["unreadable"].startswith("damaged or truncated history: ")


def test_torn_chunk_of_a_complete_run_is_damage(capsys, tmp_path):
    path = cut_datasets(tmp_path)
    code, out, err = run_cli(capsys, path)
    assert code == 2 and out == "" and err.count("\n") == 1
    assert err.startswith(f"sim info: error: {path}: damaged or truncated history: observables/")


def test_odd_run_statistics_and_protocol_attrs_are_shown_not_computed(capsys, tmp_path):
    """Text where numbers belong (a garbled or foreign file): listed as they are, no arithmetic on them."""
    path = write_history(tmp_path / "run.h5", run={"settlement": "n/a", "duration": "long", "dt": "auto"})
    add_protocol(path, attrs={"frequency": "thirty", "max_settlement_amplitude": "none"})
    code, out, _ = run_cli(capsys, path)
    assert code == 0
    lines = out.splitlines()
    assert "  settlement = n/a m" in lines and "protocol (applied at -): 2 steps" in lines
    assert not [line for line in lines if "max_settlement_amplitude" in line]
    final = _json(capsys, path)["final_settlement"]
    assert final["final"] is None and final["final_time"] is None and final["at_final_time"] is None
