"""Cycle-jumping (``run.cycle_jumping``, sim.cycles) against full stepping: error and cost, one run.

Cases, each run with cycle-jumping and with every cycle stepped, in this process (the wall
times alternate jumped / full and keep the best of ``--rounds``):

* the hold the issue names: 120 s at 30 Hz and 0.44 mm (floor), the physics of
  ``wheat-protocol-30hz-compaction`` (the DEM-calibrated compaction law);
* the three Sec. 4.4 protocols (``wheat-protocol-{23,30,48}hz-compaction``, 15 holds of
  900 s, 13,500 s of shaking): the jumped run's wall time, and (without ``--quick``) its
  settlement at the end of each step against full stepping (relative to the step's settlement, or to
  :data:`STEP_FLOOR` of the protocol's final one where the step's is smaller);
* the long holds of the DEM campaign (20 s, 600 cycles at 30 Hz): their twins (the
  compaction report's, validation/compaction_analysis.py) jumped and stepped.

Errors are those of the jumped run's settlement against the full run's, at the jumped
run's record nearest to 25 %, 50 % and 100 % of the duration (every record of a jumped run
is a stepped one; inside a jump there is none). Prints a table; ``--json`` writes the
numbers to validation/report/cycle_jumping.json.

    python3 validation/bench_cycles.py [--quick] [--rounds N] [--json]
"""

import argparse
import json
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

from sim.api import load_scene, simulate  # noqa: E402

HOLD = ("wheat-protocol-30hz-compaction", ['excitation.type="sine"', "excitation.amplitude=0.44e-3",
                                           "excitation.frequency=30.0", "run.duration=120.0"])
PROTOCOLS = ("wheat-protocol-23hz-compaction", "wheat-protocol-30hz-compaction", "wheat-protocol-48hz-compaction")
FRACTIONS = (0.25, 0.5, 1.0)
#: a protocol step's error is relative to its settlement, or to this share of the protocol's final
#: settlement where the step's is smaller: the first steps at 48 Hz settle nanometres, and a relative
#: error of those (27 % of 1e-6 mm) says nothing about the run
STEP_FLOOR = 0.01


def _timed(scene):
    t0 = time.perf_counter()
    sim, out = simulate(scene)
    return time.perf_counter() - t0, sim, out


def errors(jumped, full, duration):
    """Relative error (%) of the jumped settlement at its records nearest each fraction of the run."""
    out = []
    for frac in FRACTIONS:
        i = int(np.argmin(np.abs(jumped["time"] - frac * duration)))
        ref = float(np.interp(jumped["time"][i], full["time"], full["settlement"]))
        out.append(100.0 * (float(jumped["settlement"][i]) / ref - 1.0))
    return out


def compare(scene_on, scene_off, rounds=1):
    """Best wall times (jumped, full), the runs, and the jumper's counts."""
    best = [np.inf, np.inf]
    runs = [None, None]
    for _ in range(rounds):
        for k, sc in enumerate((scene_on, scene_off)):
            w, sim, out = _timed(sc)
            best[k] = min(best[k], w)
            runs[k] = (sim, out)
    (jsim, jumped), (_fsim, full) = runs
    duration = jsim.step * jsim.dt
    j = jsim.jumper
    return {"wall_jumped": best[0], "wall_full": best[1], "speedup": best[1] / best[0],
            "errors": errors(jumped, full, duration), "final_jumped": float(jumped["settlement"][-1]),
            "final_full": float(full["settlement"][-1]), "cycles": duration * jsim.excitation.frequency,
            "cycles_jumped": j.cycles, "jumps": j.jumps, "rejected": j.rejected, "tol": j.rtol}


def hold_case(rounds):
    name, sets = HOLD
    on = load_scene(name, [*sets, 'run.cycle_jumping="on"'])
    off = load_scene(name, [*sets, 'run.cycle_jumping="off"'])
    simulate(on), simulate(off)  # the kernel compiled or loaded before the timing
    return compare(on, off, rounds)


