"""Figures and summaries of a sweep index (``sim plot SWEEP.h5``, ``sim info SWEEP.h5``).

* one swept key: settlement (mm) against it; points that did not complete are marked x;
  with the amplitude of maximum settlement (protocol scenes) a second panel;
* two keys on a full grid: a map of the settlement over the two (cells that did not
  complete are blank), each cell labelled;
* random samples (or more keys): the settlement against each numeric key, one panel
  per key, and the spread of the settlement (median and 5-95 % band, histogram).

Every axis says its unit: a swept key's from the scene schema, shown as
:func:`sim.history.plot.display` shows it (m as mm); the settlement in mm.
"""

import numpy as np

from sim.history.export import column_label
from sim.history.plot import display
from sim.sweep.index import read_sweep

#: the settlement axis of every sweep figure (stored in m)
SETTLEMENT_LABEL = column_label("final settlement", "mm")


def key_axis(key):
    """(axis label with its unit, factor from the stored SI value) of a swept scene key."""
    from sim.scene.schema import ALL_KEYS

    spec = ALL_KEYS.get(key)
    shown, factor = display(spec.unit if spec is not None else "")
    return column_label(key, shown), factor


def _numeric(values):
    return np.asarray(values).dtype.kind in "fiu"


def layout(table):
    """"line", "map" or "samples": how the sweep's points are best drawn."""
    keys = [k for k in table["keys"] if _numeric(table["parameters"][k])]
    n = len(table["status"])
    if len(table["keys"]) == 1 and keys:
        return "line"
    if len(keys) == 2:
        a, b = (np.unique(table["parameters"][k]) for k in keys)
        if a.size * b.size == n:
            return "map"
    return "samples"


def plot_sweep(path, output=None):
    """Draw the sweep at ``path``; return (matplotlib Figure, layout)."""
    from matplotlib.figure import Figure

    t = read_sweep(path)
    kind = layout(t)
    ok = t["status"] == "complete"
    s_mm = 1e3 * t["settlement"]
    draw = {"line": _draw_line, "map": _draw_map}.get(kind, _draw_samples)
    fig = draw(Figure, t, ok, s_mm)
    fig.suptitle(f"{t['attrs'].get('source', '')}: {int(ok.sum())} of {len(ok)} points", fontsize=9)
    fig.tight_layout()
    return fig, kind


def _draw_line(figure, t, ok, s_mm):
    """One swept key: the settlement (and the amplitude of maximum settlement, if swept) against it."""
    has_amp = np.isfinite(t["max_settlement_amplitude"]).any()
    key = t["keys"][0]
    x = t["parameters"][key]
    order = np.argsort(x)
    label, factor = key_axis(key)
    x = x * factor
    fig = figure(figsize=(6.4, 7.0 if has_amp else 4.2))
    axes = fig.subplots(2 if has_amp else 1, 1, squeeze=False)[:, 0]
    axes[0].plot(x[order][ok[order]], s_mm[order][ok[order]], "o-")
    if (~ok).any():
        axes[0].plot(x[~ok], np.zeros((~ok).sum()), "rx", label="did not complete")
        axes[0].legend()
    axes[0].set_ylabel(SETTLEMENT_LABEL)
    if has_amp:
        axes[1].plot(x[order], 1e3 * t["max_settlement_amplitude"][order], "s-")
        axes[1].set_ylabel(column_label("amplitude of maximum settlement", "mm"))
    for ax in axes:
        ax.set_xlabel(label)
    return fig


def _draw_map(figure, t, ok, s_mm):
    """Two keys on a full grid: the settlement as a coloured map, each cell labelled."""
    kx, ky = [k for k in t["keys"] if _numeric(t["parameters"][k])]
    xs, ys = np.unique(t["parameters"][kx]), np.unique(t["parameters"][ky])
    grid = np.full((ys.size, xs.size), np.nan)
    for i in range(len(s_mm)):
        if ok[i]:
            grid[np.searchsorted(ys, t["parameters"][ky][i]), np.searchsorted(xs, t["parameters"][kx][i])] = s_mm[i]
    fig = figure(figsize=(7.0, 5.0))
    ax = fig.subplots()
    im = ax.pcolormesh(np.arange(xs.size + 1), np.arange(ys.size + 1), grid, shading="flat", cmap="viridis")
    for (r, c), v in np.ndenumerate(grid):
        if np.isfinite(v):
            ax.text(c + 0.5, r + 0.5, f"{v:.3g}", ha="center", va="center", fontsize=7, color="w")
    (x_label, x_factor), (y_label, y_factor) = key_axis(kx), key_axis(ky)
    ax.set_xticks(np.arange(xs.size) + 0.5, [f"{v * x_factor:.4g}" for v in xs], rotation=45)
    ax.set_yticks(np.arange(ys.size) + 0.5, [f"{v * y_factor:.4g}" for v in ys])
    ax.set_xlabel(x_label)
    ax.set_ylabel(y_label)
    fig.colorbar(im, ax=ax, label=SETTLEMENT_LABEL)
    return fig


