"""Soft DEM beds driven above their fundamental: the compaction law outside its drive range.

    python3 validation/above_report.py     # writes validation/report/above.md + a figure

Every DEM bed the compaction law was fitted on rings far above its drive (the twins' drive over
fundamental 0.03-0.43, validation/report/compaction.md), while the measured wheat column, whose
modes put its fundamental at 3.5 Hz, was shaken at 23-48 Hz (validation/report/wheat_bin.md). The
runs of ``make_yade_runs.py above`` (``validation/data/yade/above/``) lower the spheres' Young's
modulus of the r20 bin until its fundamental falls below the drive. Each was predicted by its twin
with the shipped law before it ran (``predict_dem_runs.py above``; ``above/predictions.json``, with the
commit of the prediction). This page sets each DEM run beside that prediction and beside the law as
it is now, by the ratio of drive to the twin's fundamental; then the same twins with their chains
stiffened to the DEM bed's own fundamental (its gravity-step test, ``above/*_stiffness.h5``), the
depth profile, the beds' still controls, the base bed (E 1e7 Pa) at the same drive, and what it says
about Table 4-2 (the three wheat protocols are run, cycle-jumped, for their maxima). None of these runs is in the law's fit.
Every number of the prose is a field of :func:`numbers`.
"""

import glob
import math
import os
import re
import sys
import tempfile

import h5py
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

import wheat_report  # noqa: E402
from report_template import (COMMON_ITEMS, HEADER, HEADER_ITEMS, Pick, Seq, Templates, each,  # noqa: E402
                             not_numbers, one, optional, provenance, pyplot, report_path, save_figure, summary_line, table,
                             write_page)

COMMAND = "python3 validation/above_report.py"
PAGE = report_path("above.md")
FIGURE = "figures/above_settlement.png"
DATA = os.path.join(HERE, "data", "yade")
ABOVE = os.path.join(DATA, "above")
#: the fractions of the shaking at which runs are compared (as on the compaction page)
FRACTIONS = (0.25, 0.5)
#: the base bed's stored run of each (frequency, Gamma), where there is one
BASE = {("r20", 30.0, 1.5): "campaign/r20_30hz_gamma1.5", ("r20", 30.0, 3.0): "campaign/r20_30hz_gamma3",
        ("r20", 80.0, 1.5): "general/r20_80hz_gamma1.5", ("r20mid", 30.0, 1.5): "general/r20mid_30hz_gamma1.5"}
#: each soft bed's base bed (the same bin and fill rule, the base grain)
SOFT_BASE = {"r20y2e4": "r20", "r20y1e5": "r20", "r20midy2e4": "r20mid"}
#: the base bed's run (frequency, Gamma) the softest bed's runs at that Gamma are set against
TREND = (30.0, 1.5)
#: s: runs of one duration (their shaking is a whole number of DEM steps, so it differs by a step)
DURATION_TOL = 0.05
#: drive over fundamental below which a bed counts as driven near its fundamental
NEAR = 2.0


def fundamental(sim):
    """The twin chain's fundamental, Hz (with its wall spring, as ``sim modes``)."""
    from sim.api import natural_modes

    chain = sim.chain
    m = natural_modes(chain.mass, chain.stiffness, count=1, vectors=False, ground=chain.ground)
    return math.sqrt(m.omega2[0]) / (2 * math.pi)


def bed_of(name):
    """The bed (bin and grain) of a run's or a test's name: ``r20y2e4_30hz_gamma1.5`` -> ``r20y2e4``."""
    return name.split("_")[0]


def _twin(run, sets=()):
    from compaction_analysis import depth_profile, model_run

    sim, out = model_run(run, sets, record=["consolidation"])
    return {"sim": sim, "final": float(out["settlement"][-1]), "time": out["time"], "settlement": out["settlement"],
            "f1": fundamental(sim), "profile": depth_profile(run, sim, out) or []}


