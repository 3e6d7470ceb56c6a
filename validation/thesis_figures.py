"""The thesis page's figures: our curves of the thesis' figures, with its stated values."""

import os

import numpy as np

import protocol_report
from report_template import label_axes, pyplot, report_path, save_figure
from thesis_values import *  # noqa: F403  (the thesis' values and the page's choices)

FIGURES = report_path("figures")


FIGURE_NAMES = {
    "settlement": "thesis_settlement_amplitude.png",   # Figs. 4-5..4-7
    "depth": "thesis_settlement_depth.png",            # Figs. 4-8, 4-9
    "pressure": "thesis_lateral_pressure.png",         # Figs. 5-4, 5-5
    "transmissibility": "thesis_transmissibility.png",  # Table 6-2, Fig. 6-4
    "modes": "thesis_feed_modes.png",                  # Figs. 8-5, 8-6
}


def figures(res, out=FIGURES):
    """Our curves of the thesis' figures, with its stated values; -> {key: file name}."""
    plt = pyplot()
    os.makedirs(out, exist_ok=True)
    comp = {r["frequency"]: r for r in res["compaction"]}

    fig, axes = plt.subplots(1, len(FREQS), figsize=(4.2 * len(FREQS), 3.8), sharey=True)
    for ax, f in zip(axes, FREQS):
        amps = 1e3 * res["curve_amplitudes"]
        ax.semilogx(amps, 1e3 * res["port_curves"][f], "-", color="C0", label="Appendix A port (steady, top)")
        for kind, style, label in (("-thesis", "o", "thesis twin, time domain (top)"),
                                   ("", "s--", "physical defaults (floor)")):
            prot = res["protocols"][protocol_report.PROTOCOL.format(f=f, kind=kind)]["protocol"]
            ax.semilogx([1e3 * p["amplitude"] for p in prot], [1e3 * p["settlement"] for p in prot], style,
                        ms=4, color="C0" if kind else "C1", mfc="none", label=label)
        p = comp[f]
        ax.semilogx(1e3 * p["amps"], 1e3 * p["at_end"], "^-", ms=4, color="C2",
                    label=f"compaction law (floor, {p['hold']:g} s holds)")
        ax.axvline(T42_PREDICTED[f], color="C0", lw=0.8, ls=":", label="Table 4-2 predicted")
        ax.axvline(T42_MEASURED[f], color="k", lw=0.8, ls="--", label="Table 4-2 measured")
        ax.axhline(MAX_SETTLEMENT_MM, color="0.5", lw=0.8, label="Sec. 4.5: 30 mm")
        ax.set_title(f"{f} Hz (cf. Fig. 4-{FREQS.index(f) + 5})")
        ax.set_xlabel("amplitude of the step (mm)")
    axes[0].set_ylabel("settlement (mm)")
    axes[0].legend(fontsize=6, loc="upper left")
    fig.tight_layout()
    save_figure(fig, os.path.join(out, FIGURE_NAMES["settlement"]), 100)

    fig, axes = plt.subplots(1, 2, figsize=(9, 4.2), sharey=True)
    for a, (y, s) in res["fig_4_8"].items():
        axes[0].plot(1e3 * s, 1e3 * y, label=f"{1e3 * a:.1f} mm (top)")
    axes[0].set_title(f"{FIG_4_8_FREQ} Hz (cf. Fig. 4-8)")
    for f, (y, s) in res["fig_4_9"].items():
        axes[1].plot(1e3 * s, 1e3 * y, label=f"{f} Hz")
    axes[1].set_title(f"{1e3 * FIG_4_9_AMPLITUDE:.1f} mm at the top (cf. Fig. 4-9)")
    for ax in axes:
        ax.set_xlabel("settlement of the layer (mm)")
        ax.legend(fontsize=8)
    axes[0].set_ylabel("height above the floor (mm)")
    fig.suptitle("Appendix A port (steady recurrence, thesis-compatible scenes)", fontsize=9)
    fig.tight_layout()
    save_figure(fig, os.path.join(out, FIGURE_NAMES["depth"]), 100)

    pr = res["pressure"]
    h, full = pr["hao"], pr["full"]
    fig, axes = plt.subplots(1, 2, figsize=(9.5, 4.5))
    ax = axes[0]
    w = h["windowed"]
    ax.plot(h["janssen"], h["height"], color="0.6", lw=0.8, label="Janssen (Eq. 5-1)")
    ax.plot(h["total"], h["height"], color="C0", lw=0.6, alpha=0.5, label="total per layer (Eq. 5-10)")
    ax.plot(w["total"], w["height"], "C0o-", ms=3, label=f"total, means over {h['window']} layers")
    pts = np.interp(h["heights"], w["height"][::-1], w["total"][::-1])
    ax.plot(pts, h["heights"], "kD", ms=5, mfc="none", label="our six assumed points")
    for value, color, ls, label in ((HAO_MEASURED, "k", "--", "measured average (Hao)"),
                                    (HAO_MODEL, "C3", ":", "thesis model average"),
                                    (HAO_JANSSEN, "C7", "-.", "thesis Janssen average")):
        ax.axvline(value, color=color, ls=ls, lw=0.9, label=label)
    label_axes(ax, "lateral pressure (Pa)", "height above the floor (m)", "Hao's bin, 30 Hz (cf. Fig. 5-4)", 6)
    ax = axes[1]
    ax.plot(full["janssen"], full["depth"], "o-", color="0.5", ms=3, label="Janssen")
    ax.plot(full["total"], full["depth"], "s-", color="C0", ms=3, label="total (ours)")
    ax.plot([FULL_BOTTOM_RATIO * full["janssen"][-1]], [full["depth"][-1]], "C3*", ms=10,
            label="thesis: about 1.5 x Janssen at the bottom")
    ax.invert_yaxis()
    label_axes(ax, "lateral pressure (Pa)", "depth (m)", "full-size bin, 4 m x 6 m (cf. Fig. 5-5)", 7)
    fig.tight_layout()
    save_figure(fig, os.path.join(out, FIGURE_NAMES["pressure"]), 100)

    t62 = res["table_6_2"]
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(T62_GRID, t62["curve"], "C0-", label=f"wheat column, viscous, ratio {t62['xi']:.3f} (Eq. 7-17)")
    ax.plot([r[0] for r in TABLE_6_2], t62["viscous"], "C0o", ms=4, mfc="none")
    ax.plot([r[0] for r in TABLE_6_2], [r[2] / r[1] for r in TABLE_6_2], "ks-", ms=5, label="Table 6-2, measured")
    for f in res["wheat"]["lapack"]:
        ax.axvline(f, color="C0", lw=0.6, ls=":")
    for f in WHEAT_MEASURED:
        ax.axvline(f, color="k", lw=0.6, ls="--")
    label_axes(ax, "frequency (Hz); dotted: our natural frequencies, dashed: measured", "top / base amplitude",
               "Table 6-2 (cf. Fig. 6-4)", 7)
    fig.tight_layout()
    save_figure(fig, os.path.join(out, FIGURE_NAMES["transmissibility"]), 100)

    ar = res["arch"]
    fig, axes = plt.subplots(1, 2, figsize=(9.5, 4.5))
    ax = axes[0]
    shape = ar["shape34"] / np.max(np.abs(ar["shape34"]))
    ax.plot(np.abs(shape), 1e3 * ar["faces"], "C0-")
    for p in ar["peaks"][ar["j34"]]:
        ax.axhline(1e3 * p, color="C0", lw=0.6, ls=":")
    for p in FEED_PEAKS_MM:
        ax.plot([1.02], [p], "C3<", ms=7)
    ax.axhline(1e3 * ar["arch_height"], color="k", lw=1.0, label="arch (Table 8-1)")
    label_axes(ax, "|amplitude| (normalised); red: the thesis' peaks", "height above the outlet (mm)",
               f"mode at {ar['frequencies'][ar['j34']]:.2f} Hz (cf. Fig. 8-5, 34.4 Hz)", 7)
    ax = axes[1]
    fr = ar["frequencies"]
    sel = fr <= ar["max_frequency"]
    first = [1e3 * p[0] for p, s in zip(ar["peaks"], sel) if s]
    second = [1e3 * p[1] if len(p) > 1 else np.nan for p, s in zip(ar["peaks"], sel) if s]
    ax.plot(fr[sel], first, "C0o", ms=4, label="first peak")
    ax.plot(fr[sel], second, "C1s", ms=4, mfc="none", label="second peak")
    ax.axhspan(1e3 * (ar["arch_height"] - ar["tolerance"]), 1e3 * (ar["arch_height"] + ar["tolerance"]),
               color="0.85", label="arch +- tolerance")
    for f in FEED_OPTIMAL:
        ax.axvline(f, color="C3", lw=0.8, ls=":")
    for f in ar["out"]["optimal_frequencies"]:
        ax.axvline(f, color="C0", lw=0.8, ls="--")
    label_axes(ax, "natural frequency (Hz); optimal: ours dashed, thesis dotted", "peak height above the outlet (mm)",
               "first and second peaks (cf. Fig. 8-6)", 7)
    fig.tight_layout()
    save_figure(fig, os.path.join(out, FIGURE_NAMES["modes"]), 100)
    return dict(FIGURE_NAMES)

