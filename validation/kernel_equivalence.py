"""Histories of the named scenes and of every component variant, before and after a change.

    python3 validation/kernel_equivalence.py --before REV [--out DIR]

Checks out REV (a commit, e.g. the one before a kernel change) into a temporary git
worktree, runs every case below with it and with this checkout (``sim run``, all
per-layer observables a case allows recorded), and compares each pair with ``sim
compare --rtol 0 --atol 0`` (B = before). Prints one row per case: whether the
histories are bit-identical and, where not, the largest absolute and relative
difference and the dataset it is in, so that a change of operation order can be
told from a change of physics. Exit 0 when every case is bit-identical, 1 otherwise.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
#: the thesis' model bin (wheat-model-bin before it became the physical model of the measured bin), as
#: a file that an older revision loads too
THESIS_BIN = os.path.join(ROOT, "sim", "scene", "scenes", "wheat-model-bin-thesis.toml")
ALL = '["displacement", "velocity", "contact_force", "consolidation", "structure_angle"]'
MECH = '["displacement", "velocity", "contact_force"]'
NAMED = ["wheat-protocol-23hz", "wheat-protocol-30hz", "wheat-protocol-48hz",
         "wheat-protocol-23hz-thesis", "wheat-protocol-30hz-thesis", "wheat-protocol-48hz-thesis",
         "three-dof", "wheat-column"]
SHORT = ["run.duration=2.0"]
#: case name -> (scene, --set values)
CASES = {"wheat-model-bin-thesis": (THESIS_BIN, []), **{name: (name, []) for name in NAMED}}
CASES.update({
    "linear-undamped": (THESIS_BIN, SHORT + ['model.contact="linear"', 'model.damping="none"',
                                                    'model.consolidation="none"']),
    "viscous-absolute": (THESIS_BIN, SHORT + ['model.damping="viscous"', "model.damping_ratio=0.05"]),
    "viscous-relative": (THESIS_BIN, SHORT + ['model.damping="viscous"', "model.damping_ratio=0.05",
                                                     'model.damping_reference="relative"']),
    "friction-relative": (THESIS_BIN, SHORT + ['model.damping_reference="relative"']),
    "appendix-a-dashpot": (THESIS_BIN, SHORT + ['model.friction_form="appendix-a"',
                                                       'excitation.applied_at="top"', "excitation.amplitude=1e-4",
                                                       "model.transient_damping=0.05"]),
    "coulomb-absolute": (THESIS_BIN, SHORT + ['model.damping="coulomb"']),
    "coulomb-relative": (THESIS_BIN, SHORT + ['model.damping="coulomb"',
                                                     'model.damping_reference="relative"']),
    "modal": (THESIS_BIN, SHORT + ['model.damping="modal"', "model.damping_ratio=0.05",
                                          'model.consolidation="none"']),
    "theta-contact": (THESIS_BIN, SHORT + ['model.theta_relation="contact"', "model.relaxation_time=0.1"]),
    "theta-fixed": (THESIS_BIN, SHORT + ['model.theta_relation="fixed"', "model.relaxation_time=0.1"]),
    "sweep": (THESIS_BIN, SHORT + ['excitation.type="sweep"', "excitation.f_start=5.0",
                                          "excitation.f_end=60.0", "excitation.amplitude=2e-4"]),
    "top-prescribed": (THESIS_BIN, SHORT + ['excitation.applied_at="top"', "excitation.amplitude=1e-4"]),
    "compaction": (THESIS_BIN, SHORT + ['model.consolidation="compaction"']),
    "compaction-protocol": ("wheat-protocol-30hz-compaction", ["run.duration=3.0"]),
    "viscous-unilateral": (THESIS_BIN, SHORT + ['model.damping="viscous"', "model.damping_ratio=0.05",
                                                       'model.consolidation="none"']),
})


def _record(scene, sets):
    """Every per-layer observable the case allows (consolidation ones need wedge-in)."""
    no_wedge = scene in ("three-dof", "wheat-column") or 'model.consolidation="none"' in sets
    return MECH if no_wedge else ALL


def _run(python_path, scene, sets, out):
    env = dict(os.environ, PYTHONPATH=python_path)
    args = [sys.executable, "-m", "sim.cli.main", "run", scene, "-o", out, "--quiet", "--force",
            "--set", f"run.record={_record(scene, sets)}"]
    for s in sets:
        args += ["--set", s]
    r = subprocess.run(args, env=env, capture_output=True, text=True, cwd=os.path.dirname(out))
    if r.returncode != 0:
        raise SystemExit(f"{scene} {sets}: sim run failed ({r.returncode}): {r.stderr.strip()[-400:]}")


def _compare(a, b):
    r = subprocess.run([sys.executable, "-m", "sim.cli.main", "compare", a, b, "--rtol", "0", "--atol", "0",
                        "--json"], env=dict(os.environ, PYTHONPATH=ROOT), capture_output=True, text=True)
    if r.returncode not in (0, 1):
        raise SystemExit(f"sim compare failed: {r.stderr.strip()}")
    return json.loads(r.stdout)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--before", required=True, help="git revision to compare against")
    p.add_argument("--out", default=None, help="directory for the histories (default: a temporary one)")
    p.add_argument("--only", action="append", help="run only this case (repeatable)")
    args = p.parse_args(argv)
    out = args.out or tempfile.mkdtemp(prefix="kernel-equivalence-")
    os.makedirs(out, exist_ok=True)
    tree = os.path.join(out, "before-tree")
    if not os.path.isdir(tree):
        subprocess.run(["git", "-C", ROOT, "worktree", "add", "--detach", tree, args.before], check=True,
                       capture_output=True)
    identical = True
    print(f"{'case':28s} {'result':14s} {'max_abs':>10s} {'max_rel':>10s}  dataset")
    try:
        for name, (scene, sets) in CASES.items():
            if args.only and name not in args.only:
                continue
            a, b = os.path.join(out, f"{name}.after.h5"), os.path.join(out, f"{name}.before.h5")
            _run(tree, scene, sets, b)
            _run(ROOT, scene, sets, a)
            res = _compare(a, b)
            worst = max(res["datasets"].items(), key=lambda kv: kv[1]["max_abs"] or 0.0)
            same = res["match"]
            identical &= same
            print(f"{name:28s} {'bit-identical' if same else 'differs':14s} {worst[1]['max_abs'] or 0:10.3e} "
                  f"{worst[1]['max_rel'] or 0:10.3e}  {'' if same else worst[0]}")
    finally:
        subprocess.run(["git", "-C", ROOT, "worktree", "remove", "--force", tree], capture_output=True)
    return 0 if identical else 1


if __name__ == "__main__":
    sys.exit(main())