def _own_twin(run, twin, f1):
    """The twin with its chain stiffened to the DEM bed's own fundamental ``f1`` (Hz): the twin's modulus is
    linear in the contacts' stiffness E r (sim.model.twin.twin_modulus; a twin without a wall reads ``dem.young``
    nowhere else), so ``dem.young`` scaled by (f1 / twin's f1)^2 gives the chain that fundamental."""
    young = run["young"] * (f1 / twin["f1"]) ** 2
    return _twin(run, [f"dem.young={young!r}"])


def analyse():
    import compaction_fit
    from compaction_analysis import read_run
    from predict_dem_runs import ABOVE_PREDICTIONS, load

    predictions = load(ABOVE_PREDICTIONS)
    runs, stills, tests = [], [], {}
    for path in sorted(glob.glob(os.path.join(ABOVE, "*_stiffness.h5"))):
        with h5py.File(path, "r") as f:
            y = f["yade"].attrs
            tests[bed_of(os.path.basename(path))] = {"f1": float(y["fundamental_frequency"]),
                                                     "f1_fft": float(y["fundamental_frequency_fft"]),
                                                     "floor_share": float(y["floor_share"])}
    own = {bed: t["f1"] for bed, t in tests.items()}
    # the deposits' coordination numbers (the twin takes a fixed one): each soft bed's first, and the base bed's
    coordination = {}
    for path in sorted(glob.glob(os.path.join(ABOVE, "*_seed1_rest.h5"))) + [os.path.join(DATA, "r20_rest.h5")]:
        with h5py.File(path, "r") as f:
            name = os.path.basename(path).split("_seed1")[0].split("_rest")[0].replace("-", "")
            coordination[name] = float(f["observables/coordination_number/value"][-1])
    for path in sorted(glob.glob(os.path.join(ABOVE, "*.h5"))):
        run = read_run(path)
        if run is None:
            continue
        (stills if run["gamma"] == 0.0 else runs).append(run)
    rows = []
    for run in runs:
        twin = _twin(run)
        dem = [float(x) for x in compaction_fit.dem_curve(run, FRACTIONS)] + [run["final"]]
        p = predictions.get(run["name"])
        own_f1 = own.get(bed_of(run["name"]))
        rows.append({"run": run, "twin": twin, "dem": dem, "prediction": p, "own_f1": own_f1,
                     "own_twin": _own_twin(run, twin, own_f1) if own_f1 else None})
    base = {}
    for key, name in BASE.items():
        path = os.path.join(DATA, name + ".h5")
        if os.path.exists(path):
            run = read_run(path)
            base[key] = {"run": run, "twin": _twin(run)}
    with tempfile.TemporaryDirectory() as tmp:
        protocols = {f: wheat_report.protocol(f, tmp)["max"] for f in wheat_report.FREQS}
    return {"rows": rows, "stills": stills, "base": base, "protocols": protocols, "own_tests": tests,
            "coordination": coordination}


def _row(r):
    run, twin, p = r["run"], r["twin"], r["prediction"]
    pred = p["settlement"][-1] if p else None
    o = r["own_twin"]
    return {"name": run["name"], "bed": bed_of(run["name"]), "young": run["young"], "f": run["frequency"],
            "gamma": run["gamma"],
            "f1": twin["f1"], "ratio": run["frequency"] / twin["f1"], "fill": 1e3 * run["fill"],
            "own": r["own_f1"], "seed": run["seed"], "duration": run["duration"],
            "own_now": 1e3 * o["final"] if o else None, "own_err": o["final"] / run["final"] - 1.0 if o else None,
            "own_ratio": run["frequency"] / r["own_f1"] if o else None,
            "dem": 1e3 * run["final"], "pred": 1e3 * pred if pred is not None else math.nan,
            "e_pred": pred / run["final"] - 1.0 if pred is not None else math.nan,
            "now": 1e3 * twin["final"], "e_now": twin["final"] / run["final"] - 1.0,
            "commit": p["commit"] if p else "-",
            "dem25": 1e3 * r["dem"][0], "dem50": 1e3 * r["dem"][1],
            "now25": 1e3 * float(np.interp(FRACTIONS[0] * run["duration"], twin["time"], twin["settlement"])),
            "now50": 1e3 * float(np.interp(FRACTIONS[1] * run["duration"], twin["time"], twin["settlement"]))}


