"""The compaction law against the stored DEM runs and against the thesis' measurements.

    python3 validation/compaction_report.py            # all cases, full 15-minute protocol
    python3 validation/compaction_report.py --quick    # 30 s protocol holds
    python3 validation/compaction_report.py --json     # also print the cases as one JSON object

Writes validation/report/compaction.md and its figures validation/report/figures/compaction_*.png.

What is compared:

* every stored YADE run (validation/data/yade/*.h5, campaign/*.h5 and general/*.h5; a
  3 s campaign run supersedes the 1.5 s run of the same bin, frequency and Gamma, whose
  first 1.5 s it repeats exactly) against the layered model's DEM twin: the run's own
  scene (the YADE scene file it was made from, stored in the history) with ``[model]
  consolidation = "compaction"`` only, and the DEM's sphere count and measured fill,
  i.e. the shipped calibration (``sim.model.compaction.CALIBRATION`` and ``DENSEST``)
  and the model options it implies;
* the calibration and its leave-one-group-out cross-validation (each material, each
  frequency band, each bin and depth, the long holds left out in turn, refitted on the
  rest, predicted): validation/compaction_fit.py, from its cache of twin runs on a grid
  of the kinetics (validation/data/compaction_grid.npz);
* the DEM's own scatter (three packings of one case) beside the errors;
* the time to half the final settlement (DEM: from the per-cycle maximum of its
  settlement, the bed resting on the floor; the surface rises while the bed flies);
* the depth profile: the DEM's solid fraction in height bands before and after,
  as a volumetric strain, against the chain's per-layer compaction strain;
* the stiffness of the twin (the affine contact-law estimate) against the DEM's own
  measurement where one is stored (``validation/data/yade/*_stiffness.h5``);
* the Sec. 4.4 protocol at 23 / 30 / 48 Hz with the calibrated law (scenes
  ``wheat-protocol-*hz-compaction``: 15 steps held 15 minutes, wheat's k_A and measured
  densest state from the thesis, the rate parameters from the DEM fit) against the
  measured amplitudes of maximum settlement and the 30 mm maximum; the wedge-in rule
  beside it.

Every number in the page's prose is computed (:func:`analyse`, ``compaction_analysis``),
then written: ``compaction_numbers.numbers`` returns the numbers, ``compaction_page``'s
templates (:data:`TEMPLATES`) render them and draw the figures; tests/test_reports.py checks
that no number is typed into the templates. This script runs them and holds the page's check
(the held-out tolerances and the known misses).
"""

import argparse
import json
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

# the page's parts, and the names other pages and the tests use of it
from compaction_analysis import (AT_MAXIMUM, DATA, MEASURED_AMPLITUDE, MEASURED_MAX, ROOT, case_rows,  # noqa: E402,F401
                                 cross_validation, dem_runs, model_run, per_cycle_max, protocol, stiffness_checks,
                                 t_half, twin_scene, wheat_f1)
from compaction_numbers import held_out_case_errors, numbers, shipped_matches  # noqa: E402,F401
from compaction_page import FIGURES, TEMPLATES, figures  # noqa: E402,F401
from report_template import report_path, summary_line, write_page  # noqa: E402

PAGE = report_path("compaction.md")
#: the page's check: mean and worst |relative error| of the final settlement over the predictions of
#: the leave-one-group-out cross-validation, per case against the mean over its stored packings (the
#: law gives one settlement per case and drive; a single packing's error also holds the DEM's own
#: scatter, which grows with every packing stored: two packings of one case differ by up to a quarter),
#: the known misses left out (the former held-out acceptance; the page's figures keep every prediction,
#: packing by packing)
HELD_OUT_MEAN_TOL, HELD_OUT_WORST_TOL = 0.20, 0.35
#: DEM cases (a case: its runs over every packing, named as the first packing's run) the law is known not
#: to follow, and why (the page's "Where the law fails"): the check's worst case leaves them out (they stay
#: in every figure and table of the page); the test fails once one of them is followed within the
#: tolerance, so that the list cannot outlive its reason, and when one of them is outside the kinds of
#: :data:`MISS_KINDS`, so that the list cannot grow beyond them
_STIFF = ("a stiffer material near lift-off: at 30 Hz, Gamma 1 five packings of one stiff bed settle up to "
          "about three times one another (E 5e7 Pa: 1.4-3.0 mm; E 1e8 Pa: 1.4-4.0 mm), while the base bed's two "
          "agree within 4 %; a law that predicts one value per bed and drive misses single packings by that scatter, "
          "and the strain factor, fitted where the packings scatter so, is poorly told by a fold without them; part of that "
          "scatter is the packings' own collapse (held still, the packing that settles 3.0 mm settles 1.9 mm with no "
          "drive), most of it is not (relaxed first, the five still scatter by a third: validation/data/yade/controls/)")
