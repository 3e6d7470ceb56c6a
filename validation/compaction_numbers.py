"""The compaction page's numbers: every number the page states, from ``compaction_analysis``'s results.

:func:`numbers` returns them, in the page's units, as the fields of ``compaction_page``'s
templates; the helpers each compute one section's (the cross-validation, the seeds, the twin's
sensitivity, the depth profile, where the law fails, the evidence). Some sections run the twins
they need (the stiff beds without the strain factor, the slowest drive, the braced bed).
"""

import math

import numpy as np

from compaction_analysis import (AT_MAXIMUM, COLLAPSE_SHARE, CREEP_WINDOW, EVIDENCE_CYCLES, EVIDENCE_FREQS,
                                 GAMMA_SPLIT, MEASURED_AMPLITUDE, MEASURED_MAX, MEASURED_WHEAT_F1, SENS_DELTA, SENS_TOL,
                                 by_case, case_name, dem_controls, dem_runs, packing_of,
                                 final_without_strain, law_evidence, model_run, per_cycle_max, seed_groups,
                                 structure_angles, twin_moduli, twin_sensitivity, wheat_f1)
from report_template import Pick, Seq, each, header, one, optional, span

#: the cross-validation's acceptance (reported, met or not): final settlement mean and worst, the
#: settlement curve's RMS over the DEM's final, the long holds at 25 / 50 / 100 % of their duration,
#: the depth profile per band (strain)
CV_MEAN_TOL, CV_WORST_TOL, CURVE_TOL, HOLD_TOL, PROFILE_TOL = 0.10, 0.20, 0.20, 0.20, 0.02
FIT_KEYS = ("x0", "shape", "x1", "strain_ref", "strain_exponent", "flight_ref")
#: how many long holds the acceptance asks for
HOLDS_ASKED = 4
#: where the long holds are compared, as percentages of their duration
HOLD_POINTS = Seq([25, 50, 100], sep=" / ")
#: the kinds of groups the cross-validation leaves out, in the table's order
CV_KINDS = ("material", "frequency", "bin", "hold")


def _refs():
    """The reference friction angle (deg) and restitution of the densest-state terms."""
    from sim.api import DENSEST, FRICTION_REF

    return {"ref_angle": round(math.degrees(math.atan(FRICTION_REF)), 6), "ref_en": DENSEST["restitution_ref"]}


def _cv_cell(row, kind):
    e = row["cv"].get(kind)
    return "-" if e is None else f"{e['final_error']:+.1%}"


def cv_numbers(rows, cv):
    """The cross-validation's figures (module constants for the acceptance)."""
    import compaction_fit

    preds = [e for r in rows for e in r["cv"].values()]
    worst = max(((r, k, e) for r in rows for k, e in r["cv"].items()), key=lambda t: abs(t[2]["final_error"]))
    errs = [abs(e["final_error"]) for e in preds]
    rms = [e["curve_rms"] for e in preds]
    holds = [r for r in rows if "hold" in r["cv"]]
    hold_rows = [{"name": r["name"], "frequency": r["frequency"], "gamma": r["gamma"], "duration": r["duration"],
                  "cycles": int(round(r["duration"] * r["frequency"])), "e25": r["cv"]["hold"]["at"][0.25],
                  "e50": r["cv"]["hold"]["at"][0.5], "e100": r["cv"]["hold"]["at"][1.0],
                  "rms": r["cv"]["hold"]["curve_rms"], "points": HOLD_POINTS} for r in holds]
    hold_worst = max((abs(h[k]) for h in hold_rows for k in ("e25", "e50", "e100")), default=float("nan"))
    hold_summary = ""
    if hold_rows:
        hold_text = each(hold_rows, "hold")
        hold_summary = each([{"hold_worst": hold_worst, "hold_tol": HOLD_TOL, "n": len(hold_rows),
                              "holds_asked": HOLDS_ASKED,
                              "hold_ok": Pick(hold_worst <= HOLD_TOL and len(hold_rows) >= HOLDS_ASKED),
                              "points": HOLD_POINTS}], "hold_summary")
    else:
        hold_text = each([{}], "no_hold")
    seeds = seed_table(rows)
    spreads = {t["case"]: t["spread"] for t in seeds}
    folds = [dict(f, n=len(f["cases"]), fr=f["densest"][0], fs=f["densest"][1], rs=f["densest"][2], **f["node"],
                  **_fold_scatter(f, spreads))
             for f in sorted(cv["folds"], key=lambda f: (CV_KINDS.index(f["kind"]), f["group"]))]
    case_errs = [abs(e) for _, e in held_out_case_errors(cv)]
    node, dens = cv["node"], cv["densest"]
    return {
        "n_pred": len(preds), "band_z": compaction_fit.BAND_Z, "band_lo": min(e["band"] for e in preds),
        "band_hi": max(e["band"] for e in preds), "inside": sum(e["inside"] for e in preds),
        "cv_mean": float(np.mean(errs)), "cv_worst": float(np.max(errs)),
        "cv_worst_name": worst[0]["name"], "cv_worst_kind": worst[1], "curve_worst": float(np.max(rms)),
        "curve_mean": float(np.mean(rms)), "n_case_pred": len(case_errs), "case_cv_mean": float(np.mean(case_errs)),
        "case_cv_worst": float(np.max(case_errs)), "n_seed_cases": len(seeds),
        "seed_scatter": optional(float(np.mean([t["spread"] for t in seeds])) if seeds else None, "scatter_cell"),
        "seed_table": each(seeds, "seed_row") if seeds else one("no_seeds"), "accept_cv_mean": CV_MEAN_TOL,
        "accept_cv_worst": CV_WORST_TOL,
        "accept_curve": CURVE_TOL, "cv_ok": Pick(np.mean(errs) <= CV_MEAN_TOL and np.max(errs) <= CV_WORST_TOL),
        "curve_ok": Pick(np.max(rms) <= CURVE_TOL), "fold_table": each(folds, "fold"), "hold_text": hold_text,
        "hold_summary": hold_summary,
        "missing_text": each([{"names": Seq(cv["missing"])}], "missing") if cv["missing"] else "",
        "refit_text": each([dict(node, cases=cv["n_cases"], fr=dens["fraction"], fs=dens["friction_slope"],
                                 n_nodes=len(compaction_fit.nodes()), n_best=cv["n_common_nodes"],
                                 prune=compaction_fit.PRUNE, strain_off=Pick(node["strain_ref"] == 0),
                                 flight_off=Pick(node["flight_ref"] == 0),
                                 n_flight=sum(n["flight_ref"] > 0 for n in compaction_fit.nodes()),
                                 n_strain=sum(n["strain_ref"] > 0 for n in compaction_fit.nodes()),
                                 rs=dens["restitution_slope"], cost=cv["cost"], wall=cv["wall"], **_refs(),
                                 ship_note=Pick(shipped_matches(cv)))], "refit"),
        "n_materials": len({r["groups"]["material"] for r in rows}),
        "n_freqs": len({r["groups"]["frequency"] for r in rows}), "n_bins": len({r["groups"]["bin"] for r in rows}),
        "n_holds": sum("hold" in r["groups"] for r in rows),
    }


