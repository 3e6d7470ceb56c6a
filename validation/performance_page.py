"""The performance page's templates and figures."""

import numpy as np

from performance_analysis import DEFAULT_SCENE, FIGURES, power_law
from report_template import COMMON_ITEMS, HEADER, HEADER_ITEMS, Templates, pyplot, report_path, save_figure, table

def figures(res):
    """Wall time against layer count and against simulated duration, with the fitted power laws."""
    plt = pyplot()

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
        save_figure(fig, report_path(FIGURES[key]), 90)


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
    table(("case", "scene", "layers", "kernel (layer-steps/s)", "numpy reference (layer-steps/s)", "kernel / numpy",
           "stepping (layer-steps/s)"), "{kernel_rows}"),
    "The benchmark scene (`{default_scene}`, the thesis model of the model bin, {default_layers:d} layers: friction "
    "dampers, wedge-in, unilateral contact): {kernel_rate:.3g} layer-steps/s in the kernel, {kernel_ratio:.0f} x "
    "the numpy reference "
    "({kernel_ratio_span:.0f} x over the cases), {stepping_rate:.3g} layer-steps/s through the driver.",

    "## Against the best `solve_ivp` at equal accuracy",
    "{ivp}",

    "## Wall time against layer count",
    "The benchmark scene's physics with the layer thickness held at the scene's own {thickness_mm:.2f} mm, so that "
    "the column grows with the layers ({height_lo:.3g} m at {n_lo:d} layers, {height_hi:.4g} m at {n_hi:d}) and "
    "the time step stays at {scan_dt:.3g} s ({steps_per_period:d} steps per drive period at every size). Every "
    "size runs the same {scan_steps:d} steps, so the same {scan_duration:.3g} s of simulated time: here a fixed "
    "number of steps and a fixed duration are one thing. No per-layer records; the scalars every {record_ms:g} ms "
    "to a history file, as `sim run` writes it. Stepping = the driver's loop (kernel, drive sampling, records, "
    "blow-up checks); whole = scene check, chain and table set-up, stepping and writing.",
    table(("layers", "steps", "layer-steps", "stepping (s)", "whole (s)", "layer-steps/s (stepping)",
           "ns per layer-step"), "{layer_rows}"),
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
    table(("simulated (s)", "steps", "stepping (s)", "whole (s)", "layer-steps/s (stepping)",
           "simulated s per wall s"), "{duration_rows}"),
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
    table(("n", "LAPACK (s)", "LAPACK error", "inverse superposition, Appendix C (s)", "error",
           "inverse superposition, tight (s)", "error", "solves (tight)", "Appendix C / LAPACK", "tight / LAPACK"),
          "{eigen_rows}"),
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
    table(("run", "spheres", "DEM stepping (s / simulated s)", "DEM whole", "layers", "our steps",
           "our stepping (s / simulated s)", "our whole", "DEM / ours, stepping", "DEM / ours, whole"), "{dem_rows}"),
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
ITEMS = dict(HEADER_ITEMS, **COMMON_ITEMS, **{
    "compile_cold": "compiling the benchmark scene's kernel variant in a fresh process from an empty numba cache "
                    "(`NUMBA_CACHE_DIR` an empty folder) took {cold:.1f} s, loading it from numba's cache in this "
                    "process {cached:.3f} s",
    "compile_quick": "loading the benchmark scene's kernel from numba's cache (or compiling it where the cache is "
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
                "the benchmark scene above.",
    "ivp_method_rate": "`{method}`: {layers:d} layers, {steps:d} steps, {rate:.3g} layer-steps/s in the stepping",
    "ivp_no_rate": "No equivalent rate: no row names a package method that was measured here on that chain.",
    "ivp_row": "| {error:.0e} | {package_method} | {package_wall} | {scipy_method} | {scipy_wall} | {ratio} | "
               "{equivalent} |",
    "cell": "{v:.3g}",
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

