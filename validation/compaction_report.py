"""The compaction law against the stored DEM runs and against the thesis' measurements.

    python3 validation/compaction_report.py            # all cases, full 15-minute protocol
    python3 validation/compaction_report.py --quick    # 30 s protocol holds
    python3 validation/compaction_report.py --json     # also print the cases as one JSON object

Writes validation/report/compaction.md and its figures validation/report/figures/compaction_*.png.

What is compared:

* every stored YADE run (validation/data/yade/*.h5, campaign/*.h5 and general/*.h5; a
  3 s campaign run supersedes the 1.5 s run of the same bin, frequency and Gamma, whose
  first 1.5 s it repeats exactly) against the layered model's DEM twin: the run's own
  scene (the YADE scene file it was made from, stored in the history) with ``[model]
  consolidation = "compaction"`` only, and the DEM's sphere count and measured fill,
  i.e. the shipped calibration (``sim.model.compaction.CALIBRATION`` and ``DENSEST``)
  and the model options it implies;
* the calibration and its leave-one-group-out cross-validation (each material, each
  frequency band, each bin and depth, the long holds left out in turn, refitted on the
  rest, predicted): validation/compaction_fit.py, from its cache of twin runs on a grid
  of the kinetics (validation/data/compaction_grid.npz);
* the DEM's own scatter (three packings of one case) beside the errors;
* the time to half the final settlement (DEM: from the per-cycle maximum of its
  settlement, the bed resting on the floor; the surface rises while the bed flies);
* the depth profile: the DEM's solid fraction in height bands before and after,
  as a volumetric strain, against the chain's per-layer compaction strain;
* the stiffness of the twin (the affine contact-law estimate) against the DEM's own
  measurement where one is stored (``validation/data/yade/*_stiffness.h5``);
* the Sec. 4.4 protocol at 23 / 30 / 48 Hz with the calibrated law (scenes
  ``wheat-protocol-*hz-compaction``: 15 steps held 15 minutes, wheat's k_A and measured
  densest state from the thesis, the rate parameters from the DEM fit) against the
  measured amplitudes of maximum settlement and the 30 mm maximum; the wedge-in rule
  beside it.

Every number in the page's prose is computed here (:func:`analyse`) and filled into
the templates (:data:`REPORT`, :data:`ITEMS`); tests/test_reports.py checks that no
number is typed into the templates.
"""

import argparse
import glob
import json
import math
import os
import sys
import time
import tomllib

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

from report_template import (report_path, summary_line, HEADER, HEADER_ITEMS, Pick, Seq, Templates, each,  # noqa: E402
                             not_numbers, provenance, span, write_page)

ROOT = os.path.dirname(HERE)
DATA = os.path.join(HERE, "data", "yade")
PAGE = report_path("compaction.md")
#: the page's check: mean and worst |relative error| of the final settlement over the predictions of
#: the leave-one-group-out cross-validation, the known misses left out (the former held-out acceptance;
#: the page's figures keep every prediction)
HELD_OUT_MEAN_TOL, HELD_OUT_WORST_TOL = 0.20, 0.35
#: DEM runs the law is known not to follow, and why (the page's "Where the law fails"): the check's
#: worst case leaves them out (they stay in every figure and table of the page); the test fails once
#: one of them is followed within the tolerance, so that the list cannot outlive its reason, and when
#: one of them is outside the kinds of :data:`MISS_KINDS`, so that the list cannot grow beyond them
_STIFF = ("a stiffer material near lift-off: the DEM's settlement does not fall monotonically with the stiffness "
          "(30 Hz, Gamma 1: E 5e7 Pa settles a quarter of the base bed's, E 1e8 Pa about half), so the strain "
          "factor, monotone in the stiffness, follows one stiff bed at the others' expense and a fold without it "
          "cannot learn it")
_COLLAPSE = ("the poured bed collapses in its first cycles at Gamma 0.3 and then stops (both packings stored): a "
             "one-time collapse of the poured structure, which a law driven by the drive, damped by the strain "
             "factor at so weak a drive, does not have")
_BRACED = ("a deep narrow bed whose walls carry most of its weight at rest (the DEM's floor takes about a quarter): "
           "the twin has no wall friction in its dynamics, so its long column of layers rings and compacts at Gamma 1 "
           "about as much as at Gamma 2, while the DEM's braced column compacts half as much there; the "
           "thesis' friction dampers against the container freeze the twin instead (the page's numbers)")
KNOWN_MISSES = {
    "r20y5e7_30hz_gamma1": _STIFF,
    "r20y5e7_30hz_gamma1_seed2": _STIFF,
    "r20y5e7_60hz_gamma1": _STIFF,
    "r20y5e7_60hz_gamma1.5": _STIFF,
    "r20y1e8_30hz_gamma1": _STIFF,
    "r20y1e8_30hz_gamma1_seed2": _STIFF,
    "r27y5e7_30hz_gamma1": _STIFF,
    "r20_30hz_gamma0.3": _COLLAPSE,
    "r20_30hz_gamma0.3_seed2": _COLLAPSE,
    "r20deep_30hz_gamma1": _BRACED,
}
#: the kinds of run a known miss may be: a stiffer material than the base at Gamma 1.5 or less, the
#: slowest drive (Gamma below 0.35), or a bed braced by its walls (the DEM's floor carries less than a
#: third of the weight at rest: Janssen's saturation; the tall r27 bed's floor carries 0.45)
BASE_YOUNG = 1e7
BRACED_FLOOR_RATIO = 1.0 / 3.0
MISS_KINDS = {
    "stiffer material near lift-off": lambda run: run["young"] > BASE_YOUNG and run["gamma"] <= 1.5,
    "slowest drive": lambda run: run["gamma"] < 0.35,
    "bed braced by its walls": lambda run: run["floor_force_ratio"] < BRACED_FLOOR_RATIO,
}
#: the cross-validation's acceptance (reported, met or not): final settlement mean and worst, the
#: settlement curve's RMS over the DEM's final, the long holds at 25 / 50 / 100 % of their duration,
#: the depth profile per band (strain)
CV_MEAN_TOL, CV_WORST_TOL, CURVE_TOL, HOLD_TOL, PROFILE_TOL = 0.10, 0.20, 0.20, 0.20, 0.02
FIGURES = report_path("figures")
#: measured (Table 4-2; floor amplitudes, Sec. 4.4) and the thesis' maximum settlement (Sec. 4.5)
MEASURED_AMPLITUDE = {23: 0.78e-3, 30: 0.44e-3, 48: 0.39e-3}
MEASURED_MAX = 30e-3
#: measured fundamental of the wheat column (Table 6-2)
MEASURED_WHEAT_F1 = 3.5
#: the fraction of its final value at which a protocol's settlement counts as "at its maximum"
AT_MAXIMUM = 0.95
FIT_KEYS = ("x0", "shape", "x1", "strain_ref")
#: how many long holds the acceptance asks for
HOLDS_ASKED = 4
#: where the long holds are compared, as percentages of their duration
HOLD_POINTS = Seq([25, 50, 100], sep=" / ")
#: the kinds of groups the cross-validation leaves out, in the table's order
CV_KINDS = ("material", "frequency", "bin", "hold")