def seed_table(rows):
    """A row per case with more than one packing stored: the DEM's scatter of the final settlement beside
    the shipped law (one value for the case)."""
    out = []
    for seeds in seed_groups(rows):
        vals = np.array([r["dem_settlement"] for r in seeds])
        first = seeds[0]
        out.append({"n": len(seeds), "case": case_name(first["name"]), "frequency": first["frequency"],
                    "gamma": first["gamma"], "mean_mm": 1e3 * float(vals.mean()), "sd_mm": 1e3 * float(vals.std()),
                    "spread": float(vals.std() / vals.mean()),
                    "err_mean": float(np.mean([r["layered_settlement"] for r in seeds]) / vals.mean() - 1.0),
                    "err_lo": min(r["rel_error"] for r in seeds), "err_hi": max(r["rel_error"] for r in seeds)})
    return out


def packing_means(errs):
    """Held-out predictions per case (its packings together): (case, packings, DEM mean, prediction's mean).

    The law gives one settlement per case; a single packing's error also holds the DEM's own scatter."""
    return [(c, len(g), float(np.mean([e["dem"] for e in g])), float(np.mean([e["model"] for e in g])))
            for c, g in by_case(errs).items()]


def held_out_case_errors(cv):
    """(case, relative error) of every held-out prediction of a case: the fold's mean prediction over the
    case's packings against the DEM's mean over them (:func:`packing_means`)."""
    return [(c, m / d - 1.0) for f in cv["folds"] for c, _, d, m in packing_means(f["cases"])]


def _fold_scatter(fold, spreads):
    """The fold's figures against its cases' packings' means, and the DEM's scatter over its cases with several."""
    means = packing_means(fold["cases"])
    err = [abs(e) for _, e in held_out_case_errors({"folds": [fold]})]
    sc = [spreads[c] for c, n, _, _ in means if n > 1]
    return {"case_mean": float(np.mean(err)), "case_worst": float(np.max(err)), "n_case": len(means),
            "scatter": optional(float(np.mean(sc)) if sc else None, "scatter_cell"), "n_multi": len(sc)}


def sens_numbers(runs):
    sens = twin_sensitivity(runs)
    worst = max(sens, key=sens.get)
    moved = sorted((n for n, v in sens.items() if v > SENS_TOL), key=sens.get, reverse=True)
    return each([{"delta": SENS_DELTA, "sens_mean": float(np.mean(list(sens.values()))), "sens_worst": sens[worst],
                  "sens_name": worst, "sens_gamma": runs[worst]["gamma"], "sens_tol": SENS_TOL,
                  "n_near": len(moved), "moved": Seq(moved)}], "sens")


def profile_numbers(rows):
    """The depth profile against the DEM over every band of every run, and the DEM's own band scatter."""
    with_bands = [r for r in rows if r["profile"]]
    dev = np.array([abs(p[2] - p[1]) for r in with_bands for p in r["profile"]])
    # the profile's shape: each run's bands about their own mean, layered against DEM
    shape = np.array([abs((p[2] - np.mean([q[2] for q in r["profile"]])) - (p[1] - np.mean([q[1] for q in r["profile"]])))
                      for r in with_bands for p in r["profile"]])
    sds, cases = [], []
    for group in seed_groups(with_bands):
        cases.append(f"{group[0]['name']} and {len(group) - 1} more")
        nb = min(len(r["profile"]) for r in group)
        strains = np.array([[p[1] for p in r["profile"][:nb]] for r in group])
        sds += list(np.std(strains, axis=0, ddof=1))
    bias = np.mean([np.mean([p[1] for p in r["profile"]]) - r["dem_settlement"] / r["fill"] for r in with_bands])
    sd = float(np.mean(sds)) if sds else float("nan")
    # an exact law against a DEM band that scatters as its seeds do: the share within the tolerance
    noise = float(np.mean([math.erf(PROFILE_TOL / (s * math.sqrt(2.0))) for s in sds])) if sds else float("nan")
    return {"noise_within": noise, "noise_bands": noise * dev.size, "n_bands": int(dev.size),
            "n_runs": len(with_bands), "dev_mean": float(np.mean(dev)),
            "dev_worst": float(np.max(dev)), "within": int(np.sum(dev <= PROFILE_TOL)), "tol": PROFILE_TOL,
            "profile_ok": Pick(bool(np.all(dev <= PROFILE_TOL))), "seed_cases": Seq(cases or ["none stored"]),
            "seed_sd": sd, "seed_sd_worst": float(np.max(sds)) if sds else float("nan"),
            "tol_in_sd": PROFILE_TOL / sd if sd > 0 else float("nan"), "bias": float(bias),
            "shape_mean": float(np.mean(shape)), "shape_worst": float(np.max(shape)),
            "shape_within": int(np.sum(shape <= PROFILE_TOL))}


def shipped_matches(cv, rtol=1e-3):
    """Whether sim.model.compaction ships the fit of ``cv`` (node and densest state)."""
    from sim.api import CALIBRATION, DENSEST

    same = all(CALIBRATION[k] == v if isinstance(v, str) else abs(CALIBRATION[k] - v) <= rtol * abs(v)
               for k, v in cv["node"].items())
    return same and all(abs(DENSEST[k] - v) <= rtol * max(abs(v), 1e-2) for k, v in cv["densest"].items())


