"""Steady state (Ch. 4, Table 4-2) and modes (Ch. 6) against the thesis.

    python3 validation/steady_report.py       # writes validation/report/steady_modes.md

Table 4-2 with the Appendix A port (method ``thesis``), the recurrence against the
banded solve and a dense reference, the natural frequencies and shapes of Sec. 6.4
(3 DOF) and Sec. 6.5 (wheat column), a uniform chain of :data:`UNIFORM_N` layers, and
the cost of inverse superposition against LAPACK. Takes a few seconds.

The report is computed, then written: :func:`analyse` runs everything, :func:`numbers`
returns every number the report states and :data:`TEMPLATES` renders them; no number is
typed into the prose (``tests/test_reports.py`` checks it). The thesis' own values are
the named constants below, each with its table or section.
"""

import math
import sys
import time
import warnings
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
for _path in (HERE, HERE.parent / "tests"):
    if str(_path) not in sys.path:
        sys.path.insert(0, str(_path))

from bench_modes import SIZES as BENCH_SIZES  # noqa: E402
from bench_modes import rows as bench_rows  # noqa: E402
from report_template import (HEADER, HEADER_ITEMS, Pick, Seq, Templates, each, not_numbers, provenance,  # noqa: E402
                             report_path, span, summary_line, table, write_page)
from test_steady import dense_response as dense  # noqa: E402  (the tests' dense reference)

from sim.api import banded_solve as solve  # noqa: E402
from sim.api import (THESIS_MAX_ITER, THESIS_TOL, build_chain, build_damping, column_limit,  # noqa: E402
                     inverse_superposition, load_scene, max_settlement_amplitude, natural_modes, recurrence,
                     settlement, thesis_normalised)

COMMAND = "python3 validation/steady_report.py"
PAGE = report_path("steady_modes.md")

# --- the thesis' values
FREQS = (23, 30, 48)                                   # Hz, Sec. 4.4
MEASURED = {23: 0.78, 30: 0.44, 48: 0.39}              # mm, Table 4-2, measured
PREDICTED = {23: 0.93, 30: 0.44, 48: 0.18}             # mm, Table 4-2, predicted
NOTES_PORT = {23: 0.84, 30: 0.455, 48: 0.164}          # mm, the port recomputed in THESIS_NOTES (Ch. 4)
TOP_AMPLITUDE = 0.44e-3                                # m, Table 4-2 at 30 Hz, prescribed at the top
APPENDIX_A_G = 9.8                                     # m/s^2, Appendix A
BULK_DENSITY = 797.57                                  # kg/m^3, Appendix A
FILL = 0.292                                           # m, Sec. 4.4
MAX_SETTLEMENT = 0.030                                 # m, Sec. 4.5 (30 mm)
THESIS_3DOF_F = (2.2400, 6.2783, 9.0611)               # Hz, Sec. 6.4, numerical
THESIS_3DOF_VECTORS = ((2.258, 1.806, 1.0), (-0.813, 0.490, 1.0), (0.459, -1.147, 1.0))  # Table 6-1
THESIS_WHEAT_F = (2.044, 6.131, 10.210)                # Hz, Sec. 6.5, predicted
MEASURED_WHEAT_F = (3.5, 7.0, 11.0)                    # Hz, Table 6-2
TEXT_TOL = 1e-8                                        # Eq. (6-16)'s stopping tolerance
APPENDIX_C_PI = 3.14159                                # the value of pi in Appendix C's program

# --- this report's choices
SINE = ['excitation.type="sine"', f"excitation.frequency={FREQS[1]:.1f}", f"excitation.amplitude={TOP_AMPLITUDE}"]
THESIS_MODEL = [f"model.g={APPENDIX_A_G}", 'model.damping="friction"', 'model.friction_form="appendix-a"',
                'excitation.applied_at="top"',
                f"material.max_bulk_density={BULK_DENSITY * FILL / (FILL - MAX_SETTLEMENT)!r}"]
THESIS = SINE + THESIS_MODEL
#: (layers, frequency Hz or "f1" for the fundamental, damping ratio) of the accuracy table
ACCURACY_CASES = ((60, 30, 0.05), (60, 300, 0.05), (2000, 150, 0.05), (2000, 150, 1e-6), (60, "f1", 1e-9),
                  (2000, 1000, 0.05))
