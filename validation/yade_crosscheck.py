"""Cross-check of the layered model against the stored YADE (DEM) runs.

    python3 validation/yade_crosscheck.py          # writes validation/report/yade.md + figures

Reads validation/data/yade/*.h5 (two bins, at rest and after 1.5 s at 30 Hz with
Gamma 0.5, 1.5, 3; layout in yade_scripts/README.md), runs the layered model on the
same bins with several model options, and writes the report
validation/report/yade.md with its figures validation/report/figures/yade_*.png.
Takes well under a minute (the layered runs take about 0.1 s each).

The stored DEM runs themselves are regenerated from scratch (about 25 minutes, one
core, needs Debian's `yade` package) with

    validation/make_yade_runs.sh            # all runs
    validation/make_yade_runs.sh r20        # only the R 20 mm bin

What is compared:

* settlement against time and the final settlement against amplitude, DEM vs the
  layered model with each option (contact, damping, excitation point, theta
  relation, densest bulk density), with the relative error per case;
* the structure angle: the DEM's contact-angle statistics before/after shaking vs
  the thesis' 56.1 deg, vs Eq. (4-26) at the DEM's bulk density, vs the layered
  model's own theta evolution (wedge-in consolidation);
* the wall pressure profile of the DEM vs Janssen (K = 1 - sin phi and the DEM's K);
* the cost: DEM wall time per simulated second / per particle-step vs the layered
  model's, measured in this run.

The report is computed, then written: :func:`analyse` runs the comparisons,
:func:`numbers` returns every number the report states (in the report's units), and
:func:`render` fills the templates (:data:`REPORT`, :data:`ITEMS`) with them; no
number is typed into the prose (``tests/test_yade_crosscheck.py`` checks it).
"""

import glob
import math
import os
import re
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

from report_template import (report_path, summary_line, HEADER, HEADER_ITEMS, Named, Pick, Seq, Span, Templates, each,  # noqa: E402
                             not_numbers, provenance, span)

DATA = os.path.join(HERE, "data", "yade")
FIGURES = report_path("figures")

PARTICLE_DENSITY = 1439.0          # kg/m^3, as the DEM
FRICTION_ANGLE = 25.0              # deg, particles and wall in the DEM
UNIT_AREA_RIGIDITY = 6.63e5        # N/m per m^2, the thesis' measured k_A (Sec. 4.5)
PARTICLE_DIAMETER = 0.005          # m; one layer = one kernel, as the thesis (Table 4-1)
FREQUENCY = 30.0                   # Hz
DURATION = 1.5                     # s of shaking
RELAXATION_TIME = 0.4              # s, as the protocol scenes
VISCOUS_RATIO = 0.05               # damping ratio of mode 1 for the viscous option
THESIS_THETA = 56.1                # deg, the thesis' assumption (Table 4-1)
G = 9.81
GAMMA_LIFT_OFF = 1.0               # peak floor acceleration / g above which a bed leaves the floor
STEEP, FLAT = 60.0, 15.0           # deg, bounds of the "steep" and "flat" contact shares

# Layered-model options: name -> (label, overrides of the base options)
BASE = {"contact": "unilateral", "damping": "friction", "damping_reference": "absolute",
        "applied_at": "floor", "theta_relation": "density", "max_bulk_density": "dem"}
CASES = {
    "base": ("unilateral, friction eq-4-3 absolute, floor, theta density, rho_max DEM", {}),
    "linear": ("contact linear", {"contact": "linear"}),
    "relative": ("friction eq-4-3 relative", {"damping_reference": "relative"}),
    "viscous": (f"viscous absolute, zeta_1 {VISCOUS_RATIO}", {"damping": "viscous"}),
    "viscous-rel": (f"viscous relative, zeta_1 {VISCOUS_RATIO}",
                    {"damping": "viscous", "damping_reference": "relative"}),
    "top": ("applied at top", {"applied_at": "top"}),
    "theta-fixed": ("theta fixed", {"theta_relation": "fixed"}),
    "theta-contact": ("theta contact (Ch. 5: falls with the closure)", {"theta_relation": "contact"}),
    "rho-eq426": ("rho_max Eq. 4-26 default", {"max_bulk_density": "eq-4-26"}),
}


# ----------------------------------------------------------------------------- data
def _state(grp):
    out = {k: (v.item() if hasattr(v, "item") else v) for k, v in grp.attrs.items()}
    for name, ds in grp.items():
        out[name] = ds[()]
    return out


def load_run(path):
    """One stored DEM history -> dict (attrs, states, observables)."""
    import h5py

    with h5py.File(path, "r") as f:
        y = f["yade"]
        run = {"file": os.path.basename(path),
               "attrs": {k: (v.item() if hasattr(v, "item") and np.ndim(v) == 0 else v)
                         for k, v in y.attrs.items()},
               "states": {k: _state(v) for k, v in y.items()},
               "obs": {}}
        for name, g in f["observables"].items():
            run["obs"][name] = (g["time"][()], g["value"][()])
    m = re.match(r"(r\d+)_(rest|30hz_gamma([\d.]+))\.h5$", run["file"])
    run["bin"] = m.group(1) if m else run["file"]
    run["gamma"] = float(m.group(3)) if m and m.group(3) else None
    return run


def load_runs(directory=DATA):
    """{bin: {"rest": run, "vib": [runs sorted by Gamma]}}; empty without stored runs."""
    bins = {}
    for path in sorted(glob.glob(os.path.join(directory, "*.h5"))):
        run = load_run(path)
        entry = bins.setdefault(run["bin"], {"rest": None, "vib": []})
        if run["gamma"] is None:
            entry["rest"] = run
        else:
            entry["vib"].append(run)
    for entry in bins.values():
        entry["vib"].sort(key=lambda r: r["gamma"])
    return bins


def densest(entry):
    """Densest bulk density measured in a bin's DEM runs (central region), kg/m^3."""
    return max(r["attrs"]["bulk_density_after"] for r in entry["vib"])


# ----------------------------------------------------------------------------- layered model
def layered_scene(run, rho_max_dem, options, record=("structure_angle", "contact_force"),
                  duration=DURATION):
    """Scene dict of the layered model for one DEM run and a set of options."""
    a = run["attrs"]
    fill = a["surface_height_before"]
    d = {
        "name": f"yade-{run['bin']}-gamma{run['gamma']}",
        "bin": {"diameter": a["bin_diameter"], "height": fill},
        "material": {"particle_density": PARTICLE_DENSITY, "bulk_density": a["bulk_density_before"],
                     "friction_angle": FRICTION_ANGLE, "unit_area_rigidity": UNIT_AREA_RIGIDITY},
        "layers": {"count": max(2, round(fill / PARTICLE_DIAMETER))},
        "excitation": {"type": "sine", "frequency": FREQUENCY, "amplitude": float(a["amplitudes"][0]),
                       "applied_at": options["applied_at"]},
        "model": {"contact": options["contact"], "damping": options["damping"],
                  "damping_reference": options["damping_reference"], "friction_form": "eq-4-3",
                  "consolidation": "wedge-in", "closure_cap": "layer", "relaxation_time": RELAXATION_TIME,
                  "theta_relation": options["theta_relation"]},
        "run": {"duration": duration, "record_interval": 1e-3, "record": list(record)},
    }
    if options["damping"] == "viscous":
        d["model"]["damping_ratio"] = VISCOUS_RATIO
    if options["max_bulk_density"] == "dem":
        d["material"]["max_bulk_density"] = rho_max_dem
    return d