def _base_twin(row, rows):
    """The base material's run at the same bin, frequency, Gamma, duration and seed as ``row``, or None."""
    same = ("frequency", "gamma", "duration", "seed")
    for r in rows:
        if (r["groups"]["material"] == "base" and r["groups"]["bin"] == row["groups"]["bin"]
                and all(math.isclose(r[k], row[k], rel_tol=1e-4) for k in same)):
            return r
    return None


#: a rigid bed on a floor shaken at Gamma >= 1 leaves it once a cycle
LIFTOFF_GAMMA = 1.0


def _stiffness_verdict(by):
    """Whether the DEM's settlement falls with the stiffness at one drive ({young: [settlements]}), rises
    beyond the packings' scatter (the means of two stiffnesses out of order by more than twice their
    combined standard error) or is out of order within it."""
    ys = sorted(by)
    means = [float(np.mean(by[y])) for y in ys]
    if all(b <= a for a, b in zip(means, means[1:])):
        return one("mono_falling")
    sem = [float(np.std(by[y], ddof=1) / math.sqrt(len(by[y]))) if len(by[y]) > 1 else math.inf for y in ys]
    beyond = any(means[j] - means[i] > 2.0 * math.hypot(sem[i], sem[j])
                 for i in range(len(ys)) for j in range(i + 1, len(ys)))
    if beyond:
        return one("mono_rising", liftoff=LIFTOFF_GAMMA)
    stiff = [y for y in ys[1:] if len(by[y]) > 1]
    return one("mono_scatter", liftoff=LIFTOFF_GAMMA,
               spread_hi=max(max(by[y]) / min(by[y]) for y in stiff),
               cv_hi=max(float(np.std(by[y], ddof=1) / np.mean(by[y])) for y in stiff),
               ratio_lo=min(means[1:]) / means[0], ratio_hi=max(means[1:]) / means[0])


def fails_numbers(rows, runs, calibration):
    """The stiffer materials' runs against the base bed at the same drive, without and with the strain factor."""
    import compaction_fit
    from sim.api import CALIBRATION

    stiff = sorted((r for r in rows if r["groups"]["material"].startswith("E ")),
                   key=lambda r: (r["young"], r["frequency"], r["gamma"], r["seed"], r["name"]))
    if not stiff:
        return each([{}], "no_fails")
    base_young = min(r["young"] for r in rows)
    table = []
    for r in stiff:
        base = _base_twin(r, rows)
        cv = r["cv"].get("material", {}).get("final_error")
        table.append({"name": r["name"], "young": r["young"], "frequency": r["frequency"], "gamma": r["gamma"],
                      "seed": r["seed"], "dem": 1e3 * r["dem_settlement"],
                      "dem_base": f"{1e3 * base['dem_settlement']:.2f}" if base else "-",
                      "lay_off": 1e3 * final_without_strain(runs[r["name"]]), "lay": 1e3 * r["layered_settlement"],
                      "err": r["rel_error"], "err_cv": "-" if cv is None else f"{cv:+.0%}"})
    # the drive with the most stiffnesses (the base bed's r20 runs among them)
    drives = {}
    for r in rows:
        if r["groups"]["bin"] == "r20" and r["duration"] < 10.0 and r["groups"]["material"] in ("base",) + tuple(
                {x["groups"]["material"] for x in stiff}):
            drives.setdefault((r["frequency"], r["gamma"]), {}).setdefault(r["young"], []).append(r["dem_settlement"])
    (f, g), by = max(drives.items(), key=lambda kv: (len(kv[1]), -kv[0][0]))
    ys = sorted(by)
    mono = each([{"f": f, "gamma": g, "by_young": Seq(
        f"{1e3 * np.mean(by[y]):.2f} +- {1e3 * np.std(by[y], ddof=1) if len(by[y]) > 1 else 0.0:.2f} mm at {y:g} Pa "
        f"({len(by[y])} packings)" for y in ys), "verdict": _stiffness_verdict(by)}], "mono") if len(ys) >= 3 else ""
    return each([{"young_base": base_young, "liftoff": LIFTOFF_GAMMA, "stiff_rows": each(table, "stiff_row"), "mono_text": mono,
                  "robust": compaction_fit.ROBUST_SCALE,
                  "term_text": each([{}], "fails_noterm") if CALIBRATION["strain_ref"] <= 0 else each(
                      [{"eps_ref": CALIBRATION["strain_ref"], "n_exp": CALIBRATION["strain_exponent"],
                        "s_f": CALIBRATION["flight_ref"], "flight_off": Pick(CALIBRATION["flight_ref"] <= 0),
                        "exp_costs": Seq(f"{c:.3g}" for c in calibration["exponent_costs"].values()),
                        "exps": Seq(f"{n:g}" for n in calibration["exponent_costs"]),
                        "n_hca": compaction_fit.NODE_DEFAULTS["strain_exponent"]}], "fails_term")}], "fails")


#: the slowest drive's run, the run at the next Gamma it is compared with, and the cycles of the collapse
COLLAPSE_CASE, COLLAPSE_BASE, COLLAPSE_CYCLES = "r20_30hz_gamma0.3", "r20_30hz_gamma0.5", 10