UNIT = 1.0                                             # m, the prescribed amplitude of the accuracy runs
TIGHT_TOL, TIGHT_MAX_ITER = 1e-14, 1000                # inverse superposition to convergence
UNIFORM_N = 10_000
BENCH_MODES = 3                                        # the lowest modes, as the thesis
BENCH_TIGHT_TOL = 1e-10                                # the tight tolerance bench_modes.rows uses


def model(scene, sets):
    sc = load_scene(scene, sets)
    ch = build_chain(sc)
    return ch, build_damping(sc, ch)


# ----------------------------------------------------------------------------- analysis
def table_4_2():
    ch, d = model("wheat-column", THESIS)
    rows = []
    for f in FREQS:
        w = 2 * math.pi * f
        a = max_settlement_amplitude(lambda x: settlement(ch, recurrence(ch, d, w, x).x).uncapped, column_limit(ch))
        rows.append({"f": f, "amplitude": a, "floor": abs(recurrence(ch, d, w, TOP_AMPLITUDE).z)})
    return {"rows": rows, "column_limit": column_limit(ch)}


def _max_rel(x, y):
    return float(np.max(np.abs(x - y) / np.abs(y)))


def accuracy(cases=ACCURACY_CASES):
    """Recurrence and banded solve against the dense reference, both boundaries, per case.

    An error is a float, or the reason there is none: "non-finite", "exact zeros" (the
    reference has no non-zero component), "fails: <exception>", "no reference".
    """
    rows = []
    for n, f, zeta in cases:
        ch, d = model("wheat-column", SINE + ['model.damping="viscous"', f"model.damping_ratio={zeta}",
                                             f"layers.count={n}"])
        resonance = f == "f1"
        if resonance:
            f = float(natural_modes(ch.mass, ch.stiffness, 1).frequencies[0])
        w = 2 * math.pi * f
        cut = 2 * math.sqrt(ch.stiffness[0] / ch.mass[0]) / (2 * math.pi)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            r = recurrence(ch, d, w, UNIT)
        for top in (True, False):
            try:
                xd, zd = dense(ch, d.coefficient, w, UNIT, top)
                ref = np.append(xd, zd)
            except np.linalg.LinAlgError:
                ref = None
            with np.errstate(invalid="ignore"):
                rec = np.append(r.x, r.z) if top else np.append(r.x, r.z) / r.z
            try:
                b = solve(ch, d, w, UNIT, "top" if top else "floor")
                ban = np.append(b.x, b.z)
                ban_err = "exact zeros" if ref is None else _max_rel(ban[ref != 0], ref[ref != 0])
            except Exception as exc:  # noqa: BLE001 - report the failure text
                ban_err = f"fails: {type(exc).__name__}"
            rec_err = ("non-finite" if not np.all(np.isfinite(rec)) else
                       _max_rel(rec[ref != 0], ref[ref != 0]) if ref is not None else "no reference")
            rows.append({"n": n, "f": f, "cut": cut, "zeta": zeta, "top": top, "resonance": resonance,
                         "rec_err": rec_err, "ban_err": ban_err})
    return rows


def modes(uniform_n=UNIFORM_N):
    ch = build_chain(load_scene("three-dof"))
    lap = natural_modes(ch.mass, ch.stiffness, 3)
    th = inverse_superposition(ch.mass, ch.stiffness, 3)
    tight = inverse_superposition(ch.mass, ch.stiffness, 3, tol=TIGHT_TOL, max_iter=TIGHT_MAX_ITER)
    wc = build_chain(load_scene("wheat-column"))
    t0 = time.process_time()
    big = natural_modes(np.ones(uniform_n), np.ones(uniform_n), vectors=False)
    cost = time.process_time() - t0
    j = np.arange(1, uniform_n + 1)
    exact = 4 * np.sin((2 * j - 1) * np.pi / (2 * (2 * uniform_n + 1))) ** 2
    textbook = 2 - 2 * np.cos((2 * j - 1) * np.pi / (2 * uniform_n + 1))
    return {"lapack": lap, "thesis": th, "tight": tight,
            "wheat_lapack": natural_modes(wc.mass, wc.stiffness, 3),
            "wheat_thesis": inverse_superposition(wc.mass, wc.stiffness, 3),
            "uniform_n": uniform_n, "uniform_err": float(np.max(np.abs(big.omega2 - exact) / exact)),
            "uniform_cpu": cost,
            # LAPACK's eigenvalues are good to eps times the largest (4): relative to the lowest
            "uniform_lapack_err": np.finfo(float).eps * 4 / exact[0],
            "textbook_err": float(np.max(np.abs(textbook - exact) / exact))}