def run_layered(run, rho_max_dem, case, duration=DURATION):
    """Run one case on one DEM run for ``duration`` s; returns a dict of results (SI units)."""
    from sim.integrate import simulate
    from sim.scene.load import scene_from_dict

    options = dict(BASE, **CASES[case][1])
    t0 = time.perf_counter()
    sim, out = simulate(scene_from_dict(layered_scene(run, rho_max_dem, options, duration=duration)))
    wall = time.perf_counter() - t0
    from sim.model.damping import omega_first

    theta = out["structure_angle"]
    chain = sim.chain
    fill = chain.thickness.sum()
    dem = run["attrs"]["settlement"]
    final = float(out["settlement"][-1])
    return {"case": case, "time": out["time"], "settlement": out["settlement"],
            "final": final, "rel_error": (final - dem) / dem,
            "theta_start": float(theta[0].mean()), "theta_end": float(theta[-1].mean()),
            "theta_end_min": float(theta[-1].min()), "theta_end_max": float(theta[-1].max()),
            "wall": wall, "wall_stepping": sim.wall_time, "steps": sim.n_steps, "layers": sim.chain.n,
            "dt": sim.dt, "floor_amplitude": float(np.max(np.abs(out["floor_displacement"]))),
            "top_amplitude": float(np.max(np.abs(out["top_displacement"]))),
            "f1": omega_first(chain) / (2 * math.pi), "contact_min": float(out["contact_force"].min()),
            "preload_top": float(chain.preload[0]),
            "cap": float(fill * (1.0 - run["attrs"]["bulk_density_before"] / rho_max_dem))}


def warm_up(bins):
    """Run every case once so that the compiled kernels are built before timing."""
    entry = next(iter(bins.values()))
    for case in CASES:
        run_layered(entry["vib"][0], densest(entry), case)


# ----------------------------------------------------------------------------- other references
def eq426(rho):
    from sim.model.packing import structure_angle_from_ratio

    try:
        return structure_angle_from_ratio(PARTICLE_DENSITY / rho)
    except ValueError:
        return float("nan")


def janssen(depth, rho, diameter, K, mu=None):
    """Janssen wall pressure (Eq. 5-1, :func:`sim.loads.pressure.janssen`), R_h = D/4 (Pa).

    mu defaults to tan(FRICTION_ANGLE), the DEM's wall friction.
    """
    from sim.loads.pressure import janssen as janssen_eq51

    mu = math.tan(math.radians(FRICTION_ANGLE)) if mu is None else mu
    return janssen_eq51(depth, rho, diameter, K, mu, g=G)


def ch5_increase(run, k_a):
    """Ch. 5's wall-pressure increase after vibration against the DEM's, in the bands below the surface.

    Each layer (one particle diameter thick) takes the DEM's measured settlement spread
    evenly, dh = settlement / layers; p_h0 is the DEM's own pressure before shaking and
    theta its mean contact angle. Returns the band means (Pa) of the DEM's measured
    change and of Eq. 5-6 (contact change) and Eq. 5-9 (lateral expansion, rigidity
    ``k_a`` N/m per m^2), with the pressure before.
    """
    from sim.loads.pressure import contact_change, expansion

    a, before, after = run["attrs"], run["states"]["before"], run["states"]["after"]
    d = a["particle_diameter"]
    layers = max(1, round(a["surface_height_before"] / d))
    dh = a["settlement"] / layers
    full = after["band_top"] <= after["surface_height"] + 1e-12
    p0 = np.asarray(before["wall_pressure"])[full]
    h = np.full(p0.size, d)
    ph1 = contact_change(p0, h, np.full(p0.size, dh))
    ph2 = expansion(np.full(p0.size, dh), h, a["bin_diameter"], k_a, before["structure_angle_mean"])
    return {"dh": dh, "p0": float(np.mean(p0)),
            "dem": float(np.mean(np.asarray(after["wall_pressure"])[full] - p0)),
            "ph1": float(np.mean(ph1)), "ph2": float(np.mean(ph2))}


def pressure_profiles(run, state):
    s = run["states"][state]
    h = s["surface_height"]
    depth = h - s["band_center"]
    rho = s["bulk_density_overall"]
    D = run["attrs"]["bin_diameter"]
    K_rankine = 1.0 - math.sin(math.radians(FRICTION_ANGLE))
    K_dem = s["apparent_K_lower"]
    p = s["wall_pressure"]
    pj_r = janssen(depth, rho, D, K_rankine)
    pj_d = janssen(depth, rho, D, K_dem)
    # wall friction the DEM mobilises: vertical over horizontal wall force
    mu_mob = float(np.sum(s["wall_force_vertical"]) / np.sum(s["wall_force_horizontal"]))
    pj_m = janssen(depth, rho, D, K_dem, mu=mu_mob)
    # the top band is cut at the surface: compare the bands that are whole
    full = s["band_top"] <= h + 1e-12
    return {"depth": depth, "dem": p, "janssen_rankine": pj_r, "janssen_dem": pj_d, "janssen_mob": pj_m,
            "mu_mob": mu_mob, "floor_force_ratio": s["floor_force_ratio"], "rho": rho,
            "K_rankine": K_rankine, "K_dem": K_dem, "K_bands": s["apparent_K"],
            "vertical_stress": s["vertical_stress"], "full": full,
            "err_rankine": float(np.sqrt(np.mean(((pj_r - p) / p)[full] ** 2))),
            "err_dem": float(np.sqrt(np.mean(((pj_d - p) / p)[full] ** 2))),
            "err_mob": float(np.sqrt(np.mean(((pj_m - p) / p)[full] ** 2)))}


# ----------------------------------------------------------------------------- analysis
def analyse(bins, cases=tuple(CASES), duration=DURATION):
    """All comparisons -> results dict (no files written); layered runs of ``duration`` s."""
    res = {"bins": {}, "cases": list(cases), "duration": duration}
    for name, entry in bins.items():
        rho_max = densest(entry)
        rows = []
        for run in entry["vib"]:
            a = run["attrs"]
            rows.append({"run": run, "gamma": run["gamma"], "amplitude": float(a["amplitudes"][0]),
                         "dem": a["settlement"], "dem_percent": a["settlement_percent"],
                         "fill": a["surface_height_before"],
                         "layered": {c: run_layered(run, rho_max, c, duration) for c in cases}})
        res["bins"][name] = {"entry": entry, "rho_max": rho_max, "rows": rows}
    # ranking of the cases: mean |relative error| over all runs
    errs = {c: [abs(r["layered"][c]["rel_error"]) for b in res["bins"].values() for r in b["rows"]]
            for c in cases}
    res["mean_abs_error"] = {c: float(np.mean(v)) for c, v in errs.items()}
    res["ranking"] = sorted(cases, key=lambda c: res["mean_abs_error"][c])
    return res


# ----------------------------------------------------------------------------- figures
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _finish(fig, axes, path):
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    _plt().close(fig)


def _bin_figure(res, path, width, height, draw):
    """One panel per bin, drawn by draw(ax, bin_name, bin_results)."""
    nb = len(res["bins"])
    fig, axes = _plt().subplots(1, nb, figsize=(width * nb, height), squeeze=False)
    for i, (name, b) in enumerate(res["bins"].items()):
        draw(axes[0, i], name, b)
    _finish(fig, axes, path)


def fig_settlement_time(res, path, shown):
    plt = _plt()
    nb = len(res["bins"])
    ncol = max(len(b["rows"]) for b in res["bins"].values())
    fig, axes = plt.subplots(nb, ncol, figsize=(4.2 * ncol, 3.3 * nb), squeeze=False, sharex=True)
    for i, (name, b) in enumerate(res["bins"].items()):
        for j, row in enumerate(b["rows"]):
            ax = axes[i, j]
            t, s = row["run"]["obs"]["settlement"]
            ax.plot(t, s * 1e3, "k-", lw=1.6, label="DEM (YADE)")
            for c in shown:
                L = row["layered"][c]
                ax.plot(L["time"], L["settlement"] * 1e3, lw=1.1, label=f"layered: {c}")
            ax.axvline(res["duration"], color="0.7", lw=0.8, ls=":")
            ax.set_title(f"{name}, Gamma {row['gamma']:g} (A {row['amplitude'] * 1e3:.3f} mm)", fontsize=9)
            ax.set_xlabel("time (s)")
            if j == 0:
                ax.set_ylabel("settlement (mm)")
            ax.grid(alpha=0.3)
    _finish(fig, axes, path)


