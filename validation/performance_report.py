"""Performance of the layered simulator: throughput, scaling, the protocol, eigen solvers, the DEM's cost.

    python3 validation/performance_report.py            # writes report/performance.md and its figures
    python3 validation/performance_report.py --quick    # fewer sizes, shorter runs, no 1e5 layers (~20 s)

What is measured, all in this run on this machine (best of N timings in one process,
compile time excluded from every rate and stated separately):

* kernel throughput, layer-steps per second, of the compiled kernel and of the numpy
  reference backend for the component sets of ``validation/bench_kernel.py``
  (:func:`sim.bench.bench`), and their ratio;
* against the best ``solve_ivp`` method at equal accuracy: the rows that
  ``validation/work_precision.py`` writes to ``work_precision.json`` (read, not
  recomputed; when it is missing or from another commit the page says so);
* wall time against layer count (10 ... 1e5) at a fixed layer thickness and a fixed
  number of steps, and against simulated duration at the default scene's 60 layers,
  with the exponents fitted by least squares on log-log (:func:`power_law`); the claim
  checked is a cost linear in the layers (exponent in :data:`EXPONENT_RANGE`);
* the default protocol scene's wall time, run as ``sim run`` runs it;
* the eigen solvers (``sim modes --method``) on uniform chains
  (``validation/bench_modes.py``);
* the DEM's cost per simulated second, from the stored YADE runs' attrs
  (:func:`dem_cost`), beside the layered twin of each run
  (``validation/compaction_report.py``'s ``twin_scene``) timed here.

The report is computed, then written: :func:`analyse` measures, :func:`numbers`
returns every number the page states and :data:`TEMPLATES` renders them; no number is
typed into the prose (``tests/test_performance_report.py`` checks it). ``main`` prints
the page and, last, a one-line summary for ``validation/run_all.py``.
"""

import argparse
import itertools
import json
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

import bench_kernel  # noqa: E402
import bench_modes  # noqa: E402
from report_template import (HEADER, HEADER_ITEMS, Pick, Seq, Templates, each,  # noqa: E402
                             provenance, report_path, span, summary_line, write_page)

from sim.bench import _stepping_rate, bench  # noqa: E402
from sim.model.chain import build_chain  # noqa: E402
from sim.modes.inverse import THESIS_TOL  # noqa: E402
from sim.runner import run_to_file  # noqa: E402
from sim.scene import load_scene  # noqa: E402

COMMAND = "python3 validation/performance_report.py"
PAGE = "performance.md"
FIGURES = {"layers": "figures/performance_layers.png", "duration": "figures/performance_duration.png"}
WORK_PRECISION_JSON = "work_precision.json"
DEFAULT_SCENE = "wheat-model-bin"         # the default of `sim run`
PROTOCOL_SCENE = "wheat-protocol-30hz"    # the Sec. 4.4 protocol, physical defaults, at the model bin's 30 Hz
#: layer counts from which the fixed cost per step no longer shows (a second fit of the scan)
LARGE_LAYERS = 1000
#: modes the eigen solvers compute (as the thesis does)
EIGEN_COUNT = 3
#: the fitted exponent of wall time in the layer count that a cost linear in the layers allows
EXPONENT_RANGE = (0.8, 1.3)

#: what the full page and ``--quick`` measure
PLANS = {
    "full": {
        "kernel_cases": tuple(label for label, _sets in bench_kernel.CASES), "kernel_steps": 200_000,
        "reference_steps": 2_000, "kernel_repeats": 5,
        "layer_counts": (10, 30, 100, 300, 1_000, 3_000, 10_000, 30_000, 100_000), "layer_steps": 5_000,
        "durations": (1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0),
        "repeats": 3, "eigen_sizes": (10, 100, 1_000, 10_000, 100_000), "dem_runs": None, "cold_compile": True,
    },
    "quick": {
        "kernel_cases": (bench_kernel.CASES[0][0],), "kernel_steps": 50_000, "reference_steps": 500,
        "kernel_repeats": 3, "layer_counts": (30, 300, 3_000, 30_000), "layer_steps": 2_000,
        "durations": (1.0, 3.0, 10.0, 30.0), "repeats": 2, "eigen_sizes": (10, 100, 1_000),
        "dem_runs": ("r20_30hz_gamma1.5", "r27_30hz_gamma1.5", "tall_30hz_gamma1"), "cold_compile": False,
    },
}


