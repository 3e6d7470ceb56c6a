"""Performance of the layered simulator: throughput, scaling, the protocol, eigen solvers, the DEM's cost.

    python3 validation/performance_report.py            # writes report/performance.md and its figures
    python3 validation/performance_report.py --quick    # fewer sizes, shorter runs, no 1e5 layers (~20 s)

What is measured, all in this run on this machine (best of N timings in one process,
compile time excluded from every rate and stated separately):

* kernel throughput, layer-steps per second, of the compiled kernel and of the numpy
  reference backend for the component sets of ``validation/bench_kernel.py``
  (:func:`sim.bench.bench`), and their ratio;
* against the best ``solve_ivp`` method at equal accuracy: the rows that
  ``validation/work_precision.py`` writes to ``work_precision.json`` (read, not
  recomputed; when it is missing or from another commit the page says so);
* wall time against layer count (10 ... 1e5) at a fixed layer thickness and a fixed
  number of steps, and against simulated duration at the default scene's 60 layers,
  with the exponents fitted by least squares on log-log (:func:`power_law`); the claim
  checked is a cost linear in the layers (exponent in :data:`EXPONENT_RANGE`);
* the default protocol scene's wall time, run as ``sim run`` runs it;
* the eigen solvers (``sim modes --method``) on uniform chains
  (``validation/bench_modes.py``);
* the DEM's cost per simulated second, from the stored YADE runs' attrs
  (:func:`dem_cost`), beside the layered twin of each run
  (``validation/compaction_report.py``'s ``twin_scene``) timed here.

The report is computed, then written: :func:`analyse` measures (``performance_analysis``),
:func:`numbers` returns every number the page states (``performance_numbers``) and
:data:`TEMPLATES` renders them (``performance_page``, with the figures); no number is typed
into the prose (``tests/test_performance_report.py`` checks it). ``main`` prints the page
and, last, a one-line summary for ``validation/run_all.py``.
"""

import argparse
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

# the page's parts, and the names the tests use of it
from performance_analysis import (COMMAND, DEFAULT_SCENE, EXPONENT_RANGE, FIGURES, PAGE, PLANS,  # noqa: E402,F401
                                  PROTOCOL_SCENE, analyse, dem_cost, power_law, solve_ivp_comparison, timed_run)
from performance_numbers import fits, headline, measurements, numbers, verdict  # noqa: E402,F401
from performance_page import ITEMS, REPORT, TEMPLATES, figures  # noqa: E402,F401
from report_template import report_path, summary_line, write_page  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer sizes, shorter runs, no 1e5 layers (~20 s)")
    args = ap.parse_args(argv)
    res = analyse(quick=args.quick)
    N = numbers(res)
    text = TEMPLATES.render(N)
    write_page(report_path(PAGE), text)
    figures(res)
    print(text)
    ok, _p = verdict(res)
    print(summary_line(PAGE, headline(N), ok))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