def fig_settlement_amplitude(res, path):
    def draw(ax, name, b):
        A = np.array([r["amplitude"] for r in b["rows"]]) * 1e3
        ax.plot(A, [r["dem"] * 1e3 for r in b["rows"]], "ko-", lw=2, label="DEM (YADE)")
        for c in res["cases"]:
            ax.plot(A, [r["layered"][c]["final"] * 1e3 for r in b["rows"]], ".--", lw=1, label=c)
        ax.plot(A, 2 * A, color="0.6", lw=0.8, ls=":", label="2 A (floor stroke)")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("amplitude A (mm)")
        ax.set_ylabel(f"settlement after {res['duration']:g} s (mm)")
        ax.set_title(f"{name}: fill {b['rows'][0]['fill'] * 1e3:.1f} mm", fontsize=10)
        ax.grid(alpha=0.3, which="both")
    _bin_figure(res, path, 5.5, 4.2, draw)


def fig_structure_angle(res, path):
    def draw(ax, name, b):
        before = b["entry"]["vib"][0]["states"]["before"]
        edges = before["angle_bin_edges"]
        centres = 0.5 * (edges[1:] + edges[:-1])
        h0 = before["angle_histogram"] / before["angle_histogram"].sum()
        ax.step(centres, h0, where="mid", color="k", lw=1.8, label="before (at rest)")
        for row in b["rows"]:
            after = row["run"]["states"]["after"]
            h1 = after["angle_histogram"] / after["angle_histogram"].sum()
            ax.step(centres, h1, where="mid", lw=1, label=f"after, Gamma {row['gamma']:g}")
        iso = np.diff(np.sin(np.radians(edges)))
        ax.plot(centres, iso, color="0.6", ls=":", label="random (isotropic)")
        ax.axvline(THESIS_THETA, color="r", ls="--", lw=1, label=f"thesis {THESIS_THETA} deg")
        ax.axvline(eq426(before["bulk_density"]), color="m", ls="-.", lw=1, label="Eq. 4-26 at DEM density")
        ax.set_xlabel("contact angle above horizontal (deg)")
        ax.set_ylabel("share of sphere-sphere contacts")
        ax.set_title(name, fontsize=10)
        ax.grid(alpha=0.3)
    _bin_figure(res, path, 5.5, 4.0, draw)


def fig_wall_pressure(res, path):
    def draw(ax, name, b):
        rest = b["entry"]["vib"][0]
        P = pressure_profiles(rest, "before")
        ax.plot(P["dem"], P["depth"] * 1e3, "ko-", label="DEM at rest")
        ax.plot(P["janssen_rankine"], P["depth"] * 1e3, "k--", lw=1,
                label=f"Janssen K=1-sin phi={P['K_rankine']:.2f} (rest)")
        ax.plot(P["janssen_dem"], P["depth"] * 1e3, "k:", lw=1, label=f"Janssen DEM K={P['K_dem']:.2f} (rest)")
        ax.plot(P["janssen_mob"], P["depth"] * 1e3, "k-.", lw=1,
                label=f"Janssen DEM K, DEM mobilised mu={P['mu_mob']:.3f} (rest)")
        for row in b["rows"]:
            Q = pressure_profiles(row["run"], "after")
            ax.plot(Q["dem"], Q["depth"] * 1e3, "s-", ms=3, lw=1, label=f"DEM after Gamma {row['gamma']:g}")
        ax.invert_yaxis()
        ax.set_xlabel("wall pressure (Pa)")
        ax.set_ylabel("depth below surface, band centre (mm)")
        ax.set_title(name, fontsize=10)
        ax.grid(alpha=0.3)
    _bin_figure(res, path, 5.2, 4.4, draw)


# ----------------------------------------------------------------------------- numbers
def _rows(res):
    return [(n, r) for n, b in res["bins"].items() for r in b["rows"]]


def _t_half(t, s, final):
    """First time the settlement reaches half of its final value (s)."""
    idx = np.nonzero(np.asarray(s) >= 0.5 * final)[0]
    return float(t[idx[0]]) if len(idx) and final > 0 else float("nan")


