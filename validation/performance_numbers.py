"""The performance page's numbers: the fits, the verdict and every number the page states."""

import math

import numpy as np

import bench_kernel
from performance_analysis import (DEFAULT_SCENE, EIGEN_COUNT, EXPONENT_RANGE, FIGURES, LARGE_LAYERS,
                                  WORK_PRECISION_JSON, command, power_law)
from report_template import Pick, Seq, each, optional, provenance, span
from sim.api import THESIS_TOL

def measurements(res):
    """Every measured time and rate of ``res`` (the page is ok when all are finite and positive)."""
    vals = [res["compile_cached"]] + ([res["compile_cold"]] if res["compile_cold"] is not None else [])
    for k in res["kernel"]:
        vals += [k["kernel_layer_steps_per_s"], k["reference_layer_steps_per_s"], k["stepping_layer_steps_per_s"]]
    for r in res["layers"]["rows"] + res["durations"] + [res["protocol"]] + [d["ours"] for d in res["dem"]]:
        vals += [r["whole"], r["stepping"]]
    for e in res["eigen"]:
        vals += [e["lapack"], e["thesis"], e["tight"]]
    for d in res["dem"]:
        vals += [d["dem"]["stepping"], d["dem"]["whole"]]
    for r in res["ivp"]["rows"]:
        vals += [v for v in (r["package_wall"], r["scipy_wall"], r["ratio"]) if v is not None]
    vals += [m["stepping"] for m in res["ivp"].get("measured", {}).values()]
    return [float(v) for v in vals]


def fits(res):
    """The fitted exponents: {"layers", "layers_whole", "duration", "duration_whole"} (and "dt_height")."""
    lr, dr = res["layers"]["rows"], res["durations"]
    n = [r["layers"] for r in lr]
    out = {"layers": power_law(n, [r["stepping"] for r in lr])[0],
           "layers_whole": power_law(n, [r["whole"] for r in lr])[0],
           "duration": power_law([r["duration"] for r in dr], [r["stepping"] for r in dr])[0],
           "duration_whole": power_law([r["duration"] for r in dr], [r["whole"] for r in dr])[0]}
    large = [r for r in lr if r["layers"] >= LARGE_LAYERS]
    if len(large) >= 2:
        out["layers_large"] = power_law([r["layers"] for r in large], [r["stepping"] for r in large])[0]
    # dt at a fixed height, where stability (not the drive's steps per period) sets it
    limited = [r for r in lr if r["dt_fixed_height"] < r["dt"] * (1 - 1e-9)]
    if len(limited) >= 2:
        out["dt_height"] = power_law([r["layers"] for r in limited], [r["dt_fixed_height"] for r in limited])[0]
        out["dt_height_from"] = limited[0]["layers"]
    return out


def verdict(res):
    """(ok, layer exponent): every measurement finite and positive, and, in a full run, the layer
    exponent in range. A quick run (CI, a shared machine) does not judge a timing: its few small
    sizes and the machine's load move the exponent (0.79 measured under load)."""
    p = fits(res)["layers"]
    vals = measurements(res)
    timed_ok = res.get("quick", False) or EXPONENT_RANGE[0] <= p <= EXPONENT_RANGE[1]
    return all(math.isfinite(v) and v > 0 for v in vals) and timed_ok, p


def _ivp_numbers(res, default_rate):
    ivp = res["ivp"]
    if ivp["status"] == "missing":
        return each([{"json": WORK_PRECISION_JSON}], "ivp_missing")
    if ivp["status"] == "stale":
        return each([{"json": WORK_PRECISION_JSON, "their_commit": ivp["commit"]}], "ivp_stale")
    measured = ivp.get("measured") or {}
    rows, equivalents = [], []
    for r in ivp["rows"]:
        m = measured.get(r["package_method"])
        both = r["package_wall"] is not None and r["scipy_wall"] is not None
        # the rate at which solve_ivp delivers this accuracy, in the unit of the package's method
        eq = m["layer_steps"] / m["stepping"] * r["package_wall"] / r["scipy_wall"] if both and m else None
        if eq is not None:
            equivalents.append(eq)
        rows.append({"error": r["error"], "package_method": r["package_method"] or "none reaches it",
                     "scipy_method": r["scipy_method"] or "none reaches it",
                     "package_wall": optional(r["package_wall"], "cell"),
                     "scipy_wall": optional(r["scipy_wall"], "cell"), "ratio": optional(r["ratio"], "cell"),
                     "equivalent": optional(eq, "cell")})
    ratios = [r["ratio"] for r in ivp["rows"] if r["ratio"] is not None]
    rates = [{"method": k, "layers": m["layers"], "steps": m["steps"], "rate": m["layer_steps"] / m["stepping"]}
             for k, m in sorted(measured.items())]
    how = (each([{"rates": each(rates, "ivp_method_rate", "; "), "equivalent_best": max(equivalents),
                  "best_kernel": default_rate}], "ivp_rate") if equivalents else each([{}], "ivp_no_rate"))
    return each([{"json": WORK_PRECISION_JSON,
                  "commit_note": each([{"their_commit": ivp["commit"]}], "ivp_commit") if ivp["commit"]
                  else each([{}], "ivp_no_commit"), "quick_note": Pick(ivp.get("quick")),
                  "ivp_rows": each(rows, "ivp_row"), "how": how,
                  "ratios": each([{"ratio_span": span(ratios)}], "ivp_ratios") if ratios
                  else each([{}], "ivp_no_ratios")}], "ivp_table")