def command(quick):
    return COMMAND + (" --quick" if quick else "")


# ----------------------------------------------------------------------------- measuring
def power_law(x, y):
    """Least-squares fit of ``y = c x^p`` on log-log; returns (p, c)."""
    p, logc = np.polyfit(np.log(np.asarray(x, float)), np.log(np.asarray(y, float)), 1)
    return float(p), float(math.exp(logc))


_RUN_NUMBER = itertools.count()


def timed_run(scene, folder, repeats):
    """Time ``scene`` two ways, best of ``repeats`` each, after one untimed run that compiles
    or loads its kernel:

    * ``whole`` (s): as ``sim run`` runs it, :func:`sim.runner.run_to_file` into a new
      history in ``folder`` (scene check, set-up, stepping, writing and closing the file);
    * ``stepping`` (s): the driver's loop alone on the same number of steps, as
      :mod:`sim.bench` times it (``Simulation.advance``: kernel, drive sampling, records in
      memory, blow-up checks), from its layer-steps/s.

    Also ``layers``, ``steps`` (taken, as the driver counts them), ``layer_steps``
    (layers x steps), ``dt`` (s), ``duration`` (s simulated) and ``compile`` (s, the
    untimed run's warm-up)."""
    layers = build_chain(scene).n
    whole, first = math.inf, None
    for _ in range(repeats + 1):
        path = os.path.join(folder, f"run-{next(_RUN_NUMBER)}.h5")
        t0 = time.perf_counter()
        s = run_to_file(scene, path, quiet=True)
        elapsed = time.perf_counter() - t0
        os.remove(path)
        if not s["complete"]:
            raise RuntimeError(f"{scene.name}: the run did not complete: {s['message']}")
        if first is None:
            first = s
        else:
            whole = min(whole, elapsed)
    steps = first["steps"]
    stepping = layers * steps / _stepping_rate(scene, steps, repeats)
    return {"whole": whole, "stepping": stepping, "layers": layers, "steps": steps, "layer_steps": layers * steps,
            "dt": first["dt"], "duration": first["duration"], "compile": first["compile_time"]}


def compile_times(cold):
    """(s loading or compiling the default scene's kernel in this process, s compiling it in a
    fresh process from an empty numba cache, or None when ``cold`` is false)."""
    from sim.integrate import Simulation

    cached = Simulation(load_scene(DEFAULT_SCENE)).warm_up()
    if not cold:
        return cached, None
    probe = ("from sim.integrate import Simulation; from sim.scene import load_scene; "
             f"print(Simulation(load_scene({DEFAULT_SCENE!r})).warm_up())")
    with tempfile.TemporaryDirectory() as empty:
        out = subprocess.run([sys.executable, "-c", probe], env=dict(os.environ, NUMBA_CACHE_DIR=empty),
                             capture_output=True, text=True, check=True)
    return cached, float(out.stdout.strip().splitlines()[-1])


def kernel_cases(plan):
    """bench_kernel's cases, each through :func:`sim.bench.bench` in this process."""
    rows = []
    for label, sets in bench_kernel.CASES:
        if label not in plan["kernel_cases"]:
            continue
        scene = bench_kernel.SCENES.get(label, DEFAULT_SCENE)
        b = bench(load_scene(scene, sets), kernel_steps=plan["kernel_steps"],
                  reference_steps=plan["reference_steps"], repeats=plan["kernel_repeats"])
        rows.append(dict(b, case=label, scene=scene))
    return rows