def numbers(res, elapsed):
    """Every number (and choice of words) the report states, in the report's units.

    ``elapsed`` is the wall time of the whole report (s). Keys are the fields of
    :data:`REPORT`; tables and lists are :class:`Each` rows with their own fields.
    """
    from sim.model.packing import THETA_DENSEST, densest_bulk_density

    rows = _rows(res)
    cases = res["cases"]
    runs = [r["run"] for _, r in rows]
    attrs = [run["attrs"] for run in runs]
    duration = res["duration"]
    err = res["mean_abs_error"]
    best = res["ranking"][0]
    fric = [c for c in cases if not c.startswith("viscous")]
    bestf = min(fric, key=lambda c: err[c])

    def layered(case, key):
        return [r["layered"][case][key] for _, r in rows]

    def per_amp(case):
        return [r["layered"][case]["final"] / r["amplitude"] for _, r in rows]

    N = provenance("python3 validation/yade_crosscheck.py")
    # --- the DEM runs and the layered set-up
    N["dem_d_mm"] = span(1e3 * a["particle_diameter"] for a in attrs)
    N["dem_spread_pct"] = span(100 * a["size_spread"] for a in attrs)
    N["dem_particle_density"] = span(a["particle_density"] for a in attrs)
    N["dem_friction_deg"] = span([a["friction_angle"] for a in attrs] + [a["wall_friction_angle"] for a in attrs])
    N["dem_wall_friction_same"] = Pick(all(a["wall_friction_angle"] == a["friction_angle"] for a in attrs))
    N["dem_frequency"] = span(a["frequency"] for a in attrs)
    N["dem_duration_s"] = span(a["vibration_duration"] for a in attrs)
    N["dem_rest_s"] = span(a["rest_duration"] for a in attrs)
    gammas = sorted({r["gamma"] for _, r in rows})
    N["dem_gammas"] = Seq(gammas)
    N["gamma_low"], N["gamma_mid"] = gammas[0], gammas[min(1, len(gammas) - 1)]
    N["gamma_lift_off"] = GAMMA_LIFT_OFF
    N["particle_density"] = PARTICLE_DENSITY
    N["friction_angle"] = FRICTION_ANGLE
    N["k_A"] = UNIT_AREA_RIGIDITY
    N["layer_mm"] = 1e3 * PARTICLE_DIAMETER
    N["frequency"] = FREQUENCY
    N["duration"] = duration
    N["relaxation_time"] = RELAXATION_TIME
    N["viscous_ratio"] = VISCOUS_RATIO
    N["thesis_theta"] = THESIS_THETA
    N["case_rows"] = each(({"case": c, "label": CASES[c][0]} for c in cases), "case_row")
    N["case_heads"] = each(({"case": c} for c in cases), "case_head", " | ")
    N["case_rules"] = each(({} for _ in cases), "rule", "")
    N["rho_max_bins"] = Seq(Named(n, b["rho_max"], " kg/m^3") for n, b in res["bins"].items())
    N["rho_eq426"] = densest_bulk_density(PARTICLE_DENSITY)
    N["theta_densest"] = THETA_DENSEST

    # --- settlement, per run
    run_rows = []
    for name, r in rows:
        a, L = r["run"]["attrs"], r["layered"]
        base = L["base"]
        cb = min(cases, key=lambda c: abs(L[c]["rel_error"]))
        whole, stepping = base["wall"] / duration, base["wall_stepping"] / duration
        run_rows.append({
            "bin": name, "gamma": r["gamma"], "amp_mm": 1e3 * r["amplitude"], "dem_mm": 1e3 * r["dem"],
            "dem_pct": r["dem_percent"],
            "case_cells": each(({"final_mm": 1e3 * L[c]["final"], "err_pct": 100 * L[c]["rel_error"]}
                                 for c in cases), "settlement_cell", " | "),
            "best": cb, "best_mm": 1e3 * L[cb]["final"], "best_err_pct": 100 * L[cb]["rel_error"],
            "base_mm": 1e3 * base["final"], "base_err_pct": 100 * base["rel_error"],
            "base_over_amp": base["final"] / r["amplitude"],
            "mean_before": a["structure_angle_mean_before"], "mean_after": a["structure_angle_mean_after"],
            "median_before": a["structure_angle_median_before"],
            "median_after": a["structure_angle_median_after"],
            "load_before": a["structure_angle_load_weighted_before"],
            "load_after": a["structure_angle_load_weighted_after"],
            "rho_before": a["bulk_density_before"], "rho_after": a["bulk_density_after"],
            "eq426_before": eq426(a["bulk_density_before"]), "eq426_after": eq426(a["bulk_density_after"]),
            "theta_start": base["theta_start"], "theta_end": base["theta_end"],
            "spheres": int(a["particle_count"]), "dem_wall_per_s": a["wall_per_simulated_second"],
            "dem_per_particle_step": a["wall_per_particle_step"], "dem_steps": int(a["steps"]),
            "layers": base["layers"], "steps": base["steps"], "whole_per_s": whole,
            "stepping_per_s": stepping,
            "per_layer_step": base["wall_stepping"] / (base["steps"] * base["layers"]),
            "ratio_whole": a["wall_per_simulated_second"] / whole,
            "ratio_stepping": a["wall_per_simulated_second"] / stepping,
        })
    N["runs"] = each(run_rows, "settlement_row")
    N["best_runs"] = each(run_rows, "best_row")
    N["angle_runs"] = each(run_rows, "angle_row")
    N["cost_runs"] = each(run_rows, "cost_row")
    N["case_mean_errors"] = each(({"err_pct": 100 * err[c]} for c in cases), "mean_error_cell", " | ")
    N["ranking"] = Seq(Named(f"`{c}`", 100 * err[c], " %") for c in res["ranking"])

    # --- settlement, the account
    base_final = layered("base", "final")
    dem = [r["dem"] for _, r in rows]
    N["f1"] = span(layered("base", "f1"))
    N["top_over_amp"] = span(r["layered"]["base"]["top_amplitude"] / r["amplitude"] for _, r in rows)
    N["base_over_amp"] = span(per_amp("base"))
    N["base_mm"] = span(1e3 * x for x in base_final)
    N["dem_over_amp"] = span(r["dem"] / r["amplitude"] for _, r in rows)
    N["dem_mm"] = span(1e3 * x for x in dem)
    N["dem_pct"] = span(r["dem_percent"] for _, r in rows)
    ratio = [d / b for d, b in zip(dem, base_final)]
    N["dem_over_base_tens"] = Span(10 * math.floor(min(ratio) / 10), 10 * math.ceil(max(ratio) / 10))
    N["friction_max_mm"] = 1e3 * max(r["layered"][c]["final"] for _, r in rows for c in fric if c != "top")
    N["contact_identical"] = Pick(all(a == b for a, b in zip(layered("linear", "final"), base_final)))
    N["linear_diff_pct"] = 100 * max(abs(a / b - 1) for a, b in zip(layered("linear", "final"), base_final))
    N["contact_min"] = min(r["layered"][c]["contact_min"] for _, r in rows for c in ("base", "linear"))
    N["no_slack"] = Pick(N["contact_min"] > 1e-9)
    N["preload_top"] = min(layered("base", "preload_top"))
    N["slack_cases"] = Seq(f"`{c}`" for c in cases if min(layered(c, "contact_min")) < 1e-9)
    N["theta_fixed_pct"] = span(100 * (a / b - 1) for a, b in zip(layered("theta-fixed", "final"), base_final))
    N["theta_fixed_abs_pct"] = span(abs(100 * (a / b - 1))
                                    for a, b in zip(layered("theta-fixed", "final"), base_final))
    rho_diff = max(abs(a / b - 1) for a, b in zip(layered("rho-eq426", "final"), base_final))
    N["rho_effect"] = (each([{}], "no_difference") if rho_diff < 1e-8
                       else each([{"pct": 100 * rho_diff}], "difference"))
    N["cap_mm"] = span(1e3 * c for c in layered("base", "cap"))
    N["relative_over_base"] = span(a / b for a, b in zip(layered("relative", "final"), base_final))
    N["viscous_critical"] = VISCOUS_RATIO * float(np.mean(layered("base", "f1"))) / FREQUENCY
    N["viscous_over_amp"] = span(per_amp("viscous"))
    top_floor = layered("top", "floor_amplitude")
    N["top_floor_mm"] = span(1e3 * x for x in top_floor)
    N["top_floor_over_amp"] = span(f / r["amplitude"] for f, (_, r) in zip(top_floor, rows))
    N["top_floor_gamma"] = max(top_floor) * (2 * math.pi * FREQUENCY) ** 2 / G
    N["top_mm"] = span(1e3 * x for x in layered("top", "final"))
    N["best_case"], N["best_err_pct"] = best, 100 * err[best]
    N["best_friction_case"], N["best_friction_err_pct"] = bestf, 100 * err[bestf]
    N["best_friction_is_top"] = Pick(bestf == "top")
    N["base_err_pct"] = 100 * err["base"]
    N["all_low"] = Pick(all(r["layered"][c]["rel_error"] < 0 for _, r in rows for c in cases))
    t_half = [_t_half(*r["run"]["obs"]["settlement"], r["dem"]) for _, r in rows]
    N["dem_t_half"] = span(t_half)
    N["dem_t_half_cycles"] = span(t * a["frequency"] for t, a in zip(t_half, attrs))
    N["layered_t_half"] = span(_t_half(r["layered"]["base"]["time"], r["layered"]["base"]["settlement"],
                                       r["layered"]["base"]["final"]) for _, r in rows)
    N["base_err_runs"] = span(100 * x for x in layered("base", "rel_error"))
    N["best_err_runs"] = span(100 * x for x in layered(best, "rel_error"))

    # --- structure angle
    N["random_mean"] = 90.0 - math.degrees(1.0)     # mean of asin(u), u uniform in [0, 1]
    N["random_median"] = math.degrees(math.asin(0.5))
    N["mean_rest"] = span(a["structure_angle_mean_before"] for a in attrs)
    N["load_rest"] = span(a["structure_angle_load_weighted_before"] for a in attrs)
    N["eq426_rest"] = span(eq426(a["bulk_density_before"]) for a in attrs)
    N["eq426_all"] = span([eq426(a["bulk_density_before"]) for a in attrs]
                          + [eq426(a["bulk_density_after"]) for a in attrs])
    N["load_gap"] = THESIS_THETA - N["load_rest"].hi
    N["mean_all"] = span([a["structure_angle_mean_before"] for a in attrs]
                         + [a["structure_angle_mean_after"] for a in attrs])
    N["load_all"] = span([a["structure_angle_load_weighted_before"] for a in attrs]
                         + [a["structure_angle_load_weighted_after"] for a in attrs])

    def change(key):
        return [a[f"structure_angle_{key}_after"] - a[f"structure_angle_{key}_before"] for a in attrs]

    N["eq426_change"] = span(eq426(a["bulk_density_after"]) - eq426(a["bulk_density_before"]) for a in attrs)
    N["mean_change"], N["median_change"], N["load_change"] = (
        span(change("mean")), span(change("median")), span(change("load_weighted")))
    N["median_down"] = sum(d < 0 for d in change("median"))
    N["n_runs"] = len(rows)
    N["max_change"] = max(abs(d) for key in ("mean", "median", "load_weighted") for d in change(key))
    states = [s for run in runs for s in (run["states"]["before"], run["states"]["after"])]
    N["angle_bin"] = span(np.diff(states[0]["angle_bin_edges"]))
    N["contacts"] = span(s["contacts_sphere_sphere"] for s in states)

    def share(state, lo, hi):
        e, h = state["angle_bin_edges"], state["angle_histogram"]
        return 100 * float(h[(e[:-1] >= lo) & (e[1:] <= hi)].sum() / h.sum())

    N["steep"], N["flat"] = STEEP, FLAT
    N["steep_before"] = span(share(run["states"]["before"], STEEP, 90) for run in runs)
    N["steep_after"] = span(share(run["states"]["after"], STEEP, 90) for run in runs)
    N["flat_before"] = span(share(run["states"]["before"], 0, FLAT) for run in runs)
    N["flat_after"] = span(share(run["states"]["after"], 0, FLAT) for run in runs)

    # --- wall pressure
    rest = {n: pressure_profiles(b["entry"]["vib"][0], "before") for n, b in res["bins"].items()}
    after = [pressure_profiles(r["run"], "after") for _, r in rows]
    N["mu_full"] = math.tan(math.radians(FRICTION_ANGLE))
    N["K_rankine"] = 1.0 - math.sin(math.radians(FRICTION_ANGLE))
    N["band_mm"] = span(1e3 * (s["band_top"][0] - s["band_bottom"][0]) for s in states)
    prows = []
    for name, b in res["bins"].items():
        labelled = [(each([{}], "state_rest"), b["entry"]["vib"][0], "before")] + [
            (each([{"gamma": r["gamma"]}], "state_after"), r["run"], "after") for r in b["rows"]]
        for label, run, st in labelled:
            P = pressure_profiles(run, st)
            order = np.argsort(P["depth"])
            prows.append({"bin": name, "state": label, "rho": P["rho"], "K_dem": P["K_dem"],
                          "mu_mob": P["mu_mob"], "floor_ratio": P["floor_force_ratio"],
                          "depth_mm": Seq(1e3 * P["depth"][order]),
                          **{key: Seq(np.asarray(P[key])[order])
                             for key in ("dem", "janssen_rankine", "janssen_dem", "janssen_mob", "K_bands")},
                          "err_rankine": 100 * P["err_rankine"], "err_dem": 100 * P["err_dem"],
                          "err_mob": 100 * P["err_mob"]})
    N["pressure_rows"] = each(prows, "pressure_row")
    N["pressure_fits"] = each(({"bin": n, "err_rankine": 100 * P["err_rankine"], "err_dem": 100 * P["err_dem"],
                                 "err_mob": 100 * P["err_mob"], "K_dem": P["K_dem"], "mu_mob": P["mu_mob"]}
                                for n, P in rest.items()), "pressure_fit", "; ")

    def janssen_share(P, key):
        return float(np.mean((P[key] / P["dem"])[P["full"]]))

    N["janssen_rankine_share"] = span(janssen_share(P, "janssen_rankine") for P in rest.values())
    N["janssen_dem_share"] = span(janssen_share(P, "janssen_dem") for P in rest.values())
    N["janssen_share_all"] = span([janssen_share(P, k) for P in rest.values()
                                   for k in ("janssen_rankine", "janssen_dem")])
    N["mu_mob_rest"] = span(P["mu_mob"] for P in rest.values())
    N["mu_mob_after"] = span(P["mu_mob"] for P in after)
    N["floor_ratio_after"] = span(P["floor_force_ratio"] for P in after)
    N["full_weight"] = 1.0
    N["fill_diameters"] = span(r["fill"] / r["run"]["attrs"]["bin_diameter"] for _, r in rows)
    N["mob_err"] = span(100 * P["err_mob"] for P in list(rest.values()) + after)
    # --- wall pressure after vibration: Ch. 5 (Eq. 5-6, 5-9) against the DEM's change
    k_a_dem = [r["run"]["attrs"]["normal_stiffness_mean"] / r["run"]["attrs"]["particle_diameter"] ** 2
               for _, r in rows]
    c5 = [(r, ch5_increase(r["run"], UNIT_AREA_RIGIDITY), ch5_increase(r["run"], kd))
          for (_, r), kd in zip(rows, k_a_dem)]
    N["k_a_wheat"] = UNIT_AREA_RIGIDITY
    N["k_a_dem"] = span(k_a_dem)
    N["ch5_rows"] = each(({"bin": r["run"]["bin"], "gamma": r["gamma"], "settlement_mm": 1e3 * r["dem"],
                           "dh_mm": 1e3 * w["dh"], "p0": w["p0"], "dem": w["dem"], "dem_pct": 100 * w["dem"] / w["p0"],
                           "ph1": w["ph1"], "ph1_pct": 100 * w["ph1"] / w["p0"], "ph2_wheat": w["ph2"],
                           "ph2_dem": dd["ph2"]} for r, w, dd in c5), "ch5_row")
    N["ch5_dem_pct"] = span(100 * w["dem"] / w["p0"] for _, w, _ in c5)
    N["ch5_ph1_pct"] = span(100 * w["ph1"] / w["p0"] for _, w, _ in c5)
    N["ch5_ph1_ratio"] = span(w["ph1"] / w["dem"] for _, w, _ in c5 if w["dem"] > 0)
    N["ch5_wheat_ratio"] = span((w["ph1"] + w["ph2"]) / w["dem"] for _, w, _ in c5 if w["dem"] > 0)
    N["ch5_dem_ratio"] = span((dd["ph1"] + dd["ph2"]) / w["dem"] for _, w, dd in c5 if w["dem"] > 0)
    N["ch5_all_rise"] = Pick(all(w["dem"] > 0 for _, w, _ in c5))
    N["K_dem_all"] = span(P["K_dem"] for P in list(rest.values()) + after)

    # --- cost
    first = rows[0][1]["layered"]["base"]
    N["cost_whole"] = span(r["ratio_whole"] for r in run_rows)
    N["cost_stepping"] = span(r["ratio_stepping"] for r in run_rows)
    N["setup_s"] = first["wall"] - first["wall_stepping"]
    N["layered_steps"] = first["steps"]
    N["layered_dt_us"] = 1e6 * first["dt"]
    N["dem_cost_spread"] = (max(a["wall_per_particle_step"] for a in attrs)
                            / min(a["wall_per_particle_step"] for a in attrs))
    N["dem_dt_us"] = span(1e6 * a["timestep"] for a in attrs)
    N["layers"] = span(layered("base", "layers"))
    N["n_layered"] = len(rows) * len(cases)
    N["elapsed"] = elapsed

    # --- caveats
    N["seeds_per_bin"] = max(len({r["run"]["attrs"]["seed"] for r in b["rows"]}) for b in res["bins"].values())
    N["bin_over_d"] = span(a["bin_diameter"] / 2 / a["particle_diameter"] for a in attrs)
    N["young"] = span(a["young"] for a in attrs)
    for key in ("time", "amplitude", "angle", "pressure"):
        N[f"fig_{key}"] = "figures/" + FIGURE_NAMES[key]
    return N