# ----------------------------------------------------------------------------- DEM runs
def dem_runs():
    """name -> run dict of every stored shaken DEM run (see the module doc for duplicates)."""
    import h5py

    from compaction_fit import groups_of

    found = {}
    paths = (glob.glob(os.path.join(DATA, "*.h5")) + glob.glob(os.path.join(DATA, "campaign", "*.h5"))
             + glob.glob(os.path.join(DATA, "general", "*.h5")))
    for path in sorted(paths):
        with h5py.File(path, "r") as f:
            y = f["yade"].attrs
            if "frequency" not in y or "settlement" not in f["observables"]:
                continue
            obs = f["observables/settlement"]
            run = {"name": os.path.basename(path)[:-3], "path": os.path.relpath(path, ROOT),
                   "toml": f["scene"].attrs["toml"], "frequency": float(y["frequency"]),
                   "gamma": float(y["gammas"][0]), "amplitude": float(y["amplitudes"][0]),
                   "duration": float(y["vibration_duration"]), "seed": int(y["seed"]),
                   "count": int(y["particle_count"]), "time": obs["time"][:], "settlement": obs["value"][:],
                   "final": float(y["settlement"]), "fill": float(y["surface_height_before"]),
                   "bin_diameter": float(y["bin_diameter"]), "particle_diameter": float(y["particle_diameter"]),
                   "campaign": os.path.basename(os.path.dirname(path)) in ("campaign", "general"),
                   "floor_force_ratio": float(y.get("floor_force_ratio_before", float("nan"))),
                   "wall_time": float(y.get("wall_time", 0.0)),
                   "solid_fraction": (float(y["solid_fraction_before"]), float(y["solid_fraction_after"])),
                   "angles": {k: (float(y[f"structure_angle_{k}_before"]), float(y[f"structure_angle_{k}_after"]))
                              for k in ("mean", "median", "load_weighted")}}
            if "solid_fraction_bands" in f["yade"]:
                b = f["yade/solid_fraction_bands"]
                run["bands"] = (b["band_bottom"][:], b["band_top"][:], b["value"][:])
        data = tomllib.loads(run["toml"])
        run.update(friction=float(data["material"].get("friction_angle", 25.0)),
                   en=float(data["dem"].get("en", 0.5)), young=float(data["dem"].get("young", 1e7)))
        run["groups"] = groups_of(run)
        key = run["name"]
        if key in found and found[key]["campaign"] and not run["campaign"]:
            continue
        found[key] = run
    return found


def per_cycle_max(run):
    """(cycles, settlement) at the end of each drive cycle: the largest value in the cycle."""
    t, s, f = run["time"], run["settlement"], run["frequency"]
    n = int(math.floor(run["duration"] * f + 1e-9))
    cyc = np.arange(1, n + 1)
    out = np.array([np.max(s[(t > (k - 1) / f) & (t <= k / f)], initial=-np.inf) for k in cyc])
    return cyc, out


def t_half(times, values, final):
    """First time the series reaches half of ``final`` (s), or None."""
    hit = np.nonzero(np.asarray(values) >= 0.5 * final)[0]
    return float(times[hit[0]]) if hit.size and final > 0 else None


# ----------------------------------------------------------------------------- twins
def twin_scene(run, sets=()):
    """The DEM run's own scene with consolidation = "compaction" (and ``sets``)."""
    from sim.scene.load import dump_toml, scene_from_text

    data = tomllib.loads(run["toml"])
    data.setdefault("model", {})["consolidation"] = "compaction"
    # the bed the DEM had: its sphere count and the fill it was measured at
    data["dem"]["count"] = run["count"]
    data["dem"]["measured_fill"] = run["fill"]
    data["run"]["duration"] = run["duration"]
    data["run"]["record_interval"] = min(0.25 / run["frequency"], data["run"].get("record_interval", 1.0))
    return scene_from_text(dump_toml(data), run["name"], list(sets))


def model_run(run, sets=(), record=()):
    from sim.integrate import simulate

    extra = [f"run.record={json.dumps(list(record))}"] if record else []
    sim, out = simulate(twin_scene(run, list(sets) + extra))
    return sim, out


def cross_validation(runs):
    """The grid fit on every case and the leave-one-group-out folds (validation/compaction_fit.py)."""
    import compaction_fit

    t0 = time.perf_counter()
    res = compaction_fit.analyse(runs)
    res["wall"] = time.perf_counter() - t0
    return res


def depth_profile(run, sim, out):
    """(band centres m, DEM strain, model strain) of the run's height bands, or None."""
    if "bands" not in run or "consolidation" not in out:
        return None
    bottom, top, sf = run["bands"]
    first = sf[0]
    last = sf[-1]
    heights = sim.chain.height
    strain = out["consolidation"][-1] / sim.chain.thickness
    rows = []
    for lo, hi, a, b in zip(bottom, top, first, last):
        sel = (heights >= lo) & (heights < hi)
        if not (np.isfinite(a) and np.isfinite(b)) or not sel.any():
            continue
        rows.append((0.5 * (lo + hi), 1.0 - a / b, float(np.mean(strain[sel]))))
    return rows or None


def cv_errors(cv):
    """case name -> {kind: relative error of the final settlement when its group of that kind was left out}."""
    out = {}
    for fold in cv["folds"]:
        for e in fold["cases"]:
            out.setdefault(e["name"], {})[fold["kind"]] = e
    return out


def case_rows(runs, sets=(), cv=None):
    rows = []
    held = cv_errors(cv) if cv else {}
    for name, r in sorted(runs.items()):
        t0 = time.perf_counter()
        sim, out = model_run(r, sets, record=("consolidation",))
        wall = time.perf_counter() - t0
        cyc, dem_curve = per_cycle_max(r)
        model_final = float(out["settlement"][-1])
        _, wedge = model_run(r, list(sets) + ['model.consolidation="wedge-in"', 'model.contact="unilateral"',
                                              'model.damping="viscous"', 'model.damping_reference="relative"',
                                              f"model.restitution={tomllib.loads(r['toml']).get('dem', {}).get('en', 0.5)!r}"])
        rows.append({
            "name": name, "held_out": name in held, "cv": held.get(name, {}), "groups": r["groups"],
            "frequency": r["frequency"], "gamma": r["gamma"], "amplitude": r["amplitude"], "young": r["young"],
            "dem_wall": r["wall_time"],
            "duration": r["duration"], "seed": r["seed"], "dem_settlement": r["final"],
            "layered_settlement": model_final, "rel_error": (model_final - r["final"]) / r["final"],
            "wedge_settlement": float(wedge["settlement"][-1]),
            "dem_t_half": t_half(cyc / r["frequency"], dem_curve, r["final"]),
            "layered_t_half": t_half(out["time"], out["settlement"], model_final),
            "fill": r["fill"], "bin_diameter": r["bin_diameter"], "particle_diameter": r["particle_diameter"],
            "layers": sim.chain.n, "wall": wall, "profile": depth_profile(r, sim, out),
            "dem_curve": (cyc / r["frequency"], dem_curve), "model_curve": (out["time"], out["settlement"])})
    return rows


def structure_angles(runs):
    """The DEM's contact angles before and after shaking against the twin's theta relations.

    Per run (3 s or longer, seed 1): the central solid fraction before and after gives the
    closure fraction q = 1 - phi_before / phi_after; ``density`` predicts the change of
    Eq. (4-26)'s theta from the particle-to-bulk density ratio 1 / phi, ``contact``
    tan(theta) = (1 - q) tan(theta0) (sim.model.consolidation.stiffness_table); the DEM's
    change is that of its load-weighted contact-normal angle above the horizontal (the
    angle of the contacts that carry the weight) and of the mean.
    """
    from sim.model.packing import RATIO_DENSEST, RATIO_LOOSEST, structure_angle_from_ratio

    rows = []
    for r in runs.values():
        a, b = r["solid_fraction"]
        if b <= a:
            continue
        q = 1.0 - a / b
        th = [structure_angle_from_ratio(min(max(1.0 / phi, RATIO_DENSEST), RATIO_LOOSEST)) for phi in (a, b)]
        lw = r["angles"]["load_weighted"]
        contact = math.degrees(math.atan((1.0 - q) * math.tan(math.radians(lw[0]))))
        rows.append({"name": r["name"], "q": q, "dem_lw": lw, "dem_mean": r["angles"]["mean"],
                     "d_dem": lw[1] - lw[0], "d_dem_mean": r["angles"]["mean"][1] - r["angles"]["mean"][0],
                     "d_density": th[1] - th[0], "d_contact": contact - lw[0], "theta_density": th})
    d = np.array([x["d_dem"] for x in rows])
    return {"rows": rows, "n": len(rows), "rising": int(np.sum(d > 0)),
            "d_dem_mean": float(np.mean(d)), "d_density_mean": float(np.mean([x["d_density"] for x in rows])),
            "d_contact_mean": float(np.mean([x["d_contact"] for x in rows])),
            "d_dem_mean_angle": float(np.mean([x["d_dem_mean"] for x in rows])),
            "lw_before": span([x["dem_lw"][0] for x in rows]), "lw_after": span([x["dem_lw"][1] for x in rows]),
            "theta_density_before": span([x["theta_density"][0] for x in rows])}


