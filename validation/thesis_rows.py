"""The thesis page's rows and numbers: one row per thesis number, ours beside it, and the verdict.

:func:`row` makes a row (thesis, ours, measured, the difference, the tolerance or "shown", the
verdict), :func:`rows` every row of the page in the thesis' order from ``thesis_analysis``'s
results, :func:`numbers` every number the page states (the fields of ``thesis_page``'s templates).
"""

import numpy as np

import compaction_analysis
import protocol_report
from report_template import Seq, each, one, provenance
from sim.api import THESIS_MAX_ITER, THESIS_TOL
from thesis_figures import FIGURE_NAMES
from thesis_values import *  # noqa: F403  (the thesis' values and the page's choices)


def _cell(values, fmt):
    """A table cell: '-' for None, one value or several joined by ' / ', formatted by ``fmt``."""
    if values is None:
        return each([{}], "cell_none")
    if isinstance(values, str):
        return each([{}], "cell_" + values)
    vals = list(values) if np.ndim(values) else [values]
    return each([{"v": Seq([float(v) for v in vals], sep=" / ")}], "cell_" + fmt)


def row(where, what, why, ours, thesis=None, measured=None, tol=None, kind="rel", fmt="f3", dfmt=None,
        vector=False):
    """One row: thesis, ours, measured, the difference from the thesis (else from the measured value),
    the tolerance (None: shown) and the verdict.

    ``kind`` "rel" (ours / ref - 1) or "abs" (ours - ref); several values (a list) are compared
    element by element and the largest difference by magnitude is the row's (``vector``: the
    largest absolute difference of the components).
    """
    ref = thesis if thesis is not None else measured
    diff = None
    if ref is not None and ours is not None and not isinstance(ours, str):
        o, r = np.atleast_1d(np.asarray(ours, float)), np.atleast_1d(np.asarray(ref, float))
        d = o / r - 1.0 if kind == "rel" else o - r
        diff = float(d[int(np.argmax(np.abs(d)))])
    if tol is None:
        verdict = "shown"
    else:
        verdict = "ok" if diff is not None and abs(diff) <= tol * (1 + 1e-12) else "out"
    dfmt = dfmt or ("pct" if kind == "rel" else fmt)
    return {"where": where, "what": what, "why": why, "verdict_key": verdict,
            "thesis": _cell(thesis, fmt), "ours": _cell(ours, fmt), "measured": _cell(measured, fmt),
            "diff": each([{"v": diff}], "d_" + dfmt) if diff is not None else each([{}], "cell_none"),
            "tol": (each([{}], "tol_shown") if tol is None else
                    each([{"v": tol}], "tol_" + ("pct" if kind == "rel" and tol >= 1e-3 else
                                                "rel_e" if kind == "rel" else "abs"))),
            "verdict": each([{}], "verdict_" + verdict)}


