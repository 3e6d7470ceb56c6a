"""Kernel throughput benchmark: compiled kernel vs numpy reference, and before vs after a change.

    python3 validation/bench_kernel.py                 # this checkout
    python3 validation/bench_kernel.py --before REV    # also REV, measured in the same run

Prints layer-steps per second of the compiled kernel and of the numpy reference for the
default scene and a few component combinations, their ratio, and the driver's stepping
rate (kernel plus drive sampling). With ``--before`` each case is also timed with REV
(checked out into a temporary git worktree), alternating the two in separate processes
and keeping the best of ``--rounds`` each, and the speed-up after/before is printed.
Goals: the default scene (friction + wedge-in) and the default compaction scene (``--set
model.consolidation="compaction"``) each >= 1.5x the kernel before the components' redesign
(``--before c318ea2``), the linear undamped chain >= 3e8 layer-steps/s.

``--law-cost`` does the same for the default compaction scene (``--set
model.consolidation="compaction"``): the calibrated law's share of its time, and wedge-in's
in its place.

``--breakdown`` measures where the default scene's time goes (with ``--before``, REV's too,
measured first): in one process, the
default scene and the same scene with one piece of work left out are timed in turn
(``--rounds`` x 4 alternations, best of each), and the share of the time that piece
costs is printed (1 - t_without / t_with). These are the scene's own choices (energy
bookkeeping, the record every 1 ms, wedge-in), which a scene leaves out when it does
not need them.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
#: the default case's scene: the thesis' model bin (wheat-model-bin before it became the physical model
#: of the measured bin), as a file that an older revision (``--before``) loads too
THESIS_BIN = os.path.join(ROOT, "sim", "scene", "scenes", "wheat-model-bin-thesis.toml")

CASES = [
    ("default: friction + wedge-in", []),
    ("compaction law", ['model.consolidation="compaction"']),
    ("linear, no damping", ['model.contact="linear"', 'model.damping="none"', 'model.consolidation="none"']),
    ("viscous, no consolidation", ['model.damping="viscous"', "model.damping_ratio=0.05",
                                   'model.consolidation="none"']),
    ("relative viscous", ['model.damping="viscous"', "model.damping_ratio=0.05",
                          'model.damping_reference="relative"', 'model.consolidation="none"']),
    ("coulomb (absolute)", ['model.damping="coulomb"']),
    ("thesis protocol (appendix-a)", ["run.duration=5.0"]),
    ("elastic wall", []),
    ("Jenkins wall", ['model.wall="jenkins"']),
]
SCENES = {"thesis protocol (appendix-a)": "wheat-protocol-30hz-thesis", "elastic wall": "wheat-model-bin",
          "Jenkins wall": "wheat-model-bin"}

#: run in a fresh process on this checkout or on REV's (``--before``): the names it imports are those
#: an older revision has too (REV's ``sim.api`` may not hold ``bench``)
_PROBE = """
import json, sys
from sim.bench import bench
from sim.scene import load_scene
print(json.dumps(bench(load_scene(sys.argv[1], json.loads(sys.argv[2])), kernel_steps=int(sys.argv[3]))))
"""


def _measure(tree, scene, sets, steps):
    # run in the tree: ``python -c`` puts the working folder first on sys.path, ahead of PYTHONPATH
    r = subprocess.run([sys.executable, "-c", _PROBE, scene, json.dumps(sets), str(steps)], cwd=tree,
                       env=dict(os.environ, PYTHONPATH=tree), capture_output=True, text=True, check=True)
    return json.loads(r.stdout.strip().splitlines()[-1])


#: pieces of the default scene's work, and the --set that leaves each out
BREAKDOWN = [
    ("energy bookkeeping (run.energy)", ["run.energy=false"]),
    ("records every 1 ms (every 3rd step)", ["run.record_interval=0.5"]),
    ("wedge-in closure (every 1/8 period)", ['model.consolidation="none"']),
    ("friction update (viscous dampers instead)", ['model.damping="viscous"', "model.damping_ratio=0.05"]),
]
#: the default compaction scene (the calibrated law, sim.model.compaction), and the law left out: the
#: same chain (contact and dampers as the compaction scene resolves them) without consolidation
COMPACTION = ['model.consolidation="compaction"']
COMPACTION_BREAKDOWN = [("the compaction law (consolidation none)", ['model.consolidation="none"']),
                        ("wedge-in instead of the law", ['model.consolidation="wedge-in"'])]


#: the breakdown, run in a fresh process on this checkout or on REV's (``--before``), so that it
#: imports what an older revision has too: per piece, the scene (base sets on the default scene)
#: with and without it, timed in turn in one process (best of each), and the piece's share
_BREAKDOWN_PROBE = """
import json, sys, time
import numpy as np
from sim.core.state import Drive
from sim.integrate import Simulation
from sim.scene import load_scene
base, pieces, steps, rounds, title, scene = json.loads(sys.argv[1])