def layer_scan(plan, folder):
    """Wall time against layer count: the default scene at its own layer thickness (the column
    grows with the layers, dt stays put), the same number of steps at every size, no
    per-layer records. Each row also holds ``dt_fixed_height``, the step of the same layer
    count in the scene's own column height."""
    from sim.integrate import Simulation

    base = load_scene(DEFAULT_SCENE)
    thickness = base.get("bin.height") / base.get("layers.count")
    rows = []
    for n in plan["layer_counts"]:
        # beyond about 1200 layers the wheat's overburden would squeeze the bottom springs by more than
        # 10 layer thicknesses, which sim run refuses; without gravity nothing squeezes them, and the
        # stepping (and dt) the scan times is the same
        sets = [f"layers.count={n}", 'run.record=[]', "model.gravity=false"]
        grown = sets + [f"bin.height={n * thickness!r}"]
        dt = Simulation(load_scene(DEFAULT_SCENE, grown)).dt
        row = timed_run(load_scene(DEFAULT_SCENE, grown + [f"run.duration={plan['layer_steps'] * dt!r}"]),
                        folder, plan["repeats"])
        row["height"] = n * thickness
        row["dt_fixed_height"] = Simulation(load_scene(DEFAULT_SCENE, sets)).dt
        rows.append(row)
    return {"rows": rows, "thickness": thickness, "height": base.get("bin.height"),
            "frequency": base.get("excitation.frequency"), "record_interval": base.get("run.record_interval")}


def duration_scan(plan, folder):
    """Wall time against simulated duration: the default scene as shipped."""
    return [timed_run(load_scene(DEFAULT_SCENE, [f"run.duration={d!r}"]), folder, plan["repeats"])
            for d in plan["durations"]]


def protocol_cost(plan, folder):
    scene = load_scene(PROTOCOL_SCENE)
    return dict(timed_run(scene, folder, plan["repeats"]), scene=PROTOCOL_SCENE,
                amplitude_steps=len(scene.get("excitation.amplitudes")))


def eigen_costs(plan):
    """bench_modes' rows (n, LAPACK s, err, Appendix C rule s, err, tight s, err, solves) as dicts."""
    keys = ("n", "lapack", "lapack_err", "thesis", "thesis_err", "tight", "tight_err", "solves")
    return [dict(zip(keys, r)) for r in bench_modes.rows(plan["eigen_sizes"], count=EIGEN_COUNT)]


def dem_cost(path):
    """Cost of one stored YADE run, from its ``/yade`` attrs: ``stepping`` (wall s inside
    ``O.run`` per simulated s), ``whole`` (with the measurements, per simulated s),
    ``particles``, ``steps``, ``threads``, ``simulated`` (s, shaking and rest)."""
    import h5py

    with h5py.File(path, "r") as f:
        a = f["yade"].attrs
        return {"stepping": float(a["wall_per_simulated_second"]), "whole": float(a["wall_total_per_simulated_second"]),
                "particles": int(a["particle_count"]), "steps": int(a["steps"]), "threads": int(a["threads"]),
                "simulated": float(a["simulated_time"])}


def dem_costs(plan, folder):
    """Each selected stored DEM run's cost beside its layered twin's, per simulated second."""
    import compaction_report

    runs = compaction_report.dem_runs()
    names = sorted(runs) if plan["dem_runs"] is None else [n for n in plan["dem_runs"] if n in runs]
    rows = []
    for name in names:
        run = runs[name]
        ours = timed_run(compaction_report.twin_scene(run), folder, plan["repeats"])
        dem = dem_cost(os.path.join(compaction_report.ROOT, run["path"]))
        rows.append({"name": name, "path": run["path"], "dem": dem, "ours": ours})
    return rows