def twin_moduli():
    """(scene name, affine modulus M in Pa) of the YADE scenes' twins."""
    from sim.model.compaction import TWIN_COORDINATION, TWIN_SOLID_FRACTION, twin_modulus
    from sim.scene.load import load_scene

    out = []
    for path in sorted(glob.glob(os.path.join(ROOT, "yade_scripts", "scenes", "*.toml"))):
        sc = load_scene(path, ["run.duration=1.0"])
        out.append((os.path.basename(path)[:-5], twin_modulus(sc.section("dem"), sc.get(
            "material.solid_fraction", TWIN_SOLID_FRACTION), sc.get("material.coordination_number",
                                                                    TWIN_COORDINATION))))
    return out


def stiffness_checks():
    """Twin stiffness (affine) against the DEM's own measurement, per stored stiffness file."""
    import h5py

    from sim.model.compaction import TWIN_COORDINATION, TWIN_SOLID_FRACTION, twin_modulus
    from sim.modes import natural_modes
    from sim.model.chain import build_chain

    out = []
    for path in sorted(glob.glob(os.path.join(DATA, "*_stiffness.h5")) + glob.glob(os.path.join(DATA, "stiffness",
                                                                                                "*.h5"))):
        with h5py.File(path, "r") as f:
            y = dict(f["yade"].attrs)
            scene_toml = f["scene"].attrs["toml"] if "scene" in f else None
        if scene_toml is None:
            continue
        from sim.scene.load import scene_from_text

        sc = scene_from_text(scene_toml, os.path.basename(path), ["run.duration=1.0", "excitation.gamma=[0.5]"]
                             if "frequency" not in tomllib.loads(scene_toml).get("excitation", {}) else
                             ["run.duration=1.0"])
        chain = build_chain(sc)
        f1 = math.sqrt(max(natural_modes(chain.mass, chain.stiffness, count=1, vectors=False).omega2[0], 0)) / (
            2 * math.pi)
        m_twin = twin_modulus(sc.section("dem"), sc.get("material.solid_fraction", TWIN_SOLID_FRACTION),
                              sc.get("material.coordination_number", TWIN_COORDINATION))
        m_affine = twin_modulus(sc.section("dem"), sc.get("material.solid_fraction", TWIN_SOLID_FRACTION),
                                sc.get("material.coordination_number", TWIN_COORDINATION), correction=1.0)
        out.append({"name": os.path.basename(path)[:-3], "m_twin": m_twin, "f1_twin": f1, "m_affine": m_affine,
                    "m_dem": float(y["modulus_unloading"]), "m_dem_loading": float(y["modulus"]),
                    "m_dem_f": float(y["modulus_from_frequency"]), "f1_dem": float(y["fundamental_frequency"]),
                    "floor_share": float(y["floor_share"])})
    return out


def protocol(quick, hold=None, freqs=None):
    """The compaction protocol scenes at ``freqs`` (default all three) -> per-frequency summary."""
    from sim.integrate import simulate
    from sim.scene.load import load_scene

    rows = []
    for f in sorted(MEASURED_AMPLITUDE) if freqs is None else freqs:
        sets = []
        if quick or hold:
            hold = hold or 30.0
            sets = [f"excitation.hold={hold!r}", f"run.duration={15 * hold + 15 * 3.0 / f + 1.0!r}"]
        sc = load_scene(f"wheat-protocol-{f}hz-compaction", sets)
        t0 = time.perf_counter()
        sim, out = simulate(sc)
        wall = time.perf_counter() - t0
        ex = sc.section("excitation")
        amps = ex["amplitudes"]
        hold = ex["hold"][0] if isinstance(ex["hold"], list) else ex["hold"]
        ramp = ex.get("ramp_time") or 3.0 / f
        ends = np.cumsum(np.full(len(amps), hold + ramp))
        s = out["settlement"]
        at_end = np.interp(np.minimum(ends, out["time"][-1]), out["time"], s)
        top = float(at_end.max())
        k = int(np.argmax(at_end >= AT_MAXIMUM * top)) if top > 0 else None
        rows.append({"frequency": f, "hold": hold, "steps_run": sim.step, "wall": wall,
                     "max_settlement": top, "amplitude_at_max": amps[k] if k is not None else float("nan"),
                     "measured_amplitude": MEASURED_AMPLITUDE[f], "at_end": at_end, "amps": np.array(amps),
                     "gamma_at_max": (amps[k] if k is not None else float("nan")) * (2 * math.pi * f) ** 2 / 9.81})
    return rows


