"""Ch. 4 shaker protocol in the time domain: Table 4-2, physical defaults, steady-state check.

    python3 validation/protocol_report.py     # writes validation/report/thesis_physics.md + figures

Runs the six protocol scenes (``wheat-protocol-{23,30,48}hz`` and their ``-thesis``
twins: 3 x 15 amplitude steps each), times them (the benchmark of the protocol),
compares the time-domain settlement of single sines with the banded frequency-domain
solution of the same model, and draws the settlement against amplitude (as Figs.
4-5..4-7) and along the depth (as Fig. 4-8). Takes about half a minute.

The report is computed, then written: :func:`analyse` runs everything, :func:`numbers`
returns every number the report states and :data:`TEMPLATES` renders them; no number is
typed into the prose (``tests/test_reports.py`` checks it). The thesis' own values are
the named constants below, each with its table or section.
"""

import math
import os
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

from report_template import (HEADER, HEADER_ITEMS, Pick, Seq, Templates, each, provenance, pyplot,  # noqa: E402
                             report_path, save_figure, span, summary_line, table, write_page)

from sim.api import banded_solve as solve  # noqa: E402
from sim.api import (build_chain, build_damping, column_limit, load_scene, max_settlement_amplitude,  # noqa: E402
                     recurrence, run_to_file, settlement, simulate)

COMMAND = "python3 validation/protocol_report.py"
PAGE = report_path("thesis_physics.md")
FIGURES = report_path("figures")

# --- the thesis' values
FREQS = (23, 30, 48)                                   # Hz, Sec. 4.4
MEASURED = {23: 0.78, 30: 0.44, 48: 0.39}              # mm, Table 4-2, measured
PREDICTED = {23: 0.93, 30: 0.44, 48: 0.18}             # mm, Table 4-2, predicted
MAX_SETTLEMENT_MM = 30.0                               # mm, Sec. 4.5, at every frequency
MAX_SETTLEMENT_PCT = 10.3                              # % of the fill, Sec. 4.5 (as printed)
FILL_MM = 292.0                                        # mm, the model bin's fill, Sec. 4.4
TOP_AMPLITUDE = 0.44e-3                                # m, Table 4-2 at 30 Hz, prescribed at the top

# --- this report's choices
PROTOCOL = "wheat-protocol-{f}hz{kind}"                # kind "" (physical defaults) or "-thesis" (twin)
AGREEMENT_SCENE = "wheat-model-bin-thesis"
AGREEMENT_AMPLITUDES = (0.02e-3, 0.05e-3, 0.1e-3, 0.2e-3, 0.44e-3)  # m
AGREEMENT_DURATION = 3.0                               # s of a single sine
AGREEMENT_CAP = 1400.0                                 # kg/m^3, a densest packing the closures never reach
SHARE_BIG, SHARE_SMALL = 0.10, 0.01                    # layers above these shares of the largest amplitude
PROFILE_AMPLITUDES = (0.1e-3, 0.2e-3, 0.3e-3)          # m, top amplitudes of the depth profile (Fig. 4-8)
PROFILE_DURATION = 4.0                                 # s
COST_GOAL_S = 30.0                                     # s, the goal for one set of three protocols


# ----------------------------------------------------------------------------- analysis
def protocols(tmp, freqs=FREQS):
    """Run the protocol scenes; -> ({scene name: run_to_file summary}, {set: wall s}, {set: compile s})."""
    rows, timing, compiling = {}, {}, {}
    for kind in ("", "-thesis"):
        t0 = time.perf_counter()
        for f in freqs:
            name = PROTOCOL.format(f=f, kind=kind)
            rows[name] = run_to_file(load_scene(name), os.path.join(tmp, name + ".h5"), quiet=True)
        key = kind or "physical"
        timing[key] = time.perf_counter() - t0
        compiling[key] = sum(rows[PROTOCOL.format(f=f, kind=kind)]["compile_time"] for f in freqs)
    return rows, timing, compiling


def _twin_model(f):
    sc = load_scene(PROTOCOL.format(f=f, kind="-thesis"))
    chain = build_chain(sc)
    return sc, chain, build_damping(sc, chain)


