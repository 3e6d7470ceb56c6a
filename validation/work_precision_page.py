"""The work-precision page's numbers, templates and figure, and the targets it stores for the performance page."""

import math

import numpy as np

from report_template import (HEADER, HEADER_ITEMS, Pick, Seq, Templates, each, not_numbers, provenance,
                             pyplot, save_figure, table)
from sim.api import INTEGRATORS
from work_precision_problems import (COMMAND, DAMPING_RATIO, EXIT_BAD_INPUT, FIGURE, FREQUENCY, GOAL_RATIO,
                                     GOAL_TARGETS, IMPLICIT_RTOL_MIN, LAYERS, RECORDS_PER_PERIOD, REPEAT_BELOW, REPEATS,
                                     STIFF_FACTOR, STIFF_RK_FRACTION, TARGETS)
from work_precision_analysis import best


def _setting(r):
    """Row template and fields of a run's setting (the three kinds of knob)."""
    if r["method"] == "central-difference":
        return each([{"f": r["dt_ratio"]}], "set_cd")
    if r["method"] in INTEGRATORS:
        return each([{"spp": r["setting"]}], "set_rk")
    return each([{"rtol": r["setting"]}], "set_tol")


def _rows(rows, settle=False):
    out = []
    for r in rows:
        d = {"method": r["method"], "setting": _setting(r), "steps": r["steps"], "err": r["top_error"],
             "wall": r["wall"]}
        if settle:
            d["serr"] = r["settlement_error"]
        out.append(d)
    return out


def _target_rows(tg):
    out = []
    for t in tg:
        if t["package_method"] is None or t["scipy_method"] is None:
            out.append({"e": t["error"], "cells": each([{}], "unreached")})
            continue
        out.append({"e": t["error"], "cells": each([{
            "pm": t["package_method"], "ps": _setting(t["package_row"]), "pw": t["package_wall"],
            "sm": t["scipy_method"],
            "ss": t["scipy_setting"], "sw": t["scipy_wall"], "ratio": t["ratio"]}], "reached")})
    return out


def _b_targets(rows):
    """Per target error: the fastest run reaching it in settlement and in top displacement, or none."""
    out = []
    for e in TARGETS:
        cells = []
        for key in ("settlement_error", "top_error"):
            r = best(rows, key, e)
            cells.append(each([{"s": _setting(r), "w": r["wall"]}], "b_cell") if r else each([{}], "b_none"))
        out.append({"e": e, "s_cell": cells[0], "t_cell": cells[1]})
    return out


def _goal_ratios(res):
    return [t["ratio"] for t in res["a_targets"] if t["error"] in GOAL_TARGETS]


def speed_met(res):
    """The goal ratio (package against the best solve_ivp, in wall time) met at 1e-4 and 1e-6."""
    return all(r is not None and r >= GOAL_RATIO for r in _goal_ratios(res))


def verdict(res):
    """(ok, ratios at the goal targets): the orders as designed and, in a full run, the goal ratio met at
    1e-4 and 1e-6. A quick run (CI, a shared machine) states the ratios and whether they meet the goal
    but does not judge them: they are wall times, and another process on the machine moves them (the
    ratio at 1e-6 fell from above 30 to 20 beside a concurrent run)."""
    o = res["orders"]
    orders_ok = (o["a_cd"] is not None and abs(o["a_cd"] - 2) < 0.3 and o["a_rk4"] is not None
                 and abs(o["a_rk4"] - 4) < 0.5 and o["a_dop853"] is not None and o["a_dop853"] > 6)
    return orders_ok and (res["quick"] or speed_met(res)), _goal_ratios(res)