# ----------------------------------------------------------------------------- report
REPORT = [
    "# The compaction law against DEM and against the measured wheat",
    "{header}",
    "The thesis' wedge-in rule, run on the same twins (contact dashpots, unilateral contact, its densest state "
    "from Eq. 4-26), misses the DEM's final settlement by {wedge_err:.0%} on average: its settlement is "
    "{wedge_span:.2f} times the DEM's "
    "(validation/report/yade.md: with the thesis' own options it settles far less than YADE in every run). "
    "`model.consolidation = \"compaction\"` (sim.model.compaction) replaces it by a rate law driven by each "
    "layer's cyclic stress ratio, computed by the chain itself, toward a densest solid fraction of the "
    "material. Each DEM run is predicted by its twin: the run's own scene file with `consolidation = "
    "\"compaction\"` and nothing else in `[model]`, and the bed the DEM had (its sphere count and its measured "
    "fill, `dem.count` and `dem.measured_fill`). {n_cases:d} stored DEM runs: {n_materials:d} materials, "
    "{n_freqs:d} frequency bands, {n_bins:d} bins and depths, {n_holds:d} long holds.",
    "## Cross-validation by groups",
    "Each case is predicted by the law refitted without its group: leaving out each material, each frequency "
    "band, each bin and depth, and the long holds, in turn (validation/compaction_fit.py: the kinetics on a grid, "
    "the densest state by least squares, the cache of twin runs in validation/data/compaction_grid.npz). Over "
    "all {n_pred:d} predictions: final settlement mean |error| {cv_mean:.1%}, worst {cv_worst:.1%} "
    "({cv_worst_name}, its {cv_worst_kind} left out); the settlement curve (RMS over the run over the DEM's "
    "final) worst {curve_worst:.1%}, mean {curve_mean:.1%}. Each prediction carries a band of {band_z:g} times the "
    "RMS error of the cases its fold was fitted on (half-width {band_lo:.1%}-{band_hi:.1%}): {inside:d} of "
    "{n_pred:d} held-out DEM runs fall inside it. The acceptance asks {accept_cv_mean:.0%} and "
    "{accept_cv_worst:.0%} for the final settlement, {accept_curve:.0%} for the curve: {cv_ok:met|not met} for "
    "the final settlement, {curve_ok:met|not met} for the curve. {seed_text} {sens_text}{missing_text}",
    "| left out | cases | mean error | worst error | worst curve RMS | kinetics node (kinetics, x0, B, x1, eps_ref) | densest "
    "fraction, friction slope, restitution slope |\n|---|---|---|---|---|---|---|\n{fold_table}",
    "## Every case",
    "DEM against the shipped calibration (fitted on every case) and against the cross-validation's predictions "
    "(the error with the case's material, frequency band, bin left out).",
    "| case | f (Hz) | Gamma | A (mm) | shaken (s) | bin D (mm) | d (mm) | fill (mm) | layers | DEM (mm) | "
    "layered (mm) | error | material out | band out | bin out | DEM t1/2 (s) | layered t1/2 (s) |\n"
    "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n{case_table}",
    "![settlement against time](figures/compaction_time.png)\n\n"
    "![final settlement, layered against DEM](figures/compaction_parity.png)",
    "## What drives it: cycles, time or stroke",
    "At the same Gamma the r27 bin was shaken at {evidence_freqs} Hz. If compaction went with the number of "
    "cycles, the three runs would agree after the same number of cycles; with time, at the same time; with the "
    "floor's travel (4 A per cycle, A falling as 1 / f^2), after the same travel. The DEM's settlement (per-cycle "
    "maximum) after {evidence_cycles:d} cycles, after {evidence_time:.2f} s and after the travel of {evidence_cycles:d} "
    "cycles at {evidence_fhi:g} Hz, and the spread of the three (standard deviation over mean):",
    "| Gamma | after the same cycles (mm) | spread | at the same time (mm) | spread | after the same travel (mm) | spread |",
    "|---|---|---|---|---|---|---|",
    "{evidence_table}",
    "{evidence_text}",
    "## Long holds",
    "{hold_text}",
    "{hold_summary}",
    "## Where the law fails",
    "{fails_text}",
    "{collapse_text}",
    "{braced_text}",
    "## Calibration",
    "{refit_text}",
    "The shipped values: {shipped}; densest fraction {dens_fraction:.4f} {dens_friction:+.4f} (tan phi - tan {ref_angle:g} "
    "deg) {dens_restitution:+.4f} (en - {ref_en:g}). Kinetics {kinetics}, tau0 {tau0:g} cycle, stress ratio against "
    "{reference}.",
    "## Depth profile",
    "The DEM's solid fraction in fixed height bands (central region) before and after shaking, as a "
    "volumetric strain, against the chain's per-layer compaction strain in the same bands: "
    "{profile_text}",
    "{profile_summary}",
    "![depth profile](figures/compaction_depth.png)",
    "## Structure angle",
    "{angle_text}",
    "## Stiffness of the twin",
    "{stiffness_text}",
    "## The Sec. 4.4 protocol with the calibrated law",
    "The scenes `wheat-protocol-{{23,30,48}}hz-compaction` take from the thesis the wheat (bulk and particle "
    "density, the static k_A, {wheat_layers:d} layers in the fill) and the measured densest state (max bulk density, a "
    "largest layer strain of {wheat_strain:.1%}); from the DEM fit they take the rate parameters "
    "(tau0, X0, beta, X1). Holds of {hold:g} s per step{quick: (quick run; the full page holds as the experiment)|}.",
    "| f (Hz) | amplitude at maximum, ours (mm) | measured (mm) | difference | floor Gamma there | "
    "maximum settlement (mm) | thesis (mm) | wall time (s) |\n|---|---|---|---|---|---|---|---|\n{protocol_table}",
    "{protocol_text}",
    "Why the protocol fails where the DEM runs agree: with the thesis' static k_A the wheat column's "
    "fundamental is {wheat_f1:.2f} Hz (the thesis measured {wheat_f1_measured:g} Hz, Table 6-2), so at "
    "{f_lo:d}-{f_hi:d} Hz it is driven far above its resonance: the floor shakes under a column that barely "
    "moves, and the stress ratio that drives compaction stays below the floor's Gamma except near the floor. "
    "The DEM beds ring at {dem_f1:.0f} Hz and move with the floor, so X is close to Gamma there. The law, "
    "fitted where the two agree, then needs several times the measured amplitude in the soft wheat column, "
    "and its settlement is still rising at the last step. The measured compaction at a floor Gamma near "
    "{gamma_meas:.1f} says that the real bin did not behave as that soft column: what is missing is not the "
    "rate law but the way the bin's shaking reaches the grain (a stiffer dynamic bed, or the walls that move "
    "with the floor and shear the grain beside them; damping_reference = \"container\" with wall friction "
    "alone does not supply it). The rate law is therefore shipped as the twins' and the `-compaction` "
    "scenes' consolidation; the physical wheat scenes keep wedge-in until this is resolved.",
    "![protocol](figures/compaction_protocol.png)",
    "## Cost",
    "The twin runs took {twin_wall:.2f} s in all ({n_cases} runs); the DEM runs they reproduce took "
    "{dem_hours:.2f} CPU hours.",
]