def _profile_rows(res):
    out = []
    for r in res["rows"]:
        for z, dem, law in r["twin"]["profile"]:
            out.append({"name": r["run"]["name"], "ratio": r["run"]["frequency"] / r["twin"]["f1"], "z": 1e3 * z,
                        "dem": dem, "law": law, "diff": law - dem})
    return out


def numbers(res):
    N = provenance(COMMAND)
    rows = [_row(r) for r in res["rows"]]
    for r in rows:
        r["own_cell"] = optional(r["own"], "hz1")
    rows.sort(key=lambda r: (r["young"], r["ratio"], r["name"]))
    N["rows"] = each(rows, "row")
    N["fr_a"], N["fr_b"] = (100 * q for q in FRACTIONS)
    N["n_runs"] = len(rows)
    predicted = [r for r in rows if np.isfinite(r["e_pred"])]
    N["n_predicted"] = len(predicted)
    N["pred_mean"] = 100 * float(np.mean([abs(r["e_pred"]) for r in predicted]))
    N["now_mean"] = 100 * float(np.mean([abs(r["e_now"]) for r in rows]))
    N["now_lo"], N["now_hi"] = (100 * min(r["e_now"] for r in rows), 100 * max(r["e_now"] for r in rows))
    near = [r["e_now"] for r in rows if r["ratio"] < NEAR]
    far = [r["e_now"] for r in rows if r["ratio"] >= NEAR]
    groups = {"near": NEAR, "near_n": len(near), "far_n": len(far),
              "near_mean": 100 * float(np.mean(near)) if near else None,
              "far_mean": 100 * float(np.mean(far)) if far else None}
    N["scatter"] = scatter_numbers(rows)
    N["split"] = one("split_both" if near and far else ("split_far" if far else "split_near"), **groups)
    N["ratio_lo"] = min(r["ratio"] for r in rows)
    N["ratio_hi"] = max(r["ratio"] for r in rows)
    # does the law fall further below the DEM the further above its fundamental it is driven? (rank correlation)
    ratio = np.array([r["ratio"] for r in rows])
    err = np.array([r["e_now"] for r in rows])
    rank = np.corrcoef(np.argsort(np.argsort(ratio)), np.argsort(np.argsort(err)))[0, 1]
    N["rank"] = float(rank)
    N["falls"] = Pick(rank < 0)
    N.update(own_numbers(res, rows))
    N.update(base_numbers(res, rows))
    N.update(profile_numbers(res))
    N.update(still_numbers(res))
    from compaction_analysis import wheat_f1

    f1 = wheat_f1()
    N["wheat_f1"] = f1
    N["wheat_lo"], N["wheat_hi"] = min(wheat_report.FREQS) / f1, max(wheat_report.FREQS) / f1
    own_hi = max((r["own_ratio"] for r in rows if r["own_ratio"] is not None), default=N["ratio_hi"])
    N["wheat_where"] = one("wheat_beyond" if N["wheat_lo"] > own_hi else "wheat_within", hi=own_hi)

    maxima = [1e3 * m for m in res["protocols"].values()]
    N["proto_lo"], N["proto_hi"] = min(maxima), max(maxima)
    N["corr_lo"], N["corr_hi"] = N["over_lo"] * N["proto_lo"], N["over_hi"] * N["proto_hi"]
    N["measured_max"] = wheat_report.MEASURED_MAX_MM
    N["corr_short"] = Pick(N["corr_hi"] < (1 - wheat_report.T42_MAX_TOL) * wheat_report.MEASURED_MAX_MM)
    return N


