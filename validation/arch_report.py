"""Ch. 7-8: the arch-destruction criterion and the optimal vibrator frequencies, measured beside.

    python3 validation/arch_report.py     # writes validation/report/arch.md

``sim arch feed-hopper-bin`` (sim.arch): Eq. 7-27 with Table 7-1 at Table 7-2's five
frequencies (the mode products of the table, and those of the feed column's own modes),
the peak acceleration Eq. 7-32 gives from each measured displacement, and the optimal
frequencies of Sec. 8.3.2 (the modes whose amplitude peaks lie at the arch) beside the
frequencies the experiment found best; then both sources of the mode products against the measurement
and against the feed column's own time-domain response. Every number of the prose is a field; the thesis'
values are named constants (thesis_values.py).
"""

import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

from report_template import HEADER, HEADER_ITEMS, Templates, each, provenance, report_path, summary_line, table  # noqa: E402
from report_template import write_page  # noqa: E402
from thesis_values import (FEED, FEED_COUNT, FEED_F1, FEED_HIGHEST, FEED_MEASURED_BEST, FEED_OPTIMAL,  # noqa: E402
                           TABLE_7_2_DISPLACEMENT, TABLE_7_2_EXPERIMENTAL, TABLE_7_2_F, TABLE_7_2_MISPRINTED,
                           TABLE_7_2_THEORY, TOL_OPTIMAL, TOL_TABLE_7_2)

from sim.api import arch  # noqa: E402

COMMAND = "python3 validation/arch_report.py"
PAGE = report_path("arch.md")


def analyse():
    out = arch(FEED, time_domain=True)
    return {"out": out, "eq_7_32": [math.sqrt(2) * 1e-3 * a * math.pi ** 2 * f ** 2
                                    for a, f in zip(TABLE_7_2_DISPLACEMENT, TABLE_7_2_F)]}


def numbers(res):
    N = provenance(COMMAND)
    out = res["out"]
    rows = []
    for k, f in enumerate(TABLE_7_2_F):
        table_row, mode_row = out["criteria"][k], out["criteria_modes"][k]
        rows.append({"f": f, "disp": TABLE_7_2_DISPLACEMENT[k], "exp": TABLE_7_2_EXPERIMENTAL[k],
                     "eq732": res["eq_7_32"][k], "theory": TABLE_7_2_THEORY[k],
                     "ours": table_row["required_acceleration"],
                     "err": 100 * (table_row["required_acceleration"] / TABLE_7_2_THEORY[k] - 1),
                     "xi": table_row["damping_ratio"], "mode_f": mode_row["mode_frequency"]})
    N["t72_rows"] = each(rows, "t72_row")
    N["t72_worst"] = max(abs(r["err"]) for r in rows)
    N["t72_tol"] = 100 * TOL_TABLE_7_2
    N["misprinted"] = each(({"f": f} for f in TABLE_7_2_MISPRINTED), "hz", " and ")
    N["height"], N["arch_height"] = 1e3 * out["material_height"], 1e3 * out["arch_height"]
    freqs = out["natural_frequencies"]
    N["f1"], N["f1_thesis"], N["count"] = float(freqs[0]), FEED_F1, FEED_COUNT
    N["highest_thesis"] = FEED_HIGHEST
    N["n_below"] = int(sum(f <= FEED_HIGHEST for f in freqs))
    opt = out["optimal_frequencies"]
    N["opt_rows"] = each(({"thesis": t, "ours": min(opt, key=lambda f, t=t: abs(f - t)),
                           "err": 100 * (min(opt, key=lambda f, t=t: abs(f - t)) / t - 1), "best": b}
                          for t, b in zip(FEED_OPTIMAL, FEED_MEASURED_BEST)), "opt_row")
    N["opt_all"] = each(({"f": f} for f in opt), "hz1", ", ")
    N["opt_worst"] = max(abs(min(opt, key=lambda f, t=t: abs(f - t)) / t - 1) for t in FEED_OPTIMAL) * 100
    N["opt_tol"] = 100 * TOL_OPTIMAL
    N["tolerance"] = 1e3 * out["peak_tolerance"]
    N.update(source_numbers(res))
    return N


def source_numbers(res):
    """The two sources of U_ij U_1j (Table 7-1's products, the feed column's own modes) against the
    measured breaking acceleration and against the column's own time-domain response."""
    out = res["out"]
    rows = []
    for k, f in enumerate(TABLE_7_2_F):
        td = out["time_domain_check"][k]
        rows.append({"f": f, "measured": TABLE_7_2_EXPERIMENTAL[k], "table": out["criteria_table"][k]["required_acceleration"],
                     "modes": out["criteria_modes"][k]["required_acceleration"], "ratio": out["source_ratio"][k],
                     "f_table": td["modal_prediction_table"], "f_modes": td["modal_prediction_modes"],
                     "f_run": td["peak_acceleration_ratio"], "over": td["modal_prediction_table"] / td["peak_acceleration_ratio"],
                     "modes_over": td["modal_prediction_modes"] / td["peak_acceleration_ratio"],
                     "of_measured": out["criteria_modes"][k]["required_acceleration"] / TABLE_7_2_EXPERIMENTAL[k]})

    def span_of(key):
        return min(r[key] for r in rows), max(r[key] for r in rows)

    N = {"src_rows": each(rows, "src_row")}
    for key in ("ratio", "f_table", "f_modes", "f_run", "over", "modes_over", "of_measured"):
        N[key + "_lo"], N[key + "_hi"] = span_of(key)
    N["table_vs_measured"] = max(abs(r["table"] / r["measured"] - 1) for r in rows) * 100
    return N


