"""Sweeps: a settlement map of the model bin, an uncertainty band of the protocol curve, the cost of a large study.

    python3 validation/sweep_report.py           # writes validation/report/sweep.md (~1 minute)
    python3 validation/sweep_report.py --quick   # smaller grid, fewer samples

Three things a designer asks of ``sim sweep``, each run here with the local process pool
(:data:`WORKERS` workers):

1. the final settlement of the model bin (``wheat-model-bin-thesis``) over a grid of floor
   amplitude x frequency, as a map;
2. the spread of the Sec. 4.4 protocol curve (settlement after each amplitude step, scene
   ``wheat-protocol-30hz-thesis``) when the inter-layer rigidity k_A and the friction angle
   are uncertain: :data:`SAMPLES` random draws (normal, :data:`K_A_SD` and :data:`PHI_SD`),
   median and 5-95 % band per step;
3. from the per-point cost measured in (1), an estimate on paper of a 10^6-point study on a
   cluster of N workers, with the history storage it needs.
"""

import argparse
import os
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

from report_template import (HEADER, HEADER_ITEMS, Templates, each, not_numbers, provenance,  # noqa: E402
                             report_path, save_figure, summary_line, table, write_page)

from sim.api import TASK_SECONDS, load_scene, open_history, plot_sweep, points_per_task, sweep  # noqa: E402

COMMAND = "python3 validation/sweep_report.py"
PAGE = report_path("sweep.md")
FIG_MAP, FIG_BAND = "sweep_map.png", "sweep_band.png"
MAP_SCENE = "wheat-model-bin-thesis"
BAND_SCENE = "wheat-protocol-30hz-thesis"
WORKERS = 2
AMPLITUDES = tuple(float(v) for v in np.linspace(1e-4, 8e-4, 8))    # m
FREQUENCIES = (15.0, 20.0, 25.0, 30.0, 35.0, 40.0, 50.0)            # Hz
SAMPLES = 40
K_A_SD = 0.10      # relative standard deviation of k_A
PHI_SD = 2.0       # deg, standard deviation of the friction angle
SEED = 1
BAND = (5, 50, 95)  # percentiles of the band
STUDY_POINTS = 1e6
CLUSTER = (2, 16, 64, 256, 1024)
#: a Dask scheduler hands out at most about this many tasks per second (its documented
#: per-task overhead is of the order of a millisecond); the estimate caps the rate there
SCHEDULER_RATE = 1000.0
QUICK = {"amplitudes": AMPLITUDES[::3], "frequencies": FREQUENCIES[::3], "samples": 6}


def analyse(quick=False, folder=None):
    q = QUICK if quick else {}
    amps, freqs = q.get("amplitudes", AMPLITUDES), q.get("frequencies", FREQUENCIES)
    samples = q.get("samples", SAMPLES)
    own = folder is None
    tmp = tempfile.TemporaryDirectory() if own else None
    folder = tmp.name if own else folder
    try:
        t0 = time.perf_counter()
        m = sweep(MAP_SCENE, os.path.join(folder, "map.h5"),
                  grids=[("excitation.amplitude", list(amps)), ("excitation.frequency", list(freqs))],
                  executor="local", workers=WORKERS)
        map_wall = time.perf_counter() - t0
        fig, _ = plot_sweep(os.path.join(folder, "map.h5"))
        save_figure(fig, report_path("figures/" + FIG_MAP), 90)
        base = load_scene(BAND_SCENE)
        k_a, phi = base.get("material.unit_area_rigidity"), base.get("material.friction_angle")
        band_f = base.get("excitation.frequency")
        t0 = time.perf_counter()
        b = sweep(BAND_SCENE, os.path.join(folder, "band.h5"), samples=samples, seed=SEED,
                  dists=[("material.unit_area_rigidity", "normal", k_a, K_A_SD * k_a),
                         ("material.friction_angle", "normal", phi, PHI_SD)], executor="local", workers=WORKERS)
        band_wall = time.perf_counter() - t0
        curves, amplitude = [], None
        for p in b["points"]:
            if p["status"] != "complete":
                continue
            with open_history(p["history"]) as h:
                table = h.protocol.columns
            amplitude = table["amplitude"]
            curves.append(table["settlement"])
        sizes = [os.path.getsize(p["history"]) for p in m["points"] if p["status"] == "complete"]
    finally:
        if own:
            tmp.cleanup()
    curves = np.array(curves)
    res = {"quick": quick, "map": m, "map_wall": map_wall, "band": b, "band_wall": band_wall,
           "amplitude": amplitude, "curves": curves, "k_a": k_a, "phi": phi, "samples": samples, "band_f": band_f,
           "n_amps": len(amps), "n_freqs": len(freqs), "history_bytes": float(np.mean(sizes))}
    band_figure(res)
    return res


