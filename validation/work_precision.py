"""Work-precision study of the time integrator: error against run time and step size.

    python3 validation/work_precision.py        # writes validation/report/work_precision.md

A damped wheat chain (:data:`LAYERS` layers, linear contact, viscous damping ratio
:data:`DAMPING_RATIO`) is driven at the floor with a sine of :data:`FREQUENCY`; the
steady complex amplitude of every layer is fitted (least squares on sin/cos of the
drive over the last :data:`FIT_PERIODS` periods) and compared with the exact frequency
response (a dense complex solve). The table gives the largest error over the layers
(relative to the largest amplitude) and the wall time of the run for each number of
steps per drive period in :data:`STEPS_PER_PERIOD`, and the observed order. It is what
justifies the default ``run.steps_per_period`` (error below 1 %). Takes a few seconds.

The report is computed, then written: :func:`analyse` runs the study, :func:`numbers`
returns every number the report states and :data:`TEMPLATES` renders them; no number is
typed into the prose (``tests/test_reports.py`` checks it).
"""

import math
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

from report_template import report_path, HEADER, HEADER_ITEMS, Templates, each, provenance, write_page  # noqa: E402

from sim.integrate import simulate  # noqa: E402
from sim.model import build_chain  # noqa: E402
from sim.model.damping import build_damping  # noqa: E402
from sim.scene import load_scene  # noqa: E402
from sim.scene.schema import ALL_KEYS  # noqa: E402

COMMAND = "python3 validation/work_precision.py"
PAGE = report_path("work_precision.md")
SCENE = "wheat-model-bin"
FREQUENCY = 30.0                        # Hz, floor drive
AMPLITUDE = 1e-4                        # m, floor amplitude
LAYERS = 20
DAMPING_RATIO = 0.2
DURATION = 4.0                          # s per run
FIT_PERIODS = 10                        # drive periods of the least-squares fit, at the end of the run
STEPS_PER_PERIOD = (20, 50, 100, 200, 400, 800)
DEFAULT_STEPS = ALL_KEYS["run.steps_per_period"].default
TARGET_ERROR = 1e-4                     # the error the last sentence asks the cost of


def scene(steps_per_period, duration=DURATION):
    return load_scene(SCENE, [
        f"layers.count={LAYERS}", 'model.contact="linear"', 'model.damping="viscous"',
        f"model.damping_ratio={DAMPING_RATIO}", 'model.consolidation="none"', f"excitation.frequency={FREQUENCY}",
        f"excitation.amplitude={AMPLITUDE}", f"run.steps_per_period={steps_per_period}", f"run.duration={duration}",
        f"run.record_interval={1.0 / (FREQUENCY * steps_per_period)}", 'run.record=["displacement"]'])


def exact_response(sc):
    """Complex layer amplitudes per unit floor amplitude (dense solve)."""
    chain = build_chain(sc)
    c = build_damping(sc, chain).coefficient
    w = 2 * math.pi * FREQUENCY
    k = chain.stiffness_matrix().astype(complex)
    a = k - w * w * np.diag(chain.mass) + 1j * w * np.diag(c)
    rhs = np.zeros(chain.n, complex)
    rhs[-1] = chain.stiffness[-1]
    return np.linalg.solve(a, rhs)


def fitted_amplitudes(out, periods=FIT_PERIODS):
    """Least-squares complex amplitude (x = Im(X e^{i w t})) of every layer over the last periods."""
    t = out["time"]
    sel = t >= t[-1] - periods / FREQUENCY
    w = 2 * math.pi * FREQUENCY
    basis = np.column_stack([np.sin(w * t[sel]), np.cos(w * t[sel]), np.ones(sel.sum())])
    coef, *_ = np.linalg.lstsq(basis, out["displacement"][sel], rcond=None)
    return coef[0] + 1j * coef[1]


def error_and_time(steps_per_period, duration=DURATION):
    """(largest error / largest amplitude, wall time s, steps, dt s) of one run."""
    sc = scene(steps_per_period, duration)
    t0 = time.perf_counter()
    sim, out = simulate(sc)
    wall = time.perf_counter() - t0
    exact = exact_response(sc) * AMPLITUDE
    err = np.max(np.abs(fitted_amplitudes(out) - exact)) / np.max(np.abs(exact))
    return float(err), wall, sim.n_steps, sim.dt