def solve_ivp_comparison(path, commit):
    """The equal-accuracy rows of ``work_precision.json`` (problem (a) of work_precision.md):
    {"status": "ok" | "missing" | "stale", "rows", "commit" (the file's, or None), "quick"}.
    A file whose ``commit`` is not ``commit`` (neither a prefix of the other) is stale; a file
    without one is accepted. A row's method, wall and ratio are None where no run reached
    its target error."""
    if not os.path.exists(path):
        return {"status": "missing", "rows": [], "commit": None}
    with open(path) as fh:
        data = json.load(fh)
    theirs = data.get("commit")
    if theirs and commit != "unknown" and not (str(theirs).startswith(commit) or commit.startswith(str(theirs))):
        return {"status": "stale", "rows": [], "commit": str(theirs)}
    keys = ("error", "package_method", "package_wall", "scipy_method", "scipy_wall", "ratio")
    return {"status": "ok", "rows": [{k: t.get(k) for k in keys} for t in data["targets"]],
            "commit": theirs, "quick": bool(data.get("quick", False))}


def package_rates(methods, folder, repeats):
    """{method: :func:`timed_run` of work_precision's problem (a) (``linear_scene``, its
    automatic step) with ``run.integrator = method}`` for each package method the rows name;
    a name that is not an integrator of this package is left out."""
    import work_precision

    from sim.errors import SceneError

    out = {}
    for method in sorted({m for m in methods if m}):
        try:
            scene = work_precision.linear_scene(work_precision.DURATION, run=[f"run.integrator={json.dumps(method)}"])
        except SceneError:
            continue
        out[method] = timed_run(scene, folder, repeats)
    return out


def analyse(quick=False):
    """Every measurement of the page -> results dict (writes nothing but temporary histories)."""
    plan = PLANS["quick" if quick else "full"]
    t_start = time.perf_counter()
    res = {"quick": quick, "plan": plan}
    res["compile_cached"], res["compile_cold"] = compile_times(plan["cold_compile"])
    res["kernel"] = kernel_cases(plan)
    commit = provenance(command(quick))["commit"]
    res["ivp"] = solve_ivp_comparison(report_path(WORK_PRECISION_JSON), commit)
    with tempfile.TemporaryDirectory() as folder:
        if res["ivp"]["status"] == "ok":
            res["ivp"]["measured"] = package_rates([r["package_method"] for r in res["ivp"]["rows"]], folder,
                                                   plan["repeats"])
        res["layers"] = layer_scan(plan, folder)
        res["durations"] = duration_scan(plan, folder)
        res["protocol"] = protocol_cost(plan, folder)
        res["dem"] = dem_costs(plan, folder)
    res["eigen"] = eigen_costs(plan)
    res["elapsed"] = time.perf_counter() - t_start
    return res


# ----------------------------------------------------------------------------- the page's numbers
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


def _cell(value, item="cell"):
    return each([{"value": value}], item) if value is not None else each([{}], "no_cell")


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
                     "package_wall": _cell(r["package_wall"]), "scipy_wall": _cell(r["scipy_wall"]),
                     "ratio": _cell(r["ratio"]), "equivalent": _cell(eq)})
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