def scatter_numbers(rows):
    """The DEM's own scatter over packings, for each case run from more than one (a sentence)."""
    cases = {}
    for r in rows:
        cases.setdefault(re.sub(r"_seed\d+$", "", r["name"]), []).append(r)
    many = [{"case": c, "dem": Seq((f"{r['dem']:.2f}" for r in rs), sep=" and "),
             "spread": max(r["dem"] for r in rs) / min(r["dem"] for r in rs) - 1.0,
             "law": Seq((f"{r['e_now']:+.0%}" for r in rs), sep=" and ")}
            for c, rs in sorted(cases.items()) if len(rs) > 1]
    return one("scatter_some", rows=each(many, "scatter_row", "; ")) if many else one("scatter_none")


def own_numbers(res, rows):
    """The twins with their chains at the DEM beds' own fundamentals (the gravity-step tests), by bed and by
    how far above that fundamental each run is driven."""
    from compaction_analysis import stiffness_checks

    own = [r for r in rows if r["own_now"] is not None]
    N = {"own_rows": each(own, "own_row"), "own_n": len(own), "own_near": NEAR}
    N["f1_share_lo"] = min(r["f1"] / r["own"] for r in own)
    N["f1_share_hi"] = max(r["f1"] / r["own"] for r in own)
    base = [c for c in stiffness_checks() if c["name"].startswith("r20")]
    N["base_f1_share"] = base[0]["f1_twin"] / base[0]["f1_dem"]
    N["own_mean"] = 100 * float(np.mean([abs(r["own_err"]) for r in own]))
    N["twin_mean_same"] = 100 * float(np.mean([abs(r["e_now"]) for r in own]))
    N["own_helps"] = Pick(N["own_mean"] < N["twin_mean_same"])
    beds = []
    for bed in sorted({r["bed"] for r in own}):
        mine = [r for r in own if r["bed"] == bed]
        test = res["own_tests"][bed]
        beds.append({"bed": bed, "n": len(mine), "shipped": 100 * float(np.mean([abs(r["e_now"]) for r in mine])),
                     "own": 100 * float(np.mean([abs(r["own_err"]) for r in mine])), "f1": test["f1"],
                     "f1_fft": test["f1_fft"], "walls": 1.0 - test["floor_share"]})
    N["own_beds"] = each(beds, "own_bed", "; ")
    from sim.api import TWIN_COORDINATION

    N["twin_z"] = TWIN_COORDINATION
    N["deposit_z"] = each(({"bed": k, "z": v} for k, v in sorted(res["coordination"].items())), "z_row", ", ")
    worst = max(beds, key=lambda b: b["own"])
    N["worst_bed"], N["worst_bed_own"] = worst["bed"], worst["own"]
    N["worst_spread"] = max(worst["f1"], worst["f1_fft"]) / min(worst["f1"], worst["f1_fft"]) - 1.0
    N["worst_walls"] = worst["walls"]
    # the runs driven at least NEAR times the DEM's own fundamental: the regime of the wheat protocols
    far = [r for r in own if r["own_ratio"] >= NEAR]
    N["own_far_n"] = len(far)
    N["dem_over_law"] = each(({"name": r["name"], "ratio": r["own_ratio"], "x": r["dem"] / r["own_now"]}
                              for r in far), "over_row", "; ")
    N["over_lo"] = min((r["dem"] / r["own_now"] for r in far), default=1.0)
    N["over_hi"] = max((r["dem"] / r["own_now"] for r in far), default=1.0)
    N["own_ratio_hi"] = max(r["own_ratio"] for r in own)
    return N