def _draw_samples(figure, t, ok, s_mm):
    """Sampled points: the settlement against each numeric key, and its histogram."""
    keys = [k for k in t["keys"] if _numeric(t["parameters"][k])]
    fig = figure(figsize=(4.2 * (len(keys) + 1), 4.2))
    *scatter, a2 = fig.subplots(1, len(keys) + 1, squeeze=False)[0]
    for ax, key in zip(scatter, keys):  # every sampled key, each against the settlement
        label, factor = key_axis(key)
        ax.plot(t["parameters"][key][ok] * factor, s_mm[ok], "o", ms=3)
        ax.set_xlabel(label)
        ax.set_ylabel(SETTLEMENT_LABEL)
    if ok.any():
        lo, med, hi = np.percentile(s_mm[ok], [5, 50, 95])
        a2.hist(s_mm[ok], bins=min(30, max(5, int(ok.sum() ** 0.5))))
        for v, style in ((lo, ":"), (med, "-"), (hi, ":")):
            a2.axvline(v, color="k", ls=style)
        a2.set_title(f"median {med:.3g} mm, 5-95 %: {lo:.3g}-{hi:.3g} mm", fontsize=9)
    a2.set_xlabel(SETTLEMENT_LABEL)
    a2.set_ylabel("points (count)")
    return fig


def summary(path):
    """What ``sim info SWEEP.h5`` prints: counts, ranges, the failures."""
    t = read_sweep(path)
    status, s = t["status"], t["settlement"]
    ok = status == "complete"
    out = {"kind": "sweep", "path": str(path), "status": t["attrs"].get("status"),
           "source": t["attrs"].get("source"),
           "executor": t["attrs"].get("executor"), "created": t["attrs"].get("created"),
           "points": int(len(status)), "keys": t["keys"],
           "counts": {k: int((status == k).sum()) for k in ("complete", "failed", "error", "pending")},
           "settlement_range": [float(np.min(s[ok])), float(np.max(s[ok]))] if ok.any() else None,
           "wall_time": float(np.nansum(t["wall_time"])),
           "failures": [{"index": int(i), "status": str(status[i]), "exit_class": int(t["exit_class"][i]),
                         "error": str(t["error"][i])} for i in np.flatnonzero(~ok & (status != "pending"))[:20]],
           "ranges": {}}
    for k in t["keys"]:
        v = t["parameters"][k]
        out["ranges"][k] = [float(np.min(v)), float(np.max(v))] if _numeric(v) else sorted(set(map(str, v)))
    return out


def format_summary(info):
    lines = [f"{info['path']}: sweep of {info['source']} over {', '.join(info['keys'])} ({info['points']} points, "
             f"{info['status']}, executor {info['executor']})"]
    c = info["counts"]
    lines.append(f"  points: {c['complete']} complete, {c['failed']} failed, {c['error']} error, "
                 f"{c['pending']} pending")
    for k, r in info["ranges"].items():
        lines.append(f"  {k}: " + (f"{r[0]:g} .. {r[1]:g}" if r and isinstance(r[0], float) else ", ".join(r)))
    if info["settlement_range"]:
        lo, hi = info["settlement_range"]
        lines.append(f"  final settlement: {1e3 * lo:.4g} .. {1e3 * hi:.4g} mm")
    lines.append(f"  worker time: {info['wall_time']:.1f} s")
    for f in info["failures"]:
        lines.append(f"  point {f['index']}: {f['status']} (exit class {f['exit_class']}): {f['error']}")
    if info["status"] != "complete":
        lines.append("  the sweep did not finish: rerun its command to resume it")
    return "\n".join(lines)