def protocol_case(name, quick):
    w, sim, out = _timed(load_scene(name))
    row = {"scene": name, "wall_jumped": w, "shaken": sim.step * sim.dt, "cycles_jumped": sim.jumper.cycles,
           "jumps": sim.jumper.jumps, "final_jumped": float(out["settlement"][-1])}
    if not quick:
        wf, fsim, full = _timed(load_scene(name, ['run.cycle_jumping="off"']))
        exc = fsim.excitation
        ends = exc.starts + exc.ramp + exc.holds
        errs = []
        floor = STEP_FLOOR * float(full["settlement"][-1])
        for t in ends:
            i = int(np.argmin(np.abs(out["time"] - t)))
            ref = float(np.interp(out["time"][i], full["time"], full["settlement"]))
            scale = max(ref, floor)
            errs.append(100.0 * (float(out["settlement"][i]) - ref) / scale if scale > 0 else 0.0)
        row.update(wall_full=wf, speedup=wf / w, final_full=float(full["settlement"][-1]),
                   worst_step_error=float(np.max(np.abs(errs))), final_error=errs[-1])
    return row


def dem_cases():
    from compaction_analysis import dem_runs, twin_scene

    rows = []
    for name, run in sorted(dem_runs().items()):
        if run["duration"] < 10.0:
            continue
        r = compare(twin_scene(run, ['run.cycle_jumping="on"']), twin_scene(run, ['run.cycle_jumping="off"']))
        r["case"] = name
        rows.append(r)
    return rows


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="the protocols jumped only (no 60 s full-stepping runs)")
    p.add_argument("--rounds", type=int, default=3, help="timing rounds of the 120 s hold (best of)")
    p.add_argument("--json", action="store_true", help="write validation/report/cycle_jumping.json")
    args = p.parse_args(argv)
    hold = hold_case(args.rounds)
    print(f"120 s hold at 30 Hz, 0.44 mm (tol {hold['tol']:g}): full {hold['wall_full']:.3f} s, jumped "
          f"{hold['wall_jumped']:.3f} s, speed-up {hold['speedup']:.1f}x; settlement {hold['final_full'] * 1e3:.4f} "
          f"mm stepped, {hold['final_jumped'] * 1e3:.4f} mm jumped; error at 25/50/100 %: "
          + " / ".join(f"{e:+.2f} %" for e in hold["errors"])
          + f"; {hold['cycles_jumped']} of {hold['cycles']:.0f} cycles jumped in {hold['jumps']} jumps "
          f"({hold['rejected']} rejected)")
    protocols = [protocol_case(name, args.quick) for name in PROTOCOLS]
    for r in protocols:
        line = (f"{r['scene']}: {r['shaken']:.0f} s of shaking in {r['wall_jumped']:.2f} s of wall time, "
                f"{r['cycles_jumped']} cycles jumped in {r['jumps']} jumps, settlement {r['final_jumped'] * 1e3:.3f} mm")
        if "wall_full" in r:
            line += (f"; full stepping {r['wall_full']:.1f} s ({r['speedup']:.0f}x), {r['final_full'] * 1e3:.3f} mm, "
                     f"worst step-end error {r['worst_step_error']:.2f} %")
        print(line)
    dem = dem_cases()
    print("DEM long holds (twins, run.cycle_jumping = on against off):")
    print(f"{'case':34s} {'full s':>7s} {'jumped s':>8s} {'speed-up':>8s}  error 25 / 50 / 100 %")
    for r in dem:
        print(f"{r['case']:34s} {r['wall_full']:7.3f} {r['wall_jumped']:8.3f} {r['speedup']:7.1f}x  "
              + " / ".join(f"{e:+.2f}" for e in r["errors"]))
    if args.json:
        path = os.path.join(HERE, "report", "cycle_jumping.json")
        with open(path, "w") as fh:
            json.dump({"hold": hold, "protocols": protocols, "dem": dem, "quick": args.quick}, fh, indent=1)
        print(f"wrote {os.path.relpath(path, os.path.dirname(HERE))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
