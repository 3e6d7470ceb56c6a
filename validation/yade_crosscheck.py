"""Cross-check of the layered model against the stored YADE (DEM) runs.

    python3 validation/yade_crosscheck.py          # writes validation/report/yade.md + figures

Reads validation/data/yade/*.h5 (two bins, at rest and after 1.5 s at 30 Hz with
Gamma 0.5, 1.5, 3; layout in yade_scripts/README.md), runs the layered model on the
same bins with several model options, and writes the report
validation/report/yade.md with its figures validation/report/figures/yade_*.png.
Takes well under a minute (the layered runs take about 0.1 s each).

The stored DEM runs themselves are regenerated from scratch (about 25 minutes, one
core, needs Debian's `yade` package) with

    validation/make_yade_runs.sh            # all runs
    validation/make_yade_runs.sh r20        # only the R 20 mm bin

What is compared:

* settlement against time and the final settlement against amplitude, DEM vs the
  layered model with each option (contact, damping, excitation point, theta
  relation, densest bulk density), with the relative error per case;
* the structure angle: the DEM's contact-angle statistics before/after shaking vs
  the thesis' 56.1 deg, vs Eq. (4-26) at the DEM's bulk density, vs the layered
  model's own theta evolution (wedge-in consolidation);
* the wall pressure profile of the DEM vs Janssen (K = 1 - sin phi and the DEM's K);
* the cost: DEM wall time per simulated second / per particle-step vs the layered
  model's, measured in this run.

The report is computed, then written: :func:`analyse` runs the comparisons
(``yade_analysis``), :func:`numbers` returns every number the report states, in the
report's units (``yade_numbers``), and :func:`render` fills the templates (``yade_page``)
with them; ``yade_figures`` draws the figures. No number is typed into the prose
(``tests/test_yade_crosscheck.py`` checks it).
"""

import math
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

# the page's parts, and the names the tests use of it
from report_template import report_path, summary_line  # noqa: E402
from yade_analysis import (BASE, CASES, DATA, DURATION, FRICTION_ANGLE, G, analyse, ch5_increase,  # noqa: E402,F401
                           densest, eq426, janssen, layered_scene, load_run, load_runs, pressure_profiles,
                           run_layered, warm_up)
from yade_figures import FIGURE_NAMES, FIGURES, draw_figures  # noqa: E402,F401
from yade_numbers import numbers  # noqa: E402,F401
from yade_page import ITEMS, NOT_NUMBERS, REPORT, TEMPLATES  # noqa: E402,F401

render = TEMPLATES.render                  # render(numbers, mark=None) -> Markdown
template_texts = TEMPLATES.texts           # the templates' own words
template_fields = TEMPLATES.fields         # the names of the fields they use
typed_numbers = TEMPLATES.typed_numbers    # digits of a text that are not names


def write_report(numbers_, path):
    with open(path, "w") as fh:
        fh.write(render(numbers_))


def main(argv=None):
    t_start = time.perf_counter()
    bins = load_runs()
    if not bins:
        print("no stored DEM runs in", DATA, "- run validation/make_yade_runs.sh", file=sys.stderr)
        return 1
    warm_up(bins)
    res = analyse(bins)
    draw_figures(res)
    path = report_path("yade.md")
    write_report(numbers(res, time.perf_counter() - t_start), path)
    print(f"wrote {path} in {time.perf_counter() - t_start:.1f} s")
    for c in res["ranking"]:
        print(f"  {c:12s} mean |rel. error| {100 * res['mean_abs_error'][c]:6.1f} %")
    best = res["ranking"][0]
    # a cross-check, not a reproduction: the page states the gaps; it fails only if a number is not finite
    ok = all(math.isfinite(v) for v in res["mean_abs_error"].values())
    print(summary_line("yade.md", f"{len(res['mean_abs_error'])} model variants against the stored DEM runs, "
                       f"closest {best} (mean |error| {100 * res['mean_abs_error'][best]:.0f} %)", ok))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