def base_numbers(res, rows):
    out = []
    for (bed, f, g), b in sorted(res["base"].items()):
        soft = [r for r in rows if SOFT_BASE.get(r["bed"]) == bed and r["f"] == f and r["gamma"] == g
                and abs(r["duration"] - b["run"]["duration"]) < DURATION_TOL]
        for s in soft:
            out.append({"base": b["run"]["name"], "f": f, "gamma": g, "base_dem": 1e3 * b["run"]["final"], "base_law": 1e3 * b["twin"]["final"],
                        "base_err": b["twin"]["final"] / b["run"]["final"] - 1.0,
                        "base_ratio": f / b["twin"]["f1"], "name": s["name"], "soft_dem": s["dem"],
                        "soft_law": s["now"], "soft_err": s["e_now"], "soft_ratio": s["ratio"],
                        "dem_share": s["dem"] / (1e3 * b["run"]["final"]),
                        "law_share": s["now"] / (1e3 * b["twin"]["final"])})
    N = {"base_rows": each(out, "base_row"), "base_young": next(iter(res["base"].values()))["run"]["young"]}
    # each bed of the softest grain at one Gamma at every frequency, against its base bed's run at that Gamma
    young = min(r["young"] for r in rows)
    beds, falls = [], []
    for bed in sorted({r["bed"] for r in rows if r["young"] == young}):
        ref = res["base"].get((SOFT_BASE[bed],) + TREND)
        trend = sorted((r for r in rows if r["bed"] == bed and r["gamma"] == TREND[1] and r["seed"] == 1
                        and abs(r["duration"] - ref["run"]["duration"]) < DURATION_TOL), key=lambda r: r["ratio"])
        if ref is None or len(trend) < 2:
            continue
        beds.append({"bed": bed, "base": ref["run"]["name"], "rows": each(
            ({"ratio": r["ratio"], "f": r["f"], "dem_share": r["dem"] / (1e3 * ref["run"]["final"]),
              "law_share": r["now"] / (1e3 * ref["twin"]["final"])} for r in trend), "trend_row", "; ")})
        falls.append(all(a["dem"] > b["dem"] for a, b in zip(trend, trend[1:])))
    N["trend_gamma"], N["trend_young"] = TREND[1], young
    N["trend_beds"] = each(beds, "trend_bed", "; ")
    N["dem_falls"] = Pick(falls and all(falls))
    finals = [1e3 * b["run"]["final"] for (bed, f, g), b in res["base"].items() if bed == "r20" and g == TREND[1]]
    N["base_spread"] = (max(finals) / min(finals) - 1.0) if len(finals) > 1 else 0.0
    N["dem_share_lo"] = min(r["dem_share"] for r in out)
    N["dem_share_hi"] = max(r["dem_share"] for r in out)
    N["law_share_lo"] = min(r["law_share"] for r in out)
    N["law_share_hi"] = max(r["law_share"] for r in out)
    return N


def profile_numbers(res):
    rows = _profile_rows(res)
    N = {"profile_rows": each(rows, "profile_row")}
    bottom = [r for r in rows if r["z"] == min(q["z"] for q in rows if q["name"] == r["name"])]
    N["bottom_dem_lo"] = min(r["dem"] for r in bottom)
    N["bottom_dem_hi"] = max(r["dem"] for r in bottom)
    N["bottom_law_lo"] = min(r["law"] for r in bottom)
    N["bottom_law_hi"] = max(r["law"] for r in bottom)
    N["bands"] = len(rows)
    N["bands_low"] = sum(r["diff"] < 0 for r in rows)
    N["mean_diff"] = float(np.mean([r["diff"] for r in rows]))
    return N


def still_numbers(res):
    rows = [{"name": s["name"], "young": s["young"], "fill": 1e3 * s["fill"], "still": 1e3 * s["final"],
             "share": s["final"] / s["fill"]} for s in res["stills"]]
    return {"still_rows": each(rows, "still_row"), "still_hi": max(r["still"] for r in rows)}


