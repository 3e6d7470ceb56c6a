"""Kernel throughput benchmark: compiled kernel vs numpy reference, and before vs after a change.

    python3 validation/bench_kernel.py                 # this checkout
    python3 validation/bench_kernel.py --before REV    # also REV, measured in the same run

Prints layer-steps per second of the compiled kernel and of the numpy reference for the
default scene and a few component combinations, their ratio, and the driver's stepping
rate (kernel plus drive sampling). With ``--before`` each case is also timed with REV
(checked out into a temporary git worktree), alternating the two in separate processes
and keeping the best of ``--rounds`` each, and the speed-up after/before is printed.
Goals: the default scene (friction + wedge-in) >= 1.5x the kernel before the redesign
of the kernel state, the linear undamped chain >= 3e8 layer-steps/s.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

CASES = [
    ("default: friction + wedge-in", []),
    ("linear, no damping", ['model.contact="linear"', 'model.damping="none"', 'model.consolidation="none"']),
    ("viscous, no consolidation", ['model.damping="viscous"', "model.damping_ratio=0.05",
                                   'model.consolidation="none"']),
    ("relative viscous", ['model.damping="viscous"', "model.damping_ratio=0.05",
                          'model.damping_reference="relative"', 'model.consolidation="none"']),
    ("coulomb (absolute)", ['model.damping="coulomb"']),
    ("thesis protocol (appendix-a)", ["run.duration=5.0"]),
]
SCENES = {"thesis protocol (appendix-a)": "wheat-protocol-30hz-thesis"}

_PROBE = """
import json, sys
from sim.bench import bench
from sim.scene import load_scene
print(json.dumps(bench(load_scene(sys.argv[1], json.loads(sys.argv[2])), kernel_steps=int(sys.argv[3]))))
"""


def _measure(tree, scene, sets, steps):
    r = subprocess.run([sys.executable, "-c", _PROBE, scene, json.dumps(sets), str(steps)],
                       env=dict(os.environ, PYTHONPATH=tree), capture_output=True, text=True, check=True)
    return json.loads(r.stdout.strip().splitlines()[-1])


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--before", help="git revision to time as well (same run, same machine)")
    p.add_argument("--rounds", type=int, default=2, help="alternating timings per side (default 2)")
    p.add_argument("--steps", type=int, default=200_000, help="kernel steps per timing (default 200000)")
    args = p.parse_args(argv)
    tree = None
    if args.before:
        tree = os.path.join(tempfile.mkdtemp(prefix="bench-before-"), "tree")
        subprocess.run(["git", "-C", ROOT, "worktree", "add", "--detach", tree, args.before], check=True,
                       capture_output=True)
    head = f"{'case':30s} {'kernel':>10s} {'reference':>10s} {'ratio':>6s} {'stepping':>10s}"
    print(head + (f" {'before':>10s} {'speed-up':>8s}" if tree else ""))
    try:
        for label, sets in CASES:
            scene = SCENES.get(label, "wheat-model-bin")
            after, before = [], []
            for _ in range(args.rounds):
                after.append(_measure(ROOT, scene, sets, args.steps))
                if tree:
                    before.append(_measure(tree, scene, sets, args.steps))
            a = max(after, key=lambda r: r["kernel_layer_steps_per_s"])
            line = (f"{label:30s} {a['kernel_layer_steps_per_s']:10.3e} {a['reference_layer_steps_per_s']:10.3e} "
                    f"{a['ratio']:6.1f} {a['stepping_layer_steps_per_s']:10.3e}")
            if tree:
                b = max(r["kernel_layer_steps_per_s"] for r in before)
                line += f" {b:10.3e} {a['kernel_layer_steps_per_s'] / b:8.2f}"
            print(line, flush=True)
    finally:
        if tree:
            subprocess.run(["git", "-C", ROOT, "worktree", "remove", "--force", tree], capture_output=True)


if __name__ == "__main__":
    main()
