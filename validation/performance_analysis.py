"""The performance page's measurements: every time and rate of the page, measured in this run.

:func:`analyse` runs the plan of :data:`PLANS` (full or quick): the kernel against the numpy
reference (``bench_kernel``'s cases), the equal-accuracy rows of ``work_precision.json``, the
scans in layers and in simulated duration, the protocol, the eigen solvers (``bench_modes``)
and the stored DEM runs beside their twins (``compaction_analysis``).
"""

import itertools
import json
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

import bench_kernel
import bench_modes
from report_template import provenance, report_path
from sim.api import SceneError, Simulation, bench, build_chain, load_scene, run_to_file, stepping_rate

COMMAND = "python3 validation/performance_report.py"
PAGE = "performance.md"
FIGURES = {"layers": "figures/performance_layers.png", "duration": "figures/performance_duration.png"}
WORK_PRECISION_JSON = "work_precision.json"
#: the benchmark scene: the thesis model of the model bin (the default of `sim run` is wheat-model-bin)
DEFAULT_SCENE = "wheat-model-bin-thesis"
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
    stepping = layers * steps / stepping_rate(scene, steps, repeats)
    return {"whole": whole, "stepping": stepping, "layers": layers, "steps": steps, "layer_steps": layers * steps,
            "dt": first["dt"], "duration": first["duration"], "compile": first["compile_time"]}


def compile_times(cold):
    """(s loading or compiling the default scene's kernel in this process, s compiling it in a
    fresh process from an empty numba cache, or None when ``cold`` is false)."""
    cached = Simulation(load_scene(DEFAULT_SCENE)).warm_up()
    if not cold:
        return cached, None
    probe = ("from sim.api import Simulation, load_scene; "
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
    import compaction_analysis

    runs = compaction_analysis.dem_runs()
    names = sorted(runs) if plan["dem_runs"] is None else [n for n in plan["dem_runs"] if n in runs]
    rows = []
    for name in names:
        run = runs[name]
        ours = timed_run(compaction_analysis.twin_scene(run), folder, plan["repeats"])
        dem = dem_cost(os.path.join(compaction_analysis.ROOT, run["path"]))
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