def figure(res):
    from compaction_analysis import per_cycle_max

    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for r in res["rows"]:
        run, twin = r["run"], r["twin"]
        if run["duration"] > 5:
            continue
        cyc, top = per_cycle_max(run)
        line, = axes[0].plot(cyc / run["frequency"], 1e3 * top, lw=0.9, label=run["name"])
        axes[0].plot(twin["time"], 1e3 * twin["settlement"], "--", color=line.get_color(), lw=1.0)
    axes[0].set_xlabel("time (s)")
    axes[0].set_ylabel("settlement (mm)")
    axes[0].set_title("DEM (per-cycle maximum, solid) and the shipped law's twin (dashed)", fontsize=9)
    axes[0].legend(fontsize=6)
    for r in res["rows"]:
        ratio = r["run"]["frequency"] / r["twin"]["f1"]
        axes[1].plot(ratio, 100 * (r["twin"]["final"] / r["run"]["final"] - 1), "o", color="C0")
    for r in res["rows"]:
        if r["own_twin"]:
            axes[1].plot(r["run"]["frequency"] / r["own_f1"], 100 * (r["own_twin"]["final"] / r["run"]["final"] - 1),
                         "^", color="C2")
    for b in res["base"].values():
        axes[1].plot(b["run"]["frequency"] / b["twin"]["f1"], 100 * (b["twin"]["final"] / b["run"]["final"] - 1),
                     "s", color="C1")
    axes[1].axhline(0, color="k", lw=0.5)
    axes[1].set_xscale("log")
    axes[1].set_xlabel("drive frequency / fundamental (the twin's; the DEM's for ^)")
    axes[1].set_ylabel("law - DEM, final settlement (%)")
    axes[1].set_title("soft: twin as shipped (o), at the DEM's fundamental (^); base bed (s)", fontsize=8)
    fig.tight_layout()
    save_figure(fig, report_path(FIGURE), 110)