def rows(res):
    """The page's rows, in the thesis' order."""
    c, out = res["closed"], []
    out.append(row("Table 4-1", one("q_theta", rho_p=PARTICLE_DENSITY, rho=BULK_DENSITY), one(
        "w_theta", rounded=RATIO_PRINTED, theta_rounded=c["theta_rounded"]), c["theta"], THETA_TABLE_4_1,
        tol=TOL_THETA, kind="abs", fmt="f3"))
    out.append(row("Sec. 6.5", one("q_theta_65", ratio=RATIO_PRINTED), one(
        "w_theta_65", thesis=THETA_SEC_6_5, ratio=c["ratio_578"]), c["theta_rounded"], THETA_SEC_6_5, kind="abs",
        fmt="f3"))
    out.append(row("Eq. 4-25", one("q_ratio_60"), one("w_ratio_60", ny=NY_EQ_4_24, printed=NY_PRINTED,
                                                    with_printed=c["ratio_60_printed_ny"]),
                   c["ratio_60"], RATIO_60_PRINTED, fmt="f4"))

    twins = {f: res["protocols"][TWIN.format(f=f)] for f in FREQS}
    phys = {f: res["protocols"][protocol_report.PROTOCOL.format(f=f, kind="")] for f in FREQS}
    comp = {r["frequency"]: r for r in res["compaction"]}
    for f in FREQS:
        a = res["port"][f]
        out.append(row("Table 4-2", one("q_t42_port", f=f), one("w_t42_port", notes=T42_NOTES_PORT[f]), 1e3 * a,
                       T42_PREDICTED[f], T42_MEASURED[f], tol=TOL_TABLE_4_2))
    for f in FREQS:
        a = twins[f]["max_settlement_amplitude"]
        out.append(row("Table 4-2", one("q_t42_twin", f=f), one("w_t42_twin", scene=TWIN.format(f=f),
                                                             vs_port=a / res["port"][f] - 1),
                       1e3 * a, T42_PREDICTED[f], T42_MEASURED[f], tol=TOL_TABLE_4_2))
    for f in FREQS:
        prot = phys[f]["protocol"]
        a = phys[f]["max_settlement_amplitude"]
        out.append(row("Table 4-2", one("q_t42_phys", f=f), one(
            "w_t42_phys", last=1e3 * prot[-1]["settlement"], amp=1e3 * prot[-1]["amplitude"],
            share=prot[-1]["settlement"] / prot[-1]["amplitude"]), 1e3 * a if a else "never",
            T42_PREDICTED[f], T42_MEASURED[f]))
    for f in FREQS:
        p = comp[f]
        out.append(row("Table 4-2", one("q_t42_comp", f=f), one(
            "w_t42_comp", share=compaction_analysis.AT_MAXIMUM, max=1e3 * p["max_settlement"],
            gamma=p["gamma_at_max"], hold=p["hold"], quick=_quick(res)), 1e3 * p["amplitude_at_max"],
            T42_PREDICTED[f], T42_MEASURED[f]))

    finals = [1e3 * twins[f]["protocol"][-1]["settlement"] for f in FREQS]
    out.append(row("Sec. 4.5", one("q_max_twin"), one("w_max_twin", rho_max=c["rho_twin"]), finals,
                   MAX_SETTLEMENT_MM, MAX_SETTLEMENT_MM, tol=TOL_PROTOCOL_MAX, fmt="f2", dfmt="pct2"))
    out.append(row("Sec. 4.5", one("q_pct_twin"), one("w_pct_twin", fill=FILL_MM),
                   [100 * s / FILL_MM for s in finals], MAX_SETTLEMENT_PCT, MAX_SETTLEMENT_PCT, tol=TOL_PCT,
                   kind="abs", fmt="f2"))
    out.append(row("Sec. 4.5", one("q_max_phys"), one("w_max_phys", amp=1e3 * phys[FREQS[0]]["protocol"][-1][
        "amplitude"]), [1e3 * phys[f]["protocol"][-1]["settlement"] for f in FREQS], MAX_SETTLEMENT_MM,
        MAX_SETTLEMENT_MM, fmt="f2"))
    out.append(row("Sec. 4.5", one("q_max_comp"), one("w_max_comp", f1=res["wheat_f1"], f1_meas=WHEAT_MEASURED[0],
                                                    quick=_quick(res)),
                   [1e3 * comp[f]["max_settlement"] for f in FREQS], MAX_SETTLEMENT_MM, MAX_SETTLEMENT_MM,
                   fmt="f1"))
    out.append(row("Sec. 4.5", one("q_densest", mm=MAX_SETTLEMENT_MM), one(
        "w_densest", rho_meas=MAX_BULK_DENSITY, limit=1e3 * c["limit_measured"],
        pct=100 * c["limit_measured"] / (1e-3 * FILL_MM), rho0=BULK_DENSITY_SEC_4_5, increase=c["increase"],
        printed=DENSITY_INCREASE_PCT, rho_twin=c["rho_twin"]), c["rho_for_30mm"], MAX_BULK_DENSITY, fmt="f1"))
    out.append(row("Fig. 4-8", one("q_band", f=FIG_4_8_FREQ, a=1e3 * FIG_4_8_AMPLITUDE, band=1e3 * FIG_4_8_BAND),
                   one("w_band", total=1e3 * res["band_total"]), res["band_ratio"], FIG_4_8_RATIO, fmt="f1"))

    pr = res["pressure"]
    h = pr["hao"]
    out.append(row("Sec. 5.3", one("q_hao_janssen"), one("w_hao_janssen", heights=Seq(h["heights"]), k=h["k"],
                                                       mu=h["wall_friction"]),
                   h["average"]["janssen"], HAO_JANSSEN, tol=JANSSEN_TOL, fmt="f1"))
    out.append(row("Sec. 5.3", one("q_hao_total"), one("w_hao_total", cons=HAO_CONSOLIDATION_MM, p2=pr["p2_mean"]),
                   h["average"]["total"], HAO_MODEL, HAO_MEASURED, fmt="f1"))
    out.append(row("Sec. 5.3", one("q_hao_ratio"), one("w_hao_ratio", y=pr["ratio_height"], window=h["window"]),
                   pr["ratio"], HAO_BOTTOM_FACTOR, fmt="f2"))
    out.append(row("Fig. 5-5", one("q_full"), one("w_full", f=pr["full_frequency"], fc=pr["full_cutoff"],
                                                dh=1e3 * pr["full_dh"]),
                   pr["full_ratio"], FULL_BOTTOM_RATIO, fmt="f3"))

    t = res["three_dof"]
    for j in range(3):
        out.append(row("Sec. 6.4", one("q_3dof_num", mode=j + 1), one(
            "w_3dof_num", tol=THESIS_TOL, solves=THESIS_MAX_ITER, exact=t["exact"][j]), t["port"][j],
            THREE_DOF_NUMERICAL[j], tol=TOL_3DOF, fmt="f5", dfmt="rel_e"))
    for j in range(3):
        out.append(row("Eq. 6-25", one("q_3dof_ana", mode=j + 1), one(
            "w_3dof_ana", coef=THREE_DOF_COEFFICIENTS[j], lam=t["omega2"][j], pi=APPENDIX_C_PI,
            rounded=t["rounded"][j]), t["exact"][j], THREE_DOF_ANALYTICAL[j], fmt="f4", dfmt="pct2"))
    for j in range(3):
        out.append(row("Table 6-1", one("q_t61_num", mode=j + 1), one("w_t61_num"), t["port_vectors"][j],
                       TABLE_6_1_NUMERICAL[j], tol=TOL_VECTOR, kind="abs", fmt="f3", dfmt="f4"))
    for j in range(3):
        out.append(row("Table 6-1", one("q_t61_ana", mode=j + 1), one("w_t61_ana"), t["exact_vectors"][j],
                       TABLE_6_1_ANALYTICAL[j], tol=TOL_VECTOR, kind="abs", fmt="f3", dfmt="f4"))

    wh = res["wheat"]
    for j in range(3):
        out.append(row("Sec. 6.5", one("q_wheat", mode=j + 1), one(
            "w_wheat", lapack=wh["lapack"][j], theta=wh["theta"], layers=wh["layers"],
            meas=WHEAT_MEASURED[j], stiff=(WHEAT_MEASURED[j] / wh["lapack"][j]) ** 2), wh["port"][j],
            WHEAT_PREDICTED[j], WHEAT_MEASURED[j], tol=TOL_WHEAT, kind="abs", fmt="f3", dfmt="f4"))

    t62 = res["table_6_2"]
    for (f, base, top, printed), ours in zip(TABLE_6_2, t62["viscous"]):
        out.append(row("Table 6-2", one("q_t62", f=f, base=base, top=top), one(
            "w_t62", xi=t62["xi"], printed=printed), ours, None, top / base, fmt="f2"))

    ar = res["arch"]
    crit = ar["out"]["criteria"]
    for k, f in enumerate(TABLE_7_2_F):
        out.append(row("Table 7-2", one("q_t72_theory", f=f), one(
            "w_t72_theory", h=ar["out"]["material_height"], rad=ar["radians"][k] / crit[k]["required_acceleration"] - 1),
            crit[k]["required_acceleration"], TABLE_7_2_THEORY[k], TABLE_7_2_EXPERIMENTAL[k], tol=TOL_TABLE_7_2,
            fmt="f2"))
    for k, f in enumerate(TABLE_7_2_F):
        misprint = f in TABLE_7_2_MISPRINTED
        out.append(row("Table 7-2", one("q_t72_exp", f=f, a=TABLE_7_2_DISPLACEMENT[k]),
                       one("w_t72_misprint" if misprint else "w_t72_exp"), ar["eq_7_32"][k],
                       TABLE_7_2_EXPERIMENTAL[k], tol=None if misprint else TOL_EQ_7_32, fmt="f2"))
    f722, top, bottom, xi = SEC_7_2_2
    out.append(row("Sec. 7.2.2", one("q_xi", f=f722, top=top, bottom=bottom), one("w_xi"), ar["xi"], xi,
                   tol=TOL_XI, kind="abs", fmt="f3"))

    out.append(row("Sec. 8.3.2", one("q_unit_mass"), one("w_unit_mass", thickness=1e3 * ar["thickness"]),
                   ar["unit_mass"], FEED_UNIT_MASS, tol=TOL_UNIT_MASS, kind="abs", fmt="f3"))
    out.append(row("Eq. 8-9", one("q_kd"), one("w_kd", k_scene=ar["k_scene"]), ar["kd"], EQ_8_9_KD, fmt="e3"))
    fr = ar["frequencies"]
    out.append(row("Sec. 8.3.2", one("q_feed_f1"), one("w_feed_f1", n=ar["layers"], mm=1e3 * ar["thickness"],
                                                     height=ar["height"]),
                   fr[0], FEED_F1, tol=TOL_FEED_F1, fmt="f3"))
    out.append(row("Sec. 8.3.2", one("q_feed_last", n=FEED_COUNT), one(
        "w_feed_last", n_in=int(np.sum(fr <= FEED_HIGHEST)), lo=FEED_F1, hi=FEED_HIGHEST,
        opt=Seq([o / fr[int(np.argmin(np.abs(fr - o)))] - 1 for o in FEED_OPTIMAL])), fr[FEED_COUNT - 1],
        FEED_HIGHEST, fmt="f1"))
    opt = np.array(ar["out"]["optimal_frequencies"])
    for f_thesis, f_meas in zip(FEED_OPTIMAL, FEED_MEASURED_BEST):
        ours = float(opt[int(np.argmin(np.abs(opt - f_thesis)))]) if opt.size else None
        out.append(row("Sec. 8.3.2", one("q_optimal"), one("w_optimal", tol_mm=1e3 * ar["tolerance"],
                                                         arch_mm=1e3 * ar["arch_height"],
                                                         all=Seq(opt)), ours, f_thesis, f_meas,
                       tol=TOL_OPTIMAL, fmt="f2"))
    out.append(row("Sec. 8.3.2", one("q_n_optimal", f_max=ar["max_frequency"]), one(
        "w_n_optimal", tol_mm=1e3 * ar["tolerance"]), len(opt), len(FEED_OPTIMAL), fmt="f0", dfmt="f0",
        kind="abs"))
    peaks = ar["peaks"][ar["j34"]][:len(FEED_PEAKS_MM)]
    out.append(row("Fig. 8-5", one("q_peaks", f=fr[ar["j34"]]), one("w_peaks"), [1e3 * p for p in peaks],
                   FEED_PEAKS_MM, tol=1e3 * ar["thickness"], kind="abs", fmt="f1"))
    return out


