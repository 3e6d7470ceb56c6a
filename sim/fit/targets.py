"""What a fit compares the model with: settlement histories and tables of protocol points.

A *target* is one data file, read and checked once, before any model run:

* an HDF5 history (``sim run``'s or a YADE script's): the ``settlement`` observable
  at its record times, and the conditions of the experiment from its stored scene
  (``/scene`` attr ``toml``): see :func:`conditions`;
* a ``*.csv`` table of measured protocol points (Sec. 4.4: the settlement reached at
  the end of each amplitude step), header ``amplitude,settlement`` (m, m; a `` [m]``
  unit suffix is accepted, other columns are ignored, so ``sim export``'s
  ``protocol.csv`` reads as is);
* a ``*.csv`` table of the column's measured dynamics, compared with the
  frequency-domain model (no time-domain run): natural frequencies, header
  ``mode,frequency`` (mode number 1, 2, ...; Hz), compared with ``sim modes``; or a
  transmissibility table, header ``frequency,base,top`` (Hz, m, m: Table 6-2's floor and
  top amplitudes), compared with the top / floor amplitude ratio of ``sim steady``
  (method banded) at each frequency and floor amplitude.

Residuals are ``(model - data) / scale`` with ``scale`` the largest ``|settlement|``
of the target, so that targets of different size weigh alike. The dynamics tables are
compared in logarithms, ``ln(model / measured)`` (scale 1: a relative error), so a
frequency and an amplitude ratio weigh alike.
"""

import csv
import math
import os
import tomllib
from dataclasses import dataclass, field

import numpy as np

from sim.errors import HistoryError, InputError
from sim.history.reader import open_history
from sim.scene.schema import ALL_KEYS

#: the observable a fit compares
OBSERVABLE = "settlement"
#: the columns a protocol table must have (SI: m)
TABLE_COLUMNS = ("amplitude", "settlement")
#: the tables of the column's dynamics: kind -> {column: unit}, compared in logarithms
DYNAMICS_TABLES = {
    "modes": {"mode": "", "frequency": "Hz"},
    "transmissibility": {"frequency": "Hz", "base": "m", "top": "m"},
}
#: g when neither the history's scene nor the fit's scene states ``model.g``
G_DEFAULT = ALL_KEYS["model.g"].default


@dataclass
class Target:
    """One data file of a fit.

    path : str  the file as given
    kind : "history" | "protocol" | "modes" | "transmissibility"
    x : ndarray, shape (m,)  record times, s (history), step amplitudes, m (protocol), mode
        numbers (modes) or frequencies, Hz (transmissibility)
    data : ndarray, shape (m,)  measured settlement, m; for the dynamics tables the logarithm
        of the measured frequency (Hz) or top / base ratio
    scale : float  m, largest |data|: the residuals' unit (1 for the dynamics tables)
    base : ndarray, shape (m,) or None  m, floor amplitudes of a transmissibility table
    conditions : dict  dotted scene key -> value the model takes from this file
    scene_toml : str or None  a history's stored scene (``/scene`` attr ``toml``)
    """

    path: str
    kind: str
    x: np.ndarray
    data: np.ndarray
    scale: float
    conditions: dict = field(default_factory=dict)
    scene_toml: str | None = None
    base: np.ndarray | None = None


def read_target(path):
    """Read and check one data file (history or ``*.csv`` protocol table); no model run.

    Raises
    ------
    HistoryError, InputError  (exit 2) naming the file
    """
    path = os.fspath(path)
    if path.lower().endswith(".csv"):
        return _read_table(path)
    with open_history(path) as h:
        if OBSERVABLE not in h.names:
            raise HistoryError(f"has no `{OBSERVABLE}` observable (available: {', '.join(h.names) or 'none'}); "
                               "sim fit compares settlement histories", path=path)
        time, data = h.time(OBSERVABLE), np.asarray(h.value(OBSERVABLE), float)
        toml = h.scene_toml
    if data.ndim != 1:
        raise HistoryError(f"observables/{OBSERVABLE}/value has shape {data.shape}, expected (T,)", path=path)
    return Target(path, "history", time, data, _scale(path, data), scene_toml=toml)


def _scale(path, data):
    if data.size == 0:
        raise HistoryError(f"holds no `{OBSERVABLE}` record", path=path)
    bad = ~np.isfinite(data)
    if bad.any():
        raise HistoryError(f"`{OBSERVABLE}` is not finite at record {int(np.argmax(bad))}", path=path)
    scale = float(np.max(np.abs(data)))
    if scale == 0.0:
        raise HistoryError(f"`{OBSERVABLE}` is zero throughout: nothing to fit (the residuals are scaled by its "
                           "largest value)", path=path)
    return scale


def _column(cell):
    """A header cell as (name, unit): ``amplitude [m]`` -> ("amplitude", "m"), ``amplitude`` -> ("amplitude", "")."""
    name, _, unit = cell.strip().partition("[")
    unit = unit.rstrip("] ").strip()
    return name.strip(), unit


