"""Stability and failure modes: where the integrator and the steady solvers hold, and how they fail.

    python3 validation/stability_report.py [--quick]   # writes validation/report/stability.md

One row per case, each a ``sim run`` or ``sim steady`` command line as a user would type
it, run through the console script's entry point (:func:`sim.cli.main.main`) in this
process: its exit code (0 done, 2 bad input, 3 numerical failure), its one-line message,
its ``--json`` summary and its history. A row is *stable* when the command completed,
every recorded value is finite and its error against the row's own reference is within
the row's tolerance; a case that cannot be computed must end in exit 2 or 3 with a
message. A *silent failure* is anything else: exit 0 with a non-finite value in the
output or an error beyond the tolerance, a traceback, another exit code, or a failure
without a message. The references are independent of the time integrator: the exact
frequency response (a dense complex solve, or the banded describing-function solve for
friction), the exact rest state (nothing may move), the energy balance of the recorded
energies (``work_input = kinetic + elastic + dissipated``, to round-off for linear
springs and to O(h^2) per contact change for unilateral ones, ``sim/core/kernel.py``).

Cases: the dt/dt_crit boundary (0.95, 0.99, 1.01, 1.05 x the limit 2 / w_max from the
exact w_max of M^-1 K, on a chain where the package's Gershgorin bound is 11 % low and
on one where it is nearly exact, plus a bisection for the observed limit); stiffness
contrast between layers 1e0 .. 1e8; a floor 1e4 x stiffer than the grain; friction at
vanishing amplitude; peak base acceleration 0 to 10 g with unilateral contact; 1, 2, 10,
1e3, 1e5 layers; a drive above the chain's cut-off; zero amplitude; the recurrence
against the banded solve at many layers; 1e5 s of the static state. ``--quick`` is the
same table with fewer cases and smaller sizes (1e4 layers, 1e3 s).

The report is computed, then written: :func:`analyse` runs the cases (``stability_cases``
lists them with their references, ``stability_analysis`` runs and judges them),
:func:`numbers` returns every number the page states and :data:`TEMPLATES` renders them
(``stability_page``).
"""

import argparse
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

# the page's parts, and the names the tests and work_precision use of it
from report_template import report_path, summary_line, write_page  # noqa: E402
from stability_analysis import analyse, run_case, run_cli  # noqa: E402,F401
from stability_cases import COMMAND, PAGE, SCENE, cases, dense_response, exact_omega_max  # noqa: E402,F401
from stability_page import ITEMS, NOT_NUMBERS, REPORT, TEMPLATES, numbers, ok, summary_text  # noqa: E402,F401


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer cases and smaller sizes (about 20 s)")
    args = parser.parse_args(argv)
    res = analyse(quick=args.quick)
    text = TEMPLATES.render(numbers(res))
    write_page(report_path(PAGE), text)
    print(text)
    good = ok(res)
    print(summary_line(PAGE, summary_text(res), good))
    return 0 if good else 1


if __name__ == "__main__":
    sys.exit(main())