def steady_port(f):
    """Amplitude of maximum settlement of the faithful Appendix A port (recurrence), m."""
    _sc, chain, damping = _twin_model(f)
    w = 2 * math.pi * f

    def total(a):
        return settlement(chain, recurrence(chain, damping, w, a).x, cap="none").total

    return max_settlement_amplitude(total, column_limit(chain))


def floor_for_top(f, top=TOP_AMPLITUDE):
    """Floor amplitude (m) the recurrence needs for ``top`` at the top of the twin's chain."""
    _sc, chain, damping = _twin_model(f)
    return abs(recurrence(chain, damping, 2 * math.pi * f, top).z)


def agreement(freqs=FREQS, amplitudes=AGREEMENT_AMPLITUDES, duration=AGREEMENT_DURATION):
    """Time domain against the banded solve, per drive and frequency: a list of dicts."""
    out = []
    for at in ("floor", "top"):
        for f in freqs:
            runs = []
            for amp in amplitudes:
                sc = load_scene(AGREEMENT_SCENE, [
                    'model.contact="linear"', 'model.theta_relation="fixed"',
                    f"material.max_bulk_density={AGREEMENT_CAP}", f"excitation.frequency={f}",
                    f"excitation.amplitude={amp}", f'excitation.applied_at="{at}"', f"run.duration={duration}"])
                sim, rec = simulate(sc)
                chain = build_chain(sc)
                ref = solve(chain, build_damping(sc, chain), 2 * math.pi * f, amp, at)
                s_ref = settlement(chain, ref.x, cap="layer").total
                est = sim.state.amp
                xa = np.abs(ref.x)
                rel = np.abs(est / xa - 1)
                small = xa < SHARE_SMALL * xa.max()
                residue = float(np.max(np.abs(est - xa)[small])) if small.any() else 0.0
                runs.append({"settlement_err": rec["settlement"][-1] / s_ref - 1,
                             "amp_err_big": np.max(rel[xa >= SHARE_BIG * xa.max()]),
                             "amp_err_small": np.max(rel[~small]), "settlement": s_ref,
                             "residue": residue, "residue_rel": residue / xa.max()})
            out.append({"at": at, "f": f, "runs": runs})
    return out


def depth_profiles(amplitudes=PROFILE_AMPLITUDES, duration=PROFILE_DURATION, f=30):
    """Settlement of each layer (closures of the pairs below it) after a sine at the top of the twin."""
    out = []
    for amp in amplitudes:
        sc = load_scene(PROTOCOL.format(f=f, kind="-thesis"), [
            'excitation.type="sine"', f"excitation.amplitude={amp}", f"run.duration={duration}",
            'run.record=["consolidation"]'])
        _sim, rec = simulate(sc)
        closure = rec["consolidation"][-1]
        out.append({"amplitude": amp, "height": build_chain(sc).height,
                    "below": np.cumsum(closure[::-1])[::-1]})
    return out


