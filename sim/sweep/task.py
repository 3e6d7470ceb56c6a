"""One point of a sweep, as a worker runs it: its scene into its own history file.

Top-level functions only, so that a process pool or a Dask worker can pickle them.
"""

import os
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
    from sim.runner import run_to_file
    from sim.scene.load import scene_from_text

    t0 = time.perf_counter()
    row = {"index": index, "pid": os.getpid(), "settlement": float("nan"),
           "max_settlement_amplitude": float("nan"), "kernel_time": float("nan"), "error": ""}
    try:
        scene = scene_from_text(scene_text, source)
        for stale in (path, path + ".partial"):
            if os.path.lexists(stale):
                os.remove(stale)
        summary = run_to_file(scene, path, quiet=True)
    except SimError as exc:
        row.update(status="error", exit_class=exc.exit_code, error=str(exc))
    except Exception as exc:  # a bug must not stop the sweep; the row says what it was
        row.update(status="error", exit_class=EXIT_CRASH, error=f"{type(exc).__name__}: {exc}")
    else:
        row.update(status="complete" if summary["complete"] else "failed", exit_class=int(summary["exit_code"]),
                   settlement=float(summary["settlement"]), kernel_time=float(summary["wall_time"]),
                   error=summary.get("message") or "")
        if summary.get("max_settlement_amplitude") is not None:
            row["max_settlement_amplitude"] = float(summary["max_settlement_amplitude"])
    row["wall_time"] = time.perf_counter() - t0
    return row


def run_command(index, argv, cwd=None, log=None, timeout=None):
    """Run an external program (a YADE script) as one task; return its result row.

    ``log``: a file for its stdout and stderr. The exit class is the program's exit code.
    """
    import subprocess

    t0 = time.perf_counter()
    row = {"index": index, "pid": os.getpid(), "error": ""}
    try:
        out = open(log, "w") if log else subprocess.DEVNULL
        try:
            p = subprocess.run(argv, cwd=cwd, stdout=out, stderr=subprocess.STDOUT, timeout=timeout)
        finally:
            if log:
                out.close()
        row.update(status="complete" if p.returncode == 0 else "failed", exit_class=p.returncode)
        if p.returncode:
            row["error"] = f"{argv[0]} exited with {p.returncode}" + (f" (log: {log})" if log else "")
    except (OSError, subprocess.SubprocessError) as exc:
        row.update(status="error", exit_class=EXIT_CRASH, error=f"{type(exc).__name__}: {exc}")
    row["wall_time"] = time.perf_counter() - t0
    return row