def prepared(sets):
    sim = Simulation(load_scene(scene, list(base) + list(sets)))
    sim.set_initial()
    z, zd, om, ph = sim.excitation.sample(np.arange(steps + 1) * sim.dt)
    rec = sim.make_recorder(capacity=steps // sim.rec_every + 2)
    return sim, sim.bundles._replace(records=rec.records), Drive(z, zd, om, *ph), sim.state_block.copy()

def timed(run):
    sim, bundles, drive, state0 = run
    sim.state_block[...] = state0
    sim.acc_block[...] = 0.0
    t0 = time.perf_counter()
    sim.kernel(steps, 0, 0, bundles, drive)
    return time.perf_counter() - t0

print(f"{title:40s} {'with':>10s} {'without':>10s} {'share':>6s}")
for label, sets in pieces:
    runs = (prepared([]), prepared(sets))
    best = [min(timed(r) for _ in range(2)) for r in runs]  # compiles and warms both
    for _ in range(4 * rounds):
        best = [min(b, timed(r)) for b, r in zip(best, runs)]
    n = runs[0][0].chain.n
    print(f"{label:40s} {n * steps / best[0]:10.3e} {n * steps / best[1]:10.3e} {1 - best[1] / best[0]:6.0%}",
          flush=True)
"""


def _breakdown(tree, rounds, steps, base=(), pieces=BREAKDOWN, title="left out of the default scene"):
    """The breakdown on ``tree`` (this checkout: ROOT), in its own process (see _BREAKDOWN_PROBE)."""
    spec = json.dumps([list(base), [list(p) for p in pieces], steps, rounds, title, THESIS_BIN])
    subprocess.run([sys.executable, "-c", _BREAKDOWN_PROBE, spec], cwd=tree, env=dict(os.environ, PYTHONPATH=tree),
                   check=True)


def _law_cost(tree, rounds, steps):
    """The compaction law's cost on the default compaction scene: with it, without it, wedge-in instead."""
    from sim.api import load_scene

    scene = load_scene(THESIS_BIN, COMPACTION)
    # the chain the law runs on, said explicitly, so that leaving the law out changes nothing else
    same = [f'model.{k}="{scene.get("model." + k)}"' for k in ("contact", "damping", "damping_reference")]
    _breakdown(tree, rounds, steps, COMPACTION + same, COMPACTION_BREAKDOWN, "left out of the compaction scene")


def _worktree(rev):
    """REV checked out into a temporary git worktree (removed by the caller)."""
    tree = os.path.join(tempfile.mkdtemp(prefix="bench-before-"), "tree")
    subprocess.run(["git", "-C", ROOT, "worktree", "add", "--detach", tree, rev], check=True, capture_output=True)
    return tree


def _breakdowns(args, tree):
    """The breakdown (or the law's cost) of this checkout, and with ``--before`` of REV first."""
    run = _breakdown if args.breakdown else _law_cost
    try:
        if tree:
            print(f"before ({args.before}):", flush=True)
            run(tree, args.rounds, args.steps // 2)
            print("after (this checkout):", flush=True)
        run(ROOT, args.rounds, args.steps // 2)
    finally:
        if tree:
            subprocess.run(["git", "-C", ROOT, "worktree", "remove", "--force", tree], capture_output=True)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--before", help="git revision to time as well (same run, same machine)")
    p.add_argument("--rounds", type=int, default=2, help="alternating timings per side (default 2)")
    p.add_argument("--steps", type=int, default=200_000, help="kernel steps per timing (default 200000)")
    p.add_argument("--breakdown", action="store_true", help="only the cost breakdown of the default scene")
    p.add_argument("--law-cost", action="store_true",
                   help="only the compaction law's share of the default compaction scene's time")
    args = p.parse_args(argv)
    tree = _worktree(args.before) if args.before else None
    if args.breakdown or args.law_cost:
        return _breakdowns(args, tree)
    head = f"{'case':30s} {'kernel':>10s} {'reference':>10s} {'ratio':>6s} {'stepping':>10s}"
    print(head + (f" {'before':>10s} {'speed-up':>8s}" if tree else ""))
    try:
        for label, sets in CASES:
            scene = SCENES.get(label, THESIS_BIN)
            after, before = [], []
            for _ in range(args.rounds):
                after.append(_measure(ROOT, scene, sets, args.steps))
                if tree:
                    try:
                        before.append(_measure(tree, scene, sets, args.steps))
                    except subprocess.CalledProcessError:
                        pass  # a component REV does not have
            a = max(after, key=lambda r: r["kernel_layer_steps_per_s"])
            line = (f"{label:30s} {a['kernel_layer_steps_per_s']:10.3e} {a['reference_layer_steps_per_s']:10.3e} "
                    f"{a['ratio']:6.1f} {a['stepping_layer_steps_per_s']:10.3e}")
            if tree and before:
                b = max(r["kernel_layer_steps_per_s"] for r in before)
                line += f" {b:10.3e} {a['kernel_layer_steps_per_s'] / b:8.2f}"
            elif tree:
                line += f" {'(none)':>10s}"
            print(line, flush=True)
    finally:
        if tree:
            subprocess.run(["git", "-C", ROOT, "worktree", "remove", "--force", tree], capture_output=True)


if __name__ == "__main__":
    main()
