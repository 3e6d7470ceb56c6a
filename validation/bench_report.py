"""Wall-time budgets that used to be asserted in tests, measured here instead.

    python3 validation/bench_report.py            # both figures, about 2-4 minutes
    python3 validation/bench_report.py --json

A test that asserts a wall time fails on a loaded machine (two cores shared with other
jobs) and blocks every change, so the budgets are measured by this script, which prints
each figure beside its goal and the ratio, measured in the same run:

* ``run_all.py --quick`` (every page of the validation report, reduced inputs) into a
  temporary folder: goal 120 s;
* ``sim sweep --executor dask --scheduler tcp://127.0.0.1:9`` (nothing listens there):
  the one-line refusal, exit 2, goal 30 s.

Exit 0 when both commands behaved (exit codes as expected), whatever the times: a slow
machine is reported, not failed.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
GOALS = {"run_all_quick": 120.0, "dask_refusal": 30.0}


def timed(argv, **kw):
    t0 = time.perf_counter()
    p = subprocess.run(argv, capture_output=True, text=True, **kw)
    return p, time.perf_counter() - t0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        p, wall = timed([sys.executable, os.path.join(HERE, "run_all.py"), "--quick", "--out",
                         os.path.join(tmp, "report")], cwd=os.path.dirname(HERE))
        rows["run_all_quick"] = {"wall": wall, "exit": p.returncode, "expected_exit": 0}
        p, wall = timed([sys.executable, "-m", "sim.cli.main", "sweep", "wheat-model-bin-thesis", "--grid",
                         "excitation.amplitude=1e-4", "--set", "run.duration=0.1", "--executor", "dask",
                         "--scheduler", "tcp://127.0.0.1:9", "-o", os.path.join(tmp, "s.h5")])
        rows["dask_refusal"] = {"wall": wall, "exit": p.returncode, "expected_exit": 2}
    ok = True
    for name, r in rows.items():
        r["goal"] = GOALS[name]
        r["ratio_to_goal"] = r["wall"] / r["goal"]
        ok &= r["exit"] == r["expected_exit"]
    if args.json:
        print(json.dumps(rows, indent=1))
    else:
        for name, r in rows.items():
            print(f"{name:15s} {r['wall']:8.1f} s   goal {r['goal']:6.0f} s   {r['ratio_to_goal']:.2f} x goal   "
                  f"exit {r['exit']} (expected {r['expected_exit']})")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
