"""The work-precision page's analysis: the three problems run by the package and by ``solve_ivp``."""

import numpy as np

from sim.api import Simulation, simulate
from work_precision_problems import (CD_FRACTIONS, DURATION, FREQUENCY, FULL_DURATION, QUICK, RECORDS_PER_PERIOD,
                                     REFERENCE_DIVISOR, REPEATS, RK_STEPS, SCIPY_METHODS, SCIPY_RTOL, STIFF_DURATION,
                                     STIFF_RK_FRACTION, STIFF_RTOL, STIFF_SMALLEST, TARGETS, aligned_dt, full_scene,
                                     linear_reference, linear_scene, package_ladder, relative_error, steady_start)
from work_precision_scipy import scipy_ladder


def best(rows, key, target):
    """The fastest row with error at most target (or None)."""
    ok = [r for r in rows if r[key] <= target]
    return min(ok, key=lambda r: r["wall"]) if ok else None


def targets(pkg, sci, key="top_error"):
    out = []
    for e in TARGETS:
        p, s = best(pkg, key, e), best(sci, key, e)
        out.append({"error": e, "package_method": p and p["method"], "package_setting": p and p["setting"],
                    "package_row": p,
                    "package_wall": p and p["wall"], "scipy_method": s and s["method"],
                    "scipy_setting": s and s["setting"], "scipy_wall": s and s["wall"],
                    "ratio": (s["wall"] / p["wall"]) if p and s else None})
    return out


def observed_order(rows, method, key):
    """Least-squares slope of log(error) against log(dt) of one method's runs (errors above 1e-12)."""
    r = [x for x in rows if x["method"] == method and 1e-11 < x[key] < 0.3]
    if len(r) < 2:
        return None
    return float(np.polyfit(np.log([x["dt"] for x in r]), np.log([x[key] for x in r]), 1)[0])


def analyse(quick=False):
    """Run the three problems; ``quick``: fewer settings and shorter runs (same shape)."""
    q = QUICK if quick else {}
    cd = q.get("cd_fractions", CD_FRACTIONS)
    rk = q.get("rk_steps", RK_STEPS)
    methods = q.get("scipy_methods", SCIPY_METHODS)
    rtols = q.get("scipy_rtol", SCIPY_RTOL)
    repeats = q.get("repeats", REPEATS)
    duration = q.get("duration", DURATION)
    stiff_duration = q.get("stiff_duration", STIFF_DURATION)
    full_duration = q.get("full_duration", FULL_DURATION)
    divisor = q.get("reference_divisor", REFERENCE_DIVISOR)
    res = {"quick": quick, "duration": duration, "stiff_duration": stiff_duration, "full_duration": full_duration,
           "divisor": divisor}

    # (a) the linear damped chain, started on its steady state
    def make_a(d, run):
        return linear_scene(d, False, run)
    sc_a = make_a(duration, ())
    res["a_pkg"], res["a_dt_crit"] = package_ladder(duration, make_a, linear_reference(sc_a), repeats, cd, rk,
                                                    steady_start(sc_a))
    res["a_sci"] = scipy_ladder(sc_a, duration, methods, rtols, repeats)
    res["a_targets"] = targets(res["a_pkg"], res["a_sci"])

    # (c) the stiff floor: every explicit scheme is held to the floor spring's stability limit
    def make_c(d, run):
        return linear_scene(d, True, run)
    sc_c = make_c(stiff_duration, ())
    stiff_limit = {name: Simulation(make_c(stiff_duration, (f'run.integrator="{name}"',))).dt_limit for name in rk}
    stiff_rk = {name: [round(1.0 / (FREQUENCY * STIFF_RK_FRACTION * limit))] for name, limit in stiff_limit.items()}
    res["c_pkg"], res["c_dt_crit"] = package_ladder(stiff_duration, make_c, linear_reference(sc_c), 1,
                                                    tuple(f for f in cd if f >= STIFF_SMALLEST), stiff_rk,
                                                    steady_start(sc_c))
    res["c_sci"] = scipy_ladder(sc_c, stiff_duration, methods, q.get("stiff_rtol", STIFF_RTOL), 1, stiff=True)
    res["c_targets"] = targets(res["c_pkg"], res["c_sci"])

    # (b) the full model, against the same run at a much smaller step
    ri = 1.0 / (FREQUENCY * RECORDS_PER_PERIOD)
    ref_dt = aligned_dt(Simulation(full_scene(full_duration)).dt_limit / divisor, ri)
    ref_sim, ref_out = simulate(full_scene(full_duration, (f"run.dt={ref_dt!r}",)))
    ref_settle = float(ref_out["settlement"][-1])

    def full_ref(out):
        n = min(out["time"].size, ref_out["time"].size)
        return {"top_error": relative_error(out["top_displacement"][:n], ref_out["top_displacement"][:n]),
                "settlement_error": abs(float(out["settlement"][-1]) - ref_settle) / abs(ref_settle)}
    res["b_pkg"], res["b_dt_crit"] = package_ladder(full_duration, full_scene, full_ref, repeats,
                                                    tuple(f for f in cd if f >= 4.0 / divisor), {}, align=True)
    res["b_ref"] = {"dt": ref_sim.dt, "steps": ref_sim.n_steps, "settlement": ref_settle,
                    "dt_ratio": ref_sim.dt / res["b_dt_crit"]}
    res["orders"] = {
        "a_cd": observed_order(res["a_pkg"], "central-difference", "top_error"),
        "a_rk4": observed_order(res["a_pkg"], "rk4", "top_error"),
        "a_dop853": observed_order(res["a_pkg"], "dop853", "top_error"),
        "b_top": observed_order(res["b_pkg"], "central-difference", "top_error"),
        "b_settle": observed_order(res["b_pkg"], "central-difference", "settlement_error"),
    }
    return res

