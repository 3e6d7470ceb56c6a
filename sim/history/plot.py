"""Figures of histories (``sim plot``): time series, depth-time maps, depth profiles, protocol.

The functions return a :class:`matplotlib.figure.Figure` made without pyplot: no
backend or display is needed and nothing stays registered in pyplot; save it with
:func:`save_figure` (refuses to overwrite) or ``Figure.savefig``.

A figure is a column of panels, one per *panel spec*: a tuple of observable names
drawn in the same axes (``"a+b"`` in :func:`panel_spec`), or ``("protocol",)``.

* scalar observables (value shape (T,)): lines against time. Several histories
  overlay in the same axes, each in its own colour, the legend entries their file
  names; several names in one panel must share a unit (line style per name).
* a per-layer observable (value shape (T, n_layers), e.g. ``displacement``,
  ``consolidation``): a depth-time map per history (``pcolormesh``, colour bar with
  the unit); y is the height above the floor from ``/model/height`` when present,
  else the layer number with layer 1 (the top) up. With ``profiles=True``: profiles
  along the depth at a few times instead (value on x, depth on y, as the thesis'
  Fig. 4-8), all histories in one panel.
* ``protocol``: the settlement at the end of each amplitude step against the step's
  prescribed amplitude (``/protocol``, written for a ``steps`` excitation), one line
  per history that has it; log amplitude axis when the steps span a decade or more.

Without specs the panels are :data:`DEFAULT_PANELS` (``settlement``;
``floor_displacement`` with ``top_displacement``) and ``protocol`` when any history
has the group; a default a history lacks is left out (YADE histories have no
``top_displacement``). Display units: :data:`DISPLAY_UNITS` (m as mm, m/s as mm/s);
time in s. Every axis and colour bar says its unit; the figure's title names the
scene(s) of the histories.
"""

import contextlib
import json
import math
import os
import tomllib
from dataclasses import dataclass, field

import numpy as np

from sim.errors import HistoryError, InputError, override
from sim.history.export import PROTOCOL, column_label, open_output, protocol_table
from sim.history.reader import History, open_history

#: SI unit of a history -> (unit shown, factor applied to the values)
DISPLAY_UNITS = {"m": ("mm", 1e3), "m/s": ("mm/s", 1e3), "m/s^2": ("mm/s^2", 1e3)}
#: panels drawn when no observable is named (those a history lacks are left out)
DEFAULT_PANELS = (("settlement",), ("floor_displacement", "top_displacement"))
#: number of depth profiles when no times are given (evenly spaced over the records)
PROFILE_COUNT = 5
#: a depth-time map draws at most this many records (every k-th beyond it)
MAX_MAP_RECORDS = 2000
#: line style of the n-th observable (or history) sharing a panel
LINESTYLES = ("-", "--", ":", "-.")
#: height of one panel, inches
PANEL_HEIGHT = 2.8


@dataclass
class Panel:
    """One axes of a figure.

    Attributes
    ----------
    kind : str
        ``"scalars"``, ``"map"``, ``"profiles"`` or ``"protocol"``.
    names : tuple of str
        Observables drawn (``("protocol",)`` for the protocol panel).
    members : list of int
        Indices of the histories drawn in it (one for a map).
    """

    kind: str
    names: tuple
    members: list = field(default_factory=list)


def display(unit):
    """(unit shown, factor) for values stored in ``unit``: ``("mm", 1e3)`` for ``"m"``."""
    return DISPLAY_UNITS.get(unit, (unit, 1.0))


def ordinal(n):
    """``2nd``, ``3rd``, ``4th``, ``11th``, ``21st``: an integer as an English ordinal."""
    suffix = "th" if 10 <= n % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(n % 10, "th")
    return f"{n}{suffix}"


def scene_title(histories):
    """The figure title: the scene name(s) of the histories (their file names where a scene has none)."""
    names = []
    for h in histories:
        try:
            name = tomllib.loads(h.scene_toml or "").get("name")
        except tomllib.TOMLDecodeError:
            name = None
        names.append(name if isinstance(name, str) and name else os.path.basename(h.path))
    return ", ".join(dict.fromkeys(names))


def panel_spec(text):
    """A panel spec from its command-line text: ``"floor_displacement+top_displacement"``."""
    names = tuple(part.strip() for part in text.split("+"))
    if not all(names):
        raise InputError(f"bad observable name {text!r} (names joined by '+' share a panel)")
    if PROTOCOL in names and len(names) > 1:
        raise InputError(f"{PROTOCOL!r} is a panel of its own; it cannot be joined with '+' ({text!r})")
    return names