ITEMS = dict(HEADER_ITEMS)
ITEMS.update({
    "case": "| {name} | {frequency:g} | {gamma:.3g} | {amp_mm:.3f} | {duration:.1f} | {bin_mm:.0f} | {d_mm:g} | "
            "{fill_mm:.1f} | {layers:d} | {dem_mm:.2f} | {lay_mm:.2f} | {rel_error:+.1%} | {cv_material} | "
            "{cv_frequency} | {cv_bin} | {dem_th} | {lay_th} |",
    "fold": "| {kind} {group} | {n:d} | {mean:.1%} | {worst:.1%} | {curve_rms_worst:.1%} | {kinetics}, {x0:g}, {shape:g}, "
            "{x1:g}, {strain_ref:g} | {fr:.4f}, {fs:+.4f}, {rs:+.4f} |",
    "hold": "{name} ({frequency:g} Hz, Gamma {gamma:g}, {duration:.0f} s, {cycles:d} cycles), predicted with the long "
            "holds left out: at {points} % of the hold {e25:+.1%} / {e50:+.1%} / {e100:+.1%}; curve RMS "
            "{rms:.1%}.",
    "hold_summary": "Worst |error| at {points} % of the {n:d} long holds stored: {hold_worst:.1%} (acceptance "
                    "{hold_tol:.0%} on at least {holds_asked:d} holds: {hold_ok:met|not met}).",
    "no_hold": "No long hold is stored yet (validation/make_yade_runs.py general-holds).",
    "missing": " Not yet in the grid cache (run `python3 validation/compaction_fit.py --grid`): {names}.",
    "proto": "| {frequency:d} | {amp_mm:.3f} | {meas_mm:.2f} | {amp_diff:+.0%} | {gamma_at_max:.2f} | "
             "{max_mm:.1f} | {thesis_mm:.0f} | {wall:.1f} |",
    "stiff": "{name}: the affine estimate M = {m_affine:.3g} Pa; the twin's (corrected by "
             "TWIN_STIFFNESS_CORRECTION) M = {m_twin:.3g} Pa and fundamental f1 = {f1_twin:.0f} Hz; the DEM's "
             "gravity-step test (yade_scripts/stiffness.py): M = {m_dem:.3g} Pa unloading ({m_dem_loading:.3g} Pa "
             "loading, with contact slip), {m_dem_f:.3g} Pa from its ringing at f1 = {f1_dem:.0f} Hz; affine / DEM "
             "unloading modulus {ratio:.2f}, twin / DEM {twin_ratio:.2f}. The floor took {floor_share:.0%} of the extra weight, the walls the "
             "rest: the DEM bed is braced by wall friction, which the per-area twin can only carry as a stiffer "
             "spring; the twin's correction is the mean ratio of the two bins.",
    "angles": "Over {n:d} shaken DEM runs the load-weighted contact-normal angle (above the horizontal) goes from "
              "{lw_before:.1f} deg before to {lw_after:.1f} deg after shaking; it rises in {rising:d} of {n:d}, by "
              "{d_dem_mean:+.2f} deg on average (the mean angle of all contacts by {d_dem_mean_angle:+.2f} deg). For "
              "the same densification (the central solid fraction before and after), `theta_relation = \"density\"` "
              "(Eq. 4-26) predicts {d_density_mean:+.2f} deg and `\"contact\"` (Ch. 5, tan theta falls with the "
              "layer spacing) {d_contact_mean:+.2f} deg. The DEM supports {supported:`density`, the default of the physical scenes|`contact`, "
              "not the physical scenes' default `density`}. Eq. 4-26's own angle for the poured DEM beds is {theta_density_before:.1f} deg, above the "
              "DEM's load-weighted angle: the relation's change, not its level, is what the chain uses "
              "(stiffness_table adds the change to the scene's theta).",
    "no_stiff": "No stiffness measurement of the DEM is stored yet (validation/data/yade/stiffness/); "
                "the twin's affine moduli: {moduli}.",
    "refit": "The fit on all {cases:d} cases picks the kinetics node {kinetics}, x0 {x0:g}, B {shape:g}, x1 {x1:g}, "
             "eps_ref {strain_ref:g} (the strain amplitude's reference{strain_off:, off|}) of "
             "the grid ({n_nodes:d} nodes of two kinetics: the drive on the time scale, knight, or on the rate, "
             "knight-rate; {n_strain:d} of them with the strain-amplitude factor; {n_best:d} run on every case: the later runs only at the nodes within {prune:g} "
             "times the best cost on the runs before them) and "
             "the densest fraction {fr:.4f} {fs:+.4f} (tan phi - tan {ref_angle:g} deg) {rs:+.4f} (en - {ref_en:g}); cost {cost:.3g} "
             "(fit and folds from the cache in {wall:.1f} s). {ship_note:The shipped set is this fit.|The shipped set "
             "differs from this fit (regenerate the cache and update sim.model.compaction).}",
    "sens": "The twin's own sensitivity: moving the shipped densest fraction by +-{delta:.0e}, far below what the "
            "fit resolves, moves a twin's final settlement by {sens_mean:.2%} on average (half the range over the "
            "three) and by {sens_worst:.1%} at worst ({sens_name}, Gamma {sens_gamma:g}; {n_near:d} runs by more than "
            "{sens_tol:.0%}: {moved}): the chain's bouncing (layers that lift off and land) is not smooth in its "
            "parameters, but this scatter is small beside the errors above.",
    "seeds": "The DEM's own scatter over {n:d} packings of one case ({case}: {names}): {spread:.1%} (standard "
             "deviation over mean of the final settlement), beside the errors above.",
    "no_seeds": "The DEM's own scatter (other packings of {case}) is not stored yet: only {names}.",
    "profile": "{name}: bands at {heights} mm, DEM strain {dem}, layered {lay}.",
    "fails": "The stiffer beds. The chain sees stiffer contacts only through its dynamics, and at these drives "
             "every bed moves with the floor (the DEM beds ring far above the drive), so the stress ratio alone "
             "settles nearly the same whatever the stiffness. Near Gamma {liftoff:g}, where a bed no longer lifts off, the "
             "high-cycle accumulation models (Niemunis, Wichtmann & Triantafyllidis 2005) have compaction go with "
             "the cyclic strain amplitude (stress over stiffness), which the law's factor min(1, (eps / eps_ref)^2) "
             "on B carries (a landing's strain falls only as the square root of the stiffness). Each stiff run "
             "against the base bed ({young_base:g} Pa) at the same bin, drive and seed, the law without the factor "
             "(`strain_ref` off), the shipped law, and the law refitted with the run's material left out:\n\n"
             "| run | E (Pa) | f (Hz) | Gamma | seed | DEM (mm) | base bed, DEM (mm) | law without the factor (mm) | "
             "shipped law (mm) | error | material out |\n|---|---|---|---|---|---|---|---|---|---|---|\n{stiff_rows}\n\n"
             "{mono_text} {term_text} The fit is robust (Cauchy loss, scale {robust:.0%}) so that a case it cannot "
             "follow does not set the parameters of every other; every case is kept in every figure.",
    "stiff_row": "| {name} | {young:g} | {frequency:g} | {gamma:g} | {seed:d} | {dem:.2f} | {dem_base} | {lay_off:.2f} | "
                 "{lay:.2f} | {err:+.0%} | {err_cv} |",
    "mono": "At {f:g} Hz, Gamma {gamma:g}, r20, the DEM settles {by_young} (mean over the packings stored): "
            "{monotone:falling with the stiffness, as a factor of the strain amplitude has it|not monotone in the "
            "stiffness, which no factor of the strain amplitude (monotone in the stiffness at one drive) can follow: "
            "at Gamma {liftoff:g} a bed is at the edge of lift-off, where small differences decide whether its layers fly}.",
    "fails_term": "The shipped law scales B by that factor with eps_ref {eps_ref:g}.",
    "fails_noterm": "The strain-amplitude factor (`compaction.strain_ref`) is in the law, but the fit does not choose it.",
    "collapse": "The slowest drive: {name} (Gamma {gamma:g}; {err:+.0%} with the shipped fit, {err_cv:+.0%} at worst "
                "held out). The DEM bed settles {dem_early:.2f} mm in its first {cycles:d} cycles and then no more "
                "({dem:.2f} mm at the end of {duration:g} s), while the same bed at Gamma {gamma_b:g} settles "
                "{dem_b_early:.2f} mm in those cycles and creeps on to {dem_b:.2f} mm.{other_seeds} The first cycles of any drive "
                "collapse the loose poured structure, and at Gamma {gamma:g} nothing follows: a one-time collapse, "
                "not a rate, which a law driven by the drive cannot give at so weak a drive (the law: "
                "{lay_early:.2f} mm after those cycles, {lay:.2f} mm at the end).",
    "collapse_seed": " From the packing of seed {seed:d} the same drive settles {early:.2f} mm in those cycles and "
                     "{final:.2f} mm at the end ({err:+.0%} with the shipped fit): {again:the same collapse, so it is the "
                     "drive's, not one packing's event|no such collapse, so it is one packing's event}.",
    "braced": "The bed braced by its walls: {name} ({err:+.0%} with the shipped fit, {err_cv:+.0%} at worst held "
              "out; at Gamma {gamma_b:g} {err_b:+.0%}). Its DEM floor carries {ratio:.2f} of the weight at rest (the "
              "tall r27 bed's {ratio_tall:.2f}): the walls hold the rest by friction, and the column, {fill:.0f} mm of "
              "spheres in a {diameter:.0f} mm bin, compacts {dem_strain:.1%} of its fill at Gamma {gamma:g} "
              "({dem_strain_b:.1%} at Gamma {gamma_b:g}). The twin's chain has no wall friction in its dynamics: its "
              "drive X over the last drive cycle runs {x_lo:.1f}-{x_hi:.1f} through the upper {upper:.0%} of the column at "
              "Gamma {gamma:g} (a shallow bed's is Gamma), and it settles {lay:.2f} mm ({of_room:.0%} of the room the law gives it, "
              "the sum of q_max; {lay_b:.2f} mm at Gamma {gamma_b:g}) against the DEM's {dem:.2f} mm. With the thesis' friction dampers acting against the container "
              "(`model.damping = \"friction\"`, `damping_reference = \"container\"`) the same twin moves "
              "with the bin and settles {lay_frozen:.2f} mm. The DEM lies between the two: a wall-friction "
              "component calibrated on the DEM's wall load is what the twin needs, not a change of the law.",
    "no_fails": "Every material the DEM campaign holds is within the stiffness the law was fitted on.",
    "evidence": "| {gamma:g} | {cycles} | {sp_cycles:.0%} | {time} | {sp_time:.0%} | {travel} | {sp_travel:.0%} |",
    "evidence_text": "The travel is refuted at every Gamma (spread {travel_lo:.0%}-{travel_hi:.0%}). Below Gamma "
                     "{gamma_split:g} the cycles collapse the runs better than time ({cycles_lo_mean:.0%} against "
                     "{time_lo_mean:.0%} on average); above it the runs near their plateau within tens of cycles, "
                     "and a plateau reached early agrees on any clock: cycles {cycles_hi_mean:.0%}, time "
                     "{time_hi_mean:.0%}. The law counts cycles (its time scale tau0 and its reduced age are in "
                     "cycles), as the slow drives, where the kinetics shows, ask.",
    "profile_summary": "Over all {n_bands:d} bands of {n_runs:d} runs (the shipped calibration), |layered - DEM| is "
                       "{dev_mean:.3f} strain on average and {dev_worst:.3f} at worst; {within:d} of {n_bands:d} bands "
                       "are within {tol:.2f} (acceptance: every band; {profile_ok:met|not met}). The DEM's own scatter "
                       "per band over its seeds ({seed_cases}) is {seed_sd:.3f} strain (standard deviation, mean over "
                       "bands; worst band {seed_sd_worst:.3f}): a band's tolerance is about {tol_in_sd:.1f} of the "
                       "DEM's own standard deviations, so that even an exact law would find about {noise_within:.0%} of the bands within "
                       "it ({noise_bands:.0f} of {n_bands:d}, each band scattering as the seeds' bands do). The bands are the central region below the surface layer: "
                       "their mean strain is {bias:+.3f} from the whole bed's (settlement over fill; mean over the "
                       "runs), which is what the chain's layers share out, so part of the gap is that difference. The "
                       "profile's shape (each run's bands about their own mean) differs by {shape_mean:.3f} on average "
                       "and {shape_worst:.3f} at worst; {shape_within:d} of {n_bands:d} bands within {tol:.2f}.",
    "proto_text": "The amplitude at maximum is the first step at whose end the settlement reaches {at_max:.0%} "
                  "of the protocol's largest. Amplitudes within {amp_tol:.0%} of the measured ones: {amp_ok:d} "
                  "of {n:d}; maximum settlement within {max_tol:.0%} of the thesis' value: {max_ok:d} of {n:d}.",
})