_STIFF_LIFT = ("a stiffer material just above lift-off (Gamma 1.5, at 30 and at 60 Hz): the stiff beds settle about "
               "two thirds of the base bed's there, which the flight factor now carries on average, but their packings "
               "scatter (E 5e7 Pa at 30 Hz: 6.5 and 4.2 mm) and a fold without the stiff beds or the flight factor "
               "settles them as the base material")
_COLLAPSE = ("the poured bed collapses in its first cycles at Gamma 0.3 and then stops (both packings stored); held "
             "still, with no drive, the same packings collapse about as much (validation/data/yade/controls/): the "
             "collapse is the deposit's own, released when the shaking's protocol removes the local damping it was "
             "settled with, which a law driven by the drive does not have")
_BRACED = ("a deep narrow bed whose walls carry most of its weight at rest (the DEM's floor takes about a quarter): "
           "the twin has no wall friction in its dynamics, so its long column of layers rings and compacts at Gamma 1 "
           "about as much as at Gamma 2, while the DEM's braced column compacts half as much there; the "
           "thesis' friction dampers against the container freeze the twin instead, and a Jenkins wall narrows "
           "the gap without closing it (the page's numbers); its two packings settle alike, so the miss is the "
           "twin's, not the DEM's scatter")
KNOWN_MISSES = {
    "r20y5e7_30hz_gamma1": _STIFF,
    "r20y5e7_30hz_gamma1.5": _STIFF_LIFT,
    "r20y5e7_60hz_gamma1.5": _STIFF_LIFT,
    "r20y1e8_30hz_gamma1": _STIFF,
    "r20_30hz_gamma0.3": _COLLAPSE,
    "r20deep_30hz_gamma1": _BRACED,
    "r20deep_30hz_gamma1.5": _BRACED,
}
#: the kinds of run a known miss may be: a stiffer material than the base at Gamma 1.5 or less, the
#: slowest drive (Gamma below 0.35), or a bed braced by its walls (the DEM's floor carries less than a
#: third of the weight at rest: Janssen's saturation; the tall r27 bed's floor carries 0.45)
BASE_YOUNG = 1e7
BRACED_FLOOR_RATIO = 1.0 / 3.0
MISS_KINDS = {
    "stiffer material near lift-off": lambda run: run["young"] > BASE_YOUNG and run["gamma"] <= 1.5,
    "slowest drive": lambda run: run["gamma"] < 0.35,
    "bed braced by its walls": lambda run: run["floor_force_ratio"] < BRACED_FLOOR_RATIO,
}


def analyse(quick=False, with_protocol=True):
    runs = dem_runs()
    cv = cross_validation(runs)
    rows = case_rows(runs, cv=cv)
    stiff = stiffness_checks()
    proto = protocol(quick) if with_protocol else []
    return rows, cv, stiff, proto


def summary_json(rows):
    """The cases and the cross-validation's figures; ``rel_error`` of a case is the shipped calibration's,
    the held-out figures are over every prediction of the leave-one-group-out folds."""
    held = [abs(e["final_error"]) for r in rows for e in r["cv"].values()]
    keys = ("name", "held_out", "dem_settlement", "layered_settlement", "rel_error", "dem_t_half", "layered_t_half")
    return {"cases": [{k: r[k] for k in keys} for r in rows],
            "mean_abs_rel_error_held_out": float(np.mean(held)), "worst_abs_rel_error_held_out": float(np.max(held))}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="30 s protocol holds")
    ap.add_argument("--json", action="store_true", help="print the cases as one JSON object")
    ap.add_argument("--no-protocol", action="store_true", help="leave out the Sec. 4.4 protocol runs")
    args = ap.parse_args(argv)
    rows, cv, stiff, proto = analyse(args.quick, not args.no_protocol)
    text = TEMPLATES.render(numbers(rows, cv, stiff, proto, args.quick))
    write_page(PAGE, text)
    figures(rows, proto, cv)
    s = summary_json(rows)
    print(f"compaction.md: held-out mean |error| {s['mean_abs_rel_error_held_out']:.1%}, worst "
          f"{s['worst_abs_rel_error_held_out']:.1%} over {sum(len(r['cv']) for r in rows)} predictions",
          file=sys.stderr)
    if args.json:
        print(json.dumps(s))
    errs = held_out_case_errors(cv)
    followed = [abs(e) for c, e in errs if c not in KNOWN_MISSES]
    mean, worst = float(np.mean(followed)), max(followed)
    ok = mean <= HELD_OUT_MEAN_TOL and worst <= HELD_OUT_WORST_TOL
    print(summary_line("compaction.md", f"cross-validated DEM cases (each against its packings' mean): mean |error| "
                       f"{mean:.1%}, worst {worst:.1%} without the {len(KNOWN_MISSES)} known misses (tolerance "
                       f"{HELD_OUT_MEAN_TOL:.0%} and {HELD_OUT_WORST_TOL:.0%})", ok))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
