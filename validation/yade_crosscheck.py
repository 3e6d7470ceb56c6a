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
"""

import glob
import math
import os
import re
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(HERE, "data", "yade")
REPORT = os.path.join(HERE, "report")
FIGURES = os.path.join(REPORT, "figures")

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
def layered_scene(run, rho_max_dem, options, record=("structure_angle", "contact_force")):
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
        "run": {"duration": DURATION, "record_interval": 1e-3, "record": list(record)},
    }
    if options["damping"] == "viscous":
        d["model"]["damping_ratio"] = VISCOUS_RATIO
    if options["max_bulk_density"] == "dem":
        d["material"]["max_bulk_density"] = rho_max_dem
    return d


def run_layered(run, rho_max_dem, case):
    """Run one case on one DEM run; returns a dict of results (SI units)."""
    from sim.integrate import simulate
    from sim.scene.load import scene_from_dict

    options = dict(BASE, **CASES[case][1])
    t0 = time.perf_counter()
    sim, out = simulate(scene_from_dict(layered_scene(run, rho_max_dem, options)))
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
    """Janssen wall pressure p_h(y) = (rho g R_h / mu)(1 - exp(-mu K y / R_h)), R_h = D/4 (Pa).

    mu defaults to tan(FRICTION_ANGLE), the DEM's wall friction; mu -> 0 gives the
    hydrostatic limit K rho g y.
    """
    if mu is None:
        mu = math.tan(math.radians(FRICTION_ANGLE))
    rh = diameter / 4.0
    y = np.asarray(depth, dtype=float)
    if abs(mu) < 1e-12:
        return K * rho * G * y
    return rho * G * rh / mu * -np.expm1(-mu * K * y / rh)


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
def analyse(bins, cases=tuple(CASES)):
    """All comparisons -> results dict (no files written)."""
    res = {"bins": {}, "cases": list(cases)}
    for name, entry in bins.items():
        rho_max = densest(entry)
        rows = []
        for run in entry["vib"]:
            a = run["attrs"]
            rows.append({"run": run, "gamma": run["gamma"], "amplitude": float(a["amplitudes"][0]),
                         "dem": a["settlement"], "dem_percent": a["settlement_percent"],
                         "fill": a["surface_height_before"],
                         "layered": {c: run_layered(run, rho_max, c) for c in cases}})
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
            ax.axvline(DURATION, color="0.7", lw=0.8, ls=":")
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
        ax.set_ylabel("settlement after 1.5 s (mm)")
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


# ----------------------------------------------------------------------------- report
def _f(x, fmt="{:.3g}"):
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else fmt.format(x)


def _pct(x):
    return f"{100 * x:+.1f} %"


def write_report(res, path, figure_names, elapsed):
    L = []
    w = L.append
    ranking = res["ranking"]
    w("# Layered model vs YADE (DEM)")
    w("")
    w("Generated by `python3 validation/yade_crosscheck.py` from the stored DEM runs in "
      "`validation/data/yade/` (regenerate those with `validation/make_yade_runs.sh`; "
      "definitions in `yade_scripts/README.md`). The DEM: spheres d 5 mm (+-7 %), particle "
      "density 1439 kg/m^3, friction 25 deg (particles and wall), shaken at 30 Hz for 1.5 s "
      "(then 0.15 s at rest) at Gamma = A w^2/g = 0.5, 1.5, 3.")
    w("")
    w("## Set-up of the layered model")
    w("")
    w("Same bin (diameter; fill height = the DEM's measured surface height before shaking), "
      "bulk density = the DEM's measured initial bulk density (central region), particle "
      f"density {PARTICLE_DENSITY:g} kg/m^3, friction {FRICTION_ANGLE:g} deg, unit-area rigidity "
      f"k_A = {UNIT_AREA_RIGIDITY:.3g} N/m per m^2 (the thesis' measured value; nothing in the DEM "
      "calibrates another), one layer per 5 mm kernel (as the thesis' Table 4-1), 30 Hz sine of "
      "the DEM's amplitude for 1.5 s, wedge-in consolidation with a per-layer densest-packing cap "
      f"and relaxation time {RELAXATION_TIME} s (as the protocol scenes). Cases (each changes one "
      "option of the base case):")
    w("")
    _head(w, ["case", "options"])
    for c in res["cases"]:
        w(f"| `{c}` | {CASES[c][0]} |")
    w("")
    w("rho_max DEM = the densest bulk density the DEM reached in that bin: " + ", ".join(
        f"{n} {b['rho_max']:.0f} kg/m^3" for n, b in res["bins"].items())
      + f"; the Eq. 4-26 default is {PARTICLE_DENSITY / 1.5714445873253744:.0f} kg/m^3 (theta = 60 deg).")
    w("")
    # --- settlement table
    w("## Settlement")
    w("")
    w("Final settlement (mm; DEM after the 0.15 s rest, layered at 1.5 s) and the relative error "
      "of each layered case, (layered - DEM) / DEM.")
    w("")
    _head(w, ["bin", "Gamma", "A mm", "DEM mm (%)"] + [f"`{c}`" for c in res["cases"]])
    for name, r in _rows(res):
        cells = [f"{r['layered'][c]['final'] * 1e3:.3f} ({_pct(r['layered'][c]['rel_error'])})"
                 for c in res["cases"]]
        w(f"| {name} | {r['gamma']:g} | {r['amplitude'] * 1e3:.3f} | {r['dem'] * 1e3:.2f} "
          f"({r['dem_percent']:.2f} %) | " + " | ".join(cells) + " |")
    w("| mean abs. rel. error | | | | " + " | ".join(
        f"{100 * res['mean_abs_error'][c]:.0f} %" for c in res["cases"]) + " |")
    w("")
    w("Ranking by mean |relative error|: " + ", ".join(
        f"`{c}` {100 * res['mean_abs_error'][c]:.0f} %" for c in ranking) + ".")
    w("")
    w("Best case per run:")
    w("")
    _head(w, ["bin", "Gamma", "DEM mm", "best case", "layered mm", "rel. error", "base case mm",
              "base rel. error", "settlement / floor amplitude (base)"])
    for name, r in _rows(res):
        errors = {c: abs(r["layered"][c]["rel_error"]) for c in res["cases"]}
        cb = min(errors, key=errors.get)
        Lb, L0 = r["layered"][cb], r["layered"]["base"]
        w(f"| {name} | {r['gamma']:g} | {r['dem'] * 1e3:.2f} | `{cb}` | {Lb['final'] * 1e3:.3f} | "
          f"{_pct(Lb['rel_error'])} | {L0['final'] * 1e3:.3f} | {_pct(L0['rel_error'])} | "
          f"{L0['final'] / r['amplitude']:.2f} |")
    w("")
    w(f"![settlement against time]({figure_names['time']})")
    w("")
    w(f"![final settlement against amplitude]({figure_names['amplitude']})")
    w("")
    w(_settlement_text(res))
    w("")
    # --- structure angle
    w("## Structure angle")
    w("")
    w("DEM: angle of the sphere-sphere contact normals above the horizontal (all contacts of the "
      "bed; random orientation gives mean 32.7, median 30 deg). Eq. 4-26: the structure angle "
      "the layered model assigns to the DEM's measured bulk density (central region). Layered: "
      "the mean over layers of the `base` case's theta (wedge-in, theta from density) at the "
      "start and at 1.5 s.")
    w("")
    _head(w, ["bin", "Gamma", "DEM mean before -> after", "median before -> after",
              "load-weighted before -> after", "bulk density kg/m^3", "Eq. 4-26 before -> after",
              "layered theta start -> end", "thesis"])
    for name, r in _rows(res):
        a = r["run"]["attrs"]
        L0 = r["layered"]["base"]
        w(f"| {name} | {r['gamma']:g} | {a['structure_angle_mean_before']:.1f} -> "
          f"{a['structure_angle_mean_after']:.1f} | {a['structure_angle_median_before']:.1f} -> "
          f"{a['structure_angle_median_after']:.1f} | {a['structure_angle_load_weighted_before']:.1f} -> "
          f"{a['structure_angle_load_weighted_after']:.1f} | {a['bulk_density_before']:.0f} -> "
          f"{a['bulk_density_after']:.0f} | {eq426(a['bulk_density_before']):.1f} -> "
          f"{eq426(a['bulk_density_after']):.1f} | {L0['theta_start']:.2f} -> {L0['theta_end']:.2f} | "
          f"{THESIS_THETA} |")
    w("")
    w(f"![contact-angle histograms]({figure_names['angle']})")
    w("")
    w(_angle_text(res))
    w("")
    # --- pressure
    w("## Wall pressure")
    w("")
    w("The layered model has no lateral-pressure tool yet, so the DEM's wall pressure is compared "
      "with Janssen's formula only: p_h(y) = (rho g R_h / mu)(1 - exp(-mu K y / R_h)), R_h = D/4, "
      f"mu = tan {FRICTION_ANGLE:g} deg (the DEM's wall friction), y = depth of the band centre below "
      "the surface, rho = the DEM's overall bulk density (total mass / (pi R^2 h)), K = 1 - sin phi "
      "(Rankine/Jaky, 0.577) and K = the DEM's apparent K of the lower bed; as a diagnostic also "
      "with the DEM's K and the wall friction the DEM actually mobilises, mu_mob = (vertical wall "
      "force) / (horizontal wall force), summed over the bands. The thesis' Ch. 5 "
      "increase of the wall pressure under vibration is left out (the DEM pressures are measured "
      "at rest, before and after shaking). Bands are 20 mm; the top band is cut at the surface and "
      "is left out of the rms error.")
    w("")
    _head(w, ["bin", "state", "rho kg/m^3", "K DEM (lower bed)", "mu_mob", "floor force / weight",
              "depth mm", "DEM Pa", "Janssen K=1-sin phi Pa", "Janssen K DEM Pa", "Janssen K DEM, mu_mob Pa",
              "DEM K per band", "rms rel. error (K=1-sin phi / K DEM / K DEM + mu_mob)"])
    for name, b in res["bins"].items():
        states = [("at rest", b["entry"]["vib"][0], "before")] + [
            (f"after Gamma {r['gamma']:g}", r["run"], "after") for r in b["rows"]]
        for label, run, st in states:
            P = pressure_profiles(run, st)
            order = np.argsort(P["depth"])
            def fmt(arr, order=order):
                return ", ".join(f"{v:.0f}" for v in np.asarray(arr)[order])
            w(f"| {name} | {label} | {P['rho']:.0f} | {P['K_dem']:.2f} | {P['mu_mob']:+.3f} | "
              f"{P['floor_force_ratio']:.3f} | "
              + ", ".join(f"{v * 1e3:.0f}" for v in P["depth"][order]) + f" | {fmt(P['dem'])} | "
              f"{fmt(P['janssen_rankine'])} | {fmt(P['janssen_dem'])} | {fmt(P['janssen_mob'])} | "
              + ", ".join(f"{v:.2f}" for v in np.asarray(P["K_bands"])[order])
              + f" | {100 * P['err_rankine']:.0f} % / {100 * P['err_dem']:.0f} % / {100 * P['err_mob']:.0f} % |")
    w("")
    w(f"![wall pressure profiles]({figure_names['pressure']})")
    w("")
    w(_pressure_text(res))
    w("")
    # --- cost
    w("## Cost")
    w("")
    w("DEM: stepping wall time (inside `O.run`, one thread, shared machine: varies about x2 between "
      "runs) from the `/yade` attrs. Layered (`base` case, after a warm-up run of every case that "
      "compiles the kernels), measured with `time.perf_counter` in this run: whole = scene check, "
      "chain and table set-up and stepping (`scene_from_dict` + `simulate`); stepping = the time "
      "inside the stepping loop only (`Simulation.wall_time`), the like of the DEM's figure; per "
      "layer-step = stepping / (steps x layers).")
    w("")
    _head(w, ["bin", "Gamma", "spheres", "DEM wall s / simulated s", "DEM s / particle-step", "DEM steps",
              "layers", "layered steps", "layered whole s / simulated s", "layered stepping s / simulated s",
              "layered s / layer-step", "DEM / layered, whole", "DEM / layered, stepping"])
    ratios, ratios_step = [], []
    for name, r in _rows(res):
        a = r["run"]["attrs"]
        L0 = r["layered"]["base"]
        lw = L0["wall"] / DURATION
        ls = L0["wall_stepping"] / DURATION
        ratio, ratio_s = a["wall_per_simulated_second"] / lw, a["wall_per_simulated_second"] / ls
        ratios.append(ratio)
        ratios_step.append(ratio_s)
        w(f"| {name} | {r['gamma']:g} | {a['particle_count']} | {a['wall_per_simulated_second']:.0f} | "
          f"{a['wall_per_particle_step']:.2e} | {a['steps']} | {L0['layers']} | {L0['steps']} | {lw:.3g} | "
          f"{ls:.3g} | {L0['wall_stepping'] / (L0['steps'] * L0['layers']):.2e} | {ratio:.2g} | "
          f"{ratio_s:.2g} |")
    res["cost_ratio"] = (float(min(ratios)), float(max(ratios)))
    res["cost_ratio_stepping"] = (float(min(ratios_step)), float(max(ratios_step)))
    L0 = res["bins"][next(iter(res["bins"]))]["rows"][0]["layered"]["base"]
    w("")
    w(f"Per simulated second the layered model is {res['cost_ratio'][0]:.1e} to {res['cost_ratio'][1]:.1e} "
      f"times cheaper counting its whole run, {res['cost_ratio_stepping'][0]:.1e} to "
      f"{res['cost_ratio_stepping'][1]:.1e} times counting stepping only (as the DEM's figure). The "
      f"whole run is dominated by the fixed set-up (about {L0['wall'] - L0['wall_stepping']:.2f} s per "
      f"scene), not by the {L0['steps']} steps (dt {L0['dt'] * 1e6:.0f} us against the DEM's 14 us) of "
      "a 15-19 layer chain. Everything in this report (all "
      f"{sum(len(b['rows']) for b in res['bins'].values()) * len(res['cases'])} layered runs, the "
      f"figures) took {elapsed:.1f} s.")
    w("")
    # --- account
    w("## Where the layered model agrees and where it does not")
    w("")
    w(_account_text(res))
    w("")
    with open(path, "w") as fh:
        fh.write("\n".join(L))


def _head(w, cols):
    """Write a Markdown table header."""
    w("| " + " | ".join(cols) + " |")
    w("|" + "---|" * len(cols))


def _rows(res):
    return [(n, r) for n, b in res["bins"].items() for r in b["rows"]]


def _t_half(t, s, final):
    """First time the settlement reaches half of its final value (s)."""
    idx = np.nonzero(np.asarray(s) >= 0.5 * final)[0]
    return float(t[idx[0]]) if len(idx) and final > 0 else float("nan")


def _rng(v, f="{:.2f}"):
    lo, hi = f.format(min(v)), f.format(max(v))
    if lo == hi:
        return lo
    return f"{lo} to {hi}" if lo[0] in "+-" or hi[0] in "+-" else f"{lo}-{hi}"


def _settlement_text(res):
    rows = _rows(res)
    best = res["ranking"][0]
    fric = [c for c in res["cases"] if not c.startswith("viscous")]
    bestf = min(fric, key=lambda c: res["mean_abs_error"][c])
    def fr(case):
        return [r["layered"][case]["final"] / r["amplitude"] for _, r in rows]

    rng = _rng
    base_frac, dem_frac = fr("base"), [r["dem"] / r["amplitude"] for _, r in rows]
    top_ratio = [r["layered"]["base"]["top_amplitude"] / r["amplitude"] for _, r in rows]
    f1 = [r["layered"]["base"]["f1"] for _, r in rows]
    caps = [r["layered"]["base"]["cap"] for _, r in rows]
    fric_max = max(r["layered"][c]["final"] for _, r in rows for c in fric if c != "top")
    cmin = min(r["layered"][c]["contact_min"] for _, r in rows for c in ("base", "linear"))
    slack = [c for c in res["cases"] if min(r["layered"][c]["contact_min"] for _, r in rows) < 1e-9]
    top_floor_mm = [r["layered"]["top"]["floor_amplitude"] * 1e3 for _, r in rows]
    pre = min(r["layered"]["base"]["preload_top"] for _, r in rows)
    d_lin = max(abs(r["layered"]["linear"]["final"] / r["layered"]["base"]["final"] - 1) for _, r in rows)
    d_fix = [r["layered"]["theta-fixed"]["final"] / r["layered"]["base"]["final"] - 1 for _, r in rows]
    d_rho = max(abs(r["layered"]["rho-eq426"]["final"] / r["layered"]["base"]["final"] - 1) for _, r in rows)
    top_floor = [r["layered"]["top"]["floor_amplitude"] / r["amplitude"] for _, r in rows]
    top_s = [r["layered"]["top"]["final"] * 1e3 for _, r in rows]
    visc = fr("viscous")
    th_dem = [_t_half(*r["run"]["obs"]["settlement"], r["dem"]) for _, r in rows]
    th_lay = [_t_half(r["layered"]["base"]["time"], r["layered"]["base"]["settlement"],
                      r["layered"]["base"]["final"]) for _, r in rows]
    return "\n".join([
        f"**Base case (the physical default).** The chain's fundamental is {rng(f1, '{:.1f}')} Hz, so the "
        f"30 Hz floor drive is far above it: the top moves only {rng(top_ratio)} x the floor amplitude A "
        f"and the layers move almost together; the amplitude-difference rule then gives a settlement of "
        f"{rng(base_frac)} x A ({min(r['layered']['base']['final'] for _, r in rows) * 1e3:.3f}-"
        f"{max(r['layered']['base']['final'] for _, r in rows) * 1e3:.3f} mm), linear in A. The DEM "
        f"settles {rng(dem_frac, '{:.0f}')} x A ({min(r['dem'] for _, r in rows) * 1e3:.1f}-"
        f"{max(r['dem'] for _, r in rows) * 1e3:.1f} mm), i.e. 20-40 times more: its compaction is "
        "rearrangement (at Gamma > 1 the bed leaves the floor every cycle; at Gamma 0.5 it settles in "
        "slips), which a chain of springs whose closure is set by steady amplitude differences does "
        f"not have. Every floor-driven friction case stays below {fric_max * 1e3:.2f} mm.",
        "",
        f"**Options.** Unilateral vs linear contact: identical (largest difference {100 * d_lin:.2g} %); "
        f"the smallest spring force of the base case in any run is {cmin:.1f} Pa against the top spring's "
        f"preload of {pre:.1f} Pa, so no spring goes slack (the layered bed never leaves the floor, the "
        "DEM's does at Gamma > 1); springs do go slack in the cases "
        + ", ".join(f"`{c}`" for c in slack) + ", where unilateral contact matters. Theta fixed instead of "
        f"from density: {min(d_fix) * 100:+.1f} to {max(d_fix) * 100:+.1f} %. rho_max (DEM densest vs "
        "Eq. 4-26): " + ("no difference" if d_rho < 1e-8 else f"{100 * d_rho:.2g} %") + ", as the "
        f"per-layer cap (column total {rng([c * 1e3 for c in caps], '{:.1f}')} mm with the DEM's densest) "
        "is never reached. Relative friction: x1.5-1.6 the base. Viscous absolute (mass-proportional, "
        f"zeta_1 = {VISCOUS_RATIO}, i.e. about {VISCOUS_RATIO * np.mean(f1) / FREQUENCY:.3f} of critical "
        "at 30 Hz, close to the chain's third mode): the lightly damped chain rings and the "
        f"amplitude differences grow to {rng(visc, '{:.1f}')} x A; this is the closest option overall "
        "but its level is set by the assumed damping ratio, not by anything measured, and with springs "
        "going slack it is the case most sensitive to integrator details (its values moved by up to "
        "15 % between kernel revisions; the friction cases did not). Applied at top: "
        f"prescribing the DEM's amplitude at the top makes the floor move {rng(top_floor_mm, '{:.1f}')} mm "
        f"({rng(top_floor, '{:.0f}')} x A, a floor Gamma of about "
        f"{max(top_floor_mm) * 1e-3 * (2 * math.pi * FREQUENCY) ** 2 / G:.0f}) almost whatever A is (the friction "
        f"capacity, not A, sets the drive needed), settles {rng(top_s)} mm almost independently of A, and "
        "is not the DEM's drive (the DEM drives the floor).",
        "",
        f"**Closest.** Overall `{best}` (mean |error| {100 * res['mean_abs_error'][best]:.0f} %); among "
        f"the friction (thesis) dampers `{bestf}` ({100 * res['mean_abs_error'][bestf]:.0f} %"
        + (", and only because its floor moves some 10 mm); " if bestf == "top" else "); ")
        + "the physical base case is "
        f"{100 * res['mean_abs_error']['base']:.0f} % low. No option reaches the DEM: all are low in every run.",
        "",
        f"**Time history.** The DEM reaches half its final settlement after {rng(th_dem)} s (mostly in the "
        f"first 5-10 cycles); the layered closure relaxes with {RELAXATION_TIME} s toward a level fixed by "
        f"the steady amplitude and reaches half after {rng(th_lay)} s. At Gamma > 1 the DEM's surface is "
        "measured in flight during shaking (the scatter in the figure); read the settled value at the end.",
    ])


def _angle_text(res):
    rows = _rows(res)
    dmean = [r["run"]["attrs"]["structure_angle_mean_after"] - r["run"]["attrs"]["structure_angle_mean_before"]
             for _, r in rows]
    dmed = [r["run"]["attrs"]["structure_angle_median_after"] - r["run"]["attrs"]["structure_angle_median_before"]
            for _, r in rows]
    dload = [r["run"]["attrs"]["structure_angle_load_weighted_after"]
             - r["run"]["attrs"]["structure_angle_load_weighted_before"] for _, r in rows]
    deq = [eq426(r["run"]["attrs"]["bulk_density_after"]) - eq426(r["run"]["attrs"]["bulk_density_before"])
           for _, r in rows]
    b0 = [r["run"]["attrs"]["structure_angle_mean_before"] for _, r in rows]
    lw0 = [r["run"]["attrs"]["structure_angle_load_weighted_before"] for _, r in rows]

    def share(state, lo, hi):
        e, h = state["angle_bin_edges"], state["angle_histogram"]
        return float(h[(e[:-1] >= lo) & (e[1:] <= hi)].sum() / h.sum())

    st = [(r["run"]["states"]["before"], r["run"]["states"]["after"]) for _, r in rows]
    steep0, steep1 = [share(b, 60, 90) for b, _ in st], [share(a, 60, 90) for _, a in st]
    flat0, flat1 = [share(b, 0, 15) for b, _ in st], [share(a, 0, 15) for _, a in st]
    return (
        f"The DEM's contact angles are far below the model's theta: mean {min(b0):.1f}-{max(b0):.1f} deg "
        f"at rest (close to random, 32.7), load-weighted {min(lw0):.1f}-{max(lw0):.1f} deg, against "
        f"the thesis' {THESIS_THETA} deg and Eq. 4-26's {eq426(min(r['run']['attrs']['bulk_density_before'] for _, r in rows)):.1f}-"
        f"{eq426(max(r['run']['attrs']['bulk_density_before'] for _, r in rows)):.1f} deg at the DEM's "
        "density. Eq. 4-26 is a regular-packing geometry; the DEM's random packing at the same density "
        "has a contact network with no single angle, and even weighting by vertical load leaves it "
        f"{THESIS_THETA - max(lw0):.0f}+ deg below.\n\n"
        f"What vibration did: the bed got denser (Eq. 4-26 therefore raises theta by "
        f"{min(deq):+.1f} to {max(deq):+.1f} deg, toward 60, and the layered model's own theta rises "
        "with its consolidation, though only by the little its small settlement allows), but the DEM's "
        f"contact angles did not follow: the mean changed by {min(dmean):+.1f} to {max(dmean):+.1f} deg "
        f"and the median by {min(dmed):+.1f} to {max(dmed):+.1f} deg (the median fell in "
        f"{sum(d < 0 for d in dmed)} of {len(dmed)} runs), while the load-weighted angle rose by "
        f"{min(dload):+.1f} to {max(dload):+.1f} deg (the load concentrates on steeper chains). So "
        "densification by vibration lowered or kept the typical contact angle (as the thesis' Ch. 5: "
        "consolidation lowers the contact angle) and did not raise it toward 60 deg as Ch. 4's "
        "density relation (Eq. 4-26, theta_relation = density) assumes; only the load-carrying "
        "contacts steepen a little. The changes are a few degrees at most, within 5 deg bins of a "
        "few thousand contacts. The histograms spread rather than shift: the share of contacts "
        f"steeper than 60 deg goes from {_rng([100 * x for x in steep0], '{:.1f}')} % to "
        f"{_rng([100 * x for x in steep1], '{:.1f}')} %, and that flatter than 15 deg from "
        f"{_rng([100 * x for x in flat0], '{:.1f}')} % to {_rng([100 * x for x in flat1], '{:.1f}')} %."
    )


def _pressure_text(res):
    parts = []
    after = [pressure_profiles(r["run"], "after") for _, r in _rows(res)]
    rest = [pressure_profiles(b["entry"]["vib"][0], "before") for b in res["bins"].values()]
    mob_err = [P["err_mob"] for P in rest + after]
    for name, b in res["bins"].items():
        P = pressure_profiles(b["entry"]["vib"][0], "before")
        parts.append(f"{name} at rest: rms error {100 * P['err_rankine']:.0f} % with K = 1 - sin phi, "
                     f"{100 * P['err_dem']:.0f} % with the DEM's K = {P['K_dem']:.2f}, "
                     f"{100 * P['err_mob']:.0f} % with the DEM's K and mobilised mu = {P['mu_mob']:.3f}")
    return ("; ".join(parts) + ". Janssen with the full wall friction (mu = tan 25 deg = 0.466) "
            "predicts about half the DEM's wall pressure even with the DEM's own K: the DEM's wall "
            f"friction is far from fully mobilised (mu_mob {_rng([P['mu_mob'] for P in rest])} at rest, "
            f"{_rng([P['mu_mob'] for P in after], '{:+.2f}')} after shaking, when the floor carries "
            f"{_rng([P['floor_force_ratio'] for P in after])} of the weight; > 1 means the wall friction "
            "has reversed and pulls the bed down), so the vertical stress, and with it "
            "the wall pressure, stays close to hydrostatic, K rho g y, over these shallow beds "
            "(1.8 bin diameters). With the mobilised friction the same formula follows the DEM "
            f"within {_rng([100 * e for e in mob_err], '{:.0f}')} % rms (the top band, cut at the surface, "
            "is left out). "
            "Janssen's assumption of fully mobilised wall friction, not the K, is what fails here; the "
            f"K = 1 - sin phi of the thesis is in addition below the DEM's "
            f"{_rng([P['K_dem'] for P in rest + after])}.")



def _account_text(res):
    rows = _rows(res)
    best = res["ranking"][0]
    base_err = [r["layered"]["base"]["rel_error"] for _, r in rows]
    best_err = [r["layered"][best]["rel_error"] for _, r in rows]
    return "\n".join([
        f"- Settlement: the DEM compacts {min(r['dem'] for _, r in rows) * 1e3:.1f}-"
        f"{max(r['dem'] for _, r in rows) * 1e3:.1f} mm in 1.5 s (2.9-12.4 % of the fill), about linearly "
        "in A from Gamma 0.5 to 1.5 and more slowly above. The layered model with the thesis' rule "
        "(closure = amplitude difference) on a floor-driven chain gives "
        f"{100 * min(base_err):+.0f} to {100 * max(base_err):+.0f} % (base case): settlements of about "
        "half the floor amplitude, bounded by the small relative motion of a chain driven above its "
        f"fundamental. The closest option, `{best}`, is {100 * min(best_err):+.0f} to "
        f"{100 * max(best_err):+.0f} % off, with an assumed damping ratio. The sign of the trend "
        "(more settlement at larger A) agrees; the magnitude and the mechanism do not.",
        "- What would be needed: a settlement rule driven by loss of contact and rearrangement (the "
        "DEM compacts most where the bed flies, Gamma > 1), or a closure rule calibrated on the "
        "DEM's compaction per cycle; the present rule cannot produce several mm from sub-mm relative "
        "amplitudes.",
        "- Structure angle: Eq. 4-26 (57-60 deg) and the thesis' 56.1 deg are not what the DEM's "
        "contacts show (mean ~35 deg, load-weighted ~48-52 deg), and the DEM's typical contact angle "
        "does not rise as the bed densifies under vibration (median down in 5 of 6 runs), against "
        "Ch. 4's theta_relation = density and closer to Ch. 5; in the layered model the choice changes "
        "the settlement by 1-2 % only.",
        "- Wall pressure: the layered model has no lateral-pressure tool; Janssen with fully mobilised "
        "wall friction predicts half the DEM's wall pressure (either K), with the friction the DEM "
        "mobilises it fits.",
        f"- Cost: {res['cost_ratio'][0]:.0e}-{res['cost_ratio'][1]:.0e} x cheaper per simulated second "
        f"(whole run), {res['cost_ratio_stepping'][0]:.0e}-{res['cost_ratio_stepping'][1]:.0e} x "
        "stepping only.",
        "- Caveats: one seed per bin; small bins (R/d = 4-5.5, strong wall effects); soft spheres (E 1e7 "
        "Pa); k_A is the thesis' measured value, not fitted to the DEM; the DEM's settlement "
        "includes the 0.15 s rest, the layered one is at the end of the 1.5 s drive.",
    ])


def main(argv=None):
    t_start = time.perf_counter()
    bins = load_runs()
    if not bins:
        print("no stored DEM runs in", DATA, "- run validation/make_yade_runs.sh", file=sys.stderr)
        return 1
    warm_up(bins)
    res = analyse(bins)
    os.makedirs(FIGURES, exist_ok=True)
    names = {"time": "yade_settlement_time.png", "amplitude": "yade_settlement_amplitude.png",
             "angle": "yade_structure_angle.png", "pressure": "yade_wall_pressure.png"}
    shown = list(dict.fromkeys([res["ranking"][0], "base",
                                min((c for c in res["cases"] if not c.startswith("viscous")),
                                    key=lambda c: res["mean_abs_error"][c])]))
    fig_settlement_time(res, os.path.join(FIGURES, names["time"]), shown)
    fig_settlement_amplitude(res, os.path.join(FIGURES, names["amplitude"]))
    fig_structure_angle(res, os.path.join(FIGURES, names["angle"]))
    fig_wall_pressure(res, os.path.join(FIGURES, names["pressure"]))
    write_report(res, os.path.join(REPORT, "yade.md"), {k: "figures/" + v for k, v in names.items()},
                 time.perf_counter() - t_start)
    print(f"wrote {os.path.join(REPORT, 'yade.md')} in {time.perf_counter() - t_start:.1f} s")
    for c in res["ranking"]:
        print(f"  {c:12s} mean |rel. error| {100 * res['mean_abs_error'][c]:6.1f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main())