NOT_NUMBERS = not_numbers(r"min\(1, \(eps / eps_ref\)\^2\)", r"Triantafyllidis 2005", r"4 A per cycle", r"1 / f\^2", r"\bx[01]\b", r"\br\d\d\w*", r"\bt1/2\b", r"\bf1\b", r"\d+hz", r"wedge-in", r"tau0", r"X0", r"X1",
                          r"23,30,48", r"Sec\. \d\.\d", r"compaction_\w+")
TEMPLATES = Templates(REPORT, ITEMS, NOT_NUMBERS)


def _fmt_th(v):
    return "-" if v is None else f"{v:.2f}"


def _refs():
    """The reference friction angle (deg) and restitution of the densest-state terms."""
    from sim.model.compaction import DENSEST, FRICTION_REF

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
    folds = [dict(f, n=len(f["cases"]), fr=f["densest"][0], fs=f["densest"][1], rs=f["densest"][2], **f["node"])
             for f in sorted(cv["folds"], key=lambda f: (CV_KINDS.index(f["kind"]), f["group"]))]
    node, dens = cv["node"], cv["densest"]
    return {
        "n_pred": len(preds), "band_z": compaction_fit.BAND_Z, "band_lo": min(e["band"] for e in preds),
        "band_hi": max(e["band"] for e in preds), "inside": sum(e["inside"] for e in preds),
        "cv_mean": float(np.mean(errs)), "cv_worst": float(np.max(errs)),
        "cv_worst_name": worst[0]["name"], "cv_worst_kind": worst[1], "curve_worst": float(np.max(rms)),
        "curve_mean": float(np.mean(rms)), "accept_cv_mean": CV_MEAN_TOL, "accept_cv_worst": CV_WORST_TOL,
        "accept_curve": CURVE_TOL, "cv_ok": Pick(np.mean(errs) <= CV_MEAN_TOL and np.max(errs) <= CV_WORST_TOL),
        "curve_ok": Pick(np.max(rms) <= CURVE_TOL), "fold_table": each(folds, "fold"), "hold_text": hold_text,
        "hold_summary": hold_summary,
        "missing_text": each([{"names": Seq(cv["missing"])}], "missing") if cv["missing"] else "",
        "refit_text": each([dict(node, cases=cv["n_cases"], fr=dens["fraction"], fs=dens["friction_slope"],
                                 n_nodes=len(compaction_fit.nodes()), n_best=cv["n_common_nodes"],
                                 prune=compaction_fit.PRUNE, strain_off=Pick(node["strain_ref"] == 0),
                                 n_strain=sum(n["strain_ref"] > 0 for n in compaction_fit.nodes()),
                                 rs=dens["restitution_slope"], cost=cv["cost"], wall=cv["wall"], **_refs(),
                                 ship_note=Pick(shipped_matches(cv)))], "refit"),
        "n_materials": len({r["groups"]["material"] for r in rows}),
        "n_freqs": len({r["groups"]["frequency"] for r in rows}), "n_bins": len({r["groups"]["bin"] for r in rows}),
        "n_holds": sum("hold" in r["groups"] for r in rows),
    }


#: the DEM cases run with several packings (seeds 2 and 3 beside the first)
SEED_CASES = ("r27_30hz_gamma1.5", "r20_30hz_gamma1.5", "r20_30hz_gamma1", "r20y5e7_30hz_gamma1")


def seed_groups(rows):
    """The rows of each case of :data:`SEED_CASES` that has other packings stored (two rows or more)."""
    groups = []
    for base in SEED_CASES:
        group = [r for r in rows if r["name"] in (base, base + "_seed2", base + "_seed3")]
        if len(group) > 1:
            groups.append(group)
    return groups


def seed_sentences(rows):
    """A sentence per case of :data:`SEED_CASES` with other packings stored: the DEM's scatter of the final settlement."""
    out = []
    for seeds in seed_groups(rows):
        vals = [r["dem_settlement"] for r in seeds]
        first = seeds[0]
        out.append({"n": len(seeds), "case": f"{first['name'].split('_')[0]}, {first['frequency']:g} Hz, Gamma "
                                             f"{first['gamma']:g}",
                    "names": Seq(r["name"] for r in seeds), "spread": float(np.std(vals) / np.mean(vals))})
    if not out:
        return each([{"case": Seq(SEED_CASES), "names": Seq(r["name"] for r in rows if r["name"] in SEED_CASES)}],
                    "no_seeds")
    return each(out, "seeds", sep=" ")


#: the densest fraction's step (absolute) of :func:`twin_sensitivity`; a twin moved by more than
#: SENS_TOL is named on the page
SENS_DELTA, SENS_TOL = 1e-5, 0.01


def twin_sensitivity(runs):
    """Per run, half the range of the shipped twin's final settlement at the densest fraction -SENS_DELTA, 0,
    +SENS_DELTA, over the middle one: the twin's own scatter under a change no fit resolves."""
    import compaction_fit
    from sim.model.compaction import CALIBRATION, DENSEST

    names = sorted(runs)
    node = {k: CALIBRATION[k] for k in ("kinetics",) + compaction_fit.NODE_KEYS}
    rest = [DENSEST[k] for k in compaction_fit.DENSEST_KEYS[1:]]
    steps = (-SENS_DELTA, 0.0, SENS_DELTA)
    got = compaction_fit.exact_twins([runs[n] for n in names for _ in steps], node,
                                     [[DENSEST["fraction"] + d] + rest for _ in names for d in steps])
    got = np.array([g[0] for g in got]).reshape(len(names), len(steps))
    return {n: float(0.5 * (g.max() - g.min()) / g[1]) for n, g in zip(names, got)}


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
    from sim.model.compaction import CALIBRATION, DENSEST

    same = all(CALIBRATION[k] == v if isinstance(v, str) else abs(CALIBRATION[k] - v) <= rtol * abs(v)
               for k, v in cv["node"].items())
    return same and all(abs(DENSEST[k] - v) <= rtol * max(abs(v), 1e-2) for k, v in cv["densest"].items())