def analyse(freqs=FREQS, amplitudes=AGREEMENT_AMPLITUDES, duration=AGREEMENT_DURATION,
            profile_amplitudes=PROFILE_AMPLITUDES, profile_duration=PROFILE_DURATION):
    """Everything the report states -> results dict (histories in a temporary folder).

    Fewer ``freqs`` (of :data:`FREQS`), ``amplitudes``, ``profile_amplitudes`` and shorter
    durations give a quick run of the same shape.
    """
    with tempfile.TemporaryDirectory() as tmp:
        rows, timing, compiling = protocols(tmp, freqs)
    twin = load_scene(PROTOCOL.format(f=freqs[0], kind="-thesis"))
    return {"freqs": freqs, "protocols": rows, "timing": timing, "compiling": compiling,
            "port": {f: steady_port(f) for f in freqs}, "floor_for_top": {f: floor_for_top(f) for f in freqs},
            "agreement": agreement(freqs, amplitudes, duration), "amplitudes": amplitudes, "duration": duration,
            "profiles": depth_profiles(profile_amplitudes, profile_duration, freqs[len(freqs) // 2]),
            "profile_f": freqs[len(freqs) // 2],
            "twin": {"theta": twin.get("material.structure_angle"), "phi": twin.get("material.friction_angle"),
                     "g": twin.get("model.g")},
            "layers": build_chain(load_scene(PROTOCOL.format(f=freqs[0], kind=""))).n}


# ----------------------------------------------------------------------------- figures
FIGURE_NAMES = ("protocol_settlement.png", "protocol_depth_profile.png")


def figures(res, out=FIGURES):
    """Settlement against amplitude (as Figs. 4-5..4-7) and along the depth (as Fig. 4-8); file names."""
    plt = pyplot()
    freqs, rows = res["freqs"], res["protocols"]
    fig, axes = plt.subplots(1, len(freqs), figsize=(4 * len(freqs), 3.6), sharey=True, squeeze=False)
    for ax, f in zip(axes[0], freqs):
        for kind, style in (("-thesis", "o-"), ("", "s--")):
            prot = rows[PROTOCOL.format(f=f, kind=kind)]["protocol"]
            ax.semilogx([p["amplitude"] * 1e3 for p in prot], [p["settlement"] * 1e3 for p in prot], style,
                        label="thesis twin (top prescribed)" if kind else "physical defaults (floor)")
        ax.axvline(PREDICTED[f], color="C2", lw=1, label="Table 4-2 predicted")
        ax.axvline(MEASURED[f], color="C3", lw=1, ls=":", label="Table 4-2 measured")
        ax.set_title(f"{f} Hz")
        ax.set_xlabel("amplitude (mm)")
    axes[0, 0].set_ylabel("settlement (mm)")
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, os.path.join(out, FIGURE_NAMES[0]), 110)
    fig, ax = plt.subplots(figsize=(4.5, 4))
    for p in res["profiles"]:
        ax.plot(p["below"] * 1e3, p["height"] * 1e3, label=f"{p['amplitude'] * 1e3:.1f} mm (top)")
    ax.set_xlabel("settlement of the layer (mm)")
    ax.set_ylabel("height above the floor (mm)")
    ax.set_title(f"{res['profile_f']} Hz, thesis twin (cf. Fig. 4-8)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, os.path.join(out, FIGURE_NAMES[1]), 110)
    return list(FIGURE_NAMES)


# ----------------------------------------------------------------------------- numbers
def numbers(res, figure_names=FIGURE_NAMES):
    """Every number (and choice of words) the report states, in the report's units."""
    freqs, rows = res["freqs"], res["protocols"]
    twin = {f: rows[PROTOCOL.format(f=f, kind="-thesis")] for f in freqs}
    phys = {f: rows[PROTOCOL.format(f=f, kind="")] for f in freqs}
    N = provenance(COMMAND)

    def physical_cell(f):
        a, prot = phys[f]["max_settlement_amplitude"], phys[f]["protocol"]
        if a:
            return each([{"amp_mm": 1e3 * a}], "physical_amplitude")
        return each([{"settlement_mm": 1e3 * prot[-1]["settlement"], "last_mm": 1e3 * prot[-1]["amplitude"]}],
                    "physical_never")

    N["t42_rows"] = each(({"f": f, "measured": MEASURED[f], "predicted": PREDICTED[f],
                           "port_mm": 1e3 * res["port"][f], "twin_mm": 1e3 * twin[f]["max_settlement_amplitude"],
                           "vs_predicted": 100 * (1e3 * twin[f]["max_settlement_amplitude"] / PREDICTED[f] - 1),
                           "physical": physical_cell(f)} for f in freqs), "t42_row")
    N["twin_max_mm"] = Seq((1e3 * twin[f]["protocol"][-1]["settlement"] for f in freqs), sep=" mm, ")
    N["thesis_max_mm"], N["thesis_max_pct"], N["fill_mm"] = MAX_SETTLEMENT_MM, MAX_SETTLEMENT_PCT, FILL_MM
    N["twin_theta"], N["twin_phi"], N["twin_g"] = res["twin"]["theta"], res["twin"]["phi"], res["twin"]["g"]
    N["twin_port_pct"] = max(100 * abs(twin[f]["max_settlement_amplitude"] / res["port"][f] - 1) for f in freqs)
    N["predicted"] = Seq((PREDICTED[f] for f in freqs), sep=" / ")

    N["freq_heads"] = each(({"f": f} for f in freqs), "freq_head", " | ")
    N["freq_rules"] = each(({} for _ in freqs), "rule", "")
    steps = phys[freqs[0]]["protocol"]
    N["physical_rows"] = each(({"amp_mm": 1e3 * step["amplitude"],
                                "cells": each(({"mm": 1e3 * phys[f]["protocol"][k]["settlement"]} for f in freqs),
                                              "settlement_cell", " | ")}
                               for k, step in enumerate(steps)), "physical_row")
    N["physical_over_amp"] = span(p["settlement"] / p["amplitude"] for f in freqs for p in phys[f]["protocol"])
    N["physical_reaches"] = Pick(max(p["settlement"] for f in freqs for p in phys[f]["protocol"])
                                 >= 1e-3 * MAX_SETTLEMENT_MM)
    N["floor_for_top_mm"] = Seq((1e3 * res["floor_for_top"][f] for f in freqs), sep=" / ")
    N["freqs"] = Seq(freqs, sep=" / ")
    N["top_mm"] = 1e3 * TOP_AMPLITUDE

    N["agreement_cap"] = AGREEMENT_CAP
    N["n_amplitudes"] = len(res["amplitudes"])
    N["amplitudes_mm"] = span(1e3 * a for a in res["amplitudes"])
    N["agreement_duration"] = res["duration"]
    N["share_big"], N["share_small"] = 100 * SHARE_BIG, 100 * SHARE_SMALL
    runs = [r for a in res["agreement"] for r in a["runs"]]
    N["residue"] = max(r["residue"] for r in runs)
    N["residue_pct"] = span(100 * r["residue_rel"] for r in runs)
    N["agreement_rows"] = each(({"at": a["at"], "f": a["f"],
                                 "settlement_err": 100 * max(abs(r["settlement_err"]) for r in a["runs"]),
                                 "amp_err_big": 100 * max(r["amp_err_big"] for r in a["runs"]),
                                 "amp_err_small": 100 * max(r["amp_err_small"] for r in a["runs"]),
                                 "settlement_mm": span(1e3 * r["settlement"] for r in a["runs"])}
                                for a in res["agreement"]), "agreement_row")

    N["n_freqs"], N["n_steps"] = len(freqs), len(steps)
    N["time_physical"], N["time_twins"] = res["timing"]["physical"], res["timing"]["-thesis"]
    N["compile_physical"], N["compile_twins"] = res["compiling"]["physical"], res["compiling"]["-thesis"]
    N["cost_goal"] = COST_GOAL_S
    N["physical_steps"] = sum(phys[f]["steps"] for f in freqs)
    N["layers"] = res["layers"]
    N["figures"] = each(({"name": n} for n in figure_names), "figure")
    return N


# ----------------------------------------------------------------------------- templates
REPORT = [
    "# Thesis physics in the time domain (Ch. 4 protocol, Table 4-2)",
    HEADER,
    "Amplitudes in mm.",
    "The measured tables (modes, Table 6-2, Table 4-2, Hao's bin) beside the physical model of the measured "
    "bin, with its wall and calibrated dynamics: wheat_bin.md.",
    "## Table 4-2: amplitude of maximum settlement",
    table(("f (Hz)", "measured", "thesis predicted", "steady port (Appendix A)", "time domain, thesis twin",
           "vs predicted", "time domain, physical defaults"), "{t42_rows}"),
    "Maximum settlement of the thesis twins: {twin_max_mm:.2f} mm (thesis: {thesis_max_mm:g} mm, "
    "{thesis_max_pct:g} % of {fill_mm:g} mm).",
    "The twins run the model of Appendix A: top amplitude prescribed (the floor is driven with the motion the "
    "recurrence gives for it), theta {twin_theta:g} deg, phi {twin_phi:g} deg, g {twin_g:g}, bilateral springs, "
    "the code's friction force min(C_a, w^2 m Re X) in quadrature with the top motion, and the cap on the "
    "column total. That force is a frequency-domain construct: as a feedback on a running estimate of Re X it "
    "is unstable in the time domain (tried: the free vibration grows exponentially), so it is applied open "
    "loop from the recurrence at each amplitude level, with a dashpot on the velocity relative to the "
    "recurrence's steady motion to damp the free vibration the ramps start (zero in steady state). The twin "
    "therefore reproduces the faithful steady port to about {twin_port_pct:.1g} %; the remaining gap to the "
    "thesis' printed {predicted:.2f} mm is the port's own (THESIS_NOTES).",
    "## Physical defaults, settlement per step (mm)",
    "| amplitude | {freq_heads} |\n|---|{freq_rules}\n{physical_rows}",
    "With the floor driven (as in the experiment), theta from the density ratio and the Eq. 4-3 friction on "
    "absolute velocities, the dampers pin the upper layers to the inertial frame: the amplitude decays within "
    "a few layers above the floor and the wedge-in rule (closure = difference of adjacent amplitudes) sums to "
    "{physical_over_amp:.2f} times the floor amplitude. The measured {thesis_max_mm:g} mm "
    "{physical_reaches:is reached|is never reached}: the thesis' agreement rests on prescribing the TOP "
    "amplitude (the floor then needs {floor_for_top_mm:.1f} mm at {freqs:d} Hz for {top_mm:.2f} mm at the "
    "top).",
    "## Time domain against the frequency domain (same model)",
    "Floor or top drive, Eq. 4-3 friction (describing function), linear contact, theta fixed, a high "
    "densest-packing cap ({agreement_cap:g} kg/m^3) so that the closures are not capped; {n_amplitudes:d} "
    "amplitudes {amplitudes_mm:.2f} mm; time-domain settlement after {agreement_duration:g} s vs "
    "`sim.steady.banded` (describing-function friction solved self-consistently); layer amplitudes (lock-in "
    "estimate) of the layers above {share_big:g} % and above {share_small:g} % of the largest amplitude. Below "
    "{share_small:g} % the estimate keeps a residue of {residue_pct:.2g} % of the largest amplitude (up to "
    "{residue:.0e} m) from the slow settling drift.",
    table(("drive", "f (Hz)", "worst settlement error", "amplitude error, layers > {share_big:g} %",
           "layers > {share_small:g} %", "settlement range (mm)"), "{agreement_rows}"),
    "## Cost",
    "{n_freqs:d} x {n_steps:d}-step protocol, physical defaults: {time_physical:.1f} s of wall time (of which "
    "{compile_physical:.1f} s compiling the kernel); thesis twins: {time_twins:.1f} s (compiling "
    "{compile_twins:.1f} s; goal: under {cost_goal:g} s each set), {physical_steps:d} steps of {layers:d} "
    "layers.",
    "## Figures",
    "{figures}",
]

ITEMS = dict(HEADER_ITEMS, **{
    "t42_row": "| {f:d} | {measured:.2f} | {predicted:.2f} | {port_mm:.3f} | {twin_mm:.3f} | "
               "{vs_predicted:+.1f} % | {physical} |",
    "physical_amplitude": "{amp_mm:.3f}",
    "physical_never": "never (settlement {settlement_mm:.2f} mm at {last_mm:.2f} mm)",
    "freq_head": "{f:d} Hz",
    "rule": "---|",
    "physical_row": "| {amp_mm:.4f} | {cells} |",
    "settlement_cell": "{mm:.3f}",
    "agreement_row": "| {at} | {f:d} | {settlement_err:.2f} % | {amp_err_big:.2f} % | {amp_err_small:.2f} % | "
                     "{settlement_mm:.3g} |",
    "figure": "![{name}](figures/{name})",
})

TEMPLATES = Templates(REPORT, ITEMS)


#: a quick analysis of the same shape (``--quick``, run_all.py --quick, the report tests)
QUICK = {"freqs": (30,), "amplitudes": (0.1e-3,), "duration": 0.5, "profile_amplitudes": (0.1e-3,),
         "profile_duration": 0.2}
#: the thesis-compatible twins reproduce the steady port's Table 4-2 to this fraction
TWIN_TOL = 0.02


def main(argv=None):
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one frequency, one amplitude, short runs")
    args = ap.parse_args(argv)
    res = analyse(**(QUICK if args.quick else {}))
    N = numbers(res, figures(res))
    text = TEMPLATES.render(N)
    write_page(PAGE, text)
    print(text)
    ok = N["twin_port_pct"] <= 100 * TWIN_TOL
    print(summary_line("thesis_physics.md", f"time-domain thesis twins within {N['twin_port_pct']:.2g} % of the "
                       f"steady port's Table 4-2 (tolerance {100 * TWIN_TOL:g} %)", ok))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