# ----------------------------------------------------------------------------- report template
#: file names of the figures, under report/figures/
FIGURE_NAMES = {"time": "yade_settlement_time.png", "amplitude": "yade_settlement_amplitude.png",
                "angle": "yade_structure_angle.png", "pressure": "yade_wall_pressure.png"}

#: the report: Markdown blocks (joined by blank lines), fields from :func:`numbers`
REPORT = [
    "# Layered model vs YADE (DEM)",
    HEADER,
    "Generated by `python3 validation/yade_crosscheck.py` from the stored DEM runs in "
    "`validation/data/yade/` (regenerate those with `validation/make_yade_runs.sh`; definitions "
    "in `yade_scripts/README.md`). The DEM: spheres d {dem_d_mm:g} mm (+-{dem_spread_pct:.0f} %), "
    "particle density {dem_particle_density:.0f} kg/m^3, friction {dem_friction_deg:g} deg "
    "{dem_wall_friction_same:(particles and wall)|(particles; the wall's differs)}, shaken at "
    "{dem_frequency:g} Hz for {dem_duration_s:.3g} s (then {dem_rest_s:.3g} s at rest) at "
    "Gamma = A w^2/g = {dem_gammas:g}.",
    "## Set-up of the layered model",
    "Same bin (diameter; fill height = the DEM's measured surface height before shaking), bulk "
    "density = the DEM's measured initial bulk density (central region), particle density "
    "{particle_density:g} kg/m^3, friction {friction_angle:g} deg, unit-area rigidity k_A = {k_A:.3g} "
    "N/m per m^2 (the thesis' measured value; nothing in the DEM calibrates another), one layer per "
    "{layer_mm:g} mm kernel (as the thesis' Table 4-1), {frequency:g} Hz sine of the DEM's amplitude "
    "for {duration:g} s, wedge-in consolidation with a per-layer densest-packing cap and relaxation "
    "time {relaxation_time:g} s (as the protocol scenes). Cases (each changes one option of the base "
    "case):",
    "| case | options |\n|---|---|\n{case_rows}",
    "rho_max DEM = the densest bulk density the DEM reached in that bin: {rho_max_bins:.0f}; the "
    "Eq. 4-26 default is {rho_eq426:.0f} kg/m^3 (theta = {theta_densest:g} deg).",
    "## Settlement",
    "Final settlement (mm; DEM after the {dem_rest_s:.3g} s rest, layered at {duration:g} s) and the "
    "relative error of each layered case, (layered - DEM) / DEM.",
    "| bin | Gamma | A mm | DEM mm (%) | {case_heads} |\n|---|---|---|---|{case_rules}\n{runs}\n"
    "| mean abs. rel. error | | | | {case_mean_errors} |",
    "Ranking by mean |relative error|: {ranking:.0f}.",
    "Best case per run:",
    "| bin | Gamma | DEM mm | best case | layered mm | rel. error | base case mm | base rel. error "
    "| settlement / floor amplitude (base) |\n|---|---|---|---|---|---|---|---|---|\n{best_runs}",
    "![settlement against time]({fig_time})",
    "![final settlement against amplitude]({fig_amplitude})",
    "**Base case (the physical default).** The chain's fundamental is {f1:.1f} Hz, so the "
    "{frequency:g} Hz floor drive is far above it: the top moves only {top_over_amp:.2f} x the floor "
    "amplitude A and the layers move almost together; the amplitude-difference rule then gives a "
    "settlement of {base_over_amp:.2f} x A ({base_mm:.3f} mm), linear in A. The DEM settles "
    "{dem_over_amp:.0f} x A ({dem_mm:.1f} mm), i.e. {dem_over_base_tens:.0f} times more: its compaction "
    "is rearrangement (at Gamma > {gamma_lift_off:g} the bed leaves the floor every cycle; at Gamma "
    "{gamma_low:g} it settles in slips), which a chain of springs whose closure is set by steady "
    "amplitude differences does not have. Every floor-driven friction case stays below "
    "{friction_max_mm:.2f} mm.",
    "**Options.** Unilateral vs linear contact: {contact_identical:identical|not identical} (largest "
    "difference {linear_diff_pct:.2g} %); the smallest spring force of the base case in any run is "
    "{contact_min:.1f} Pa against the top spring's preload of {preload_top:.1f} Pa, "
    "{no_slack:so no spring goes slack (the layered bed never leaves the floor|so springs go slack "
    "(the layered bed leaves the floor too}, the DEM's does at Gamma > {gamma_lift_off:g}); springs "
    "do go slack in the cases {slack_cases}, where unilateral contact matters. Theta fixed instead "
    "of from density: {theta_fixed_pct:+.1f} %. rho_max (DEM densest vs Eq. 4-26): "
    "{rho_effect}, as the per-layer cap (column total {cap_mm:.1f} mm with the "
    "DEM's densest) is never reached. Relative friction: x{relative_over_base:.1f} the base. Viscous "
    "absolute (mass-proportional, zeta_1 = {viscous_ratio:g}, i.e. about {viscous_critical:.3f} of "
    "critical at {frequency:g} Hz, close to the chain's third mode): the lightly damped chain rings "
    "and the amplitude differences grow to {viscous_over_amp:.1f} x A; this is the closest option "
    "overall but its level is set by the assumed damping ratio, not by anything measured, and with "
    "springs going slack it is the case most sensitive to integrator details (its values have moved "
    "between kernel revisions; the friction cases' have not). Applied at top: prescribing the DEM's "
    "amplitude at the top makes the floor move {top_floor_mm:.1f} mm ({top_floor_over_amp:.0f} x A, "
    "a floor Gamma of about {top_floor_gamma:.0f}) almost whatever A is (the friction capacity, not "
    "A, sets the drive needed), settles {top_mm:.2f} mm almost independently of A, and is not the "
    "DEM's drive (the DEM drives the floor).",
    "**Closest.** Overall `{best_case}` (mean |error| {best_err_pct:.0f} %); among the friction "
    "(thesis) dampers `{best_friction_case}` ({best_friction_err_pct:.0f} %"
    "{best_friction_is_top:, and only because its floor is driven far harder than the DEM's|}); the "
    "physical base case is {base_err_pct:.0f} % low. {all_low:No option reaches the DEM: all are "
    "low in every run.|Some option reaches the DEM in some run.}",
    "**Time history.** The DEM reaches half its final settlement after {dem_t_half:.2f} s (within "
    "the first {dem_t_half_cycles:.0f} cycles); the layered closure relaxes with "
    "{relaxation_time:g} s toward a level fixed by the steady amplitude and reaches half after "
    "{layered_t_half:.2f} s. At Gamma > {gamma_lift_off:g} the DEM's surface is measured in flight "
    "during shaking (the scatter in the figure); read the settled value at the end.",
    "## Structure angle",
    "DEM: angle of the sphere-sphere contact normals above the horizontal (all contacts of the "
    "bed; random orientation gives mean {random_mean:.1f}, median {random_median:.0f} deg). "
    "Eq. 4-26: the structure angle the layered model assigns to the DEM's measured bulk density "
    "(central region). Layered: the mean over layers of the `base` case's theta (wedge-in, theta "
    "from density) at the start and at {duration:g} s.",
    "| bin | Gamma | DEM mean before -> after | median before -> after | load-weighted before -> "
    "after | bulk density kg/m^3 | Eq. 4-26 before -> after | layered theta start -> end | thesis "
    "|\n|---|---|---|---|---|---|---|---|---|\n{angle_runs}",
    "![contact-angle histograms]({fig_angle})",
    "The DEM's contact angles are far below the model's theta: mean {mean_rest:.1f} deg at rest "
    "(close to random, {random_mean:.1f}), load-weighted {load_rest:.1f} deg, against the thesis' "
    "{thesis_theta:g} deg and Eq. 4-26's {eq426_rest:.1f} deg at the DEM's density. Eq. 4-26 is a "
    "regular-packing geometry; the DEM's random packing at the same density has a contact network "
    "with no single angle, and even weighting by vertical load leaves it {load_gap:.0f}+ deg "
    "below.\n\n"
    "What vibration did: the bed got denser (Eq. 4-26 therefore raises theta by "
    "{eq426_change:+.1f} deg, toward {theta_densest:g}, and the layered model's own theta rises with "
    "its consolidation, though only by the little its small settlement allows), but the DEM's "
    "contact angles did not follow: the mean changed by {mean_change:+.1f} deg and the median by "
    "{median_change:+.1f} deg (the median fell in {median_down:d} of {n_runs:d} runs), while the "
    "load-weighted angle rose by {load_change:+.1f} deg (the load concentrates on steeper chains). "
    "So densification by vibration lowered or kept the typical contact angle (as the thesis' Ch. 5: "
    "consolidation lowers the contact angle) and did not raise it toward {theta_densest:g} deg as "
    "Ch. 4's density relation (Eq. 4-26, theta_relation = density) assumes; only the load-carrying "
    "contacts steepen a little. The changes are {max_change:.1f} deg at most, within "
    "{angle_bin:g} deg bins of {contacts:.0f} contacts. The histograms spread rather than shift: the "
    "share of contacts steeper than {steep:g} deg goes from {steep_before:.1f} % to "
    "{steep_after:.1f} %, and that flatter than {flat:g} deg from {flat_before:.1f} % to "
    "{flat_after:.1f} %.",
    "## Wall pressure",
    "The layered model has no lateral-pressure tool yet, so the DEM's wall pressure is compared "
    "with Janssen's formula only: p_h(y) = (rho g R_h / mu)(1 - exp(-mu K y / R_h)), R_h = D/4, "
    "mu = tan {friction_angle:g} deg (the DEM's wall friction), y = depth of the band centre below "
    "the surface, rho = the DEM's overall bulk density (total mass / (pi R^2 h)), K = 1 - sin phi "
    "(Rankine/Jaky, {K_rankine:.3f}) and K = the DEM's apparent K of the lower bed; as a diagnostic "
    "also with the DEM's K and the wall friction the DEM actually mobilises, mu_mob = (vertical "
    "wall force) / (horizontal wall force), summed over the bands. The thesis' Ch. 5 increase "
    "after vibration is the next section. Bands are {band_mm:.0f} mm; the top band is cut at the "
    "surface and is left out of the rms error.",
    "| bin | state | rho kg/m^3 | K DEM (lower bed) | mu_mob | floor force / weight | depth mm | "
    "DEM Pa | Janssen K=1-sin phi Pa | Janssen K DEM Pa | Janssen K DEM, mu_mob Pa | DEM K per band "
    "| rms rel. error (K=1-sin phi / K DEM / K DEM + mu_mob) |\n"
    "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n{pressure_rows}",
    "![wall pressure profiles]({fig_pressure})",
    "{pressure_fits}. Janssen with the full wall friction (mu = tan {friction_angle:g} deg = "
    "{mu_full:.3f}) predicts {janssen_rankine_share:.1f} (K = 1 - sin phi) and "
    "{janssen_dem_share:.1f} (the DEM's own K) times the DEM's wall pressure at rest: the DEM's wall "
    "friction is far from fully mobilised (mu_mob {mu_mob_rest:.2f} at rest, {mu_mob_after:+.2f} "
    "after shaking, when the floor carries {floor_ratio_after:.2f} of the weight; more than "
    "{full_weight:g} means the wall friction has reversed and pulls the bed down), so the vertical "
    "stress, and with it the wall pressure, stays close to hydrostatic, K rho g y, over these "
    "shallow beds ({fill_diameters:.1f} bin diameters). With the mobilised friction the same "
    "formula follows the DEM within {mob_err:.0f} % rms (the top band, cut at the surface, is left "
    "out). Janssen's assumption of fully mobilised wall friction, not the K, is what fails here; "
    "the K = 1 - sin phi of the thesis is in addition below the DEM's {K_dem_all:.2f}.",
    "## Wall pressure after vibration (Ch. 5)",
    "The DEM measures the wall pressure at rest before and after shaking, in the same bands above "
    "the floor. Ch. 5 predicts its rise from the consolidation (`sim.loads`): the contact change "
    "p_h1 = dh p_h0 / (h - dh) (Eq. 5-6) and the resisted lateral expansion p_h2 = k_A S dh "
    "sin theta cos theta / S_w (Eq. 5-9; S the floor area, S_w = pi D h the wall of a layer). To test the mechanism rather than the layered "
    "model's (far too small) settlement, each layer, one particle diameter thick, is given the "
    "DEM's own measured settlement spread evenly (dh = settlement / layers), p_h0 is the DEM's "
    "pressure before shaking and theta its mean contact angle; k_A is either the wheat's "
    "{k_a_wheat:.3g} N/m per m^2 that the thesis uses or the DEM bed's own contact stiffness "
    "k_n / d^2 = {k_a_dem:.3g} N/m per m^2. Means over the bands below the surface:",
    "| bin | Gamma | DEM settlement mm | dh per layer mm | p_h0 Pa | DEM change Pa | DEM change % | "
    "p_h1 Pa | p_h1 % | p_h2, wheat k_A Pa | p_h2, DEM k_A Pa |\n"
    "|---|---|---|---|---|---|---|---|---|---|---|\n{ch5_rows}",
    "The DEM's wall pressure {ch5_all_rise:rises after every shaking|does not rise after every shaking}"
    ": its changes, {ch5_dem_pct:+.0f} %, are of both signs and within the scatter of a band's "
    "pressure (a few dozen wall contacts per band). The contact-change term alone predicts "
    "{ch5_ph1_pct:.0f} % ({ch5_ph1_ratio:.2f} times the rise where there is one): the DEM neither "
    "confirms nor refutes Eq. 5-6, whose effect is smaller than the DEM's resolution here. It does "
    "refute Eq. 5-9 at face value: with the wheat's k_A the two terms give {ch5_wheat_ratio:.1f} "
    "times the measured rise, and with the stiffness of the DEM's own contacts {ch5_dem_ratio:.3g} "
    "times. The DEM's consolidation is rearrangement of particles, not an elastic compression "
    "held against the wall, so Eq. 5-9 (which turns dh into a lateral strain at the bulk's "
    "rigidity) does not describe it; only its calibration to a material's measured k_A keeps it "
    "finite. What the DEM does support of Ch. 5 is the static part with the wall friction it "
    "mobilises (previous section).",
    "## Cost",
    "DEM: stepping wall time (inside `O.run`, one thread, shared machine: the stored runs' cost per "
    "particle-step spans a factor {dem_cost_spread:.1f}) from the `/yade` attrs. Layered (`base` case, after a warm-up run of every case that "
    "compiles the kernels), measured with `time.perf_counter` in this run: whole = scene check, "
    "chain and table set-up and stepping (`scene_from_dict` + `simulate`); stepping = the time "
    "inside the stepping loop only (`Simulation.wall_time`), the like of the DEM's figure; per "
    "layer-step = stepping / (steps x layers).",
    "| bin | Gamma | spheres | DEM wall s / simulated s | DEM s / particle-step | DEM steps | layers "
    "| layered steps | layered whole s / simulated s | layered stepping s / simulated s | layered s "
    "/ layer-step | DEM / layered, whole | DEM / layered, stepping |\n"
    "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n{cost_runs}",
    "Per simulated second the layered model is {cost_whole.lo:.1e} to {cost_whole.hi:.1e} times "
    "cheaper counting its whole run, {cost_stepping.lo:.1e} to {cost_stepping.hi:.1e} times "
    "counting stepping only (as the DEM's figure). The whole run is dominated by the fixed set-up "
    "(about {setup_s:.2f} s per scene), not by the {layered_steps:d} steps (dt {layered_dt_us:.0f} us "
    "against the DEM's {dem_dt_us:.0f} us) of a {layers:.0f} layer chain. Everything in this report "
    "(all {n_layered:d} layered runs, the figures) took {elapsed:.1f} s.",
    "## Where the layered model agrees and where it does not",
    "- Settlement: the DEM compacts {dem_mm:.1f} mm in {dem_duration_s:.3g} s ({dem_pct:.1f} % of the "
    "fill), about linearly in A from Gamma {gamma_low:g} to {gamma_mid:g} and more slowly above. The "
    "layered model with the thesis' rule (closure = amplitude difference) on a floor-driven chain "
    "gives {base_err_runs:+.0f} % (base case): settlements of about {base_over_amp:.1f} of the floor "
    "amplitude, bounded by the small relative motion of a chain driven above its fundamental. The "
    "closest option, `{best_case}`, is {best_err_runs:+.0f} % off, with an assumed damping ratio. The "
    "sign of the trend (more settlement at larger A) agrees; the magnitude and the mechanism do "
    "not.\n"
    "- What would be needed: a settlement rule driven by loss of contact and rearrangement (the "
    "DEM compacts most where the bed flies, Gamma > {gamma_lift_off:g}), or a closure rule "
    "calibrated on the DEM's compaction per cycle; the present rule cannot produce several mm from "
    "sub-mm relative amplitudes.\n"
    "- Structure angle: Eq. 4-26 ({eq426_all:.0f} deg) and the thesis' {thesis_theta:g} deg are not "
    "what the DEM's contacts show (mean ~{mean_all:.0f} deg, load-weighted ~{load_all:.0f} deg), and "
    "the DEM's typical contact angle does not rise as the bed densifies under vibration (median down "
    "in {median_down:d} of {n_runs:d} runs), against Ch. 4's theta_relation = density and closer to "
    "Ch. 5; in the layered model the choice changes the settlement by {theta_fixed_abs_pct:.0f} % "
    "only.\n"
    "- Wall pressure: the layered model has no lateral-pressure tool; Janssen with fully mobilised "
    "wall friction predicts {janssen_share_all:.1f} times the DEM's wall pressure (either K), with "
    "the friction the DEM mobilises it fits.\n"
    "- Cost: {cost_whole:.0e} x cheaper per simulated second (whole run), {cost_stepping:.0e} x "
    "stepping only.\n"
    "- Caveats: {seeds_per_bin:d} seed per bin; small bins (R/d = {bin_over_d:g}, strong wall "
    "effects); soft spheres (E {young:.0e} Pa); k_A is the thesis' measured value, not fitted to the "
    "DEM; the DEM's settlement includes the {dem_rest_s:.3g} s rest, the layered one is at the end "
    "of the {duration:g} s drive.",
]

