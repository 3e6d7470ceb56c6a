"""Compare two HDF5 histories dataset by dataset (``sim compare``).

Every observable present in both files (matched by name) and every ``/model``
array present in both (named ``model/<name>``) is compared; B is the reference.

Tolerance test (numpy ``isclose`` convention, B the reference)::

    |a - b| <= atol_eff + rtol * |b|        element-wise, equality is ok

with ``atol_eff = atol + interp_error_bound`` (the bound is 0 unless A had to be
interpolated, see below). ``max_rel`` is ``max |a - b| / |b|`` over the elements
with ``|b| > 0`` (None if there are none). NaN in either file counts as a
difference unless both hold NaN at the same place; likewise +-inf unless equal.

Time alignment. When both files hold the same time samples (same length, identical
times) the values are compared element-wise. When B's times inside the overlap
are a subset of A's (e.g. a killed run against the full one), those samples of A
are picked, again without interpolation. Otherwise A is linearly interpolated onto
B's times inside the overlap ``[max(t0a, t0b), min(t1a, t1b)]``, per layer for 2-D
values. Linear interpolation of a smooth ``f`` errs by at most
``(dt_a**2 / 8) max|f''|``; ``max|f''|`` is estimated from A's second divided
differences and ``dt_a`` is A's largest sampling interval. Sampled second
differences miss curvature peaks between samples, so the bound reported as
``interp_error_bound`` carries a safety factor :data:`INTERP_SAFETY` (2), and it is
added to ``atol`` so that coarse and fine sampling of the same run compare equal;
a real difference larger than the bound is still detected.

Shape mismatches along the layer axis and the absence of a time overlap are
reported in the dataset entry (``ok`` false, ``note``), never raised. A damaged
file raises :class:`~sim.errors.HistoryError` wherever it is read, also while the
values are read one dataset at a time (the CLI: exit 2, never 1).

Scenes. Both files normally store their resolved scene (``/scene`` attr ``toml``;
YADE histories store theirs too). The differing dotted keys are listed in
``scene_diff``; they do not decide ``match`` (the data do). A missing or unparsable
scene is a ``scene_note``, not an error.
"""

import datetime
import tomllib

import numpy as np

from sim.errors import InputError
from sim.history.reader import open_history, shape_text

#: default relative tolerance: tight enough to catch any change of physics, loose
#: enough for reordered floating-point sums (numba vs numpy, other machines)
DEFAULT_RTOL = 1e-6
#: default absolute tolerance, in each dataset's own unit; 0 because one number
#: cannot suit m, J and N at once
DEFAULT_ATOL = 0.0
#: margin on the estimated linear-interpolation error bound
INTERP_SAFETY = 2.0
#: top-level note of a result in which some dataset was interpolated
INTERP_NOTE = (
    "A was linearly interpolated onto B's times inside the time overlap; per dataset "
    f"interp_error_bound = {INTERP_SAFETY:g} * dt_a^2/8 * max|f''| (f'' from A's second "
    "differences) is added to atol"
)
MODEL_PREFIX = "model/"
_ABSENT = object()  # a scene key missing from one side


def check_tolerance(label, value):
    """Return ``value`` as a float if it is finite and >= 0, else raise InputError.

    ``label`` names it in the message (``"rtol"``, ``"--atol"``).
    """
    value = float(value)
    if not np.isfinite(value):
        raise InputError(f"{label} must be finite, got {value:g}")
    if value < 0:
        raise InputError(f"{label} must be >= 0, got {value:g}")
    return value


