"""Every number of the thesis the package can compute, side by side with ours.

    python3 validation/thesis_report.py            # writes validation/report/thesis.md + figures
    python3 validation/thesis_report.py --quick    # the compaction protocol with short holds

One row per thesis number: the thesis' value, ours, the measured value where the
thesis has one, the difference, the tolerance (a reproduction claim) or "shown" (a
known difference between the physical model and the thesis or the measurement, with
its explanation), the verdict. Covered: Table 4-1's structure angle, Table 4-2 (the
Appendix A port, the thesis-compatible and physical protocols in the time domain, the
compaction law), the 30 mm / 10.3 % maximum settlement, Fig. 4-8's depth ratio,
Sec. 5.3 (Hao's bin, the full-size bin), Sec. 6.4 and Table 6-1, Sec. 6.5, Table 6-2
(the wheat column's transmissibility), Table 7-2, Sec. 8.3.2; figures of our curves
for Figs. 4-5..4-9, 5-4, 5-5, 6-4, 8-5 and 8-6.

The numbers are computed by the package (and by the other reports' functions: the
protocols of ``protocol_report``, the compaction protocol of ``compaction_report``),
then written: :func:`analyse` runs everything (``thesis_analysis``), :func:`numbers` returns
every number the page states (``thesis_rows``) and :data:`TEMPLATES` renders them
(``thesis_page``; ``thesis_figures`` draws the figures); no number is typed into the prose
(``tests/test_thesis_report.py`` checks it). The thesis' values are the named constants of
``thesis_values``, each with its table or section. Where the thesis contradicts itself
the choice follows ``THESIS_NOTES.md`` and the row says so.

The full run takes about four minutes (the compaction protocol, 15 steps held
15 minutes at three frequencies, in a pool of two processes); ``--quick`` holds each
step :data:`QUICK_HOLD` s and takes about half a minute.
"""

import argparse
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

# the page's parts, and the names the tests use of it
from report_template import report_path, summary_line, write_page  # noqa: E402
from thesis_analysis import analyse  # noqa: E402,F401
from thesis_figures import FIGURE_NAMES, FIGURES, figures  # noqa: E402,F401
from thesis_page import ITEMS, REPORT, TEMPLATES  # noqa: E402,F401
from thesis_rows import numbers, row, rows, verdicts  # noqa: E402,F401
from thesis_values import *  # noqa: E402,F401,F403  (the thesis' values and the page's choices)

PAGE = report_path("thesis.md")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help=f"hold each step of the compaction protocol {QUICK_HOLD:g} s (not 900 s)")
    args = ap.parse_args(argv)
    res = analyse(quick=args.quick)
    names = figures(res, FIGURES)
    N = numbers(res, names)
    text = TEMPLATES.render(N)
    write_page(PAGE, text)
    print(text)
    ok = N["n_out"] == 0
    print(summary_line("thesis.md", f"{N['n_rows']} rows: {N['n_ok']} reproduced within tolerance, {N['n_shown']} "
                                    f"shown with an explanation, {N['n_out']} outside tolerance", ok))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