# ----------------------------------------------------------------------------- figures
def figures(res):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    series = [("layers", res["layers"]["rows"], "layers", "layer count n", "n"),
              ("duration", res["durations"], "duration", "simulated duration T (s)", "T")]
    for key, rows, xkey, xlabel, sym in series:
        x = np.array([r[xkey] for r in rows], float)
        fig, ax = plt.subplots(figsize=(5.5, 4))
        xs = np.geomspace(x.min(), x.max(), 50)
        for ykey, fkey, marker, label in (("stepping", key, "o", "stepping"),
                                          ("whole", key + "_whole", "s", "whole run")):
            y = np.array([r[ykey] for r in rows])
            p, c = power_law(x, y)
            line, = ax.loglog(x, y, marker, label=f"{label} (best of {res['plan']['repeats']})")
            ax.loglog(xs, c * xs ** p, "-", color=line.get_color(), lw=0.9,
                      label=f"fit {label}: {c:.2g} {sym}^{p:.2f}")
        top = rows[-1]["stepping"]
        ax.loglog(xs, top * xs / x[-1], ":", color="0.5", lw=0.9, label="linear (slope 1), through the last point")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("wall time (s)")
        if key == "layers":
            ax.set_title(f"{DEFAULT_SCENE}, {rows[0]['steps']} steps, fixed layer thickness", fontsize=9)
        else:
            ax.set_title(f"{DEFAULT_SCENE}, {rows[0]['layers']} layers", fontsize=9)
        ax.grid(True, which="both", lw=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        path = report_path(FIGURES[key])
        os.makedirs(os.path.dirname(path), exist_ok=True)
        fig.savefig(path, dpi=90)
        plt.close(fig)


# ----------------------------------------------------------------------------- the page
REPORT = [
    "# Performance",
    HEADER,
    "Every time on this page was measured in this run, on the machine above, with `time.perf_counter` in one "
    "process, as the best of {repeats:d} timings ({kernel_repeats:d} for the kernel): the machine's cores are "
    "shared with other jobs, so the best timing is the least disturbed one, and figures vary by a few ten per cent "
    "between runs. Every ratio is of two figures measured in one run (this one, or work_precision's for the rows "
    "read from it). Compiling the kernel is excluded from every rate "
    "(each scene runs, or its kernel is warmed up, once before it is timed): {compile}. Layer-steps = layers x "
    "steps, as the driver counts them; a rate is layer-steps per second of wall time.",

    "## Kernel throughput against the numpy reference",
    "`sim.bench.bench` on the component sets of `validation/bench_kernel.py`: the compiled kernel (one call of "
    "{kernel_steps:d} steps, the drive sampled beforehand), the numpy reference backend on the same scene from the "
    "same state ({reference_steps:d} steps: it is a per-step loop, so fewer steps give the same rate), their ratio, "
    "and the driver's stepping (kernel, drive sampling and chunk bookkeeping).",
    "| case | scene | layers | kernel (layer-steps/s) | numpy reference (layer-steps/s) | kernel / numpy | "
    "stepping (layer-steps/s) |\n|---|---|---|---|---|---|---|\n{kernel_rows}",
    "The default scene (`{default_scene}`, {default_layers:d} layers: friction dampers, wedge-in, unilateral "
    "contact): {kernel_rate:.3g} layer-steps/s in the kernel, {kernel_ratio:.0f} x the numpy reference "
    "({kernel_ratio_span:.0f} x over the cases), {stepping_rate:.3g} layer-steps/s through the driver.",

    "## Against the best `solve_ivp` at equal accuracy",
    "{ivp}",

    "## Wall time against layer count",
    "The default scene's physics with the layer thickness held at the scene's own {thickness_mm:.2f} mm, so that "
    "the column grows with the layers ({height_lo:.3g} m at {n_lo:d} layers, {height_hi:.4g} m at {n_hi:d}) and "
    "the time step stays at {scan_dt:.3g} s ({steps_per_period:d} steps per drive period at every size). Every "
    "size runs the same {scan_steps:d} steps, so the same {scan_duration:.3g} s of simulated time: here a fixed "
    "number of steps and a fixed duration are one thing. No per-layer records; the scalars every {record_ms:g} ms "
    "to a history file, as `sim run` writes it. Stepping = the driver's loop (kernel, drive sampling, records, "
    "blow-up checks); whole = scene check, chain and table set-up, stepping and writing.",
    "| layers | steps | layer-steps | stepping (s) | whole (s) | layer-steps/s (stepping) | ns per layer-step |\n"
    "|---|---|---|---|---|---|---|\n{layer_rows}",
    "![wall time against layer count]({fig_layers})",
    "Least squares on log-log over the {n_sizes:d} sizes: stepping time ~ n^{exp_layers:.2f}, whole run "
    "~ n^{exp_layers_whole:.2f}. The claim is a cost linear in the layers (every step visits each layer a fixed "
    "number of times); this page accepts a fitted exponent in [{exp_lo:g}, {exp_hi:g}], and the stepping's is "
    "{exp_inside:inside it|OUTSIDE it}. Below a few hundred layers a fixed cost per step (drive sampling, "
    "records, chunk bookkeeping: about {per_step_lo_us:.2f} us per step at {n_lo:d} layers beside the cheapest "
    "{per_layer_step_ns:.2f} ns per layer-step of the scan) weighs{exp_under_one:, which keeps the fitted "
    "exponent under one|; the largest sizes are slower per layer-step still, and the fitted exponent is above one}: "
    "{rate_lo:.3g} layer-steps/s at {n_lo:d} layers against {rate_hi:.3g} at {n_hi:d}{large_fit}.",
    "Holding the column height instead (the scene's {height:.3g} m cut into thinner layers) shortens the step: "
    "a layer's mass falls with its thickness while its spring (`unit_area_rigidity`, per layer) does not, so the "
    "highest frequency rises. At {n_hi:d} layers dt is {dt_height_hi:.3g} s ({dt_height_lo:.3g} s at {n_lo:d}), "
    "{steps_factor_hi:.3g} x the steps per simulated second of the table above: a simulated second would cost "
    "about {height_cost_hi:.3g} s of stepping there (the measured cost per step times the steps){dt_height_fit}.",

    "## Wall time against simulated duration",
    "`{default_scene}` as shipped ({dur_layers:d} layers, dt {dur_dt:.3g} s, scalars every {record_ms:g} ms to "
    "the history), simulated durations {durations:g} s:",
    "| simulated (s) | steps | stepping (s) | whole (s) | layer-steps/s (stepping) | simulated s per wall s |\n"
    "|---|---|---|---|---|---|\n{duration_rows}",
    "![wall time against simulated duration]({fig_duration})",
    "Least squares on log-log: stepping ~ T^{exp_duration:.2f}, whole run ~ T^{exp_duration_whole:.2f}. The "
    "stepping costs {stepping_per_s:.3g} s per simulated second; the whole run adds a fixed set-up of about "
    "{setup:.3f} s (whole minus stepping at the shortest run), which is the larger part below about "
    "{crossover:.2g} s simulated{dur_under_one: and pulls the whole run's exponent under one|}. At the longest run "
    "({longest:g} s) the whole run takes {longest_whole_over_stepping:.2g} x the stepping: beyond the set-up, "
    "recording and writing the history (a row every {record_ms:g} ms) cost about {writing_per_s:.2g} s per simulated "
    "second there, {writing_more:more|less} than the stepping.",

    "## The protocol",
    "`{protocol_scene}` (the Sec. 4.4 shaker protocol, physical defaults: {protocol_amp_steps:d} amplitude steps, "
    "{protocol_duration:.1f} s simulated, {protocol_layers:d} layers, {protocol_steps:d} steps), run as `sim run` "
    "runs it (history written): {protocol_whole:.2f} s of wall time for the whole run, of which "
    "{protocol_stepping:.2f} s stepping; {protocol_rate:.3g} layer-steps/s in the stepping, {protocol_rate_whole:.3g} "
    "over the whole run: {protocol_realtime:.0f} x faster than the shaker.",

    "## Eigen solvers",
    "`sim modes --method` on uniform chains (`validation/bench_modes.py`: the lowest {eigen_count:d} modes, "
    "the error = largest relative frequency error against the exact eigenvalues, seconds of wall time): LAPACK "
    "(`lapack`, the default) and the thesis' inverse superposition (Sec. 6.3, `inverse-superposition`) with "
    "Appendix C's stopping rule (tol {thesis_tol:g}) and with bench_modes' tight tolerance.",
    "| n | LAPACK (s) | LAPACK error | inverse superposition, Appendix C (s) | error | "
    "inverse superposition, tight (s) | error | solves (tight) | Appendix C / LAPACK | tight / LAPACK |\n"
    "|---|---|---|---|---|---|---|---|---|---|\n{eigen_rows}",
    "At n = {eigen_n:d} LAPACK takes {eigen_lapack_s:.2g} s; inverse superposition costs {eigen_ratio_thesis:.2f} x "
    "that with Appendix C's rule and {eigen_ratio_tight:.2f} x with the tight tolerance, but Appendix C's rule "
    "stops at a frequency error of {eigen_err_thesis:.1e} (LAPACK: {eigen_err_lapack:.1e}).",

    "## The DEM's cost beside ours",
    "Each stored shaken YADE run ({n_dem:d} runs in `validation/data/yade/`, a campaign run replacing the shorter "
    "run of the same case as in the compaction report; {dem_particles:.0f} spheres) beside its layered twin (the "
    "run's own scene with `consolidation = \"compaction\"`, `compaction_report.twin_scene`; {dem_layers:.0f} "
    "layers), per simulated second. DEM: the `/yade` attrs `wall_per_simulated_second` (the stepping inside "
    "`O.run`) and `wall_total_per_simulated_second` (with the measurements every few ms); each run used "
    "{dem_threads:.0f} thread, so these wall times bound its CPU seconds from above (the machine was shared: the "
    "stored runs' README finds up to a factor of two between runs of one size). Ours: measured here as above "
    "(stepping; whole = set-up, stepping, history written).",
    "| run | spheres | DEM stepping (s / simulated s) | DEM whole | layers | our steps | "
    "our stepping (s / simulated s) | our whole | DEM / ours, stepping | DEM / ours, whole |\n"
    "|---|---|---|---|---|---|---|---|---|---|\n{dem_rows}",
    "Median over the runs: the DEM costs {dem_median_whole:.3g} x our whole run per simulated second "
    "({dem_span_whole:.3g} x over the runs) and {dem_median_stepping:.3g} x our stepping ({dem_span_stepping:.3g} x): "
    "{dem_cpu_s:.3g} CPU s per simulated second against our {ours_cpu_s:.2g} s. The work differs: the DEM resolves "
    "every sphere and contact, the twin a chain of layers whose laws were fitted to these runs.",

    "## Summary",
    "- Kernel: {kernel_rate:.3g} layer-steps/s on `{default_scene}`, {kernel_ratio:.0f} x the numpy reference.\n"
    "- Layers: stepping ~ n^{exp_layers:.2f} from {n_lo:d} to {n_hi:d} layers at a fixed layer thickness and "
    "{scan_steps:d} steps ({exp_inside:linear, as claimed|NOT linear}); duration: whole run ~ "
    "T^{exp_duration_whole:.2f}, stepping ~ T^{exp_duration:.2f}.\n"
    "- Protocol `{protocol_scene}`: {protocol_whole:.2f} s wall, {protocol_rate:.3g} layer-steps/s.\n"
    "- Eigen solvers at n = {eigen_n:d}: inverse superposition {eigen_ratio_thesis:.2f} x LAPACK (Appendix C's "
    "rule).\n"
    "- DEM: {dem_median_whole:.3g} x our cost per simulated second (median, whole runs).\n"
    "- Verdict: {ok:every measurement finite and positive, the layer exponent in range|OUT OF TOLERANCE}. "
    "{quick:A quick page (`--quick`: fewer sizes, shorter runs, no cold compile).|The full page.} "
    "Its measurements took {elapsed:.0f} s.",
]

ITEMS = dict(HEADER_ITEMS, **{
    "compile_cold": "compiling the default scene's kernel variant in a fresh process from an empty numba cache "
                    "(`NUMBA_CACHE_DIR` an empty folder) took {cold:.1f} s, loading it from numba's cache in this "
                    "process {cached:.3f} s",
    "compile_quick": "loading the default scene's kernel from numba's cache (or compiling it where the cache is "
                     "empty) took {cached:.3f} s in this process; the compile from an empty cache is measured by "
                     "the full page only",
    "kernel_row": "| {case} | `{scene}` | {n_layers:d} | {kernel_layer_steps_per_s:.3g} | "
                  "{reference_layer_steps_per_s:.3g} | {ratio:.0f} | {stepping_layer_steps_per_s:.3g} |",
    "ivp_missing": "`{json}` is not in the report folder (`validation/work_precision.py` writes it; "
                   "`validation/run_all.py` runs that before this page), so the comparison with the best "
                   "`solve_ivp` method at equal accuracy is on work_precision.md only.",
    "ivp_stale": "`{json}` is from commit `{their_commit}`, not this page's, so its rows are not shown; the "
                 "comparison with the best `solve_ivp` method at equal accuracy is on work_precision.md "
                 "(regenerate both).",
    "ivp_table": "From `{json}` (written by `validation/work_precision.py`{commit_note}{quick_note:, a quick run|}; "
                 "problem (a) of work_precision.md, the linear damped chain): for each target error the fastest "
                 "run of the package and the fastest `solve_ivp` method that reach it, with their wall times "
                 "(stepping against the `solve_ivp` call) measured there in one run. {ratios} {how}\n\n"
                 "| target error | package | package wall (s) | `solve_ivp` method | `solve_ivp` wall (s) | ratio "
                 "(as stored) | `solve_ivp` equivalent (layer-steps/s) |\n"
                 "|---|---|---|---|---|---|---|\n{ivp_rows}",
    "ivp_commit": ", commit `{their_commit}`",
    "ivp_no_commit": ", which names no commit",
    "ivp_ratios": "The stored ratios span {ratio_span:.3g}.",
    "ivp_no_ratios": "No target is reached by both.",
    "ivp_rate": "The equivalent rate puts `solve_ivp` in the package's unit: the rate of the row's package method "
                "on the same chain, measured here at its automatic step ({rates}), times package wall / "
                "`solve_ivp` wall: the layer-steps per second `solve_ivp` would need to match it. The best is "
                "{equivalent_best:.3g} layer-steps/s, against the central-difference kernel's {best_kernel:.3g} on "
                "the default scene above.",
    "ivp_method_rate": "`{method}`: {layers:d} layers, {steps:d} steps, {rate:.3g} layer-steps/s in the stepping",
    "ivp_no_rate": "No equivalent rate: no row names a package method that was measured here on that chain.",
    "ivp_row": "| {error:.0e} | {package_method} | {package_wall} | {scipy_method} | {scipy_wall} | {ratio} | "
               "{equivalent} |",
    "cell": "{value:.3g}",
    "no_cell": "-",
    "layer_row": "| {layers:d} | {steps:d} | {layer_steps:.3g} | {stepping:.3g} | {whole:.3g} | {rate:.3g} | "
                 "{per:.2f} |",
    "large_fit": "; fitted from {from:d} layers on, the stepping's exponent is {exp:.2f}",
    "no_large_fit": "",
    "dt_fit": "; where stability sets it (from {from:d} layers) the fitted dt ~ n^{dt_exp:.2f}",
    "no_dt_fit": "",
    "duration_row": "| {duration:g} | {steps:d} | {stepping:.3g} | {whole:.3g} | {rate:.3g} | {realtime:.3g} |",
    "eigen_row": "| {n:d} | {lapack:.2e} | {lapack_err:.1e} | {thesis:.2e} | {thesis_err:.1e} | {tight:.2e} | "
                 "{tight_err:.1e} | {solves:d} | {ratio_thesis:.2f} | {ratio_tight:.2f} |",
    "dem_row": "| {name} | {particles:d} | {dem_stepping:.3g} | {dem_whole:.3g} | {layers:d} | {steps:d} | "
               "{ours_stepping:.3g} | {ours_whole:.3g} | {ratio_stepping:.3g} | {ratio_whole:.3g} |",
})

TEMPLATES = Templates(REPORT, ITEMS)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer sizes, shorter runs, no 1e5 layers (~20 s)")
    args = ap.parse_args(argv)
    res = analyse(quick=args.quick)
    N = numbers(res)
    text = TEMPLATES.render(N)
    write_page(report_path(PAGE), text)
    figures(res)
    print(text)
    ok, _p = verdict(res)
    print(summary_line(PAGE, headline(N), ok))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