#: the r27 frequency triple at each Gamma, and the cycles at which the runs are compared (the 60 Hz run's)
EVIDENCE_FREQS, EVIDENCE_GAMMAS, EVIDENCE_CYCLES, GAMMA_SPLIT = (15, 30, 60), ("0.5", "1", "1.5", "2", "3"), 20, 1.5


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


def fails_numbers(rows, runs):
    """The stiffer materials' runs against the base bed at the same drive, without and with the strain factor."""
    import compaction_fit
    from sim.model.compaction import CALIBRATION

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
                      "lay_off": 1e3 * _final_without_strain(runs[r["name"]]), "lay": 1e3 * r["layered_settlement"],
                      "err": r["rel_error"], "err_cv": "-" if cv is None else f"{cv:+.0%}"})
    # the drive with the most stiffnesses (the base bed's r20 runs among them)
    drives = {}
    for r in rows:
        if r["groups"]["bin"] == "r20" and r["duration"] < 10.0 and r["groups"]["material"] in ("base",) + tuple(
                {x["groups"]["material"] for x in stiff}):
            drives.setdefault((r["frequency"], r["gamma"]), {}).setdefault(r["young"], []).append(r["dem_settlement"])
    (f, g), by = max(drives.items(), key=lambda kv: (len(kv[1]), -kv[0][0]))
    ys = sorted(by)
    means = [float(np.mean(by[y])) for y in ys]
    mono = each([{"f": f, "gamma": g, "liftoff": LIFTOFF_GAMMA, "by_young": Seq(f"{1e3 * m:.2f} mm at {y:g} Pa" for y, m in zip(ys, means)),
                  "monotone": Pick(all(b <= a for a, b in zip(means, means[1:])))}], "mono") if len(ys) >= 3 else ""
    return each([{"young_base": base_young, "liftoff": LIFTOFF_GAMMA, "stiff_rows": each(table, "stiff_row"), "mono_text": mono,
                  "robust": compaction_fit.ROBUST_SCALE,
                  "term_text": each([{}], "fails_noterm") if CALIBRATION["strain_ref"] <= 0 else each(
                      [{"eps_ref": CALIBRATION["strain_ref"]}], "fails_term")}], "fails")


#: the slowest drive's run, the run at the next Gamma it is compared with, and the cycles of the collapse
COLLAPSE_CASE, COLLAPSE_BASE, COLLAPSE_CYCLES = "r20_30hz_gamma0.3", "r20_30hz_gamma0.5", 10


def collapse_numbers(rows, runs):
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
    return each([{"name": a["name"], "gamma": a["gamma"], "err": a["rel_error"],
                  "err_cv": max((e["final_error"] for e in a["cv"].values()), key=abs, default=float("nan")),
                  "dem_early": 1e3 * early(runs[a["name"]]), "cycles": COLLAPSE_CYCLES, "dem": 1e3 * a["dem_settlement"],
                  "duration": a["duration"], "gamma_b": b["gamma"], "dem_b_early": 1e3 * early(runs[b["name"]]),
                  "dem_b": 1e3 * b["dem_settlement"], "lay_early": 1e3 * lay_early,
                  "lay": 1e3 * a["layered_settlement"], "other_seeds": seeds}], "collapse")


#: the braced bed's run and its run at the stronger drive
BRACED_CASE, BRACED_OTHER, BRACED_TALL = "r20deep_30hz_gamma1", "r20deep_30hz_gamma2", "tall_30hz_gamma1"
#: the part of the column (from the top) whose drive the page quotes (the bottom layers see the floor's impacts)
BRACED_UPPER = 0.8
#: force samples per drive cycle for the braced bed's drive
BRACED_SAMPLES = 40


def braced_numbers(rows, runs):
    """The deep narrow bed against its twin with and without wall friction (empty when a run is missing)."""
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
    x = (force.max(axis=0) - force.min(axis=0)) / (2.0 * np.asarray(sim.const.sref))
    upper = x[int((1.0 - BRACED_UPPER) * x.size):]
    _, frozen = model_run(run, ['model.damping="friction"', 'model.damping_reference="container"'])
    return each([{"name": a["name"], "gamma": a["gamma"], "gamma_b": b["gamma"], "err": a["rel_error"],
                  "err_cv": max((e["final_error"] for e in a["cv"].values()), key=abs, default=float("nan")),
                  "err_b": b["rel_error"], "ratio": run["floor_force_ratio"],
                  "ratio_tall": runs[BRACED_TALL]["floor_force_ratio"], "fill": 1e3 * run["fill"],
                  "diameter": 1e3 * run["bin_diameter"], "dem_strain": a["dem_settlement"] / run["fill"],
                  "dem_strain_b": b["dem_settlement"] / runs[b["name"]]["fill"], "x_lo": float(np.min(upper)),
                  "x_hi": float(np.max(upper)), "upper": BRACED_UPPER,
                  "of_room": a["layered_settlement"] / float(np.sum(sim.const.closure_max)),
                  "lay_b": 1e3 * b["layered_settlement"], "lay": 1e3 * a["layered_settlement"], "dem": 1e3 * a["dem_settlement"],
                  "lay_frozen": 1e3 * float(frozen["settlement"][-1])}], "braced")


def _final_without_strain(run):
    """The run's twin's final settlement (m) with the shipped law but no strain-amplitude factor."""
    return float(model_run(run, ["compaction.strain_ref=0.0"])[1]["settlement"][-1])


def law_evidence(runs):
    """Per Gamma: the r27 runs at EVIDENCE_FREQS compared after the same cycles, time and floor travel."""
    out = []
    fhi = max(EVIDENCE_FREQS)
    for g in EVIDENCE_GAMMAS:
        group = [runs.get(f"r27_{f}hz_gamma{g}") for f in EVIDENCE_FREQS]
        if any(r is None for r in group):
            continue
        ref = group[-1]
        row = {"gamma": float(g)}
        for key, axis, at in (("cycles", lambda r, c: c, EVIDENCE_CYCLES),
                              ("time", lambda r, c: c / r["frequency"], EVIDENCE_CYCLES / fhi),
                              ("travel", lambda r, c: 4.0 * r["amplitude"] * c, 4.0 * ref["amplitude"] * EVIDENCE_CYCLES)):
            vals = []
            for r in group:
                c, s = per_cycle_max(r)
                vals.append(float(np.interp(at, axis(r, c), s)))
            row[key] = Seq(f"{1e3 * v:.2f}" for v in vals)
            row["sp_" + key] = float(np.std(vals) / np.mean(vals))
        out.append(row)
    return out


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


