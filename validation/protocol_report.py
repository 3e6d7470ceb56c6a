"""Ch. 4 shaker protocol in the time domain: Table 4-2, physical defaults, steady-state check.

Regenerates ``validation/report/thesis_physics.md``. Runs the six protocol scenes
(``wheat-protocol-{23,30,48}hz`` and their ``-thesis`` twins: 3 x 15 amplitude steps
each), times them (the benchmark of the 3 x 15-step protocol), and compares the
time-domain settlement of single sines with the banded frequency-domain solution of
the same model. Usage: ``python validation/protocol_report.py`` (about half a minute).
"""

import math
import os
import tempfile
import time

import numpy as np

from sim.integrate import simulate
from sim.model import build_chain
from sim.model.damping import build_damping
from sim.runner import run_to_file
from sim.scene import load_scene
from sim.steady.banded import solve
from sim.steady.settlement import column_limit, max_settlement_amplitude, settlement
from sim.steady.thesis import recurrence

HERE = os.path.dirname(os.path.abspath(__file__))
FREQS = (23, 30, 48)
MEASURED = {23: 0.78, 30: 0.44, 48: 0.39}  # Table 4-2, mm
PREDICTED = {23: 0.93, 30: 0.44, 48: 0.18}


def protocols(tmp):
    rows, timing = {}, {}
    for kind in ("", "-thesis"):
        t0 = time.perf_counter()
        for f in FREQS:
            name = f"wheat-protocol-{f}hz{kind}"
            rows[name] = run_to_file(load_scene(name), os.path.join(tmp, name + ".h5"), quiet=True)
        timing[kind or "physical"] = time.perf_counter() - t0
    return rows, timing


def steady_port(f):
    sc = load_scene(f"wheat-protocol-{f}hz-thesis")
    chain = build_chain(sc)
    damping = build_damping(sc, chain)
    w = 2 * math.pi * f

    def total(a):
        return settlement(chain, recurrence(chain, damping, w, a).x, cap="none").total

    return max_settlement_amplitude(total, column_limit(chain))


def agreement():
    out = []
    for at in ("floor", "top"):
        for f in FREQS:
            errs = []
            for amp in (0.02e-3, 0.05e-3, 0.1e-3, 0.2e-3, 0.44e-3):
                sc = load_scene("wheat-model-bin", [
                    'model.contact="linear"', 'model.theta_relation="fixed"', "material.max_bulk_density=1400",
                    f"excitation.frequency={f}",
                    f"excitation.amplitude={amp}", f'excitation.applied_at="{at}"', "run.duration=3"])
                sim, rec = simulate(sc)
                chain = build_chain(sc)
                ref = solve(chain, build_damping(sc, chain), 2 * math.pi * f, amp, at)
                s_ref = settlement(chain, ref.x, cap="layer").total
                est = sim.state.amp
                xa = np.abs(ref.x)
                rel = np.abs(est / xa - 1)
                errs.append((rec["settlement"][-1] / s_ref - 1, np.max(rel[xa >= 0.1 * xa.max()]),
                             np.max(rel[xa >= 0.01 * xa.max()]), s_ref))
            out.append((at, f, errs))
    return out