def analyse(uniform_n=UNIFORM_N, bench_sizes=BENCH_SIZES, cases=ACCURACY_CASES):
    """Everything the report states -> results dict; smaller ``uniform_n`` and
    ``bench_sizes`` give a quick run of the same shape."""
    return {"table_4_2": table_4_2(), "accuracy": accuracy(cases), "modes": modes(uniform_n),
            "bench": bench_rows(bench_sizes, BENCH_MODES)}


# ----------------------------------------------------------------------------- numbers
def _ceil_1sig(x):
    """``x`` rounded up to one significant digit (a bound: 5.4e-5 -> 6e-5)."""
    p = 10.0 ** math.floor(math.log10(x))
    return math.ceil(x / p) * p


def _err_cell(err):
    if isinstance(err, float):
        return each([{"err": err}], "err")
    return each([{"text": err}], "err_text")


def numbers(res):
    """Every number (and choice of words) the report states, in the report's units."""
    N = provenance(COMMAND)
    t42 = res["table_4_2"]
    N["thesis_sets"] = Seq(THESIS_MODEL, sep=" ")
    N["column_limit_mm"] = 1e3 * t42["column_limit"]
    N["top_amplitude_mm"] = 1e3 * TOP_AMPLITUDE
    N["t42_rows"] = each(({"f": r["f"], "measured": MEASURED[r["f"]], "predicted": PREDICTED[r["f"]],
                           "notes": NOTES_PORT[r["f"]], "port_mm": 1e3 * r["amplitude"],
                           "vs_thesis": 1e3 * r["amplitude"] / PREDICTED[r["f"]] - 1, "floor_mm": 1e3 * r["floor"]}
                          for r in t42["rows"]), "t42_row")

    acc = res["accuracy"]
    N["accuracy_rows"] = each(({"n": r["n"], "f": r["f"], "cut": r["cut"], "zeta": r["zeta"],
                                "boundary": "top" if r["top"] else "floor", "rec_err": _err_cell(r["rec_err"]),
                                "ban_err": _err_cell(r["ban_err"])} for r in acc), "accuracy_row")
    fine = [r for r in acc if not r["resonance"] and isinstance(r["rec_err"], float)]
    N["unit"] = UNIT
    N["representable_layers"] = Seq(sorted({r["n"] for r in fine}), sep=" or ")
    N["representable_f"] = span(r["f"] for r in fine)
    N["float_max"] = np.finfo(float).max
    overflow = {(r["n"], r["f"]): r for r in acc if r["rec_err"] == "non-finite"}
    N["overflow_cases"] = each(({"n": n, "f": f} for n, f in overflow), "overflow_case", "; ")

    m = res["modes"]
    lap, th, tight = m["lapack"], m["thesis"], m["tight"]
    N["thesis_tol"], N["thesis_max_iter"], N["text_tol"] = THESIS_TOL, THESIS_MAX_ITER, TEXT_TOL
    N["tight_tol"] = TIGHT_TOL
    shapes, th_shapes = thesis_normalised(lap.shapes), thesis_normalised(th.shapes)
    misses = [{"mode": j + 1, "port": p, "thesis": t} for j in range(3)
              for p, t in zip(th_shapes[j], THESIS_3DOF_VECTORS[j]) if f"{p:.3f}" != f"{t:.3f}"]
    N["vector_misses"] = (each(misses, "vector_miss", "; ") if misses else each([{}], "vector_no_miss"))
    N["thesis_wheat_f"] = Seq(THESIS_WHEAT_F, sep=" / ")
    N["wheat_dev"] = _ceil_1sig(float(np.max(np.abs(m["wheat_thesis"].frequencies - THESIS_WHEAT_F))))
    N["thesis_3dof_f"] = Seq(THESIS_3DOF_F, sep=" / ")
    N["three_dof_dev"] = _ceil_1sig(float(np.max(np.abs(th.frequencies / THESIS_3DOF_F - 1))))
    N["not_digit_for_digit"] = Pick(any(f"{a:.4f}" != f"{b:.4f}" for a, b in zip(th.frequencies, THESIS_3DOF_F)))
    N["program_pi"] = APPENDIX_C_PI
    N["pi_error"] = (math.pi - APPENDIX_C_PI) / math.pi
    N["modes_rows"] = each(({"mode": j + 1, "lapack": lap.frequencies[j], "thesis": THESIS_3DOF_F[j],
                             "port": th.frequencies[j], "solves": int(th.iterations[j]),
                             "tight_err": abs(tight.frequencies[j] / lap.frequencies[j] - 1),
                             "lapack_vector": Seq(shapes[j]), "thesis_vector": Seq(THESIS_3DOF_VECTORS[j]),
                             "port_vector": Seq(th_shapes[j])} for j in range(3)), "modes_row")
    N["wheat_rows"] = each(({"mode": j + 1, "lapack": m["wheat_lapack"].frequencies[j],
                             "port": m["wheat_thesis"].frequencies[j], "thesis": THESIS_WHEAT_F[j],
                             "measured": MEASURED_WHEAT_F[j]} for j in range(3)), "wheat_row")
    N["uniform_n"] = m["uniform_n"]
    N["uniform_err"], N["uniform_cpu"] = m["uniform_err"], m["uniform_cpu"]
    N["uniform_lapack_err"], N["textbook_err"] = m["uniform_lapack_err"], m["textbook_err"]

    N["bench_modes"] = BENCH_MODES
    N["bench_tight_tol"] = BENCH_TIGHT_TOL
    N["bench_rows"] = each(({"n": n, "t_l": t_l, "e_l": e_l, "t_t": t_t, "e_t": e_t, "t_i": t_i, "e_i": e_i,
                             "its": its, "ratio": t_i / t_l} for n, t_l, e_l, t_t, e_t, t_i, e_i, its in res["bench"]),
                           "bench_row")
    return N