def history_labels(paths):
    """Legend labels of histories: their file names, or the paths as given where two names clash."""
    names = [os.path.basename(os.fspath(p)) for p in paths]
    return [name if names.count(name) == 1 else os.fspath(p) for name, p in zip(names, paths)]


# -- planning: which panels, which histories in each ---------------------------------


def _kind(histories, name):
    """``"scalars"``, ``"layer"`` or None (recorded by no history) for an observable name."""
    ranks = {len(h.shape(name)) for h in histories if name in h.names}
    if len(ranks) > 1:
        raise InputError(f"{name!r} is a scalar in some histories and per-layer in others; plot them apart")
    return {1: "scalars", 2: "layer"}[ranks.pop()] if ranks else None


def _available(histories):
    names = sorted(set().union(*(h.names for h in histories)))
    return names + ([PROTOCOL] if any(protocol_table(h) is not None for h in histories) else [])


def _not_recorded(histories, name):
    """The one-line error for a name no history records."""
    from sim.core.observables import LAYER_OBSERVABLES

    files = ", ".join(h.path for h in histories)
    if name in LAYER_OBSERVABLES:
        return InputError(f"{files}: per-layer observable {name!r} is not recorded; the scene must record it "
                          f"(run.record, e.g. {override('run.record', json.dumps([name]))})")
    hint = " (and no such history file)" if "." in name or os.sep in name else ""
    return InputError(f"no observable {name!r} in {files}{hint} (available: {', '.join(_available(histories))})")


def plan_panels(histories, specs=None, profiles=False):
    """The panels of a figure of open histories.

    Parameters
    ----------
    histories : list of History
    specs : list of tuple of str, optional
        Panel specs (see :func:`panel_spec`); default :data:`DEFAULT_PANELS` and
        ``protocol`` when a history has it.
    profiles : bool
        Per-layer observables as depth profiles (one panel) instead of maps (one per history).

    Returns
    -------
    panels : list of Panel
    notes : list of str
        One line per named observable that some (not all) histories lack.

    Raises
    ------
    InputError
        An observable no history records (the message lists the available names;
        for a per-layer name, that the scene must record it in ``run.record``), a
        protocol panel without any ``/protocol``, per-layer names joined with
        others, or names of different units in one panel.
    """
    explicit = bool(specs)
    if not explicit:
        specs = list(DEFAULT_PANELS)
        if any(protocol_table(h) is not None for h in histories):
            specs.append((PROTOCOL,))
    panels, notes = [], []
    for spec in specs:
        plan = _protocol_panel if spec == (PROTOCOL,) else _observable_panels
        found, lacking = plan(histories, spec, explicit, profiles)
        panels += found
        notes += lacking
    if not panels:
        raise InputError(f"none of the default observables in {', '.join(h.path for h in histories)}; name one "
                         f"(available: {', '.join(_available(histories))})")
    if profiles and not any(p.kind == "profiles" for p in panels):
        raise InputError("--profiles needs a per-layer observable name (e.g. displacement)")
    return panels, notes


def _protocol_panel(histories, spec, explicit, profiles):
    """([the protocol panel], notes) over the histories that have a /protocol table."""
    members = [i for i, h in enumerate(histories) if protocol_table(h) is not None]
    if not members:
        raise InputError(f"no /protocol group in {', '.join(h.path for h in histories)} "
                         "(a steps excitation writes one)")
    notes = [f"{h.path}: no /protocol group" for h in histories if protocol_table(h) is None]
    return [Panel(PROTOCOL, spec, members)], notes


def _observable_panels(histories, spec, explicit, profiles):
    """(panels, notes) of one spec of observable names: one scalars panel, maps or a profiles panel.

    A default (not ``explicit``) name that no history records is dropped silently.
    """
    kinds = {name: _kind(histories, name) for name in spec}
    missing = [name for name, kind in kinds.items() if kind is None]
    if explicit and missing:
        raise _not_recorded(histories, missing[0])
    names = tuple(name for name in spec if kinds[name] is not None)
    if not names:
        return [], []
    per_layer = kinds[names[0]] == "layer"
    if "layer" in (kinds[n] for n in names) and len(names) > 1:
        raise InputError(f"per-layer observables go one per panel, not joined with '+' ({'+'.join(names)})")
    members = [i for i, h in enumerate(histories) if any(n in h.names for n in names)]
    notes = [f"{h.path}: does not record {n!r}" + (" (the scene must record it: run.record)" if per_layer else "")
             for h in histories for n in names if explicit and n not in h.names]
    if per_layer:
        if profiles:
            return [Panel("profiles", names, members)], notes
        return [Panel("map", names, [i]) for i in members], notes
    units = sorted({display(histories[i].unit(n))[0] for i in members for n in names if n in histories[i].names})
    if len(units) > 1:
        raise InputError(f"{'+'.join(names)}: units differ ({', '.join(units)}); draw them in separate panels")
    return [Panel("scalars", names, members)], notes