def collapse_numbers(rows, runs, controls):
    """The slowest drive's early collapse against the next Gamma's creep (empty when either run is missing)."""
    by = {r["name"]: r for r in rows}
    if COLLAPSE_CASE not in by or COLLAPSE_BASE not in by:
        return ""
    a, b = by[COLLAPSE_CASE], by[COLLAPSE_BASE]

    def early(run):
        cyc, s = per_cycle_max(run)
        return float(np.interp(COLLAPSE_CYCLES, cyc, s))

    others = [r for r in rows if r["name"].startswith(COLLAPSE_CASE + "_seed")]
    seeds = each([{"seed": r["seed"], "early": 1e3 * early(runs[r["name"]]), "final": 1e3 * r["dem_settlement"],
                   "err": r["rel_error"], "again": Pick(early(runs[r["name"]]) >= 0.8 * r["dem_settlement"])}
                  for r in others], "collapse_seed", sep="")
    _, out = model_run(runs[a["name"]])
    lay_early = float(np.interp(COLLAPSE_CYCLES / a["frequency"], out["time"], out["settlement"]))
    # the same packings held still (the controls), where stored
    packs = {packing_of(r["name"], runs[r["name"]]["seed"]) for r in [a] + others}
    held = sorted((c["packing"][1], c["final"]) for c in controls if c["kind"] == "still" and c["packing"] in packs)
    if held:
        still = one("collapse_still", still=Seq([1e3 * v for _, v in held]), seeds=Seq([sd for sd, _ in held]))
    else:
        still = one("collapse_nostill", gamma=a["gamma"])
    return each([{"name": a["name"], "gamma": a["gamma"], "err": a["rel_error"],
                  "err_cv": max((e["final_error"] for e in a["cv"].values()), key=abs, default=float("nan")),
                  "dem_early": 1e3 * early(runs[a["name"]]), "cycles": COLLAPSE_CYCLES, "dem": 1e3 * a["dem_settlement"],
                  "duration": a["duration"], "gamma_b": b["gamma"], "dem_b_early": 1e3 * early(runs[b["name"]]),
                  "dem_b": 1e3 * b["dem_settlement"], "lay_early": 1e3 * lay_early,
                  "lay": 1e3 * a["layered_settlement"], "other_seeds": seeds, "still": still}], "collapse")


#: the stiff bed whose packings' scatter the relaxed runs test, and its drive
STIFF_BIN, STIFF_GAMMA = "r20y5e7", 1.0
#: the relaxation "narrows" the packings' scatter when the relaxed runs' is below this share of the stored
NARROWER = 0.75


def _mean_sd(values):
    v = np.asarray(values, dtype=float)
    return float(v.mean()), float(v.std(ddof=1)) if v.size > 1 else float("nan")


def controls_numbers(rows, runs, controls):
    """The DEM's own protocol against its controls (``compaction_analysis.dem_controls``): the still beds'
    own collapse beside the same packings' stored runs, the relaxed runs beside the stored ones and the
    shipped law, the stiff bed's packings with and without the relaxation. Empty without controls."""
    import tomllib

    if not controls:
        return ""
    by_row = {r["name"]: r for r in rows}
    still = [c for c in controls if c["kind"] == "still"]
    relaxed = [c for c in controls if c["kind"] == "relaxed"]
    any_run = next(iter(runs.values()))
    damping = tomllib.loads(any_run["toml"]).get("dem", {}).get("damping", 0.2)

    def material_of(c):
        same = [runs[n] for n in c["same_packing"]]
        return same[0]["groups"]["material"] if same else "-"

    def packing_runs(c, limit=4):
        items = [(g, v) for n, (g, v) in c["same_packing"].items() if runs[n]["frequency"] == 30.0
                 and abs(runs[n]["duration"] - 3.0) < 0.05][:limit]
        return Seq([f"{g:g}: {1e3 * v:.2f}" for g, v in items], sep="; ", empty="-")

    collapsed = [c for c in still if c["final"] / c["fill"] > COLLAPSE_SHARE]
    still_rows = [{"bin": c["packing"][0], "seed": c["packing"][1], "material": material_of(c), "count": c["count"],
                   "fill_mm": 1e3 * c["fill"], "still_mm": 1e3 * c["final"], "share": c["final"] / c["fill"],
                   "t_half": optional(c["t_half"] if c in collapsed else None, "t_half"),
                   "stored": packing_runs(c)} for c in still]
    # the still bed beside the same packing's slowest drive at 30 Hz
    low = []
    for c in collapsed:
        at30 = [(g, v, n) for n, (g, v) in c["same_packing"].items() if runs[n]["frequency"] == 30.0]
        if at30:
            g, v, n = min(at30)
            low.append({"bin": c["packing"][0], "seed": c["packing"][1], "still": 1e3 * c["final"], "name": n,
                        "gamma": g, "stored": 1e3 * v, "ratio": c["final"] / v})
    relaxed_rows = []
    for c in sorted(relaxed, key=lambda c: (c["packing"], c["gamma"])):
        st = runs.get(c["stored"]) if c["stored"] else None
        lay = by_row[c["stored"]]["layered_settlement"] if c["stored"] in by_row else None
        relaxed_rows.append({"name": c["name"], "bin": c["packing"][0], "seed": c["packing"][1], "gamma": c["gamma"],
                             "relax": c["relax"], "drop": 1e3 * c["relax_drop"], "final": 1e3 * c["final"],
                             "stored": optional(1e3 * st["final"] if st else None, "mm2"),
                             "diff": optional(c["final"] / st["final"] - 1.0 if st and st["final"] > 0 else None,
                                              "pct"),
                             "lay": optional(1e3 * lay if lay is not None else None, "mm2"),
                             "lay_err": optional(lay / c["final"] - 1.0 if lay is not None and c["final"] > 0
                                                 else None, "pct")})
    # additivity: the relaxation's drop plus the relaxed run's settlement against the stored run
    added = [(c["relax_drop"] + c["final"]) / runs[c["stored"]]["final"] - 1.0 for c in relaxed
             if c["stored"] and c["packing"] in {d["packing"] for d in collapsed}]
    additive = one("controls_additive", n=len(added), span=span(added)) if added else ""
    # the stored runs of the packings that collapse held still: their settlement less that collapse (the
    # drive's part, if the two add as the relaxed runs say) against the shipped law
    own = {c["packing"]: c["final"] for c in collapsed}
    packing = {r["name"]: packing_of(r["name"], runs[r["name"]]["seed"]) for r in rows}
    drive = [(r, own[packing[r["name"]]]) for r in rows if packing[r["name"]] in own]
    drive_text = ""
    if drive:
        drive_text = one("controls_drive", n=len(drive), n_packings=len(own),
                         share=span([c / r["dem_settlement"] for r, c in drive]),
                         err_stored=float(np.mean([abs(r["layered_settlement"] / r["dem_settlement"] - 1.0)
                                                   for r, _ in drive])),
                         err_drive=float(np.mean([abs(r["layered_settlement"] / (r["dem_settlement"] - c) - 1.0)
                                                  for r, c in drive if r["dem_settlement"] > c])),
                         n_pos=sum(r["dem_settlement"] > c for r, c in drive),
                         over=sum(r["layered_settlement"] > r["dem_settlement"] - c for r, c in drive))
    stiff = [c for c in relaxed if c["packing"][0] == STIFF_BIN and abs(c["gamma"] - STIFF_GAMMA) < 1e-9
             and c["stored"]]
    stiff_text = ""
    if len(stiff) > 1:
        stored = [runs[c["stored"]]["final"] for c in stiff]
        rel = [c["final"] for c in stiff]
        sm, ss = _mean_sd(stored)
        rm, rs = _mean_sd(rel)
        still_stiff = [c for c in still if c["packing"][0] == STIFF_BIN]
        stiff_text = one("controls_stiff", bin=STIFF_BIN, gamma=STIFF_GAMMA, n=len(stiff),
                         stored_mean=1e3 * sm, stored_sd=1e3 * ss, stored_cv=ss / sm, rel_mean=1e3 * rm,
                         rel_sd=1e3 * rs, rel_cv=rs / rm, drops=span([1e3 * c["relax_drop"] for c in stiff]),
                         relax=stiff[0]["relax"], n_still=len(still_stiff),
                         still=span([1e3 * c["final"] for c in still_stiff]) if still_stiff else span([0.0]),
                         less=Pick(rs / rm < NARROWER * ss / sm))
    creep = [1e3 * c["creep"] for c in still if c["creep"] is not None]

    def creep_of(group):
        v = [1e3 * c["creep"] for c in group if c["creep"] is not None]
        return span(v or [float("nan")])
    return one("controls", damping=damping, n_still=len(still), n_collapsed=len(collapsed),
               creep_med=float(np.median(creep)) if creep else float("nan"),
               creep_span=span(creep or [float("nan")]), window=CREEP_WINDOW, creep_collapsed=creep_of(collapsed),
               creep_quiet=creep_of([c for c in still if c not in collapsed]),
               share=COLLAPSE_SHARE,
               still_span=span([1e3 * c["final"] for c in collapsed] or [0.0]),
               pct_span=span([c["final"] / c["fill"] for c in collapsed] or [0.0]),
               t_span=span([c["t_half"] for c in collapsed if c["t_half"] is not None] or [0.0]),
               quiet=Seq([f"{c['packing'][0]} seed {c['packing'][1]}" for c in still if c not in collapsed]),
               still_table=each(still_rows, "controls_still"), low=each(low, "controls_low", sep=" "),
               relaxed_table=each(relaxed_rows, "controls_relaxed"), stiff_text=stiff_text, additive=additive,
               drive_text=drive_text)