def numbers(res):
    """Every number (and choice of words) the page states, in the page's units."""
    plan, quick = res["plan"], res["quick"]
    N = provenance(command(quick))
    ok, _ = verdict(res)
    F = fits(res)

    # --- compile
    N["compile"] = (each([{"cached": res["compile_cached"], "cold": res["compile_cold"]}], "compile_cold")
                    if res["compile_cold"] is not None else each([{"cached": res["compile_cached"]}], "compile_quick"))
    N["repeats"], N["kernel_repeats"] = plan["repeats"], plan["kernel_repeats"]

    # --- kernel
    default = next(k for k in res["kernel"] if k["case"] == bench_kernel.CASES[0][0])
    N["kernel_steps"], N["reference_steps"] = plan["kernel_steps"], plan["reference_steps"]
    N["kernel_rows"] = each(res["kernel"], "kernel_row")
    N["default_scene"], N["default_layers"] = DEFAULT_SCENE, default["n_layers"]
    N["kernel_rate"], N["kernel_ratio"] = default["kernel_layer_steps_per_s"], default["ratio"]
    N["stepping_rate"] = default["stepping_layer_steps_per_s"]
    N["kernel_ratio_span"] = span(k["ratio"] for k in res["kernel"])
    N["ivp"] = _ivp_numbers(res, default["kernel_layer_steps_per_s"])

    # --- layers
    L = res["layers"]
    lr = L["rows"]
    lo, hi = lr[0], lr[-1]
    N["thickness_mm"] = 1e3 * L["thickness"]
    N["height_lo"], N["height_hi"] = lo["height"], hi["height"]
    N["n_lo"], N["n_hi"], N["n_sizes"] = lo["layers"], hi["layers"], len(lr)
    N["scan_dt"], N["scan_steps"] = lo["dt"], lo["steps"]
    N["scan_duration"] = lo["duration"]
    N["steps_per_period"] = round(1.0 / (L["frequency"] * lo["dt"]))
    N["record_ms"] = 1e3 * L["record_interval"]
    N["layer_rows"] = each(({"layers": r["layers"], "steps": r["steps"], "layer_steps": r["layer_steps"],
                             "stepping": r["stepping"], "whole": r["whole"], "rate": r["layer_steps"] / r["stepping"],
                             "per": 1e9 * r["stepping"] / r["layer_steps"]} for r in lr), "layer_row")
    N["exp_layers"], N["exp_layers_whole"] = F["layers"], F["layers_whole"]
    N["exp_lo"], N["exp_hi"] = EXPONENT_RANGE
    N["exp_under_one"] = Pick(F["layers"] < 1.0)
    N["large_fit"] = (each([{"exp": F["layers_large"], "from": LARGE_LAYERS}], "large_fit") if "layers_large" in F
                      else each([{}], "no_large_fit"))
    N["exp_inside"] = Pick(EXPONENT_RANGE[0] <= F["layers"] <= EXPONENT_RANGE[1])
    N["rate_lo"], N["rate_hi"] = lo["layer_steps"] / lo["stepping"], hi["layer_steps"] / hi["stepping"]
    # the fixed cost of a step: the smallest size's time per step less its layers at the
    # cheapest cost per layer-step of the scan
    per_layer_step = min(r["stepping"] / r["layer_steps"] for r in lr)
    N["per_step_lo_us"] = 1e6 * (lo["stepping"] / lo["steps"] - lo["layers"] * per_layer_step)
    N["per_layer_step_ns"] = 1e9 * per_layer_step
    N["height"] = L["height"]
    N["dt_height_hi"] = hi["dt_fixed_height"]
    N["dt_height_lo"] = lo["dt_fixed_height"]
    N["steps_factor_hi"] = hi["dt"] / hi["dt_fixed_height"]
    N["height_cost_hi"] = hi["stepping"] / hi["duration"] * hi["dt"] / hi["dt_fixed_height"]
    N["dt_height_fit"] = (each([{"dt_exp": F["dt_height"], "from": F["dt_height_from"]}], "dt_fit")
                          if "dt_height" in F else each([{}], "no_dt_fit"))
    N["fig_layers"], N["fig_duration"] = FIGURES["layers"], FIGURES["duration"]

    # --- durations
    dr = res["durations"]
    N["durations"] = Seq([r["duration"] for r in dr])
    N["duration_rows"] = each(({"duration": r["duration"], "steps": r["steps"], "stepping": r["stepping"],
                                "whole": r["whole"], "rate": r["layer_steps"] / r["stepping"],
                                "realtime": r["duration"] / r["whole"]} for r in dr), "duration_row")
    N["dur_layers"], N["dur_dt"] = dr[0]["layers"], dr[0]["dt"]
    N["exp_duration"], N["exp_duration_whole"] = F["duration"], F["duration_whole"]
    N["setup"] = dr[0]["whole"] - dr[0]["stepping"]
    per_second = dr[-1]["stepping"] / dr[-1]["duration"]
    N["stepping_per_s"] = per_second
    N["crossover"] = N["setup"] / per_second
    N["dur_under_one"] = Pick(F["duration_whole"] < 1.0)
    longest = dr[-1]
    N["longest"] = longest["duration"]
    N["longest_whole_over_stepping"] = longest["whole"] / longest["stepping"]
    N["writing_per_s"] = (longest["whole"] - longest["stepping"] - N["setup"]) / longest["duration"]
    N["writing_more"] = Pick(N["writing_per_s"] > longest["stepping"] / longest["duration"])

    # --- protocol
    P = res["protocol"]
    N["protocol_scene"], N["protocol_amp_steps"] = P["scene"], P["amplitude_steps"]
    N["protocol_duration"], N["protocol_layers"], N["protocol_steps"] = P["duration"], P["layers"], P["steps"]
    N["protocol_whole"], N["protocol_stepping"] = P["whole"], P["stepping"]
    N["protocol_rate"] = P["layer_steps"] / P["stepping"]
    N["protocol_rate_whole"] = P["layer_steps"] / P["whole"]
    N["protocol_realtime"] = P["duration"] / P["whole"]

    # --- eigen solvers
    E = res["eigen"]
    N["eigen_rows"] = each(({**e, "ratio_thesis": e["thesis"] / e["lapack"], "ratio_tight": e["tight"] / e["lapack"]}
                            for e in E), "eigen_row")
    N["eigen_count"], N["thesis_tol"] = EIGEN_COUNT, THESIS_TOL
    big = E[-1]
    N["eigen_n"], N["eigen_ratio_thesis"], N["eigen_ratio_tight"] = big["n"], big["thesis"] / big["lapack"], \
        big["tight"] / big["lapack"]
    N["eigen_lapack_s"], N["eigen_err_thesis"], N["eigen_err_lapack"] = big["lapack"], big["thesis_err"], \
        big["lapack_err"]

    # --- DEM
    D = res["dem"]
    drows = [{"name": d["name"], "particles": d["dem"]["particles"], "dem_stepping": d["dem"]["stepping"],
              "dem_whole": d["dem"]["whole"], "layers": d["ours"]["layers"], "steps": d["ours"]["steps"],
              "ours_stepping": d["ours"]["stepping"] / d["ours"]["duration"],
              "ours_whole": d["ours"]["whole"] / d["ours"]["duration"],
              "ratio_stepping": d["dem"]["stepping"] / (d["ours"]["stepping"] / d["ours"]["duration"]),
              "ratio_whole": d["dem"]["whole"] / (d["ours"]["whole"] / d["ours"]["duration"])} for d in D]
    N["dem_rows"] = each(drows, "dem_row")
    N["n_dem"] = len(drows)
    N["dem_particles"] = span(r["particles"] for r in drows)
    N["dem_threads"] = span(d["dem"]["threads"] for d in D)
    N["dem_median_stepping"] = float(np.median([r["ratio_stepping"] for r in drows]))
    N["dem_median_whole"] = float(np.median([r["ratio_whole"] for r in drows]))
    N["dem_span_stepping"] = span(r["ratio_stepping"] for r in drows)
    N["dem_span_whole"] = span(r["ratio_whole"] for r in drows)
    N["dem_cpu_s"] = span(r["dem_stepping"] for r in drows)
    N["ours_cpu_s"] = span(r["ours_whole"] for r in drows)
    N["dem_layers"] = span(r["layers"] for r in drows)

    # --- verdict and the page's own cost
    N["ok"] = Pick(ok)
    N["elapsed"] = res["elapsed"]
    N["quick"] = Pick(quick)
    return N


def headline(N):
    """The summary line's text: throughput, ratio to numpy, the layer exponent."""
    return (f"kernel {N['kernel_rate']:.2e} layer-steps/s, {N['kernel_ratio']:.0f}x numpy; "
            f"exponent in layers {N['exp_layers']:.2f}; protocol {N['protocol_whole']:.2f} s; "
            f"DEM {N['dem_median_whole']:.2g}x ours")