# -- drawing -------------------------------------------------------------------------


def _depth_axis(history, n_layers):
    """(y values, y label, invert) of the depth axis of a per-layer observable."""
    height = history.model.get("height")
    if height is not None and np.shape(height) == (n_layers,):
        shown, factor = display(history.model_unit("height"))
        return height * factor, column_label("height above the floor", shown), False
    return np.arange(1, n_layers + 1), "layer (1 = top)", True


def _draw_scalars(ax, entries, names):
    """Lines of scalar observables against time; entries: list of (label, History)."""
    lines = []
    for i, (label, h) in enumerate(entries):
        for j, name in enumerate(names):
            if name not in h.names:
                continue
            shown, factor = display(h.unit(name))
            if len(entries) == 1:
                style = {"color": f"C{j}", "label": name}
            else:
                style = {"color": f"C{i}", "linestyle": LINESTYLES[j % len(LINESTYLES)],
                         "label": label if len(names) == 1 else f"{label}: {name}"}
            lines += ax.plot(h.time(name), h.value(name) * factor, **style)
    ax.set_xlabel(column_label("time", "s"))
    ax.set_ylabel(column_label(", ".join(names), shown))
    if len(lines) > 1:
        ax.legend(fontsize="small")


def _draw_map(fig, ax, label, h, name):
    time, value = h.time(name), h.value(name)
    if len(time) < 2:
        raise InputError(f"{h.path}: {name!r} has {len(time)} record(s); a depth-time map needs 2 or more")
    stride = math.ceil(len(time) / MAX_MAP_RECORDS)
    y, ylabel, invert = _depth_axis(h, value.shape[1])
    shown, factor = display(h.unit(name))
    shown_value = (value[::stride] * factor).T
    low, high = float(np.nanmin(shown_value)), float(np.nanmax(shown_value))
    # signed values (displacement, velocity) on a diverging map centred on zero
    colours = ({"cmap": "RdBu_r", "vmin": -max(-low, high), "vmax": max(-low, high)} if low < 0 < high
               else {"cmap": "viridis"})
    mesh = ax.pcolormesh(time[::stride], y, shown_value, shading="nearest", rasterized=True, **colours)
    fig.colorbar(mesh, ax=ax, label=column_label(name, shown))
    ax.set_title(label + (f" (every {ordinal(stride)} record)" if stride > 1 else ""), fontsize="medium")
    ax.set_xlabel(column_label("time", "s"))
    ax.set_ylabel(ylabel)
    if invert:
        ax.invert_yaxis()


def profile_indices(time, times=None, count=PROFILE_COUNT):
    """Record indices of the depth profiles: nearest to ``times`` (s), else ``count`` evenly spaced.

    Raises InputError for a time outside the records (by more than one sampling interval).
    """
    if times is None:
        return sorted(set(np.linspace(0, len(time) - 1, min(count, len(time))).round().astype(int).tolist()))
    slack = float(np.max(np.diff(time))) if len(time) > 1 else 0.0
    for t in times:
        if not time[0] - slack <= t <= time[-1] + slack:
            raise InputError(f"time {t:g} s is outside the records ({time[0]:g} .. {time[-1]:g} s)")
    return [int(np.argmin(np.abs(time - t))) for t in times]


def _draw_profiles(ax, entries, name, times):
    axes_labels, lines = set(), []
    for i, (label, h) in enumerate(entries):
        if name not in h.names:
            continue
        time, value = h.time(name), h.value(name)
        y, ylabel, invert = _depth_axis(h, value.shape[1])
        axes_labels.add((ylabel, invert))
        shown, factor = display(h.unit(name))
        try:
            picks = profile_indices(time, times)
        except InputError as exc:
            raise InputError(f"{h.path}: {exc}") from None
        colours = [f"C{k}" for k in range(len(picks))]
        for k, index in zip(colours, picks):
            text = f"t = {time[index]:.4g} s"
            lines += ax.plot(value[index] * factor, y, color=k, linestyle=LINESTYLES[i % len(LINESTYLES)],
                             label=text if len(entries) == 1 else f"{label}, {text}")
    if len(axes_labels) > 1:
        raise InputError(f"{name!r}: the histories differ in depth axis (height / layer number); plot them apart")
    (ylabel, invert), = axes_labels
    ax.set_xlabel(column_label(name, shown))
    ax.set_ylabel(ylabel)
    if invert:
        ax.invert_yaxis()
    ax.legend(fontsize="small")


