"""The YADE cross-check's numbers: every number (and choice of words) the page states.

:func:`numbers` turns :func:`yade_analysis.analyse`'s results into the fields of
``yade_page``'s templates, in the page's units.
"""

import math

import numpy as np

from report_template import Named, Pick, Seq, Span, each, provenance, span
from yade_analysis import (CASES, FREQUENCY, FRICTION_ANGLE, G, GAMMA_LIFT_OFF, PARTICLE_DENSITY,
                           PARTICLE_DIAMETER, RELAXATION_TIME, STEEP, FLAT, THESIS_THETA, UNIT_AREA_RIGIDITY,
                           VISCOUS_RATIO, ch5_increase, eq426, pressure_profiles)
from yade_figures import FIGURE_NAMES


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
    from sim.api import THETA_DENSEST, densest_bulk_density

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