def numbers(res, figure=FIGURE):
    """Every number (and choice of words) the report states."""
    ok = speed_met(res)
    cd_a = [r for r in res["a_pkg"] if r["method"] == "central-difference" and r["top_error"] < 0.3]
    # the central difference's error coefficient on (a): err = C (w h)^2, fitted on its runs
    wh = np.array([2 * math.pi * FREQUENCY * r["dt"] for r in cd_a])
    coef = float(np.exp(np.mean(np.log([r["top_error"] for r in cd_a]) - 2 * np.log(wh))))
    default_spp = 100
    o = res["orders"]
    goal = [t for t in res["a_targets"] if t["error"] in GOAL_TARGETS]
    N = provenance(COMMAND, res["quick"])
    N.update({
        "layers": LAYERS, "damping_ratio": DAMPING_RATIO, "frequency": FREQUENCY, "duration": res["duration"],
        "stiff_duration": res["stiff_duration"], "full_duration": res["full_duration"],
        "stiff_factor": STIFF_FACTOR, "repeats": REPEATS if not res["quick"] else 1,
        "records": RECORDS_PER_PERIOD, "a_dt_crit": res["a_dt_crit"], "c_dt_crit": res["c_dt_crit"],
        "b_dt_crit": res["b_dt_crit"], "divisor": res["divisor"], "b_ref_dt": res["b_ref"]["dt"],
        "b_ref_steps": res["b_ref"]["steps"], "b_ref_settle_mm": 1e3 * res["b_ref"]["settlement"],
        "a_pkg": each(_rows(res["a_pkg"]), "row"), "a_sci": each(_rows(res["a_sci"]), "row"),
        "c_pkg": each(_rows(res["c_pkg"]), "row"), "c_sci": each(_rows(res["c_sci"]), "row"),
        "b_pkg": each(_rows(res["b_pkg"], True), "row_b"),
        "b_targets": each(_b_targets(res["b_pkg"]), "b_target"),
        "a_targets": each(_target_rows(res["a_targets"]), "target"),
        "c_targets": each(_target_rows(res["c_targets"]), "target"),
        "order_cd": o["a_cd"], "order_rk4": o["a_rk4"], "order_dop853": o["a_dop853"],
        "order_b_top": o["b_top"], "order_b_settle": o["b_settle"],
        "cd_coef": coef, "default_spp": default_spp, "default_err": coef * (2 * math.pi / default_spp) ** 2,
        "goal_ratio": GOAL_RATIO, "goal_errors": each([{"e": t["error"]} for t in goal], "goal_e", " and "),
        "goal": Pick(ok),
        "goal_ratios": each([{"r": t["ratio"] or 0.0} for t in goal], "goal_r", " and "),
        "figure": figure, "rk4_order": INTEGRATORS["rk4"].order, "dop853_order": INTEGRATORS["dop853"].order,
        "exit_bad_input": EXIT_BAD_INPUT, "repeat_below": REPEAT_BELOW, "implicit_min": IMPLICIT_RTOL_MIN,
        "rtols": Seq(sorted({r["setting"] for r in res["a_sci"]}, reverse=True), sep=", "),
        "stiff_rk_fraction": STIFF_RK_FRACTION,
    })
    return N


