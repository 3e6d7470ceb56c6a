"""The YADE cross-check's figures: settlement against time and amplitude, contact angles, wall pressure."""

import os

import numpy as np

from report_template import pyplot, report_path, save_figure
from yade_analysis import THESIS_THETA, eq426, pressure_profiles

FIGURES = report_path("figures")
#: file names of the figures, under report/figures/
FIGURE_NAMES = {"time": "yade_settlement_time.png", "amplitude": "yade_settlement_amplitude.png",
                "angle": "yade_structure_angle.png", "pressure": "yade_wall_pressure.png"}


def _finish(fig, axes, path):
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, path, 110)


def _bin_figure(res, path, width, height, draw):
    """One panel per bin, drawn by draw(ax, bin_name, bin_results)."""
    nb = len(res["bins"])
    fig, axes = pyplot().subplots(1, nb, figsize=(width * nb, height), squeeze=False)
    for i, (name, b) in enumerate(res["bins"].items()):
        draw(axes[0, i], name, b)
    _finish(fig, axes, path)


def fig_settlement_time(res, path, shown):
    plt = pyplot()
    nb = len(res["bins"])
    ncol = max(len(b["rows"]) for b in res["bins"].values())
    fig, axes = plt.subplots(nb, ncol, figsize=(4.2 * ncol, 3.3 * nb), squeeze=False, sharex=True)
    for i, (name, b) in enumerate(res["bins"].items()):
        for j, row in enumerate(b["rows"]):
            ax = axes[i, j]
            t, s = row["run"]["obs"]["settlement"]
            ax.plot(t, s * 1e3, "k-", lw=1.6, label="DEM (YADE)")
            for c in shown:
                L = row["layered"][c]
                ax.plot(L["time"], L["settlement"] * 1e3, lw=1.1, label=f"layered: {c}")
            ax.axvline(res["duration"], color="0.7", lw=0.8, ls=":")
            ax.set_title(f"{name}, Gamma {row['gamma']:g} (A {row['amplitude'] * 1e3:.3f} mm)", fontsize=9)
            ax.set_xlabel("time (s)")
            if j == 0:
                ax.set_ylabel("settlement (mm)")
            ax.grid(alpha=0.3)
    _finish(fig, axes, path)


def fig_settlement_amplitude(res, path):
    def draw(ax, name, b):
        A = np.array([r["amplitude"] for r in b["rows"]]) * 1e3
        ax.plot(A, [r["dem"] * 1e3 for r in b["rows"]], "ko-", lw=2, label="DEM (YADE)")
        for c in res["cases"]:
            ax.plot(A, [r["layered"][c]["final"] * 1e3 for r in b["rows"]], ".--", lw=1, label=c)
        ax.plot(A, 2 * A, color="0.6", lw=0.8, ls=":", label="2 A (floor stroke)")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("amplitude A (mm)")
        ax.set_ylabel(f"settlement after {res['duration']:g} s (mm)")
        ax.set_title(f"{name}: fill {b['rows'][0]['fill'] * 1e3:.1f} mm", fontsize=10)
        ax.grid(alpha=0.3, which="both")
    _bin_figure(res, path, 5.5, 4.2, draw)


def fig_structure_angle(res, path):
    def draw(ax, name, b):
        before = b["entry"]["vib"][0]["states"]["before"]
        edges = before["angle_bin_edges"]
        centres = 0.5 * (edges[1:] + edges[:-1])
        h0 = before["angle_histogram"] / before["angle_histogram"].sum()
        ax.step(centres, h0, where="mid", color="k", lw=1.8, label="before (at rest)")
        for row in b["rows"]:
            after = row["run"]["states"]["after"]
            h1 = after["angle_histogram"] / after["angle_histogram"].sum()
            ax.step(centres, h1, where="mid", lw=1, label=f"after, Gamma {row['gamma']:g}")
        iso = np.diff(np.sin(np.radians(edges)))
        ax.plot(centres, iso, color="0.6", ls=":", label="random (isotropic)")
        ax.axvline(THESIS_THETA, color="r", ls="--", lw=1, label=f"thesis {THESIS_THETA} deg")
        ax.axvline(eq426(before["bulk_density"]), color="m", ls="-.", lw=1, label="Eq. 4-26 at DEM density")
        ax.set_xlabel("contact angle above horizontal (deg)")
        ax.set_ylabel("share of sphere-sphere contacts")
        ax.set_title(name, fontsize=10)
        ax.grid(alpha=0.3)
    _bin_figure(res, path, 5.5, 4.0, draw)


def fig_wall_pressure(res, path):
    def draw(ax, name, b):
        rest = b["entry"]["vib"][0]
        P = pressure_profiles(rest, "before")
        ax.plot(P["dem"], P["depth"] * 1e3, "ko-", label="DEM at rest")
        ax.plot(P["janssen_rankine"], P["depth"] * 1e3, "k--", lw=1,
                label=f"Janssen K=1-sin phi={P['K_rankine']:.2f} (rest)")
        ax.plot(P["janssen_dem"], P["depth"] * 1e3, "k:", lw=1, label=f"Janssen DEM K={P['K_dem']:.2f} (rest)")
        ax.plot(P["janssen_mob"], P["depth"] * 1e3, "k-.", lw=1,
                label=f"Janssen DEM K, DEM mobilised mu={P['mu_mob']:.3f} (rest)")
        for row in b["rows"]:
            Q = pressure_profiles(row["run"], "after")
            ax.plot(Q["dem"], Q["depth"] * 1e3, "s-", ms=3, lw=1, label=f"DEM after Gamma {row['gamma']:g}")
        ax.invert_yaxis()
        ax.set_xlabel("wall pressure (Pa)")
        ax.set_ylabel("depth below surface, band centre (mm)")
        ax.set_title(name, fontsize=10)
        ax.grid(alpha=0.3)
    _bin_figure(res, path, 5.2, 4.4, draw)


def draw_figures(res):
    """Every figure of the page, into :data:`FIGURES`, under :data:`FIGURE_NAMES`."""
    os.makedirs(FIGURES, exist_ok=True)
    shown = list(dict.fromkeys([res["ranking"][0], "base",
                                min((c for c in res["cases"] if not c.startswith("viscous")),
                                    key=lambda c: res["mean_abs_error"][c])]))
    fig_settlement_time(res, os.path.join(FIGURES, FIGURE_NAMES["time"]), shown)
    fig_settlement_amplitude(res, os.path.join(FIGURES, FIGURE_NAMES["amplitude"]))
    fig_structure_angle(res, os.path.join(FIGURES, FIGURE_NAMES["angle"]))
    fig_wall_pressure(res, os.path.join(FIGURES, FIGURE_NAMES["pressure"]))