def _cv_figures(res):
    """(predictions, mean |final error|, worst, mean curve RMS) of a cross-validation's held-out predictions."""
    preds = [e for f in res["folds"] for e in f["cases"]]
    err = [abs(e["final_error"]) for e in preds]
    return len(preds), float(np.mean(err)), float(np.max(err)), float(np.mean([e["curve_rms"] for e in preds]))


def target_numbers(cv):
    """The shipped fit's target, the settlement as stored (compaction_fit.TARGET), against each run's drive's
    part (compaction_analysis.target_comparison in ``cv["other_target"]``): how the drive's parts were had,
    the packings' scatter of each over the cases whose collapse was taken off, each fit's held-out figures.
    Empty without it."""
    import compaction_fit

    other = cv.get("other_target")
    if not other:
        return ""
    drive = other["runs"]
    taken = [n for n, r in drive.items() if r["target"] != "stored"]
    cases = {case_name(n) for n in taken}
    # the cases with several packings, one or more of them with its collapse taken off
    groups = [sorted((drive[x["name"]] for x in g), key=lambda r: r["seed"])
              for g in by_case([{"name": n} for n in drive if case_name(n) in cases]).values() if len(g) > 1]
    scatter = [tuple(float(v.std() / v.mean()) for v in (np.array([r["stored_final"] for r in rs]),
                                                          np.array([r["final"] for r in rs]))) for rs in groups]
    out = sorted(n for n, r in drive.items() if not r["resolved"])
    n_s, m_s, w_s, c_s = _cv_figures(cv)
    n_d, m_d, w_d, c_d = _cv_figures(other["cv"])
    sc_s = float(np.mean([a for a, _ in scatter])) if scatter else float("nan")
    sc_d = float(np.mean([b for _, b in scatter])) if scatter else float("nan")
    dens = other["cv"]["densest"]
    # a case whose packings both collapse and stay still: what each settles as stored and as the drive's part
    mixed = [rs for rs in groups if any(r["target"] == "stored" and r["collapse"] is not None for r in rs)
             and any(r["target"] != "stored" for r in rs)]
    example = ""
    if mixed:
        # the base material's case with the most packings, each held still, if any (else any case)
        rs = max(mixed, key=lambda rs: (all(r["collapse"] is not None for r in rs) and rs[0]["groups"]["material"]
                                        == "base", len(rs)))
        example = one("controls_target_case", case=case_name(rs[0]["name"]), packings=Seq(
            [f"seed {r['seed']} " + (f"held still {1e3 * r['collapse']:.2f} mm" if r["collapse"] is not None
                                     else "with no still control")
             + f", as stored {1e3 * r['stored_final']:.2f} mm, drive's part {1e3 * r['final']:.2f} mm" for r in rs],
            sep="; "))
    return one("controls_target", example=example, n_less=sum(drive[n]["target"] == "less still" for n in taken),
               n_relaxed=sum(drive[n]["target"] == "relaxed" for n in taken), n_out=len(out),
               out_names=Seq(out), share=COLLAPSE_SHARE, d_n=n_d, d_mean=m_d, d_worst=w_d, d_curve=c_d, s_n=n_s,
               s_mean=m_s, s_worst=w_s, s_curve=c_s, n_cases=len(scatter), sc_stored=sc_s, sc_drive=sc_d,
               n_larger=sum(b > a for a, b in scatter), d_fraction=dens["fraction"],
               d_friction=dens["friction_slope"], target=compaction_fit.TARGET,
               kept=Pick(compaction_fit.TARGET == "stored" and sc_d > sc_s and m_d > m_s))