REPORT = [
    "# Work-precision: the package's integrators against scipy's `solve_ivp`",
    HEADER,
    "Error against wall time on three problems. Package: the central difference (the default, any scene) at "
    "fractions of its stability limit dt_crit, and the compiled Runge-Kutta schemes of `run.integrator` for "
    "smooth scenes (`rk4`, classical, order {rk4_order:d}; `dop853`, the order-{dop853_order:d} solution of "
    "Dormand and Prince's pair at a fixed step) at steps per drive period. scipy: `solve_ivp` over rtol "
    "{rtols:.0e} (Radau and BDF down to {implicit_min:.0e}; atol the same fraction of the drive's displacement "
    "and velocity), with a vectorised "
    "right-hand side (one sparse product) and the constant sparse Jacobian (Radau, BDF) or its band (LSODA). "
    "Error: largest deviation of the top displacement from the reference over the run, relative to its "
    "largest value. Wall time: the package's stepping time against the `solve_ivp` call, best of "
    "{repeats:d} (a run over {repeat_below:g} s once) after a compiling run; neither includes building the "
    "model.",
    "## (a) Linear damped chain",
    "{layers:d} layers of wheat, viscous damping ratio {damping_ratio:g} (absolute dashpots), floor drive "
    "{frequency:g} Hz, {duration:g} s simulated, started on the exact steady state (dense complex solve of the "
    "frequency response) so that the reference is exact throughout; dt_crit = {a_dt_crit:.4g} s; records "
    "{records:d} per period. Settlement is identically zero in a linear chain, so the top displacement "
    "is the measure.",
    table(("method", "setting", "steps (scipy: evaluations)", "top error", "wall (s)"), "{a_pkg}\n{a_sci}"),
    "Fastest way to each error, measured in this run:",
    table(("error", "package", "wall (s)", "best scipy", "wall (s)", "scipy / package"), "{a_targets}"),
    "Observed orders (slope of log error against log dt): central difference {order_cd:.2f}, rk4 "
    "{order_rk4:.2f}, dop853 {order_dop853:.2f}. The central difference's error here is about "
    "{cd_coef:.2f} (w h)^2, {default_err:.1e} at the default `run.steps_per_period = {default_spp:d}`: "
    "enough where the model's own uncertainty is a few per cent, which is its use, but a second-order scheme "
    "cannot reach high accuracy cheaply. At {goal_errors} the package is {goal_ratios} times faster than "
    "the best scipy method{goal:, at least the| , short of the} {goal_ratio:g} times asked for.",
    "![work-precision](figures/{figure})",
    "## (c) Stiff floor",
    "Problem (a) with the spring to the floor {stiff_factor:.0e} times stiffer, {stiff_duration:g} s simulated; "
    "dt_crit = {c_dt_crit:.3g} s. Every explicit scheme is held to the floor spring's stability limit "
    "whatever the accuracy asked (the Runge-Kutta schemes at {stiff_rk_fraction:g} of theirs; scipy's explicit "
    "methods at one tolerance only, for the same reason, and so LSODA and BDF, which take far more evaluations "
    "than Radau here): this is where the implicit methods with their banded Jacobian can pay.",
    table(("method", "setting", "steps (scipy: evaluations)", "top error", "wall (s)"), "{c_pkg}\n{c_sci}"),
    table(("error", "package", "wall (s)", "best scipy", "wall (s)", "scipy / package"), "{c_targets}"),
    "## (b) Full model: unilateral contact, friction, wedge-in",
    "The `wheat-model-bin-thesis` scene for {full_duration:g} s; reference: the same run at dt = {b_ref_dt:.3g} s "
    "(dt_crit / {divisor:d}, {b_ref_steps:d} steps; settlement {b_ref_settle_mm:.4f} mm); dt_crit = "
    "{b_dt_crit:.4g} s.",
    table(("method", "setting", "steps", "top error", "settlement error", "wall (s)"), "{b_pkg}"),
    "Fastest way to each error on this problem (the central difference; the Runge-Kutta schemes refuse it):",
    table(("error", "settlement", "wall (s)", "top displacement", "wall (s)"), "{b_targets}"),
    "Observed orders: top displacement {order_b_top:.2f}, settlement {order_b_settle:.2f}. Non-smooth physics "
    "limits the order: a layer landing (unilateral contact), the friction coefficient and the closures updated "
    "step-wise from the amplitude estimate, and the friction cap all have kinks that a step straddles, so the "
    "error is first or second order whatever the scheme. The package therefore refuses `rk4` and `dop853` on "
    "such scenes (exit {exit_bad_input:d}, naming the component) and steps them with the central difference, "
    "which resolves each landing with `run.contact_steps` steps. scipy is not run on this problem: its friction and "
    "closure updates are discrete, not an ODE that `solve_ivp` could take without changing the model.",
]
ITEMS = dict(HEADER_ITEMS, **{
    "row": "| {method} | {setting} | {steps:d} | {err:.2e} | {wall:.4f} |",
    "row_b": "| {method} | {setting} | {steps:d} | {err:.2e} | {serr:.2e} | {wall:.4f} |",
    "set_cd": "dt = {f:.3g} dt_crit",
    "set_rk": "{spp:d} steps per period",
    "set_tol": "rtol {rtol:.0e}",
    "target": "| {e:.0e} | {cells}",
    "reached": "{pm}, {ps} | {pw:.4f} | {sm}, rtol {ss:.0e} | {sw:.4f} | {ratio:.0f} |",
    "unreached": "not reached by one of the two in this run | | | | |",
    "goal_e": "{e:.0e}",
    "b_target": "| {e:.0e} | {s_cell} | {t_cell} |",
    "b_cell": "{s} | {w:.4f}",
    "b_none": "not reached down to the smallest step run |",
    "goal_r": "{r:.0f}",
})
#: digits that are names: the schemes (rk4, dop853, RK45) and the page's figure
TEMPLATES = Templates(REPORT, ITEMS, not_numbers(r"\b(?:rk4|dop853|DOP853|RK45)\b", r"figures/\w+\.png"))


def figures(res, path):
    """Error against wall time of every run of problems (a) and (c)."""
    plt = pyplot()

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, key, title in ((axes[0], "a", "(a) linear damped chain"), (axes[1], "c", "(c) stiff floor")):
        rows = res[f"{key}_pkg"] + res[f"{key}_sci"]
        for method in dict.fromkeys(r["method"] for r in rows):
            r = sorted((x for x in rows if x["method"] == method), key=lambda x: x["wall"])
            pkg = method in INTEGRATORS
            ax.loglog([x["wall"] for x in r], [max(x["top_error"], 1e-16) for x in r], "o-" if pkg else "s--",
                      label=method + ("" if pkg else " (scipy)"))
        for e in TARGETS:
            ax.axhline(e, color="0.8", lw=0.8)
        ax.set_xlabel("wall time (s)")
        ax.set_ylabel("relative error of the top displacement")
        ax.set_title(title)
        ax.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, path, 90)


def json_targets(res):
    return {"targets": [{k: t[k] for k in ("error", "package_method", "package_wall", "scipy_method",
                                           "scipy_wall", "ratio")} for t in res["a_targets"]],
            "commit": provenance(COMMAND)["commit"], "quick": res["quick"]}