def band_figure(res):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.4))
    ax = fig.subplots()
    a = 1e3 * res["amplitude"]
    lo, med, hi = np.percentile(1e3 * res["curves"], [5, 50, 95], axis=0)
    ax.fill_between(a, lo, hi, alpha=0.3, label="5-95 %")
    ax.plot(a, med, "o-", label="median")
    ax.set_xscale("log")
    ax.set_xlabel("top amplitude of the step (mm)")
    ax.set_ylabel("settlement after the step (mm)")
    ax.set_title(f"{BAND_SCENE}: {res['curves'].shape[0]} samples of k_A and phi", fontsize=9)
    ax.legend()
    fig.tight_layout()
    save_figure(fig, report_path("figures/" + FIG_BAND), 90)


def verdict(res):
    ok_map = all(p["status"] == "complete" for p in res["map"]["points"])
    ok_band = all(p["status"] == "complete" for p in res["band"]["points"]) and res["curves"].size > 0
    return ok_map and ok_band


def numbers(res):
    m, b = res["map"], res["band"]
    s_map = np.array([p["settlement"] for p in m["points"]])
    # the median: a worker's first point also loads the compiled kernels
    per_point = float(np.median([p["wall_time"] for p in m["points"]]))
    per_task = points_per_task(per_point)  # sim sweep's batching (sim.sweep.batch_size)
    lo, med, hi = np.percentile(res["curves"], BAND, axis=0)
    steps = [{"a": 1e3 * a, "lo": 1e3 * x, "med": 1e3 * y, "hi": 1e3 * z}
             for a, x, y, z in zip(res["amplitude"], lo, med, hi)]
    gb = STUDY_POINTS * res["history_bytes"] / 1e9
    amax = [p["max_settlement_amplitude"] for p in b["points"]]
    cluster = []
    for n in CLUSTER:
        rate = min(n / per_point, SCHEDULER_RATE * per_task)
        cluster.append({"n": n, "hours": STUDY_POINTS / rate / 3600.0,
                        "bound": each([{}], "sched" if n / per_point > SCHEDULER_RATE * per_task else "workers")})
    N = provenance(COMMAND, res["quick"])
    N.update({
        "map_scene": MAP_SCENE, "band_scene": BAND_SCENE, "workers": WORKERS,
        "n_map": len(m["points"]), "n_amps": res["n_amps"], "n_freqs": res["n_freqs"],
        "map_wall": res["map_wall"], "map_rate": len(m["points"]) / res["map_wall"],
        "map_lo": 1e3 * float(np.min(s_map)), "map_hi": 1e3 * float(np.max(s_map)),
        "fig_map": FIG_MAP, "fig_band": FIG_BAND,
        "samples": res["samples"], "k_a": res["k_a"], "k_a_sd": 100 * K_A_SD, "phi": res["phi"], "phi_sd": PHI_SD,
        "band_wall": res["band_wall"], "band_rate": len(b["points"]) / res["band_wall"],
        "seed": SEED, "steps": each(steps, "step"),
        "amax_spread": each([{"lo": 1e3 * float(np.nanpercentile(amax, 5)),
                              "hi": 1e3 * float(np.nanpercentile(amax, 95))}], "amax"),
        "per_point_ms": 1e3 * per_point, "history_kb": res["history_bytes"] / 1e3,
        "study_points": STUDY_POINTS, "study_gb": gb, "cluster": each(cluster, "cluster_row"),
        "scheduler_rate": SCHEDULER_RATE, "serial_days": STUDY_POINTS * per_point / 86400.0,
        "per_task": per_task, "task_seconds": TASK_SECONDS, "band_f": res["band_f"], "p_lo": BAND[0],
        "p_hi": BAND[2],
    })
    return N