def _draw_protocol(ax, entries):
    lines, amplitudes = [], []
    for label, h in entries:
        table = protocol_table(h)
        lacking = [c for c in ("amplitude", "settlement") if c not in table.columns]
        if lacking:
            raise HistoryError(f"/protocol lacks {', '.join(lacking)}", path=h.path)
        amplitude, settlement = table.columns["amplitude"], table.columns["settlement"]
        a_unit, s_unit = table.units["amplitude"], table.units["settlement"]
        a_shown, a_factor = display(a_unit)
        s_shown, s_factor = display(s_unit)
        lines += ax.plot(amplitude * a_factor, settlement * s_factor, "o-", label=label)
        amplitudes.append(amplitude)
    amplitudes = np.concatenate(amplitudes)
    if amplitudes.size and amplitudes.min() > 0 and amplitudes.max() >= 10 * amplitudes.min():
        ax.set_xscale("log")
    ax.set_xlabel(column_label("amplitude", a_shown))
    ax.set_ylabel(column_label("settlement", s_shown))
    ax.set_title("settlement at the end of each amplitude step", fontsize="medium")
    if len(lines) > 1:
        ax.legend(fontsize="small")


def draw_panels(histories, panels, labels=None, times=None):
    """Draw planned panels of open histories into a new Figure.

    Parameters
    ----------
    histories : list of History
    panels : list of Panel
        From :func:`plan_panels`.
    labels : list of str, optional
        Legend label of each history; default :func:`history_labels` of their paths.
    times : list of float, optional
        Times (s) of the depth profiles; default :data:`PROFILE_COUNT` evenly spaced.

    Returns
    -------
    matplotlib.figure.Figure
        One axes per panel (plus colour-bar axes of the maps), top to bottom.
    """
    from matplotlib.figure import Figure

    labels = labels or history_labels([h.path for h in histories])
    fig = Figure(figsize=(8.0, PANEL_HEIGHT * len(panels) + 0.4), layout="constrained")
    axes = fig.subplots(len(panels), 1, squeeze=False)[:, 0]
    for ax, panel in zip(axes, panels):
        entries = [(labels[i], histories[i]) for i in panel.members]
        if panel.kind == "scalars":
            _draw_scalars(ax, entries, panel.names)
        elif panel.kind == "map":
            _draw_map(fig, ax, *entries[0], panel.names[0])
        elif panel.kind == "profiles":
            _draw_profiles(ax, entries, panel.names[0], times)
        else:
            _draw_protocol(ax, entries)
    fig.suptitle(scene_title(histories), fontsize="medium")
    return fig


def plot(sources, specs=None, profiles=False, times=None):
    """A figure of one or more histories (paths or open :class:`History` objects).

    Parameters
    ----------
    sources : str, os.PathLike, History, or a list of them
    specs : list of str or tuple of str, optional
        Panel specs: ``"settlement"``, ``"floor_displacement+top_displacement"``,
        ``"displacement"``, ``"protocol"``; default as the module docstring says.
    profiles : bool
        Per-layer observables as depth profiles instead of depth-time maps.
    times : list of float, optional
        Times of the profiles, s.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if isinstance(sources, (str, os.PathLike, History)):
        sources = [sources]  # one history
    if isinstance(specs, str):
        specs = [specs]
    specs = [panel_spec(s) if isinstance(s, str) else tuple(s) for s in (specs or [])]
    with contextlib.ExitStack() as stack:
        histories = [s if isinstance(s, History) else stack.enter_context(open_history(s)) for s in sources]
        panels, _notes = plan_panels(histories, specs, profiles)
        return draw_panels(histories, panels, times=times)


def image_format(path):
    """The matplotlib format of an output file from its extension; InputError if unsupported."""
    from matplotlib.figure import Figure

    supported = Figure().canvas.get_supported_filetypes()
    ext = os.path.splitext(os.fspath(path))[1].lower().lstrip(".")
    if ext not in supported:
        raise InputError(f"{path}: unknown image format {('.' + ext) if ext else '(no extension)'} "
                         f"(use one of {', '.join('.' + e for e in sorted(supported))})")
    return ext


def save_figure(fig, path, force=False, dpi=120):
    """Save a figure, format from the extension; an existing file only with ``force``."""
    fmt = image_format(path)
    with open_output(path, force, binary=True) as stream:
        fig.savefig(stream, format=fmt, dpi=dpi)
    return os.fspath(path)