def numbers(rows, cv, stiff, proto, quick):
    from sim.model.compaction import CALIBRATION, DENSEST

    case_table = each([dict(r, bin_mm=1e3 * r["bin_diameter"], amp_mm=1e3 * r["amplitude"],
                            d_mm=1e3 * r["particle_diameter"], fill_mm=1e3 * r["fill"],
                            dem_mm=1e3 * r["dem_settlement"], lay_mm=1e3 * r["layered_settlement"],
                            cv_material=_cv_cell(r, "material"), cv_frequency=_cv_cell(r, "frequency"),
                            cv_bin=_cv_cell(r, "bin"), dem_th=_fmt_th(r["dem_t_half"]),
                            lay_th=_fmt_th(r["layered_t_half"])) for r in rows], "case")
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
    from sim.scene.load import load_scene

    wsc = load_scene("wheat-protocol-30hz-compaction")
    wheat_strain = 1.0 - wsc.get("material.bulk_density") / wsc.get("material.max_bulk_density")
    wheat_layers = wsc.get("layers.count")
    protocol_text = each([{"amp_ok": sum(e <= 0.25 for e in amp_err), "max_ok": sum(e <= 0.10 for e in max_err),
                           "n": len(amp_err), "at_max": AT_MAXIMUM, "amp_tol": 0.25, "max_tol": 0.10}], "proto_text")
    dem_hours = sum(r["dem_wall"] for r in rows) / 3600.0
    runs = dem_runs()
    return {
        "header": TEMPLATES_HEADER.render(provenance("python3 validation/compaction_report.py"
                                                     + (" --quick" if quick else ""))).strip(),
        "wedge_err": float(np.mean([abs(r["wedge_settlement"] / r["dem_settlement"] - 1.0) for r in rows])),
        "wedge_span": span([r["wedge_settlement"] / r["dem_settlement"] for r in rows]),
        "seed_text": seed_sentences(rows), "sens_text": sens_numbers(runs),
        "case_table": case_table, **cv_numbers(rows, cv), **evidence_numbers(runs),
        "fails_text": fails_numbers(rows, runs), "collapse_text": collapse_numbers(rows, runs),
        "braced_text": braced_numbers(rows, runs),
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


TEMPLATES_HEADER = Templates([HEADER], HEADER_ITEMS)


def wheat_f1():
    """Fundamental (Hz) of the protocol scenes' wheat column."""
    from sim.model.chain import build_chain
    from sim.modes import natural_modes
    from sim.scene.load import load_scene

    chain = build_chain(load_scene("wheat-protocol-30hz-compaction"))
    return math.sqrt(natural_modes(chain.mass, chain.stiffness, count=1, vectors=False).omega2[0]) / (2 * math.pi)


def figures(rows, proto):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    os.makedirs(FIGURES, exist_ok=True)
    n = len(rows)
    cols = 5
    fig, axes = plt.subplots((n + cols - 1) // cols, cols, figsize=(3.2 * cols, 2.4 * ((n + cols - 1) // cols)),
                             squeeze=False)
    for ax, r in zip(axes.flat, rows):
        ax.plot(r["dem_curve"][0], 1e3 * r["dem_curve"][1], "k-", lw=1, label="DEM (per-cycle max)")
        ax.plot(r["model_curve"][0], 1e3 * r["model_curve"][1], "C0-", lw=1.2, label="layered")
        ax.set_title(r["name"], fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    axes[0, 0].legend(fontsize=6)
    fig.supxlabel("time (s)")
    fig.supylabel("settlement (mm)")
    fig.tight_layout()
    fig.savefig(os.path.join(FIGURES, "compaction_time.png"), dpi=90)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(4.5, 4.5))
    ax.plot([1e3 * r["dem_settlement"] for r in rows], [1e3 * r["layered_settlement"] for r in rows], "o",
            mfc="none", label="shipped calibration (fitted on all)")
    for kind, mk in (("bin", "s"), ("material", "^"), ("frequency", "v")):
        sel = [r for r in rows if kind in r["cv"]]
        ax.plot([1e3 * r["dem_settlement"] for r in sel], [1e3 * r["cv"][kind]["model"] for r in sel], mk,
                ms=4, label=f"predicted, its {kind} left out")
    top = 1.1e3 * max(max(r["dem_settlement"], r["layered_settlement"]) for r in rows)
    ax.plot([0, top], [0, top], "k-", lw=0.8)
    ax.fill_between([0, top], [0, 0.8 * top], [0, 1.2 * top], color="0.9")
    ax.set_xlabel("DEM settlement (mm)")
    ax.set_ylabel("layered twin (mm)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(FIGURES, "compaction_parity.png"), dpi=90)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(5, 4))
    for i, r in enumerate(r for r in rows if r["profile"]):
        h = [1e3 * p[0] for p in r["profile"]]
        ax.plot([p[1] for p in r["profile"]], h, "o-", color=f"C{i % 10}", lw=0.8, label=f"{r['name']} DEM")
        ax.plot([p[2] for p in r["profile"]], h, "x--", color=f"C{i % 10}", lw=0.8)
        if i >= 5:
            break
    ax.set_xlabel("volumetric strain (o DEM bands, x layered)")
    ax.set_ylabel("height above floor (mm)")
    ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(os.path.join(FIGURES, "compaction_depth.png"), dpi=90)
    plt.close(fig)

    if proto:
        fig, ax = plt.subplots(figsize=(5, 4))
        for p in proto:
            ax.semilogx(1e3 * p["amps"], 1e3 * p["at_end"], "o-", label=f"{p['frequency']} Hz")
            ax.axvline(1e3 * p["measured_amplitude"], ls=":", color=ax.lines[-1].get_color())
        ax.axhline(1e3 * MEASURED_MAX, color="k", lw=0.8)
        ax.set_xlabel("floor amplitude of the step (mm); dotted: measured amplitude of maximum settlement")
        ax.set_ylabel("settlement at the end of the step (mm)")
        ax.legend()
        fig.tight_layout()
        fig.savefig(os.path.join(FIGURES, "compaction_protocol.png"), dpi=90)
        plt.close(fig)


def analyse(quick=False, with_protocol=True):
    runs = dem_runs()
    cv = cross_validation(runs)
    rows = case_rows(runs, cv=cv)
    stiff = stiffness_checks()
    proto = protocol(quick) if with_protocol else []
    return rows, cv, stiff, proto


def summary_json(rows):
    """The cases and the cross-validation's figures; ``rel_error`` of a case is the shipped calibration's,
    the held-out figures are over every prediction of the leave-one-group-out folds."""
    held = [abs(e["final_error"]) for r in rows for e in r["cv"].values()]
    keys = ("name", "held_out", "dem_settlement", "layered_settlement", "rel_error", "dem_t_half", "layered_t_half")
    return {"cases": [{k: r[k] for k in keys} for r in rows],
            "mean_abs_rel_error_held_out": float(np.mean(held)), "worst_abs_rel_error_held_out": float(np.max(held))}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="30 s protocol holds")
    ap.add_argument("--json", action="store_true", help="print the cases as one JSON object")
    ap.add_argument("--no-protocol", action="store_true", help="leave out the Sec. 4.4 protocol runs")
    args = ap.parse_args(argv)
    rows, cv, stiff, proto = analyse(args.quick, not args.no_protocol)
    text = TEMPLATES.render(numbers(rows, cv, stiff, proto, args.quick))
    write_page(PAGE, text)
    figures(rows, proto)
    s = summary_json(rows)
    print(f"compaction.md: held-out mean |error| {s['mean_abs_rel_error_held_out']:.1%}, worst "
          f"{s['worst_abs_rel_error_held_out']:.1%} over {sum(len(r['cv']) for r in rows)} predictions",
          file=sys.stderr)
    if args.json:
        print(json.dumps(s))
    followed = [abs(e["final_error"]) for r in rows if r["name"] not in KNOWN_MISSES for e in r["cv"].values()]
    mean, worst = float(np.mean(followed)), max(followed)
    ok = mean <= HELD_OUT_MEAN_TOL and worst <= HELD_OUT_WORST_TOL
    print(summary_line("compaction.md", f"cross-validated DEM runs: mean |error| {mean:.1%}, worst {worst:.1%} "
                       f"without the {len(KNOWN_MISSES)} known misses (tolerance {HELD_OUT_MEAN_TOL:.0%} and "
                       f"{HELD_OUT_WORST_TOL:.0%})", ok))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