#: templates of the rows of :class:`Each` values, by name
ITEMS = {
    **HEADER_ITEMS,
    "case_row": "| `{case}` | {label} |",
    "case_head": "`{case}`",
    "rule": "---|",
    "settlement_row": "| {bin} | {gamma:g} | {amp_mm:.3f} | {dem_mm:.2f} ({dem_pct:.2f} %) | {case_cells} |",
    "settlement_cell": "{final_mm:.3f} ({err_pct:+.1f} %)",
    "mean_error_cell": "{err_pct:.0f} %",
    "best_row": "| {bin} | {gamma:g} | {dem_mm:.2f} | `{best}` | {best_mm:.3f} | {best_err_pct:+.1f} % | "
                "{base_mm:.3f} | {base_err_pct:+.1f} % | {base_over_amp:.2f} |",
    "angle_row": "| {bin} | {gamma:g} | {mean_before:.1f} -> {mean_after:.1f} | {median_before:.1f} -> "
                 "{median_after:.1f} | {load_before:.1f} -> {load_after:.1f} | {rho_before:.0f} -> "
                 "{rho_after:.0f} | {eq426_before:.1f} -> {eq426_after:.1f} | {theta_start:.2f} -> "
                 "{theta_end:.2f} | {thesis_theta:g} |",
    "no_difference": "no difference",
    "difference": "up to {pct:.2g} %",
    "state_rest": "at rest",
    "state_after": "after Gamma {gamma:g}",
    "pressure_row": "| {bin} | {state} | {rho:.0f} | {K_dem:.2f} | {mu_mob:+.3f} | {floor_ratio:.3f} | "
                    "{depth_mm:.0f} | {dem:.0f} | {janssen_rankine:.0f} | {janssen_dem:.0f} | "
                    "{janssen_mob:.0f} | {K_bands:.2f} | {err_rankine:.0f} % / {err_dem:.0f} % / "
                    "{err_mob:.0f} % |",
    "ch5_row": "| {bin} | {gamma:g} | {settlement_mm:.2f} | {dh_mm:.3f} | {p0:.0f} | {dem:+.0f} | {dem_pct:+.0f} | "
               "{ph1:.0f} | {ph1_pct:.0f} | {ph2_wheat:.0f} | {ph2_dem:.3g} |",
    "pressure_fit": "{bin} at rest: rms error {err_rankine:.0f} % with K = 1 - sin phi, {err_dem:.0f} % "
                    "with the DEM's K = {K_dem:.2f}, {err_mob:.0f} % with the DEM's K and mobilised mu = "
                    "{mu_mob:.3f}",
    "cost_row": "| {bin} | {gamma:g} | {spheres:d} | {dem_wall_per_s:.0f} | {dem_per_particle_step:.2e} | "
                "{dem_steps:d} | {layers:d} | {steps:d} | {whole_per_s:.3g} | {stepping_per_s:.3g} | "
                "{per_layer_step:.2e} | {ratio_whole:.2g} | {ratio_stepping:.2g} |",
}