#: the braced bed's run and its run at the stronger drive
BRACED_CASE, BRACED_OTHER, BRACED_TALL = "r20deep_30hz_gamma1", "r20deep_30hz_gamma2", "tall_30hz_gamma1"
#: the part of the column (from the top) whose drive the page quotes (the bottom layers see the floor's impacts)
BRACED_UPPER = 0.8
#: force samples per drive cycle for the braced bed's drive
BRACED_SAMPLES = 40


def braced_numbers(rows, runs):
    """The deep narrow bed against its twin with its wall, without it, and with the thesis' container
    friction in its place (empty when a run is missing)."""
    by = {r["name"]: r for r in rows}
    if not all(n in by for n in (BRACED_CASE, BRACED_OTHER, BRACED_TALL)):
        return ""
    a, b = by[BRACED_CASE], by[BRACED_OTHER]
    run = runs[a["name"]]
    # the drive X = (f_max - f_min) / (2 sigma_ref) of each spring over the last full drive cycle, from its
    # force recorded BRACED_SAMPLES times a cycle (the kernel's own extremes restart at each update)
    f = run["frequency"]
    sim, out = model_run(run, [f"run.record_interval={1.0 / (BRACED_SAMPLES * f)!r}"], record=["contact_force"])
    last = out["time"] >= out["time"][-1] - 1.0 / f - 1e-12
    force = out["contact_force"][last]
    x = (force.max(axis=0) - force.min(axis=0)) / (2.0 * np.asarray(sim.bundles.law.const.sref))
    upper = x[int((1.0 - BRACED_UPPER) * x.size):]
    jen, with_wall = model_run(run, ['model.wall="jenkins"'])
    bare, nowall = model_run(run, ['model.wall="none"'])
    _, frozen = model_run(run, ['model.wall="none"', 'model.damping="friction"', 'model.damping_reference="container"'])
    cap = jen.chain.wall_capacity
    return each([{"name": a["name"], "gamma": a["gamma"], "gamma_b": b["gamma"], "err": a["rel_error"],
                  "err_cv": max((e["final_error"] for e in a["cv"].values()), key=abs, default=float("nan")),
                  "err_b": b["rel_error"], "ratio": run["floor_force_ratio"], "dem_wall": 1.0 - run["floor_force_ratio"],
                  "ratio_tall": runs[BRACED_TALL]["floor_force_ratio"], "fill": 1e3 * run["fill"],
                  "diameter": 1e3 * run["bin_diameter"], "dem_strain": a["dem_settlement"] / run["fill"],
                  "dem_strain_b": b["dem_settlement"] / runs[b["name"]]["fill"], "x_lo": float(np.min(upper)),
                  "x_hi": float(np.max(upper)), "upper": BRACED_UPPER,
                  "cap_share": float(np.sum(cap) / np.sum(jen.chain.weight)),
                  "lay_jenkins": 1e3 * float(with_wall["settlement"][-1]), "lay_nowall": 1e3 * float(nowall["settlement"][-1]),
                  "of_room": float(nowall["settlement"][-1]) / float(np.sum(bare.bundles.law.const.closure_max)),
                  "lay_b": 1e3 * b["layered_settlement"], "lay": 1e3 * a["layered_settlement"], "dem": 1e3 * a["dem_settlement"],
                  "lay_frozen": 1e3 * float(frozen["settlement"][-1])}], "braced")


def wall_numbers(rows, runs, quick):
    """The Jenkins wall against no wall, each twin on its own grid, fit and folds (the shipped one is
    the one of smaller mean cross-validated error); empty for a quick page or when the other grid lacks
    a case."""
    from compaction_analysis import other_wall_comparison, twin_scene
    from compaction_grid import OTHER_FILES, nodes
    from sim.api import TWIN_WALL, TWIN_WALL_CONTACTS, twin_wall_stiffness

    if quick:
        return ""
    other = other_wall_comparison(runs)
    if other is None:
        return ""
    preds = [e for r in rows for e in r["cv"].values()]
    errs = [abs(e["final_error"]) for e in preds]
    rms = [e["curve_rms"] for e in preds]
    dev = [abs(p[2] - p[1]) for r in rows if r["profile"] for p in r["profile"]]
    dev_o = [abs(p[2] - p[1]) for r in rows if r["profile"] for p in (other["runs"][r["name"]]["profile"] or [])]
    by = {r["name"]: r for r in rows}
    shipped = {"n": len(preds), "mean": float(np.mean(errs)), "worst": float(np.max(errs)), "curve_mean": float(np.mean(rms)),
               "curve_worst": float(np.max(rms)), "within": int(np.sum(np.array(dev) <= PROFILE_TOL)),
               "braced": by[BRACED_CASE]["rel_error"]}
    alt = {"n": other["n_pred"], "mean": other["cv_mean"], "worst": other["cv_worst"], "curve_mean": other["curve_mean"],
           "curve_worst": other["curve_worst"], "within": int(np.sum(np.array(dev_o) <= PROFILE_TOL)),
           "braced": other["runs"][BRACED_CASE]["final"] / by[BRACED_CASE]["dem_settlement"] - 1.0}
    jen, bare = (shipped, alt) if TWIN_WALL == "jenkins" else (alt, shipped)
    k_ws = [twin_wall_stiffness(twin_scene(runs[r["name"]]).section("dem")) for r in rows]
    out = {"contacts": TWIN_WALL_CONTACTS, "k_lo": min(k_ws), "k_hi": max(k_ws),
           "n_bands": len(dev), "tol": PROFILE_TOL, "braced": BRACED_CASE, "other_file": OTHER_FILES[other["wall"]],
           "other_nodes": other["n_nodes"], "n_nodes": len(nodes()), "shipped_jenkins": Pick(TWIN_WALL == "jenkins"),
           "better": Pick(shipped["mean"] <= alt["mean"])}
    out.update({f"j_{k}": v for k, v in jen.items()})
    out.update({f"n_{k}": v for k, v in bare.items()})
    return each([out], "wall")