def _differences(a, b, rtol, atol, times=None):
    """Statistics of ``a - b`` for two arrays of one shape.

    Parameters
    ----------
    a, b : ndarray, shape (T,) or (T, n_layers) (observables) or (n_layers,) (model)
    rtol : float
    atol : float or ndarray broadcastable to ``a`` (per-layer interpolation bounds)
    times : ndarray, shape (T,) s, optional
        Time of each row of ``b``; gives ``time_of_max`` (None without it).
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    with np.errstate(invalid="ignore", over="ignore"):
        same = (a == b) | (np.isnan(a) & np.isnan(b))
        finite = np.isfinite(a) & np.isfinite(b)
        diff = np.where(finite, np.abs(a - b), 0.0)
        absb = np.where(finite, np.abs(b), 0.0)
        fail = (finite & (diff > atol + rtol * absb)) | (~same & ~finite)
        rel = np.where(absb > 0, diff / np.where(absb > 0, absb, 1.0), 0.0)
    entry = {
        "max_abs": float(diff.max()) if diff.size else 0.0,
        "max_rel": float(rel.max()) if (absb > 0).any() else None,
        "rms": float(np.sqrt(np.mean(diff[finite] ** 2))) if finite.any() else 0.0,
        "ok": not fail.any(),
        "time_of_max": None,
        "n_compared": int(a.size),
        "n_differ": int(fail.sum()),
    }
    if entry["max_abs"] > 0:
        where = np.unravel_index(int(np.argmax(diff)), diff.shape)
        if times is not None:
            entry["time_of_max"] = float(times[where[0]])
        if diff.ndim == 2:
            entry["layer_of_max"] = int(where[1])
    lonely = int((~same & ~finite).sum())
    if lonely:
        entry["note"] = f"{lonely} values NaN/inf in one file only (or unequal infinities)"
    return entry


def _failed(note):
    """Dataset entry of a pair that could not be compared at all."""
    return {"max_abs": None, "max_rel": None, "rms": None, "ok": False, "time_of_max": None, "note": note}


def _interp_bound(ta, va):
    """Linear-interpolation error bound of A per layer: ``SAFETY * dt^2/8 * max|f''|``.

    Parameters
    ----------
    ta : ndarray, shape (T,) s, strictly increasing (the reader checks it)
    va : ndarray, shape (T, k)

    Returns
    -------
    bound : ndarray, shape (k,), in the unit of ``va``
    note : str or None
    """
    if len(ta) < 3:
        return np.zeros(va.shape[1]), "fewer than 3 samples in A: interpolation error not bounded"
    h = np.diff(ta)
    slope = np.diff(va, axis=0) / h[:, None]
    curvature = 2.0 * np.diff(slope, axis=0) / (ta[2:] - ta[:-2])[:, None]
    with np.errstate(invalid="ignore"):
        peak = np.nan_to_num(np.nanmax(np.abs(curvature), axis=0), nan=0.0, posinf=0.0)
    return INTERP_SAFETY * h.max() ** 2 / 8.0 * peak, None


def _align(ta, va, tb, vb):
    """Put A's values on B's times.

    Returns
    -------
    a, b : ndarray, same shape (rows = records of B inside the overlap)
    times : ndarray, shape (rows,) s
    bound : ndarray, shape (n_layers,) or (), interpolation error bound (0 if exact)
    notes : list of str
    interpolated : bool
    Or None and a note when there is no overlap.
    """
    if ta.shape == tb.shape and np.array_equal(ta, tb):
        return (va, vb, tb, np.zeros(va.shape[1:]), [], False), None
    if not len(ta) or not len(tb):
        return None, f"no overlap in time (A has {len(ta)} records, B {len(tb)})"
    lo, hi = max(ta[0], tb[0]), min(ta[-1], tb[-1])
    if not lo <= hi:
        return None, f"no overlap in time: A [{ta[0]:g}, {ta[-1]:g}] s, B [{tb[0]:g}, {tb[-1]:g}] s"
    inside = (tb >= lo) & (tb <= hi)
    notes = []
    if not inside.all():
        notes.append(f"compared on the overlap [{lo:g}, {hi:g}] s: {int(inside.sum())} of {len(tb)} records of B")
    tb, vb = tb[inside], vb[inside]
    pick = np.clip(np.searchsorted(ta, tb), 0, len(ta) - 1)
    if np.array_equal(ta[pick], tb):
        return (va[pick], vb, tb, np.zeros(va.shape[1:]), notes, False), None
    columns = va.reshape(len(ta), -1)
    a = np.column_stack([np.interp(tb, ta, col) for col in columns.T]).reshape((len(tb),) + va.shape[1:])
    bound, note = _interp_bound(ta, columns)
    if note:
        notes.append(note)
    return (a, vb, tb, bound.reshape(va.shape[1:]), notes, True), None


def _compare_observable(ha, hb, name, rtol, atol):
    """Dataset entry of one observable and whether A was interpolated."""
    va, vb = ha.value(name), hb.value(name)
    if va.shape[1:] != vb.shape[1:]:
        return _failed(f"shape {shape_text(('T',) + va.shape[1:])} vs {shape_text(('T',) + vb.shape[1:])}"), False
    aligned, failure = _align(ha.time(name), va, hb.time(name), vb)
    if failure:
        return _failed(failure), False
    a, b, times, bound, notes, interpolated = aligned
    entry = _differences(a, b, rtol, atol + bound, times)
    if interpolated:
        entry["interp_error_bound"] = float(np.max(bound, initial=0.0))
    if notes:
        entry["note"] = "; ".join(notes + ([entry["note"]] if "note" in entry else []))
    return entry, interpolated


def _compare_model(ma, mb, rtol, atol):
    if ma.shape != mb.shape:
        return _failed(f"shape {shape_text(ma.shape)} vs {shape_text(mb.shape)}")
    return _differences(ma, mb, rtol, atol)


def _flatten(table, prefix=""):
    """(dotted key, value) pairs of a parsed TOML table, nested tables unrolled."""
    for key, value in table.items():
        if isinstance(value, dict):
            yield from _flatten(value, f"{prefix}{key}.")
        else:
            yield prefix + key, value


def _plain(value):
    """A parsed TOML value as JSON can hold it (dates and times become ISO text); absent -> None."""
    if value is _ABSENT:
        return None
    if isinstance(value, (datetime.date, datetime.time)):
        return value.isoformat()
    if isinstance(value, list):
        return [_plain(v) for v in value]
    return value


def _scene_keys(history, side):
    """(dotted key -> value, None) of a history's stored scene, or (None, why not)."""
    if history.scene_toml is None:
        return None, f"{side} stores no scene"
    try:
        return dict(_flatten(tomllib.loads(history.scene_toml))), None
    except tomllib.TOMLDecodeError as exc:
        return None, f"the scene stored in {side} is not valid TOML ({exc})"