# ----------------------------------------------------------------------------- templates
REPORT = [
    "# Steady state and modes (Ch. 4, Ch. 6, Appendix A, C, D)",
    HEADER,
    "## Amplitude of maximum settlement (Table 4-2), method `thesis`",
    "Scene `wheat-column` with `--set {thesis_sets}` (column limit {column_limit_mm:.0f} mm). The "
    "amplitude is the smallest top amplitude at which the UNCAPPED total settlement reaches the "
    "column limit (bisection, `sim steady --max-settlement-amplitude`). With per-layer caps the total "
    "only approaches the limit asymptotically; the thesis' figures need the column reading.",
    table(("f (Hz)", "measured (mm)", "thesis predicted (mm)", "recomputed ref. (mm)", "this port (mm)", "vs thesis",
           "floor for {top_amplitude_mm:g} mm top (mm)"), "{t42_rows}"),
    "## Recurrence against the banded solve (linear viscous damper)",
    "Errors are the largest per-component relative error against a dense `numpy.linalg.solve` of "
    "all layer equations plus the boundary row. Floor-prescribed by recurrence = march from X_0 = {unit:g} "
    "and scale by Z. Measured finding: the top-down march is NOT less accurate than the banded solve "
    "wherever its numbers are representable ({representable_layers:d} layers, {representable_f:g} Hz, light "
    "or heavy damping); "
    "it computes the solution that grows downward, which is what the top-prescribed problem asks "
    "for. It fails by overflow above the cut-off when |lambda|^n exceeds the largest double, "
    "{float_max:.1e} ({overflow_cases}), "
    "where the banded floor solve returns the decaying response (top underflowing to zero; "
    "its per-component error there is that of a tail approaching the underflow threshold, not checked "
    "further). "
    "Near a resonance with almost no damping both lose the same ~eps*Q in Z: that is the "
    "conditioning of the problem, not of the method.",
    table(("n", "f (Hz)", "cut-off (Hz)", "zeta", "boundary", "recurrence err", "banded err"), "{accuracy_rows}"),
    "## Natural frequencies and shapes",
    "Appendix C's stopping rule (|dif| < {thesis_tol:g} or more than {thesis_max_iter:d} solves) is the "
    "default of "
    "`--method inverse-superposition`, because it is what produced the printed numbers; Eq. (6-16)'s "
    "text says {text_tol:.0e}. It reproduces Table 6-1's vectors to the printed digits ({vector_misses}) "
    "and the wheat column's {thesis_wheat_f:.3f} Hz (within {wheat_dev:.0e} Hz); the 3-DOF frequencies "
    "come out within "
    "{three_dof_dev:.0e} of {thesis_3dof_f:.4f}{not_digit_for_digit: but not digit for digit|, digit for "
    "digit} (the program's pi = {program_pi:g} explains "
    "{pi_error:.0e} only).",
    table(("mode", "exact / LAPACK (Hz)", "thesis numerical", "inv. sup. tol {thesis_tol:g} (solves)",
           "inv. sup. tol {tight_tol:.0e} rel. err", "LAPACK vector", "thesis vector (Table 6-1)",
           "inv. sup. {thesis_tol:g} vector"), "{modes_rows}"),
    table(("wheat column mode", "LAPACK (Hz)", "inv. sup. tol {thesis_tol:g}", "thesis", "measured (Table 6-2)"),

    "{wheat_rows}"),
    "Uniform chain of {uniform_n:d} layers, all {uniform_n:d} frequencies: largest relative error "
    "{uniform_err:.1e} in {uniform_cpu:.2f} s CPU (LAPACK alone: relative error {uniform_lapack_err:.0e} "
    "expected on the lowest mode without the stretch-form refinement; the textbook form 2 - 2 cos loses "
    "{textbook_err:.1e} on its own).",
    "## Cost of inverse superposition against LAPACK (lowest {bench_modes:d} modes, uniform chains)",
    table(("n", "LAPACK s", "LAPACK err", "inv. sup. tol {thesis_tol:g} s", "err",
           "inv. sup. tol {bench_tight_tol:.0e} s", "err", "solves", "cost ratio ({bench_tight_tol:.0e} / LAPACK)"),
          "{bench_rows}"),
]

