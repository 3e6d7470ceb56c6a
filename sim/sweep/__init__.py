"""Parameter sweeps: many runs of one scene over a grid or random samples of its keys.

>>> from sim.sweep import sweep                                          # doctest: +SKIP
>>> r = sweep("wheat-model-bin", "map.h5", grids=[("excitation.amplitude", [2e-4, 4e-4]),
...                                              ("excitation.frequency", [20.0, 30.0])],
...           executor="local", workers=2)
>>> r["points"][0]["settlement"]

The points are validated before any runs (:mod:`sim.sweep.points`), run by an
executor (:mod:`sim.sweep.executors`: serial, a local process pool, Dask), each into
its own history, and tabulated in one index file (:mod:`sim.sweep.index`) as they
finish. Rerunning the same sweep resumes it.
"""

import math
import sys
import time

from sim.errors import Interrupted
from sim.sweep.executors import EXECUTORS, Stopped, make_executor, stop_on_signals
from sim.sweep.index import SweepIndex, read_sweep
from sim.sweep.points import build_points, point_sets, resolve
from sim.sweep.task import run_points

__all__ = ["sweep", "read_sweep", "build_points", "point_sets", "EXECUTORS"]


class _Progress:
    """A line on stderr every few seconds: points done, failures, rate, time left."""

    def __init__(self, total, enabled, every=2.0):
        self.total, self.enabled, self.every = total, enabled, every
        self.t0 = self.last = time.perf_counter()
        self.done = self.failed = 0

    def update(self, row):
        if row.get("interrupted") and row["status"] == "pending":  # stopped by a signal: not a failure
            return
        self.done += 1
        self.failed += row["status"] != "complete"
        now = time.perf_counter()
        if self.enabled and (now - self.last > self.every or self.done == self.total):
            rate = self.done / max(now - self.t0, 1e-9)
            left = (self.total - self.done) / rate if rate > 0 else math.inf
            print(f"sim sweep: {self.done}/{self.total} points ({self.failed} failed), {rate:.2f} points/s"
                  + (f", about {left:.0f} s left" if self.done < self.total else ""), file=sys.stderr, flush=True)
            self.last = now


#: a task of a pool should hold about this much work (s): the per-task cost of dispatch (a
#: Dask scheduler's is of the order of a millisecond) is then a small part of it
TASK_SECONDS = 0.25
#: and each worker should get at least this many tasks, so that the last ones balance
TASKS_PER_WORKER = 4


def points_per_task(seconds):
    """Points of ``seconds`` each that make about :data:`TASK_SECONDS` of work (at least 1)."""
    return max(1, int(TASK_SECONDS / seconds))


def batch_size(base, n_points, workers):
    """Points per task: about :data:`TASK_SECONDS` of work, at least :data:`TASKS_PER_WORKER` tasks
    per worker; 1 for points longer than that (a killed worker then loses only its point)."""
    from sim.integrate import Simulation

    sim = Simulation(base)  # its step and size only: the kernel is loaded on first use, not here
    seconds = 0.01 + sim.n_steps * sim.chain.n / 1e8  # history file + stepping at ~1e8 layer-steps/s
    by_balance = max(1, math.ceil(n_points / (TASKS_PER_WORKER * max(1, workers))))
    return max(1, min(points_per_task(seconds), by_balance))


def _run_tasks(ex, tasks, index, on_result, retries):
    """Run the tasks on the executor; 0, or the exit code (130 / 143) of the signal that stopped them."""
    try:
        with stop_on_signals():
            ex.run(run_points, tasks, index.started, on_result, retries=retries)
    except (Stopped, KeyboardInterrupt) as exc:
        return getattr(exc, "exit_code", 130)
    return 0


def _raise_interrupted(out, n_points, stopped):
    table = read_sweep(out)
    done = int(sum(s == "complete" for s in table["status"]))
    raise Interrupted(f"interrupted by {'SIGINT' if stopped == 130 else 'SIGTERM'}: {done} of {n_points} "
                      f"points complete, kept in {out}; the same command runs the rest", exit_code=stopped)


def sweep(scene, out, grids=(), zipped=False, samples=0, dists=(), seed=0, sets=(), executor="serial",
          workers=None, scheduler=None, quiet=True, retries=2):
    """Run a sweep into the index ``out``; return {"points": [...], "wall_time", ...}.

    Parameters
    ----------
    scene : str  named scene or TOML path;  sets : list of ``KEY=VALUE`` applied to every point
    grids : list of (key, values);  zipped : bool  lists side by side instead of crossed
    samples : int, dists : list of (key, kind, a, b), seed : int  random points (crossed with the grid)
    executor : "serial" | "local" | "dask";  workers : int;  scheduler : Dask address

    Raises InputError / SceneError (exit 2) before any point runs: a bad key or value in
    any point, an empty grid, an unreachable scheduler, an ``out`` that is not this
    sweep's index. Interrupted (exit 130 / 143) when SIGINT or SIGTERM stops it: the points it
    finished are kept in the index, whose status is then ``interrupted``, and the same call runs the
    rest.
    """
    points = build_points(grids, zipped, samples, dists, seed)
    base, texts = resolve(scene, sets, points)
    ex = make_executor(executor, workers, scheduler)  # connects before the index exists
    t0 = time.perf_counter()
    status = "interrupted"
    try:
        index = SweepIndex.open(out, base.to_toml(), base.source, sets, points, executor)
        try:
            todo = index.pending()
            skipped = len(points) - len(todo)
            progress = _Progress(len(todo), not quiet)

            def on_result(row):
                index.record(row)
                progress.update(row)

            size = 1 if executor == "serial" else batch_size(base, len(todo), ex.workers)
            tasks = []
            for k in range(0, len(todo), size):
                chunk = todo[k:k + size]
                tasks.append((tuple(chunk), ([(i, texts[i], base.source, index.history_path(i)) for i in chunk],)))
            stopped = _run_tasks(ex, tasks, index, on_result, retries)
            # a point whose own run took a signal (a worker's) is pending: the sweep is not complete
            status = "interrupted" if stopped or index.pending() else "complete"
        finally:
            index.close(status)
    finally:
        ex.close()
    if stopped:
        _raise_interrupted(out, len(points), stopped)
    wall = time.perf_counter() - t0
    table = read_sweep(out)
    rows = []
    for i, point in enumerate(points):
        rows.append({"parameters": point, "status": str(table["status"][i]),
                     "settlement": float(table["settlement"][i]),
                     "max_settlement_amplitude": float(table["max_settlement_amplitude"][i]),
                     "wall_time": float(table["wall_time"][i]), "kernel_time": float(table["kernel_time"][i]),
                     "exit_class": int(table["exit_class"][i]), "attempts": int(table["attempts"][i]),
                     "error": str(table["error"][i]), "history": table["history"][i]})
    return {"points": rows, "wall_time": wall, "output": str(out), "executor": executor, "workers": ex.workers,
            "skipped": skipped, "run": len(todo), "points_per_s": len(todo) / wall if wall > 0 else math.nan,
            "failed": sum(r["status"] != "complete" for r in rows)}
