"""The YADE cross-check's analysis: the stored DEM runs and the layered model run on the same bins.

:func:`load_runs` reads validation/data/yade/*.h5 (two bins, at rest and after 1.5 s at 30 Hz
with Gamma 0.5, 1.5, 3; layout in yade_scripts/README.md); :func:`run_layered` runs the
layered model on a run's bin with one of the options of :data:`CASES`; :func:`analyse` runs
every case on every run. The other references: Eq. (4-26) (:func:`eq426`), Janssen's wall
pressure (:func:`janssen`, :func:`pressure_profiles`) and Ch. 5's rise after vibration
(:func:`ch5_increase`).
"""

import glob
import math
import os
import re
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(HERE, "data", "yade")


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
    from sim.api import omega_first, scene_from_dict, simulate

    options = dict(BASE, **CASES[case][1])
    t0 = time.perf_counter()
    sim, out = simulate(scene_from_dict(layered_scene(run, rho_max_dem, options, duration=duration)))
    wall = time.perf_counter() - t0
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
    from sim.api import structure_angle_from_ratio

    try:
        return structure_angle_from_ratio(PARTICLE_DENSITY / rho)
    except ValueError:
        return float("nan")


def janssen(depth, rho, diameter, K, mu=None):
    """Janssen wall pressure (Eq. 5-1, :func:`sim.loads.pressure.janssen`), R_h = D/4 (Pa).

    mu defaults to tan(FRICTION_ANGLE), the DEM's wall friction.
    """
    from sim.api import janssen as janssen_eq51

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
    from sim.api import contact_change, expansion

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