def _quick(res):
    return one("quick_yes", hold=res["compaction"][0]["hold"]) if res["quick"] else one("quick_no")


def verdicts(the_rows):
    """(reproduced, shown, outside) counts."""
    keys = [r["verdict_key"] for r in the_rows]
    return keys.count("ok"), keys.count("shown"), keys.count("out")


def numbers(res, figure_names=FIGURE_NAMES):
    """Every number (and choice of words) the page states."""
    N = provenance(COMMAND, res["quick"])
    the_rows = rows(res)
    ok, shown, out = verdicts(the_rows)
    N["rows"] = each(the_rows, "row")
    N["n_rows"], N["n_ok"], N["n_shown"], N["n_out"] = len(the_rows), ok, shown, out
    N["quick"] = _quick(res)
    t62 = res["table_6_2"]
    N["t62_damping"], N["t62_reference"] = t62["damping"], t62["reference"]
    N["t62_xi"], N["t62_peak"] = t62["xi"], t62["peak"]
    N["t62_friction"], N["t62_friction_form"] = t62["friction_damping"], t62["friction_form"]
    N["t62_scene"] = WHEAT_COLUMN
    N["t62_rows"] = each(({"f": r[0], "base": r[1], "top": r[2], "printed": r[3], "ratio": r[2] / r[1],
                           "viscous": v, "friction": fr}
                          for r, v, fr in zip(TABLE_6_2, t62["viscous"], t62["friction"])), "t62_row")
    N["t62_model_f"] = Seq(res["wheat"]["lapack"], sep=" / ")
    N["t62_measured_f"] = Seq(WHEAT_MEASURED, sep=" / ")
    N["t62_friction_max"] = float(np.max(t62["friction"]))
    N["wall_compaction"], N["wall_rest"] = res["wall"]["compaction"], res["wall"]["rest"]
    N["processes"] = each([{"n": PROCESSES}], "pool") if not res["quick"] else each([{}], "one_process")
    N["figures"] = each(({"name": figure_names[k], "caption": each([{}], "cap_" + k)} for k in FIGURE_NAMES),
                        "figure", "\n\n")
    return N