#: digits in the templates' own text that are names, not numbers: citations of the
#: thesis, exponents and constants of formulas, and program names
NOT_NUMBERS = not_numbers(
    r"\b1 ?- ?(?:sin|exp)\b",                            # 1 - sin phi, 1 - exp(...)
    r"D/4|zeta_1|p_h[012]",                             # Ch. 5's p_h0, p_h1, p_h2
)

TEMPLATES = Templates(REPORT, ITEMS, NOT_NUMBERS)
render = TEMPLATES.render                  # render(numbers, mark=None) -> Markdown
template_texts = TEMPLATES.texts           # the templates' own words
template_fields = TEMPLATES.fields         # the names of the fields they use
typed_numbers = TEMPLATES.typed_numbers    # digits of a text that are not names


def write_report(numbers_, path):
    with open(path, "w") as fh:
        fh.write(render(numbers_))


def main(argv=None):
    t_start = time.perf_counter()
    bins = load_runs()
    if not bins:
        print("no stored DEM runs in", DATA, "- run validation/make_yade_runs.sh", file=sys.stderr)
        return 1
    warm_up(bins)
    res = analyse(bins)
    os.makedirs(FIGURES, exist_ok=True)
    shown = list(dict.fromkeys([res["ranking"][0], "base",
                                min((c for c in res["cases"] if not c.startswith("viscous")),
                                    key=lambda c: res["mean_abs_error"][c])]))
    fig_settlement_time(res, os.path.join(FIGURES, FIGURE_NAMES["time"]), shown)
    fig_settlement_amplitude(res, os.path.join(FIGURES, FIGURE_NAMES["amplitude"]))
    fig_structure_angle(res, os.path.join(FIGURES, FIGURE_NAMES["angle"]))
    fig_wall_pressure(res, os.path.join(FIGURES, FIGURE_NAMES["pressure"]))
    path = report_path("yade.md")
    write_report(numbers(res, time.perf_counter() - t_start), path)
    print(f"wrote {path} in {time.perf_counter() - t_start:.1f} s")
    for c in res["ranking"]:
        print(f"  {c:12s} mean |rel. error| {100 * res['mean_abs_error'][c]:6.1f} %")
    best = res["ranking"][0]
    # a cross-check, not a reproduction: the page states the gaps; it fails only if a number is not finite
    ok = all(math.isfinite(v) for v in res["mean_abs_error"].values())
    print(summary_line("yade.md", f"{len(res['mean_abs_error'])} model variants against the stored DEM runs, "
                       f"closest {best} (mean |error| {100 * res['mean_abs_error'][best]:.0f} %)", ok))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