REPORT = [
    "# Soft DEM beds driven above their fundamental",
    HEADER,
    "Every DEM bed of the compaction law's fit rings far above its drive, while the measured wheat column "
    "(fundamental {wheat_f1:.2f} Hz from its measured modes) was shaken {wheat_lo:.1f}-{wheat_hi:.1f} times "
    "above its fundamental in the protocols of Table 4-2 (validation/report/wheat_bin.md). These {n_runs:d} DEM "
    "runs (`validation/make_yade_runs.py above`, `validation/data/yade/above/`) are the r20 bin with softer "
    "spheres, so that the twin's fundamental falls below the drive: drive over fundamental "
    "{ratio_lo:.2f}-{ratio_hi:.2f}. They are not in the law's fit; {n_predicted:d} of them were predicted by "
    "their twins with the shipped law before they ran (`validation/predict_dem_runs.py above`, the commit "
    "named).",
    table(("run", "E (Pa)", "f (Hz)", "Gamma", "twin's fundamental (Hz)", "the DEM bed's (Hz)", "drive / fundamental",
           "fill (mm)",
           "DEM (mm)", "predicted before (mm)", "error", "predicted at", "law now (mm)", "error",
           "at {fr_a:g} / {fr_b:g} % of the shaking: DEM (mm)", "law now (mm)"), "{rows}"),
    "The predictions made before the runs miss the DEM's final settlement by {pred_mean:.0f} % on average; the "
    "law as shipped now by {now_mean:.0f} % ({now_lo:+.0f} % to {now_hi:+.0f} %). {split} The rank correlation of the error with the drive ratio is {rank:+.2f}: "
    "{falls:the further above its fundamental a bed is driven, the further the law falls below the DEM|the "
    "law's error does not grow the further above its fundamental a bed is driven}. {scatter}",
    "![soft beds](" + FIGURE + ")",
    "## The twin's stiffness against the DEM bed's own",
    "The twin's chain takes its stiffness from an affine estimate of the packing's modulus, corrected on the "
    "base bed (sim.model.twin: for the r20 bin's base bed its fundamental is {base_f1_share:.2f} of the DEM's, "
    "validation/report/compaction.md). The DEM's own gravity-step test (yade_scripts/stiffness.py on each soft "
    "bed's first packing, `above/*_stiffness.h5`) puts the soft beds' fundamentals higher: the twin's is "
    "{f1_share_lo:.2f}-{f1_share_hi:.2f} of the DEM's. Softer spheres overlap more under the bed's weight and "
    "the deposit gains contacts (coordination numbers of the deposits: {deposit_z}), which the estimate (a "
    "fixed coordination number, {twin_z:g}) does not have. The same twins "
    "with their chains stiffened to the DEM's own fundamental (the contacts' stiffness, `dem.young`, scaled in the "
    "twin; nothing else changed):",
    table(("run", "drive / the DEM's fundamental", "DEM (mm)", "twin as shipped (mm)", "error",
           "twin at the DEM's fundamental (mm)", "error"), "{own_rows}"),
    "At the beds' own fundamentals the law misses these {own_n:d} runs by {own_mean:.0f} % on average (as shipped: "
    "{twin_mean_same:.0f} %): {own_helps:the stiffness is part of the shipped twins' miss|the stiffness does not "
    "explain the shipped twins' miss}. By bed (runs: mean miss as shipped, at the DEM's fundamental; the DEM's "
    "fundamental by its gravity step's zero crossings and by its spectrum; the share of the step's extra weight "
    "its walls take): {own_beds}. The law misses {worst_bed} most at the DEM's fundamental ({worst_bed_own:.0f} % "
    "on average, in both directions); the DEM's two estimates of that bed's fundamental differ by "
    "{worst_spread:.0%}, and its walls take {worst_walls:.0%} of the step's extra weight, which the twin, without a "
    "wall, carries on its springs.",
    "## Beside the base bed at the same drive",
    "Each soft bed's base bed is the same bin with the campaign's grain (E {base_young:.0e} Pa): its stored runs at "
    "the same frequency, Gamma and duration.",
    table(("base run", "f (Hz)", "Gamma", "base bed: DEM (mm)", "its twin (mm)", "error", "drive / fundamental",
           "soft run", "DEM (mm)", "twin (mm)", "error", "drive / fundamental", "soft / base, DEM",
           "soft / base, law"), "{base_rows}"),
    "A soft bed settles {dem_share_lo:.2f}-{dem_share_hi:.2f} of what the base bed settles at the same drive; the "
    "law gives {law_share_lo:.2f}-{law_share_hi:.2f}. The soft deposits are denser to start with (their fill is "
    "lower for the same sphere count: their contacts overlap more under their own weight), so part of the "
    "smaller settlement is the smaller room to the densest state, which the twin knows from the fill.",
    "## Depth profile",
    table(("run", "drive / fundamental", "band centre (mm)", "DEM strain", "law strain", "law - DEM"),
          "{profile_rows}"),
    "In the lowest band the DEM compacts {bottom_dem_lo:.3f}-{bottom_dem_hi:.3f}, the law "
    "{bottom_law_lo:.3f}-{bottom_law_hi:.3f}; over all {bands:d} bands the law is below the DEM in "
    "{bands_low:d} (mean law - DEM {mean_diff:+.3f}).",
    "## The soft beds held still",
    table(("control", "E (Pa)", "fill (mm)", "settled by itself (mm)", "of the fill"), "{still_rows}"),
    "No soft deposit collapses by itself (at most {still_hi:.3f} mm): their settlement is the drive's.",
    "## What it says about Table 4-2",
    "At Gamma {trend_gamma:g} each bed of the softest grain (E {trend_young:.0e} Pa; first packing, shaken as "
    "long as its base bed) settles, as a share of its base bed's settlement at that Gamma (drive / the twin's "
    "fundamental: DEM share, law share as shipped): {trend_beds}. The r20 base bed itself settles alike at every "
    "frequency at that Gamma (its stored runs within {base_spread:.0%} of each other). "
    "{dem_falls:So the DEM bed, too, settles the less the further above its fundamental it is driven, at one "
    "Gamma: a column driven far above its fundamental hardly compacts, in the DEM as in the chain|The DEM bed's "
    "settlement does not fall steadily with the drive ratio at one Gamma}. The wheat protocols drive their column {wheat_lo:.1f}-{wheat_hi:.1f} times above "
    "its fundamental, {wheat_where}; "
    "the runs driven at least {own_near:g} times the DEM's own fundamental ({own_far_n:d}, up to "
    "{own_ratio_hi:.2f} times it) settle {over_lo:.2f}-{over_hi:.2f} times what the law gives in a chain of their "
    "own stiffness ({dem_over_law}). The wheat scenes' column has its measured modes' stiffness; if the law missed "
    "it as it misses those runs, the protocols' maximum settlements ({proto_lo:.1f}-{proto_hi:.1f} mm, "
    "validation/report/wheat_bin.md) would be {corr_lo:.1f}-{corr_hi:.1f} mm, against the measured "
    "{measured_max:g} mm: {corr_short:short of it: the DEM supports the wheat page's reading that a column as soft "
    "as the measured modes say does not compact as the measured bin did|within reach of it: the law's miss in "
    "this regime could account for the gap of Table 4-2}.",
]
ITEMS = dict(HEADER_ITEMS, **COMMON_ITEMS, **{
    "row": "| {name} | {young:.0e} | {f:g} | {gamma:g} | {f1:.1f} | {own_cell} | {ratio:.2f} | {fill:.1f} | {dem:.2f} | "
           "{pred:.2f} | {e_pred:+.0%} | {commit} | {now:.2f} | {e_now:+.0%} | {dem25:.2f} / {dem50:.2f} | "
           "{now25:.2f} / {now50:.2f} |",
    "base_row": "| {base} | {f:g} | {gamma:g} | {base_dem:.2f} | {base_law:.2f} | {base_err:+.0%} | {base_ratio:.2f} | {name} | "
                "{soft_dem:.2f} | {soft_law:.2f} | {soft_err:+.0%} | {soft_ratio:.2f} | {dem_share:.2f} | "
                "{law_share:.2f} |",
    "profile_row": "| {name} | {ratio:.2f} | {z:.0f} | {dem:.3f} | {law:.3f} | {diff:+.3f} |",
    "split_both": "Driven less than {near:g} times its fundamental the twin is {near_mean:+.0f} % off on average "
                  "({near_n:d} runs), further above it {far_mean:+.0f} % ({far_n:d} runs).",
    "split_far": "Every run is driven at least {near:g} times its fundamental: the twin is {far_mean:+.0f} % off on "
                 "average.",
    "split_near": "Every run is driven less than {near:g} times its fundamental: the twin is {near_mean:+.0f} % off "
                  "on average.",
    "trend_row": "{ratio:.2f} at {f:g} Hz: {dem_share:.2f}, {law_share:.2f}",
    "wheat_beyond": "beyond the largest ratio these runs reach ({hi:.2f} times the DEM's own fundamental)",
    "wheat_within": "partly within the ratios these runs reach (up to {hi:.2f} times the DEM's own fundamental)",
    "trend_bed": "{bed} against {base}: {rows}",
    "hz1": "{v:.1f}",
    "own_bed": "{bed} ({n:d}: {shipped:.0f} %, {own:.0f} %; {f1:.1f} and {f1_fft:.1f} Hz; walls {walls:.0%})",
    "z_row": "{bed} {z:.2f}",
    "over_row": "{name} at {ratio:.2f}: {x:.2f}",
    "scatter_some": "The DEM's own scatter over packings (case: final settlement of each packing, mm, their "
                    "spread, and the law's error on each): {rows}.",
    "scatter_none": "Each case was run from one packing: the DEM's scatter over packings is not measured here.",
    "scatter_row": "{case}: {dem} ({spread:.0%}; {law})",
    "own_row": "| {name} | {own_ratio:.2f} | {dem:.2f} | {now:.2f} | {e_now:+.0%} | {own_now:.2f} | {own_err:+.0%} |",
    "still_row": "| {name} | {young:.0e} | {fill:.1f} | {still:.3f} | {share:.2%} |",
})
TEMPLATES = Templates(REPORT, ITEMS, not_numbers(r"\br\d\d\w*", r"\d+hz\w*", r"\bf1\b", r"\.h5\b"))


def main():
    res = analyse()
    N = numbers(res)
    text = TEMPLATES.render(N)
    write_page(PAGE, text)
    figure(res)
    print(text)
    print(summary_line("above.md", f"{N['n_runs']} soft DEM beds driven {N['ratio_lo']:.2g}-{N['ratio_hi']:.2g} "
                       f"times their fundamental: the shipped law {N['now_mean']:.0f} % off on average", True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