def prediction_numbers(rows, runs):
    """The runs predicted before they existed (validation/predict_dem_runs.py) beside their DEM runs."""
    import compaction_fit
    from predict_dem_runs import load

    stored = load()
    by = {r["name"]: r for r in rows}
    out, pending = [], []
    for name, p in sorted(stored.items()):
        run, row = runs.get(name), by.get(name)
        if run is None or row is None:
            pending.append(name)
            continue
        dem = [float(x) for x in compaction_fit.dem_curve(run, p["fractions"][:-1])] + [run["final"]]
        err = [a / b - 1.0 for a, b in zip(p["settlement"], dem)]
        out.append({"name": name, "commit": p["commit"], "frequency": run["frequency"], "gamma": run["gamma"],
                    "d_mm": 1e3 * run["particle_diameter"], "dem": Seq((f"{1e3 * x:.2f}" for x in dem), sep=" / "),
                    "pred": Seq((f"{1e3 * x:.2f}" for x in p["settlement"]), sep=" / "), "e_end": err[-1],
                    "e_worst": max(err, key=abs), "lay_mm": 1e3 * row["layered_settlement"],
                    "cv_bin": _cv_cell(row, "bin"),
                    "same_bed": p["count"] == run["count"] and abs(p["fill"] - run["fill"]) <= 1e-6})
    waiting = one("pending", names=Seq(pending)) if pending else ""
    if not out:
        return one("no_predicted", pending=waiting)
    ends = [abs(r["e_end"]) for r in out]
    return one("predicted", n=len(out), within=sum(e <= CV_WORST_TOL for e in ends), tol=CV_WORST_TOL,
               mean=float(np.mean(ends)), worst=float(max(ends)), points=Seq(
                   (f"{100 * q:g}" for q in stored[out[0]["name"]]["fractions"]), sep=" / "),
               same=Pick(all(r["same_bed"] for r in out)), rows=each(out, "predicted_row"), pending=waiting)


def evidence_numbers(runs):
    rows = law_evidence(runs)
    if not rows:
        return {"evidence_table": "", "evidence_text": "", "evidence_freqs": Seq(EVIDENCE_FREQS, sep=" / "),
                "evidence_cycles": EVIDENCE_CYCLES, "evidence_time": EVIDENCE_CYCLES / max(EVIDENCE_FREQS),
                "evidence_fhi": max(EVIDENCE_FREQS)}
    lo = [r for r in rows if r["gamma"] < GAMMA_SPLIT]
    hi = [r for r in rows if r["gamma"] >= GAMMA_SPLIT]
    text = each([{"travel_lo": min(r["sp_travel"] for r in rows), "travel_hi": max(r["sp_travel"] for r in rows),
                  "gamma_split": GAMMA_SPLIT,
                  "cycles_lo_mean": float(np.mean([r["sp_cycles"] for r in lo])),
                  "time_lo_mean": float(np.mean([r["sp_time"] for r in lo])),
                  "cycles_hi_mean": float(np.mean([r["sp_cycles"] for r in hi])),
                  "time_hi_mean": float(np.mean([r["sp_time"] for r in hi]))}], "evidence_text")
    return {"evidence_table": each(rows, "evidence"), "evidence_text": text,
            "evidence_freqs": Seq(EVIDENCE_FREQS, sep=" / "), "evidence_cycles": EVIDENCE_CYCLES,
            "evidence_time": EVIDENCE_CYCLES / max(EVIDENCE_FREQS), "evidence_fhi": max(EVIDENCE_FREQS)}


#: the Gamma series above lift-off: the base bed of this bin at this frequency, shaken the campaign's 3 s
ABOVE_BIN, ABOVE_FREQ, ABOVE_MAX_DURATION = "r20", 30.0, 5.0


def open_share(run, cycles=10):
    """The twin's (shipped law) share of the last ``cycles`` drive cycles in which a spring carried no compression,
    mean over its springs."""
    _, out = model_run(run, ["run.record_interval=0.0002"], record=["contact_force"])
    t = np.asarray(out["time"])
    last = t > t[-1] - cycles / run["frequency"]
    return float(np.mean(np.asarray(out["contact_force"])[last] <= 0.0))


def above_numbers(rows, runs):
    """The base bed of :data:`ABOVE_BIN` at :data:`ABOVE_FREQ` Hz from lift-off up: the DEM's mean over its packings
    (and their spread) beside the twin's, per Gamma."""
    series = [r for r in rows if r["name"].split("_")[0] == ABOVE_BIN and r["frequency"] == ABOVE_FREQ
              and r["gamma"] >= LIFTOFF_GAMMA and r["duration"] <= ABOVE_MAX_DURATION]
    gammas = sorted({r["gamma"] for r in series})
    if len(gammas) < 3:
        return ""
    table = []
    for g in gammas:
        at = [r for r in series if r["gamma"] == g]
        dem = np.array([r["dem_settlement"] for r in at])
        lay = float(np.mean([r["layered_settlement"] for r in at]))
        table.append({"gamma": g, "n": len(at), "run": at[0]["name"], "dem": 1e3 * dem.mean(), "dem_lo": 1e3 * dem.min(),
                      "dem_hi": 1e3 * dem.max(), "lay": 1e3 * lay, "err": lay / dem.mean() - 1.0,
                      "spread": dem.max() / dem.min() - 1.0})
    first, lift = table[0], table[1]
    above = table[1:]
    top = max(above, key=lambda t: t["dem"])
    multi = [t for t in table if t["n"] > 1]
    errs = [abs(t["err"]) for t in table]
    return each([{"open_lift": open_share(runs[lift["run"]]), "open_lo": open_share(runs[first["run"]]),
                  "within": Pick(max(errs) <= CV_WORST_TOL), "tol": CV_WORST_TOL, "bin": ABOVE_BIN, "f": ABOVE_FREQ,
                  "rows": each(table, "above_row"), "g_lo": first["gamma"],
                  "g_lift": lift["gamma"], "g_hi": table[-1]["gamma"], "g_top": top["gamma"],
                  "dem_jump": lift["dem"] / first["dem"] - 1.0, "lay_jump": lift["lay"] / first["lay"] - 1.0,
                  "dem_grow": top["dem"] / lift["dem"] - 1.0,
                  "lay_span": max(t["lay"] for t in above) / min(t["lay"] for t in above) - 1.0,
                  "err_lo": min(t["err"] for t in table), "err_hi": max(t["err"] for t in table),
                  "spread_hi": max(t["spread"] for t in multi) if multi else 0.0, "n_multi": len(multi)}], "above")