REPORT = [
    "# Ch. 7-8: arch destruction and the optimal vibrator frequencies",
    HEADER,
    "`sim arch feed-hopper-bin`: ground feed above a hopper outlet, {height:.0f} mm of material above a "
    "{arch_height:.0f} mm arch (Table 7-1, Sec. 8.3). Eq. 7-27 with H(alpha) in degrees (THESIS_NOTES.md).",
    "## Table 7-2: the acceleration that breaks the arch (m/s^2)",
    table(("f (Hz)", "measured displacement (mm)", "experimental (as printed)", "Eq. 7-32 from the displacement",
           "theoretical (as printed)", "ours, Eq. 7-27", "vs theoretical", "damping ratio",
           "the feed column's nearest mode (Hz)"), "{t72_rows}"),
    "Worst difference from the theoretical column {t72_worst:.1f} % (tolerance {t72_tol:g} %). The "
    "experimental column is Eq. 7-32 applied to the measured displacement, except at {misprinted} Hz, "
    "where the printed value is not what Eq. 7-32 gives (a misprint of the table, THESIS_NOTES.md). Each "
    "test frequency lies next to a natural frequency of the feed column (last column): the criterion takes "
    "that mode's damping ratio and mode product (Table 7-1).",
    "## Optimal vibrator frequencies (Sec. 8.3.2)",
    "The feed column's fundamental is {f1:.2f} Hz (thesis {f1_thesis:g} Hz); {n_below:d} modes up to "
    "{highest_thesis:g} Hz (thesis: {count:d}). A mode is optimal when an amplitude peak lies at the arch "
    "(within {tolerance:g} mm): {opt_all} Hz.",
    table(("thesis' optimal (Hz)", "ours (Hz)", "difference", "best in the experiment (Hz)"), "{opt_rows}"),
    "Worst difference {opt_worst:.1f} % (tolerance {opt_tol:g} %).",
    "## Which mode products: Table 7-1's or the feed column's own modes",
    "Eq. 7-25 amplifies the vibrator's acceleration at the arch layer by U_ij U_1j rho h / (2 xi). `sim arch` "
    "computes the criterion from both sources of U_ij U_1j: the scene's `arch.mode_products` (Table 7-1, the "
    "criterion above) and the feed column's own mass-normalised modes (`arch.use_modes`, `--modes`). They do not "
    "agree, and `sim arch` says so. The time-domain check (`sim arch --time-domain`) runs the feed column itself "
    "at each frequency, with the mode's damping ratio, and measures the arch layer's acceleration per unit floor "
    "acceleration.",
    table(("f (Hz)", "experimental (m/s^2, as printed)", "criterion, Table 7-1 (m/s^2)", "criterion, own modes (m/s^2)",
           "own modes / Table 7-1", "arch-layer factor, Table 7-1", "arch-layer factor, own modes",
           "arch-layer factor, time domain"), "{src_rows}"),
    "Table 7-1's products reproduce the measured breaking accelerations (the experimental column as printed, within "
    "{table_vs_measured:.0f} %), but the "
    "amplification they imply at the arch layer, {f_table_lo:.0f}-{f_table_hi:.0f}, is {over_lo:.0f}-{over_hi:.0f} "
    "times what the feed column gives when it is shaken ({f_run_lo:.2f}-{f_run_hi:.2f}). The column's own modes give "
    "{f_modes_lo:.2f}-{f_modes_hi:.2f}, {modes_over_lo:.2f}-{modes_over_hi:.2f} times the time domain's (Eq. 7-25 loads "
    "the bottom layer with the whole column's inertia, the run moves the floor). With them the criterion asks "
    "{of_measured_lo:.0f}-{of_measured_hi:.0f} times the acceleration that broke the measured arches. So Table 7-1's "
    "products are not the modes of the thesis' own chain (the thesis does not say how it normalised them): they "
    "reproduce Table 7-2 for this bin and this feed, and the shipped scene keeps them (`arch.use_modes = false`). "
    "For another bin the products of its own modes are what the layered model supports, and those were never "
    "checked against a measured arch: the measured arches broke at accelerations that the inertial force of "
    "Eq. 7-25 in this chain does not explain. Either the arch breaks by a mechanism the one-dimensional chain "
    "leaves out, or the thesis' products carry a scale it does not state.",
]

ITEMS = dict(HEADER_ITEMS, **{
    "t72_row": "| {f:g} | {disp:.2f} | {exp:.2f} | {eq732:.2f} | {theory:.2f} | {ours:.2f} | {err:+.1f} % | "
               "{xi:.2f} | {mode_f:.1f} |",
    "hz": "{f:g}",
    "hz1": "{f:.1f}",
    "opt_row": "| {thesis:g} | {ours:.1f} | {err:+.1f} % | {best:g} |",
    "src_row": "| {f:g} | {measured:.2f} | {table:.2f} | {modes:.4g} | {ratio:.1f} | {f_table:.1f} | {f_modes:.3f} | "
               "{f_run:.3f} |",
})

TEMPLATES = Templates(REPORT, ITEMS)


def main():
    N = numbers(analyse())
    text = TEMPLATES.render(N)
    write_page(PAGE, text)
    print(text)
    ok = N["t72_worst"] <= 100 * TOL_TABLE_7_2 and N["opt_worst"] <= 100 * TOL_OPTIMAL
    print(summary_line("arch.md", f"Table 7-2 within {N['t72_worst']:.2g} % of the theoretical column, optimal "
                       f"frequencies within {N['opt_worst']:.2g} %", ok))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