REPORT = [
    "# Parameter sweeps (`sim sweep`)",
    HEADER,
    "Each sweep below ran on the local process pool ({workers:d} workers), every point into its own history, "
    "the table of points in one index file (`sim info`, `sim plot` read it).",
    "## Settlement map of the model bin",
    "Scene `{map_scene}`, final settlement after its run over a grid of {n_amps:d} floor amplitudes x "
    "{n_freqs:d} frequencies ({n_map:d} points): {map_wall:.1f} s of wall time, {map_rate:.1f} points/s. "
    "Settlement {map_lo:.3f} to {map_hi:.3f} mm.",
    "![settlement map](figures/{fig_map})",
    "## Uncertainty band of the protocol curve",
    "Scene `{band_scene}` (the thesis-compatible Sec. 4.4 protocol at {band_f:g} Hz), {samples:d} random draws "
    "(seed {seed:d}) of k_A (normal, mean {k_a:.4g} N/m per m^2, standard deviation {k_a_sd:g} %) and of the "
    "friction angle (normal, mean {phi:g} deg, standard deviation {phi_sd:g} deg): {band_wall:.1f} s of wall "
    "time, {band_rate:.2f} points/s. The amplitude of maximum settlement{amax_spread}.",
    table(("top amplitude (mm)", "{p_lo:g} % (mm)", "median (mm)", "{p_hi:g} % (mm)"), "{steps}"),
    "![protocol band](figures/{fig_band})",
    "## Cost of a large study, on paper",
    "Measured above: {per_point_ms:.1f} ms per point of `{map_scene}` in its worker (scene, kernel, history "
    "file; the median, as a worker's first point also loads the compiled kernels), {history_kb:.0f} kB of "
    "history per point. A study of {study_points:.0e} such points takes {serial_days:.1f} days on one core and "
    "stores {study_gb:.0f} GB of histories (record less, `run.record_interval`, or keep only the index, for "
    "studies this size). On a cluster of N workers, with perfect scaling and a Dask scheduler handing out at "
    "most {scheduler_rate:.0f} tasks/s, `sim sweep` batching {per_task:d} such points per task (about "
    "{task_seconds:g} s of work each):",
    table(("N workers", "hours", "limited by"), "{cluster}"),
]

ITEMS = dict(HEADER_ITEMS, **{
    "step": "| {a:.4f} | {lo:.3f} | {med:.3f} | {hi:.3f} |",
    "amax": " lies between {lo:.4f} and {hi:.4f} mm (5-95 %)",
    "cluster_row": "| {n:d} | {hours:.2f} | {bound} |",
    "workers": "the workers",
    "sched": "the scheduler",
})

#: digits that are names: the scene, k_A, the percentile band, the figures
NAMES = not_numbers(r"wheat-protocol-30hz-thesis", r"k_A", r"\b5-95 %", r"figures/\w+\.png")
TEMPLATES = Templates(REPORT, ITEMS, NAMES)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a smaller grid and fewer samples")
    args = ap.parse_args(argv)
    res = analyse(args.quick)
    N = numbers(res)
    text = TEMPLATES.render(N)
    write_page(PAGE, text)
    print(text)
    ok = verdict(res)
    print(summary_line("sweep.md", f"map of {N['n_map']} points at {N['map_rate']:.1f} points/s, band of "
                       f"{N['samples']} samples; a 1e6-point study {N['serial_days']:.1f} days on one core", ok))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