def numbers(rows, cv, stiff, proto, quick):
    from sim.api import CALIBRATION, DENSEST, TWIN_WALL

    case_table = each([dict(r, bin_mm=1e3 * r["bin_diameter"], amp_mm=1e3 * r["amplitude"],
                            d_mm=1e3 * r["particle_diameter"], fill_mm=1e3 * r["fill"],
                            dem_mm=1e3 * r["dem_settlement"], lay_mm=1e3 * r["layered_settlement"],
                            cv_material=_cv_cell(r, "material"), cv_frequency=_cv_cell(r, "frequency"),
                            cv_bin=_cv_cell(r, "bin"), dem_th=optional(r["dem_t_half"], "t_half"),
                            lay_th=optional(r["layered_t_half"], "t_half")) for r in rows], "case")
    if stiff:
        stiffness_text = each([dict(s, ratio=s["m_affine"] / s["m_dem"], twin_ratio=s["m_twin"] / s["m_dem"])
                               for s in stiff], "stiff")
    else:
        stiffness_text = each([{"moduli": Seq(f"{name} {m:.3g} Pa" for name, m in twin_moduli())}], "no_stiff")
    profiles = [r for r in rows if r["profile"] and r["name"] in ("r27_30hz_gamma1", "r27_30hz_gamma2",
                                                                  "tall_30hz_gamma1", "tall_30hz_gamma2")]
    profile_summary = each([profile_numbers(rows)], "profile_summary")
    profile_text = each([{"name": r["name"], "heights": Seq(f"{1e3 * p[0]:.0f}" for p in r["profile"]),
                          "dem": Seq(f"{p[1]:.3f}" for p in r["profile"]),
                          "lay": Seq(f"{p[2]:.3f}" for p in r["profile"])} for r in profiles], "profile")
    prot_rows = [dict(p, amp_mm=1e3 * p["amplitude_at_max"], meas_mm=1e3 * p["measured_amplitude"],
                      amp_diff=p["amplitude_at_max"] / p["measured_amplitude"] - 1.0,
                      max_mm=1e3 * p["max_settlement"], thesis_mm=1e3 * MEASURED_MAX) for p in proto]
    max_err = [abs(p["max_settlement"] / MEASURED_MAX - 1.0) for p in proto]
    amp_err = [abs(p["amplitude_at_max"] / p["measured_amplitude"] - 1.0) for p in proto]
    from sim.api import load_scene

    wsc = load_scene("wheat-protocol-30hz-compaction")
    wheat_strain = 1.0 - wsc.get("material.bulk_density") / wsc.get("material.max_bulk_density")
    wheat_layers = wsc.get("layers.count")
    protocol_text = each([{"amp_ok": sum(e <= 0.25 for e in amp_err), "max_ok": sum(e <= 0.10 for e in max_err),
                           "n": len(amp_err), "at_max": AT_MAXIMUM, "amp_tol": 0.25, "max_tol": 0.10}], "proto_text")
    dem_hours = sum(r["dem_wall"] for r in rows) / 3600.0
    runs = dem_runs()
    controls = dem_controls(runs)
    return {
        "header": header("python3 validation/compaction_report.py", quick),
        "wedge_err": float(np.mean([abs(r["wedge_settlement"] / r["dem_settlement"] - 1.0) for r in rows])),
        "wedge_span": span([r["wedge_settlement"] / r["dem_settlement"] for r in rows]),
        "sens_text": sens_numbers(runs),
        "case_table": case_table, **cv_numbers(rows, cv), **evidence_numbers(runs),
        "fails_text": fails_numbers(rows, runs, cv), "above_text": above_numbers(rows, runs),
        "collapse_text": collapse_numbers(rows, runs, controls),
        "controls_text": controls_numbers(rows, runs, controls), "target_text": target_numbers(cv),
        "braced_text": braced_numbers(rows, runs), "predicted_text": prediction_numbers(rows, runs),
        "wall_text": wall_numbers(rows, runs, quick), "twin_wall_kind": TWIN_WALL,
        "shipped": Seq(f"{k} {CALIBRATION[k]:g}" for k in FIT_KEYS), "dens_fraction": DENSEST["fraction"],
        "dens_friction": DENSEST["friction_slope"], "dens_restitution": DENSEST["restitution_slope"],
        "tau0": CALIBRATION["tau0"], **_refs(),
        "kinetics": CALIBRATION["kinetics"], "reference": "Janssen's static stress" if CALIBRATION["janssen"]
        else "the overburden", "profile_text": profile_text,
        "profile_summary": profile_summary, "stiffness_text": stiffness_text,
        "wheat_strain": wheat_strain, "wheat_layers": wheat_layers, "hold": proto[0]["hold"] if proto else float("nan"), "quick": Pick(quick),
        "protocol_table": each(prot_rows, "proto"), "protocol_text": protocol_text,
        "wheat_f1": wheat_f1(), "wheat_f1_measured": MEASURED_WHEAT_F1, "f_lo": min(MEASURED_AMPLITUDE),
        "f_hi": max(MEASURED_AMPLITUDE),
        "dem_f1": float(np.mean([x["f1_dem"] for x in stiff])) if stiff else float("nan"),
        "gamma_meas": float(np.mean([MEASURED_AMPLITUDE[f] * (2 * math.pi * f) ** 2 / 9.81 for f in sorted(MEASURED_AMPLITUDE)[:2]])),
        "angle_text": each([dict(angles := structure_angles(runs), supported=Pick(abs(angles["d_dem_mean"] - angles["d_density_mean"])
                                                        < abs(angles["d_dem_mean"] - angles["d_contact_mean"])))],
                           "angles"),
        "twin_wall": sum(r["wall"] for r in rows), "n_cases": len(rows), "dem_hours": dem_hours,
    }

