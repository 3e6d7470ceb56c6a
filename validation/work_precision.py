"""Work-precision of the time integrators against scipy's ``solve_ivp``: error against run time.

    python3 validation/work_precision.py           # writes validation/report/work_precision.md
    python3 validation/work_precision.py --quick   # fewer steps and tolerances (same shape)
    python3 validation/work_precision.py --json    # also prints {"targets": [...]} (problem a)

Three problems, each integrated by the package (the central difference at
dt = dt_crit x {0.9, 0.5, 0.25, ..., 1/256}; the compiled ``rk4`` and ``dop853`` of
``run.integrator`` at a range of steps per drive period) and by ``scipy.integrate.solve_ivp``
(RK45, DOP853, LSODA, Radau, BDF over a range of tolerances) on the same equations:

(a) the linear damped chain: :data:`LAYERS` layers of wheat, viscous damping ratio
    :data:`DAMPING_RATIO` (absolute dashpots), floor drive at :data:`FREQUENCY`, :data:`DURATION`
    simulated; reference: the exact steady state (dense complex solve of the frequency
    response), reached to 1e-10 by then (every mode decays at c/2m);
(b) the full model: the ``wheat-model-bin-thesis`` scene (unilateral contact, Eq. 4-3 friction
    with the lock-in amplitude estimate, wedge-in consolidation); reference: the same run at
    dt_crit / :data:`REFERENCE_DIVISOR`. Its friction coefficient and closures are updated
    step-wise from the amplitude estimate, so it has no ODE form that ``solve_ivp`` could
    take without changing the model: scipy is not run on it;
(c) a stiff case: problem (a) with the spring to the floor :data:`STIFF_FACTOR` times stiffer.

Error: largest deviation of the top displacement from the reference over the last
:data:`WINDOW_PERIODS` drive periods, relative to its largest value (and for (b) the
relative error of the final settlement; problem (a)'s settlement is identically zero).
Wall time: the stepping time (``Simulation.wall_time``: kernel and drive sampling) against
the ``solve_ivp`` call, each the best of :data:`REPEATS` runs after a compiling run;
neither includes setting up the model. scipy gets a vectorised right-hand side
(one sparse product) and, for the implicit methods, the constant sparse Jacobian (Radau,
BDF) or its band (LSODA, states interleaved x_0, v_0, x_1, ... so that it is banded).

The page is computed, then written: ``work_precision_problems`` (the problems, the package's
runs), ``work_precision_scipy`` (``solve_ivp``'s) and ``work_precision_analysis``
(:func:`analyse`) compute; ``work_precision_page`` (:func:`numbers`, :data:`TEMPLATES`, the
figure) writes.
"""

import argparse
import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

# the page's parts, and the names the tests and the performance page use of it
from report_template import report_path, summary_line, write_page  # noqa: E402
from work_precision_analysis import analyse  # noqa: E402,F401
from work_precision_page import ITEMS, REPORT, TEMPLATES, figures, json_targets, numbers, verdict  # noqa: E402,F401
from work_precision_problems import (COMMAND, DURATION, FIGURE, GOAL_RATIO, JSON_PATH, PAGE,  # noqa: E402,F401
                                     linear_scene)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer settings, shorter runs")
    ap.add_argument("--json", action="store_true", help='print {"targets": [...]} of problem (a)')
    args = ap.parse_args(argv)
    res = analyse(quick=args.quick)
    figures(res, report_path("figures/" + FIGURE))
    text = TEMPLATES.render(numbers(res))
    write_page(PAGE, text)
    with open(JSON_PATH, "w") as fh:
        json.dump(json_targets(res), fh, indent=1)
    ok, ratios = verdict(res)
    if args.json:
        print(json.dumps(json_targets(res)))
    else:
        print(text)
    shown = ", ".join(f"{t['error']:.0e}: {t['ratio']:.0f}x" if t["ratio"] else f"{t['error']:.0e}: n/a"
                      for t in res["a_targets"])
    print(summary_line("work_precision.md", f"package against the best solve_ivp on (a), {shown} (goal "
                       f"{GOAL_RATIO:g}x at 1e-4 and 1e-6{'; not judged in a quick run' if res['quick'] else ''})", ok))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
