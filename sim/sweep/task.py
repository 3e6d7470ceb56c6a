"""One point of a sweep, as a worker runs it: its scene into its own history file.

Top-level functions only, so that a process pool or a Dask worker can pickle them.
"""

import os
import signal
import time

from sim.errors import SimError

#: the exit classes a point can end with (as the CLI's exit codes)
EXIT_OK, EXIT_BAD_INPUT, EXIT_NUMERICAL, EXIT_CRASH = 0, 2, 3, 1


def run_point(index, scene_text, source, path):
    """Run one point; return its result row (a dict of plain values).

    A history left by an attempt that was killed is replaced: the file is the sweep's own
    (``SWEEP.points/pNNNNN.h5``), never one a user wrote. A point that fails (bad value,
    numerical failure) returns its error and exit class instead of raising, so that the
    sweep goes on.
    """
    from sim.runner import SignalFlag, run_to_file
    from sim.scene.load import scene_from_text

    t0 = time.perf_counter()
    row = {"index": index, "pid": os.getpid(), "settlement": float("nan"),
           "max_settlement_amplitude": float("nan"), "kernel_time": float("nan"), "error": ""}
    try:
        scene = scene_from_text(scene_text, source)
        for stale in (path, path + ".partial"):
            if os.path.lexists(stale):
                os.remove(stale)
        # while the run writes its history a signal is noted, not raised: the run's own flag takes it while
        # it steps (the history is then saved as interrupted), one before or after the stepping is handed
        # here (sim.runner.SignalFlag); the point is read below and the executor stops the sweep for it
        with SignalFlag() as deferred:
            try:
                summary = run_to_file(scene, path, quiet=True)
            finally:
                deferred.handled = True  # read below, not handed on
    except SimError as exc:
        row.update(status="error", exit_class=exc.exit_code, error=str(exc))
    except Exception as exc:  # a bug must not stop the sweep; the row says what it was
        row.update(status="error", exit_class=EXIT_CRASH, error=f"{type(exc).__name__}: {exc}")
    else:
        if summary["status"] == "interrupted":  # stopped by SIGINT/SIGTERM: not run to an end, run again
            row.update(status="pending", exit_class=int(summary["exit_code"]), error="interrupted",
                       interrupted=int(summary["exit_code"]))
            row["wall_time"] = time.perf_counter() - t0
            return row
        row.update(status="complete" if summary["complete"] else "failed", exit_class=int(summary["exit_code"]),
                   settlement=float(summary["settlement"]), kernel_time=float(summary["wall_time"]),
                   error=summary.get("message") or "")
        if summary.get("max_settlement_amplitude") is not None:
            row["max_settlement_amplitude"] = float(summary["max_settlement_amplitude"])
        if deferred.received is not None:  # the signal came after the stepping: the point is done, the sweep stops
            row["interrupted"] = 130 if deferred.received == signal.SIGINT else 143
    row["wall_time"] = time.perf_counter() - t0
    return row


def finished_row(index, scene_text, path):
    """The result row of a point whose history is already complete and of the same scene, or None.

    A task of several points that was cut short (its worker killed) is run again whole; the
    points it had finished are read back from their histories instead of being run twice.
    """
    if not os.path.exists(path):
        return None
    from sim.errors import HistoryError
    from sim.history.reader import open_history

    import tomllib

    try:
        with open_history(path) as h:
            if h.status != "complete" or tomllib.loads(h.scene_toml or "") != tomllib.loads(scene_text):
                return None
            stats = dict(h.run_stats)
    except (HistoryError, OSError, tomllib.TOMLDecodeError):
        return None
    nan = float("nan")
    return {"index": index, "pid": os.getpid(), "status": "complete", "exit_class": EXIT_OK, "error": "",
            "settlement": float(stats.get("settlement", nan)),
            "max_settlement_amplitude": float(stats.get("max_settlement_amplitude", nan)),
            "kernel_time": float(stats.get("wall_time", nan)), "wall_time": 0.0, "reused": True}


def run_points(batch):
    """Run the points of one task in turn: ``batch`` is a list of (index, scene_text, source, path)."""
    rows = []
    for index, scene_text, source, path in batch:
        rows.append(finished_row(index, scene_text, path) or run_point(index, scene_text, source, path))
    return rows


def run_command(index, argv, cwd=None, log=None, outputs=(), env=None):
    """Run an external program (a YADE script) as one task; return its result row.

    ``outputs``: (temporary, final) paths; when the program ends well each temporary file
    is moved into place, so a run that fails or is killed leaves no partial output.
    ``log``: a file for its stdout and stderr; ``env``: its whole environment. The exit
    class is the program's exit code.
    """
    import subprocess

    t0 = time.perf_counter()
    row = {"index": index, "pid": os.getpid(), "error": ""}
    try:
        for tmp, _final in outputs:
            if os.path.lexists(tmp):
                os.remove(tmp)
        out = open(log, "w") if log else subprocess.DEVNULL
        try:
            p = subprocess.run(argv, cwd=cwd, stdout=out, stderr=subprocess.STDOUT, env=env)
        finally:
            if log:
                out.close()
        if p.returncode == 0:
            for tmp, final in outputs:
                os.replace(tmp, final)
        row.update(status="complete" if p.returncode == 0 else "failed", exit_class=p.returncode)
        if p.returncode:
            row["error"] = f"{' '.join(argv[-6:])} exited with {p.returncode}" + (f" (log: {log})" if log else "")
    except (OSError, subprocess.SubprocessError) as exc:
        row.update(status="error", exit_class=EXIT_CRASH, error=f"{type(exc).__name__}: {exc}")
    row["wall_time"] = time.perf_counter() - t0
    return row


def run_commands(batch):
    """A task of external programs: ``batch`` is a list of run_command keyword dicts (with ``index``)."""
    return [run_command(**item) for item in batch]