ITEMS = dict(HEADER_ITEMS, **{
    "t42_row": "| {f:d} | {measured:.2f} | {predicted:.2f} | {notes:g} | {port_mm:.4f} | {vs_thesis:+.1%} | "
               "{floor_mm:.3f} |",
    "accuracy_row": "| {n:d} | {f:.4g} | {cut:.0f} | {zeta:g} | {boundary} | {rec_err} | {ban_err} |",
    "err": "{err:.1e}",
    "err_text": "{text}",
    "overflow_case": "{n:d} layers at {f:g} Hz",
    "vector_miss": "mode {mode:d}: {port:.3f} vs {thesis:.3f}",
    "vector_no_miss": "all of them",
    "modes_row": "| {mode:d} | {lapack:.6f} | {thesis:.4f} | {port:.5f} ({solves:d}) | {tight_err:.1e} | "
                 "{{{lapack_vector:.3f}}} | {{{thesis_vector:.3f}}} | {{{port_vector:.3f}}} |",
    "wheat_row": "| {mode:d} | {lapack:.4f} | {port:.4f} | {thesis:.3f} | {measured:.1f} |",
    "bench_row": "| {n:d} | {t_l:.2e} | {e_l:.1e} | {t_t:.2e} | {e_t:.1e} | {t_i:.2e} | {e_i:.1e} | {its:d} | "
                 "{ratio:.1f} |",
})

#: names with digits in this report's words: the march's start X_0, the formula 2 - 2 cos, 3-DOF
TEMPLATES = Templates(REPORT, ITEMS, not_numbers(r"X_0", r"\b2 - 2 cos\b", r"\b3-DOF\b"))


#: a quick analysis of the same shape (``--quick``, run_all.py --quick, the report tests)
QUICK = {"uniform_n": 200, "bench_sizes": (10, 20)}
#: the port reproduces the recomputed reference of Table 4-2 to this fraction
PORT_TOL = 0.01
#: and the wheat column's natural frequencies to this (Hz)
FREQUENCY_TOL = 1e-3


def verdict(res, N):
    """(ok, text): Table 4-2's port against the recomputed reference, Sec. 6.5's frequencies."""
    dev = max(abs(r["amplitude"] / (1e-3 * NOTES_PORT[r["f"]]) - 1) for r in res["table_4_2"]["rows"])
    ok = dev <= PORT_TOL and N["wheat_dev"] <= FREQUENCY_TOL
    return ok, (f"Table 4-2 port within {100 * dev:.1f} % of the recomputed reference (tolerance "
                f"{100 * PORT_TOL:g} %), wheat column frequencies within {N['wheat_dev']:.0e} Hz "
                f"(tolerance {FREQUENCY_TOL:g})")


def main(argv=None):
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a smaller modes benchmark")
    args = ap.parse_args(argv)
    res = analyse(**(QUICK if args.quick else {}))
    N = numbers(res)
    text = TEMPLATES.render(N)
    write_page(str(PAGE), text)
    print(text)
    ok, line = verdict(res, N)
    print(summary_line("steady_modes.md", line, ok))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