def analyse(steps_per_period=STEPS_PER_PERIOD, duration=DURATION):
    """One run per entry of ``steps_per_period`` (after a compiling run) -> results dict.

    ``steps_per_period`` must hold :data:`DEFAULT_STEPS`; fewer entries or a shorter
    ``duration`` give a quick (less converged) study of the same shape.
    """
    if DEFAULT_STEPS not in steps_per_period:
        raise ValueError(f"steps_per_period must hold the default {DEFAULT_STEPS}, got {steps_per_period}")
    error_and_time(steps_per_period[0], duration)  # compile outside the timings
    rows = []
    for spp in steps_per_period:
        err, wall, steps, dt = error_and_time(spp, duration)
        rows.append({"spp": spp, "err": err, "wall": wall, "steps": steps, "dt": dt})
    for prev, row in zip(rows, rows[1:]):
        row["order"] = math.log(prev["err"] / row["err"]) / math.log(row["spp"] / prev["spp"])
    return {"rows": rows, "duration": duration}


def _one_significant(x):
    return float(f"{x:.1g}")


def numbers(res):
    """Every number (and choice of words) the report states, in the report's units."""
    rows = res["rows"]
    default = next(r for r in rows if r["spp"] == DEFAULT_STEPS)
    wh = 2 * math.pi / DEFAULT_STEPS             # w h at the default step
    # the order the study shows (the mean observed one, rounded) sets the extrapolation
    mean_order = float(np.mean([r["order"] for r in rows[1:]]))
    order = round(mean_order)
    if order < 1:
        raise ValueError(f"the study does not converge (observed order {mean_order:.2f}): runs too short?")
    N = provenance(COMMAND)
    N.update({
        "layers": LAYERS, "damping_ratio": DAMPING_RATIO, "frequency": FREQUENCY, "duration": res["duration"],
        "fit_periods": FIT_PERIODS,
        "rows": each(({"spp": r["spp"], "dt": r["dt"], "steps": r["steps"], "err": r["err"], "wall": r["wall"],
                       "order": each([{"order": r["order"]}], "order") if "order" in r else each([{}], "no_order")}
                      for r in rows), "row"),
        "order_claim": each([{"order": mean_order}], "second_order" if order == 2 else "other_order"),
        "error_coefficient": default["err"] / wh ** 2,
        "default_steps": DEFAULT_STEPS,
        "default_error": default["err"],
        # the default's error stays below the next power of ten, in per cent
        "default_bound_pct": 10.0 ** math.ceil(math.log10(100 * default["err"])),
        "halving_factor": 2.0 ** order,
        "target_error": TARGET_ERROR,
        "target_steps": _one_significant(DEFAULT_STEPS * (default["err"] / TARGET_ERROR) ** (1 / order)),
    })
    return N


REPORT = [
    "# Work-precision of the time integrator",
    HEADER,
    "A {layers:d}-layer wheat chain, viscous damping ratio {damping_ratio:g}, {frequency:g} Hz floor drive, "
    "{duration:g} s; error = largest error of the steady complex amplitude (fitted over the last "
    "{fit_periods:d} periods) over the layers against the exact frequency response, relative to the largest "
    "amplitude.",
    "| steps per period | dt (s) | steps | max error / max amplitude | observed order | wall time (s) |\n"
    "|---|---|---|---|---|---|\n{rows}",
    "{order_claim}: the error is about "
    "{error_coefficient:.1f} (w h)^2 here. This chain has a mode close to the drive frequency, which magnifies "
    "the scheme's phase error into the amplitude; far from resonance the error is smaller. The default "
    "`run.steps_per_period = {default_steps:d}` keeps it below {default_bound_pct:g} % ({default_error:.1e}), "
    "below the model's own uncertainty (the thesis' stiffness and friction are known to a few per cent) at a "
    "cost that is rarely noticeable; each halving of dt doubles the cost and divides the error by "
    "{halving_factor:.0f}, so {target_error:.0e} needs about {target_steps:.0f} steps per period.",
]

ITEMS = dict(HEADER_ITEMS, **{
    "row": "| {spp:d} | {dt:.3g} | {steps:d} | {err:.2e} | {order} | {wall:.3f} |",
    "order": "{order:.2f}",
    "no_order": "",
    "second_order": "Second order, as the central difference with time-centred damping should be",
    "other_order": "Observed order {order:.2f}, not the second order of the central difference with "
                   "time-centred damping",
})

TEMPLATES = Templates(REPORT, ITEMS)


def main():
    text = TEMPLATES.render(numbers(analyse()))
    write_page(PAGE, text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