def scene_diff(ha, hb):
    """The keys whose values differ between the scenes stored in two histories.

    Returns
    -------
    diff : list of {``key``, ``a``, ``b``}
        Top-level keys first, then by dotted key; a key absent from one side has
        None there.
        Numbers compare by value (``5`` equals ``5.0``).
    note : str or None
        Why the scenes were not compared (one is missing or not valid TOML).
    """
    a, why_a = _scene_keys(ha, "A")
    b, why_b = _scene_keys(hb, "B")
    if why_a or why_b:
        return [], "; ".join(why for why in (why_a, why_b) if why) + ": scenes not compared"
    return [{"key": key, "a": _plain(a.get(key, _ABSENT)), "b": _plain(b.get(key, _ABSENT))}
            for key in sorted(set(a) | set(b), key=_scene_order) if a.get(key, _ABSENT) != b.get(key, _ABSENT)], None


def _scene_order(key):
    """Top-level keys (``name``) first, then the dotted ones, each alphabetically."""
    return "." in key, key


def compare(a_path, b_path, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, only=None):
    """Compare history A against the reference history B.

    Parameters
    ----------
    a_path, b_path : str or os.PathLike
        History files (B is the reference of the relative test and of the times).
    rtol : float, >= 0
        Relative tolerance (default :data:`DEFAULT_RTOL`).
    atol : float, >= 0
        Absolute tolerance in each dataset's unit (default :data:`DEFAULT_ATOL`).
    only : list of str, optional
        Restrict to these dataset names (observables, or ``model/<name>``).

    Returns
    -------
    dict
        ``match`` (bool: every compared dataset ok; names only in one file do not
        count), ``datasets`` {name: {``max_abs``, ``max_rel``, ``rms``, ``ok``,
        ``time_of_max`` (s of B's time at ``max_abs``; None for model arrays or
        when there is no difference), ``n_compared``, ``n_differ``, and when
        relevant ``layer_of_max`` (0-based column), ``interp_error_bound``,
        ``note``}}, ``only_in_a``, ``only_in_b`` (sorted names), ``interpolated``
        (names compared after interpolation; with a top-level ``note`` if any),
        ``scene_diff`` and ``scene_note`` (see :func:`scene_diff`), and the inputs
        ``a``, ``b``, ``rtol``, ``atol``.

    Raises
    ------
    HistoryError
        Either file is unreadable, not a history, or damaged where it is read.
    InputError
        A negative or non-finite tolerance, or a name in ``only`` that is in
        neither file.
    """
    rtol = check_tolerance("rtol", rtol)
    atol = check_tolerance("atol", atol)
    with open_history(a_path) as ha, open_history(b_path) as hb:
        scenes, scene_note = scene_diff(ha, hb)
        names_a = set(ha.names) | {MODEL_PREFIX + k for k in ha.model}
        names_b = set(hb.names) | {MODEL_PREFIX + k for k in hb.model}
        wanted = names_a | names_b
        if only is not None:
            unknown = [name for name in only if name not in wanted]
            if unknown:
                raise InputError(
                    f"unknown dataset {unknown[0]!r} (available: {', '.join(sorted(wanted)) or 'none'})"
                )
            wanted = set(only)
        observables = sorted(n for n in wanted & names_a & names_b if not n.startswith(MODEL_PREFIX))
        models = sorted(n for n in wanted & names_a & names_b if n.startswith(MODEL_PREFIX))
        datasets, interpolated = {}, []
        for name in observables:
            datasets[name], was_interpolated = _compare_observable(ha, hb, name, rtol, atol)
            if was_interpolated:
                interpolated.append(name)
        for name in models:
            key = name[len(MODEL_PREFIX):]
            datasets[name] = _compare_model(ha.model[key], hb.model[key], rtol, atol)
    result = {
        "a": str(a_path),
        "b": str(b_path),
        "rtol": rtol,
        "atol": atol,
        "match": all(entry["ok"] for entry in datasets.values()),
        "datasets": datasets,
        "only_in_a": sorted((names_a - names_b) & wanted),
        "only_in_b": sorted((names_b - names_a) & wanted),
        "interpolated": interpolated,
        "scene_diff": scenes,
        "scene_note": scene_note,
    }
    if interpolated:
        result["note"] = INTERP_NOTE
    return result