def _read_table(path):
    if not os.path.exists(path):
        raise InputError(f"{path}: no such file")
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = [row for row in csv.reader(fh) if any(cell.strip() for cell in row)]
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read the protocol table: {getattr(exc, 'strerror', None) or exc}") from None
    if not rows:
        raise InputError(f"{path}: empty; a protocol table needs the header `amplitude,settlement` (m, m)")
    header = [_column(cell) for cell in rows[0]]
    names = [name for name, _ in header]
    for kind, columns in DYNAMICS_TABLES.items():
        if all(col in names for col in columns) and "settlement" not in names:
            return _read_dynamics(path, kind, columns, rows, header, names)
    index = {}
    for col in TABLE_COLUMNS:
        if col not in names:
            raise InputError(f"{path}: the header must name the columns `amplitude,settlement` (m, m), "
                             f"got `{','.join(rows[0])}`")
        k = names.index(col)
        if header[k][1] not in ("", "m"):
            raise InputError(f"{path}: column `{col}` must be in m, got [{header[k][1]}]")
        index[col] = k
    values = {col: [] for col in TABLE_COLUMNS}
    for line, row in enumerate(rows[1:], start=2):
        for col, k in index.items():
            cell = row[k].strip() if k < len(row) else ""
            try:
                v = float(cell)
            except ValueError:
                v = math.nan
            if not math.isfinite(v):
                raise InputError(f"{path}: line {line}: `{col}` must be a finite number (m), got {cell!r}")
            if col == "amplitude" and not 0.0 < v <= ALL_KEYS["excitation.amplitudes"].hi:
                raise InputError(f"{path}: line {line}: `amplitude` must be in (0, "
                                 f"{ALL_KEYS['excitation.amplitudes'].hi:g}] m, got {v:g}")
            values[col].append(v)
    if not values["amplitude"]:
        raise InputError(f"{path}: the protocol table has a header but no rows")
    data = np.asarray(values["settlement"])
    return Target(path, "protocol", np.asarray(values["amplitude"]), data, _scale(path, data))


def _read_dynamics(path, kind, columns, rows, header, names):
    """A table of natural frequencies or of transmissibility (module doc), every cell checked."""
    values = {col: [] for col in columns}
    for col, unit in columns.items():
        got = header[names.index(col)][1]
        if got not in ("", unit):
            raise InputError(f"{path}: column `{col}` must be in {unit or 'no unit'}, got [{got}]")
    for line, row in enumerate(rows[1:], start=2):
        for col, unit in columns.items():
            k = names.index(col)
            cell = row[k].strip() if k < len(row) else ""
            try:
                v = float(cell)
            except ValueError:
                v = math.nan
            whole = col != "mode" or (v == int(v) if math.isfinite(v) else False)
            if not (math.isfinite(v) and v > 0.0 and whole):
                what = "a whole number >= 1" if col == "mode" else f"a positive finite number ({unit})"
                raise InputError(f"{path}: line {line}: `{col}` must be {what}, got {cell!r}")
            values[col].append(v)
        if kind == "modes" and values["mode"][-1] in values["mode"][:-1]:
            first = values["mode"].index(values["mode"][-1]) + 2
            raise InputError(f"{path}: line {line}: mode {int(values['mode'][-1])} is given again (first at line "
                             f"{first}): each mode once")
    if not values["frequency"]:
        raise InputError(f"{path}: the {kind} table has a header but no rows")
    if kind == "modes":
        return Target(path, kind, np.asarray(values["mode"]), np.log(values["frequency"]), 1.0)
    ratio = np.asarray(values["top"]) / np.asarray(values["base"])
    return Target(path, kind, np.asarray(values["frequency"]), np.log(ratio), 1.0, base=np.asarray(values["base"]))


def _number(path, key, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise HistoryError(f"stored scene: `{key}` must be a finite number, got {value!r}", path=path)
    return float(value)


def conditions(text, path, g=G_DEFAULT):
    """The conditions of the experiment a history's stored scene states, as scene overrides.

    Every ``[excitation]`` key the schema knows (type, frequency, amplitude, applied_at,
    amplitudes and hold of a protocol, ...) and ``run.duration``. A YADE scene's
    ``excitation.gamma`` (peak floor acceleration A w^2 / g, possibly a one-element
    list) becomes ``excitation.amplitude = gamma g / (2 pi f)^2``, with g the stored
    scene's ``model.g`` or else ``g``; a scene stating a frequency and an amplitude
    but no type is a sine.

    Parameters
    ----------
    text : str  the stored scene (TOML)
    path : str  the history, for messages
    g : float  m/s^2, gravity when the stored scene does not give ``model.g``

    Returns
    -------
    dict  dotted key -> value (Python values, as ``sim.load_scene(overrides=...)``)
    """
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise HistoryError(f"the stored scene (/scene attr toml) is not valid TOML: {exc}", path=path) from None
    ex = raw.get("excitation", {})
    ex = ex if isinstance(ex, dict) else {}
    out = {f"excitation.{k}": v for k, v in ex.items() if f"excitation.{k}" in ALL_KEYS and k != "gamma"}
    if "gamma" in ex and "amplitude" not in ex:
        gamma = ex["gamma"]
        if isinstance(gamma, list):
            if len(gamma) != 1:
                raise HistoryError(f"stored scene: `excitation.gamma` holds {len(gamma)} values; the model takes "
                                   "one sine per history", path=path)
            gamma = gamma[0]
        gamma = _number(path, "excitation.gamma", gamma)
        if "frequency" not in ex:
            raise HistoryError("stored scene: `excitation.gamma` without `excitation.frequency`", path=path)
        freq = _number(path, "excitation.frequency", ex["frequency"])
        model = raw.get("model", {})
        g = _number(path, "model.g", model["g"]) if isinstance(model, dict) and "g" in model else g
        out["excitation.amplitude"] = gamma * g / (2.0 * math.pi * freq) ** 2
    if "excitation.type" not in out and "excitation.frequency" in out and "excitation.amplitude" in out:
        out["excitation.type"] = "sine"
    run = raw.get("run", {})
    if isinstance(run, dict) and "duration" in run:
        out["run.duration"] = run["duration"]
    return out
