"""Benchmark of ``sim fit --executor``: a fit whose model runs take long, in turn and on a pool.

    python3 validation/bench_fit.py                 # 600 s histories: model runs of about 0.7 s, 2 workers
    python3 validation/bench_fit.py --duration 4    # short model runs (about 0.02 s): the pool does not pay

Two synthetic settlement histories of ``wheat-model-bin-thesis`` (the true k_A and relaxation
time, 30 Hz 0.44 mm and 25 Hz 0.30 mm, ``--duration`` s each) are fitted from start values
25 % off, once with the model runs in turn and once with each finite-difference Jacobian's
runs on the local pool (``--executor local``). Printed: the wall time of each, the model
runs, the recovered values and the speed-up. The pool pays when a Jacobian's runs (keys x
targets, here 4) take long against its start-up.
"""

import argparse
import os
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))

from sim.api import fit, load_scene, make_executor, run_to_file  # noqa: E402

TRUE = {"material.unit_area_rigidity": 6.63e5, "model.relaxation_time": 0.4}
START = {"material.unit_area_rigidity": 8.2875e5, "model.relaxation_time": 0.3}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=600.0, help="simulated s of each history (default 600)")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    base = [f"run.duration={args.duration}", "run.record_interval=0.01", 'model.theta_relation="fixed"']
    with tempfile.TemporaryDirectory() as d:
        paths = []
        for name, extra in (("a", []), ("b", ["excitation.frequency=25.0", "excitation.amplitude=3e-4"])):
            path = os.path.join(d, name + ".h5")
            t0 = time.perf_counter()
            run_to_file(load_scene("wheat-model-bin-thesis", base + extra), path, quiet=True)
            paths.append(path)
        one_run = time.perf_counter() - t0
        scene = load_scene("wheat-model-bin-thesis", base + [f"{k}={v!r}" for k, v in START.items()])
        rows = {}
        for label in ("serial", "local"):
            ex = None if label == "serial" else make_executor("local", args.workers)
            t0 = time.perf_counter()
            try:
                r = fit(scene, paths, list(TRUE), executor=ex)
            finally:
                if ex is not None:
                    ex.close()
            rows[label] = (time.perf_counter() - t0, r)
    print(f"fit of {', '.join(TRUE)} to 2 histories of {args.duration:g} s (one model run {one_run:.2f} s)")
    for label, (wall, r) in rows.items():
        vals = ", ".join(f"{k} {e['value']:.6g}" for k, e in r["parameters"].items())
        print(f"  {label:6s}: {wall:6.1f} s, {r['runs']} model runs; {vals}")
    print(f"  local x {args.workers} / serial: {rows['serial'][0] / rows['local'][0]:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
