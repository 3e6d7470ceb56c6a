"""Benchmark of ``sim sweep``: per-point overhead in serial, speed-up of the local pool and of Dask.

    python3 validation/bench_sweep.py                 # 1000 points of the default scene, ~4 minutes
    python3 validation/bench_sweep.py --points 100    # a smaller grid
    python3 validation/bench_sweep.py --json

One grid of the default scene (``wheat-model-bin-thesis``, 5 s of shaking: amplitude x
frequency) is swept three times in one run: ``serial``, ``local`` with 2 workers and
``dask`` on a 2-worker ``LocalCluster`` (started by the sweep, as ``--executor dask``
without ``--scheduler`` does). Printed:

* per point, in serial: the sweep's wall time, the point's own run in its worker (scene,
  kernel, history file, as ``sim run`` does it), its stepping time (kernel and record
  flushes), and the sweep's overhead = sweep wall - the points' own runs (validating the
  points, dispatch, writing the index), as a fraction of the stepping time;
* points/s of each executor and its speed-up over serial (the pools' start-up included).
"""

import argparse
import json
import math
import os
import sys
import tempfile
import time

import numpy as np

from sim.api import sweep

GOALS = {"overhead": 0.20, "local": 1.7, "dask": 1.5}


def grid(points):
    n_a = max(1, int(round(math.sqrt(points * 25 / 40))))
    n_f = max(1, points // n_a)
    return [("excitation.amplitude", [float(v) for v in np.linspace(1e-4, 6e-4, n_a)]),
            ("excitation.frequency", [float(v) for v in np.linspace(15.0, 45.0, n_f)])]


def one(executor, g, folder, workers):
    out = os.path.join(folder, f"{executor}.h5")
    t0 = time.perf_counter()
    res = sweep("wheat-model-bin-thesis", out, grids=g, executor=executor, workers=workers, quiet=True)
    wall = time.perf_counter() - t0
    pts = res["points"]
    assert all(p["status"] == "complete" for p in pts), executor
    return {"executor": executor, "workers": res["workers"], "wall": wall, "points": len(pts),
            "points_per_s": len(pts) / wall, "task": float(np.mean([p["wall_time"] for p in pts])),
            "kernel": float(np.mean([p["kernel_time"] for p in pts]))}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=1000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    g = grid(args.points)
    with tempfile.TemporaryDirectory() as folder:
        sweep("wheat-model-bin-thesis", os.path.join(folder, "warm.h5"), grids=[("excitation.amplitude", [1e-4])])
        rows = {ex: one(ex, g, folder, args.workers) for ex in ("serial", "local", "dask")}
    s = rows["serial"]
    overhead = s["wall"] / s["points"] - s["task"]
    out = {"points": s["points"], "serial": s, "local": rows["local"], "dask": rows["dask"],
           "overhead_per_point": overhead, "overhead_vs_kernel": overhead / s["kernel"],
           "history_per_point": s["task"] - s["kernel"],
           "speedup_local": s["wall"] / rows["local"]["wall"], "speedup_dask": s["wall"] / rows["dask"]["wall"]}
    out["goals"] = {"overhead_vs_kernel": out["overhead_vs_kernel"] < GOALS["overhead"],
                    "speedup_local": out["speedup_local"] >= GOALS["local"],
                    "speedup_dask": out["speedup_dask"] >= GOALS["dask"]}
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"{s['points']} points of wheat-model-bin-thesis (5 s each), {args.workers} workers, {os.cpu_count()} cores")
    print(f"serial, per point: sweep {1e3 * s['wall'] / s['points']:.1f} ms; the point's own run "
          f"{1e3 * s['task']:.1f} ms, of which stepping {1e3 * s['kernel']:.1f} ms")
    print(f"sweep overhead (validation, dispatch, index): {1e3 * overhead:.2f} ms per point = "
          f"{100 * out['overhead_vs_kernel']:.1f} % of the stepping time (goal < {100 * GOALS['overhead']:.0f} %)")
    print(f"  (each point's history file: {1e3 * out['history_per_point']:.1f} ms, part of the point's own run)")
    for ex in ("serial", "local", "dask"):
        r = rows[ex]
        sp = s["wall"] / r["wall"]
        goal = f" (goal >= {GOALS[ex]:g}x)" if ex in GOALS else ""
        print(f"{ex:7s} x {r['workers']}: {r['wall']:7.1f} s, {r['points_per_s']:6.1f} points/s, "
              f"{sp:.2f}x serial{goal}")
    return 0 if all(out["goals"].values()) else 1


if __name__ == "__main__":
    sys.exit(main())