def figures(rows):
    """Settlement against amplitude (as Figs. 4-5..4-7) and along the depth (as Fig. 4-8)."""
    try:
        import matplotlib
    except ImportError:
        return []
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = os.path.join(HERE, "report", "figures")
    os.makedirs(out, exist_ok=True)
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6), sharey=True)
    for ax, f in zip(axes, FREQS):
        for kind, style in (("-thesis", "o-"), ("", "s--")):
            prot = rows[f"wheat-protocol-{f}hz{kind}"]["protocol"]
            ax.semilogx([p["amplitude"] * 1e3 for p in prot], [p["settlement"] * 1e3 for p in prot], style,
                        label="thesis twin (top prescribed)" if kind else "physical defaults (floor)")
        ax.axvline(PREDICTED[f], color="C2", lw=1, label="Table 4-2 predicted")
        ax.axvline(MEASURED[f], color="C3", lw=1, ls=":", label="Table 4-2 measured")
        ax.set_title(f"{f} Hz")
        ax.set_xlabel("amplitude (mm)")
    axes[0].set_ylabel("settlement (mm)")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    names = ["protocol_settlement.png"]
    fig.savefig(os.path.join(out, names[0]), dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(4.5, 4))
    for amp in (0.1e-3, 0.2e-3, 0.3e-3):
        sc = load_scene("wheat-protocol-30hz-thesis", ['excitation.type="sine"', f"excitation.amplitude={amp}",
                                                       "run.duration=4", 'run.record=["consolidation"]'])
        sim, rec = simulate(sc)
        chain = build_chain(sc)
        closure = rec["consolidation"][-1]
        # settlement of the surface above each height: closures of the pairs below it
        below = np.cumsum(closure[::-1])[::-1]
        ax.plot(below * 1e3, chain.height * 1e3, label=f"{amp * 1e3:.1f} mm (top)")
    ax.set_xlabel("settlement of the layer (mm)")
    ax.set_ylabel("height above the floor (mm)")
    ax.set_title("30 Hz, thesis twin (cf. Fig. 4-8)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    names.append("protocol_depth_profile.png")
    fig.savefig(os.path.join(out, names[1]), dpi=110)
    plt.close(fig)
    return names


def main():
    tmp = tempfile.mkdtemp()
    rows, timing = protocols(tmp)
    lines = ["# Thesis physics in the time domain (Ch. 4 protocol, Table 4-2)", "",
             "Generated by `validation/protocol_report.py`. Amplitudes in mm.", "",
             "## Table 4-2: amplitude of maximum settlement", "",
             "| f (Hz) | measured | thesis predicted | steady port (Appendix A) | time domain, thesis twin "
             "| vs predicted | time domain, physical defaults |",
             "|---|---|---|---|---|---|---|"]
    for f in FREQS:
        twin = rows[f"wheat-protocol-{f}hz-thesis"]["max_settlement_amplitude"] * 1e3
        phys = rows[f"wheat-protocol-{f}hz"]
        phys_a = phys["max_settlement_amplitude"]
        phys_txt = (f"{phys_a * 1e3:.3f}" if phys_a else
                    f"never (settlement {phys['protocol'][-1]['settlement'] * 1e3:.2f} mm at 2.22 mm)")
        port = steady_port(f) * 1e3
        lines.append(f"| {f} | {MEASURED[f]} | {PREDICTED[f]} | {port:.3f} | {twin:.3f} | "
                     f"{100 * (twin / PREDICTED[f] - 1):+.1f} % | {phys_txt} |")
    lines += ["", "Maximum settlement of the thesis twins: "
              + ", ".join(f"{rows[f'wheat-protocol-{f}hz-thesis']['protocol'][-1]['settlement'] * 1e3:.2f} mm"
                          for f in FREQS) + " (thesis: 30 mm, 10.3 % of 292 mm).", "",
              "The twins run the model of Appendix A: top amplitude prescribed (the floor is driven with the "
              "motion the recurrence gives for it), theta 57.8 deg, phi 25.2 deg, g 9.8, bilateral springs, "
              "the code's friction force min(C_a, w^2 m Re X) in quadrature with the top motion, and the cap on "
              "the column total. That force is a frequency-domain construct: as a feedback on a running "
              "estimate of Re X it is unstable in the time domain (tried: 1e12-fold growth per second), so it "
              "is applied open loop from the recurrence at each amplitude level, with a dashpot on the "
              "velocity relative to the recurrence's steady motion to damp the free vibration the ramps start "
              "(zero in steady state). The twin therefore reproduces the faithful steady port to about 1 %; "
              "the remaining gap to the thesis' printed 0.93 / 0.18 mm is the port's own (THESIS_NOTES).", "",
              "## Physical defaults, settlement per step (mm)", "",
              "| amplitude | " + " | ".join(f"{f} Hz" for f in FREQS) + " |", "|---|---|---|---|"]
    for k, step in enumerate(rows["wheat-protocol-30hz"]["protocol"]):
        vals = [rows[f"wheat-protocol-{f}hz"]["protocol"][k]["settlement"] * 1e3 for f in FREQS]
        lines.append(f"| {step['amplitude'] * 1e3:.4f} | " + " | ".join(f"{v:.3f}" for v in vals) + " |")
    lines += ["", "With the floor driven (as in the experiment), theta from the density ratio and the Eq. 4-3 "
              "friction on absolute velocities, the dampers pin the upper layers to the inertial frame: the "
              "amplitude decays within a few layers above the floor and the wedge-in rule (closure = difference "
              "of adjacent amplitudes) sums to about half the floor amplitude. The measured 30 mm is never "
              "reached: the thesis' agreement rests on prescribing the TOP amplitude (the floor then needs "
              "3.5 / 4.8 / 1.7 mm at 23 / 30 / 48 Hz for 0.44 mm at the top).", "",
              "## Time domain against the frequency domain (same model)", "",
              "Floor or top drive, Eq. 4-3 friction (describing function), linear contact, theta fixed, "
              "a high densest-packing cap (1400 kg/m^3) so that the closures are not capped; five amplitudes "
              "0.02 .. 0.44 mm; time-domain settlement after 3 s vs `sim.steady.banded` (describing-function "
              "friction solved self-consistently); layer amplitudes (lock-in estimate) of the layers above "
              "10 % and above 1 % of the largest amplitude. Below 1 % the estimate keeps a residue of about "
              "1e-8 m from the slow settling drift (the test bounds it by 0.1 % of the largest amplitude).", "",
              "| drive | f (Hz) | worst settlement error | amplitude error, layers > 10 % | layers > 1 % "
              "| settlement range (mm) |",
              "|---|---|---|---|---|---|"]
    for at, f, errs in agreement():
        e_s = max(abs(e[0]) for e in errs)
        lo, hi = min(e[3] for e in errs) * 1e3, max(e[3] for e in errs) * 1e3
        lines.append(f"| {at} | {f} | {100 * e_s:.2f} % | {100 * max(e[1] for e in errs):.2f} % | "
                     f"{100 * max(e[2] for e in errs):.2f} % | {lo:.3g} .. {hi:.3g} |")
    lines += ["", "## Cost", "",
              f"3 x 15-step protocol, physical defaults: {timing['physical']:.1f} s of wall time; "
              f"thesis twins: {timing['-thesis']:.1f} s (goal: under 30 s each set), "
              f"{sum(r['steps'] for n, r in rows.items() if not n.endswith('thesis'))} steps of 60 layers."]
    names = figures(rows)
    if names:
        lines += ["", "## Figures", ""] + [f"![{n}](figures/{n})" for n in names]
    text = "\n".join(lines) + "\n"
    os.makedirs(os.path.join(HERE, "report"), exist_ok=True)
    with open(os.path.join(HERE, "report", "thesis_physics.md"), "w") as fh:
        fh.write(text)
    print(text)


if __name__ == "__main__":
    main()
