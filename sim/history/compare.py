"""Compare two HDF5 histories dataset by dataset (``sim compare``).

Every observable present in both files (matched by name), every ``/model``
array present in both (named ``model/<name>``) and every column of the ``/protocol``
table of a steps run present in both (named ``protocol/<column>``, one value per
amplitude step) is compared; B is the reference. With ``overlap``, protocol tables
of different lengths are compared on the steps both hold (a killed protocol against
the whole one).

Tolerance test (numpy ``isclose`` convention, B the reference)::

    |a - b| <= atol_eff + rtol * |b|        element-wise, equality is ok

with ``atol_eff = atol + interp_error_bound`` (the bound is 0 unless A had to be
interpolated, see below). ``max_rel`` is ``max |a - b| / |b|`` over the elements
with ``|b| > 0`` (None if there are none). NaN in either file counts as a
difference unless both hold NaN at the same place; likewise +-inf unless equal.

What must agree before values are compared. Two histories that cover different
time spans, hold different record counts (or other sample times), or store a
dataset in different units differ, whatever their numbers: a regression check must
not pass on a run that stopped early, and a J next to a J/m^2 is not a number to
subtract. Each such dataset is ``ok`` false with a ``reason`` (``"span"``,
``"records"``, ``"units"``, ``"shape"``; ``"values"`` for numbers out of tolerance)
and a ``note`` that names both sides. Spans and sample times agree when they are
equal to :data:`TIME_RTOL` of the largest time (the same run writes them to the bit).

Two options relax this, each named in the result (``overlap``, ``resample``) and in
the verdict:

* ``overlap``: compare on the common span ``[max(t0a, t0b), min(t1a, t1b)]`` only
  (e.g. a killed run against the full one); no common span is still a difference.
* ``resample``: compare histories sampled at other times. Where B's times are a
  subset of A's, those samples of A are picked, without interpolation; otherwise A
  is linearly interpolated onto B's times, per layer for 2-D values. Linear
  interpolation of a smooth ``f`` errs by at most ``(dt_a**2 / 8) max|f''|``;
  ``max|f''|`` is estimated from A's second divided differences and ``dt_a`` is A's
  largest sampling interval. Sampled second differences miss curvature peaks
  between samples, so the bound reported as ``interp_error_bound`` carries a safety
  factor :data:`INTERP_SAFETY` (2), and it is added to ``atol`` so that coarse and
  fine sampling of the same run compare equal; a real difference larger than the
  bound is still detected.

Shape mismatches along the layer axis, spans, record counts and units are reported
in the dataset entry (``ok`` false, ``reason``, ``note``), never raised. A damaged
file raises :class:`~sim.errors.HistoryError` wherever it is read, also while the
values are read one dataset at a time (the CLI: exit 2, never 1).

Scenes. Both files normally store their resolved scene (``/scene`` attr ``toml``;
YADE histories store theirs too). The differing dotted keys are listed in
``scene_diff``; they do not decide ``match`` (the data do). A missing or unparsable
scene is a ``scene_note``, not an error.

The result (:func:`compare`, what ``sim compare --json`` prints): ``match`` (bool:
every compared dataset ok; names only in one file do not count, and the CLI's verdict then says on
how many of B's datasets A matched), ``datasets`` {name:
{``max_abs``, ``max_rel``, ``rms``, ``ok``, ``reason`` (None when ok, else ``"values"``,
``"span"``, ``"records"``, ``"units"`` or ``"shape"``), ``time_of_max`` (s of B's time at
``max_abs``; None for model arrays or when there is no difference), ``n_compared``,
``n_differ``, and when relevant ``layer_of_max`` (0-based column), ``interp_error_bound``,
``note``, ``span_a``/``span_b`` ([first, last] s) and ``n_records_a``/``n_records_b``}},
``only_in_a``, ``only_in_b`` (sorted names), ``interpolated`` (names compared after
interpolation; with a top-level ``note`` if any), ``spans`` {``a``, ``b``} (each file's
[first, last] recorded time, s, or None), ``overlap`` and ``resample`` (the options),
``overlap_span`` ([lo, hi] s where ``overlap`` cut a dataset to the common span, else
None), ``scene_diff`` and ``scene_note`` (see :func:`scene_diff`), and the inputs ``a``,
``b``, ``rtol``, ``atol``.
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
#: relative tolerance of two times that are the same sample (times are step * dt, so a
#: run and its resumed or repeated twin write them to the bit)
TIME_RTOL = 1e-9
MODEL_PREFIX = "model/"
PROTOCOL_PREFIX = "protocol/"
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
        "reason": "values" if fail.any() else None,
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


def _failed(note, reason):
    """Dataset entry of a pair that could not be compared as numbers (``reason``: what differs)."""
    return {"max_abs": None, "max_rel": None, "rms": None, "ok": False, "time_of_max": None, "reason": reason,
            "note": note}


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


def _span(t):
    """(first, last) time of a record, s; None without records."""
    return (float(t[0]), float(t[-1])) if len(t) else None


def _span_text(span):
    return "no records" if span is None else f"[{span[0]:g}, {span[1]:g}] s"


def _same_times(ta, tb):
    """Whether two time arrays hold the same samples (to :data:`TIME_RTOL` of the largest time)."""
    if ta.shape != tb.shape:
        return False
    if not len(ta):
        return True
    tol = TIME_RTOL * max(abs(ta[0]), abs(ta[-1]), abs(tb[0]), abs(tb[-1]))
    return bool(np.all(np.abs(ta - tb) <= tol))


def _same_span(ta, tb):
    if not len(ta) or not len(tb):
        return len(ta) == len(tb)
    return _same_times(ta[[0, -1]], tb[[0, -1]])


def _sampling_text(t, span):
    """``1001 records every 0.001 s`` (the largest interval when they are uneven)."""
    if len(t) < 2:
        return f"{len(t)} record{'s' if len(t) != 1 else ''}"
    steps = np.diff(t)
    every = f"every {steps.max():g} s" if np.ptp(steps) <= TIME_RTOL * abs(span[1]) + 1e-15 else \
        f"at most {steps.max():g} s apart"
    return f"{len(t)} records {every}"


def _align(ta, va, tb, vb, overlap=False, resample=False):
    """Put A's values on B's times, or say why they cannot be compared.

    Returns
    -------
    aligned : tuple or None
        ``(a, b, times, bound, notes, interpolated)``: ``a`` and ``b`` of one shape (rows =
        records of B compared), ``times`` (rows,) s, ``bound`` the interpolation error
        bound, shape (n_layers,) or () (0 if exact), ``notes`` list of str,
        ``interpolated`` bool. None when they cannot be compared.
    failure : (note, reason) or None
    overlap_span : (lo, hi) or None
        The common span compared on, when ``overlap`` cut either side.
    """
    span_a, span_b = _span(ta), _span(tb)
    notes, cut = [], None
    if not _same_span(ta, tb):
        spans = f"A {_span_text(span_a)}, B {_span_text(span_b)}"
        if not overlap:
            return None, (f"spans differ: {spans} (--overlap compares on the common span only)", "span"), None
        if span_a is None or span_b is None:
            return None, (f"no overlap in time: {spans}", "span"), None
        lo, hi = max(span_a[0], span_b[0]), min(span_a[1], span_b[1])
        if not lo <= hi:
            return None, (f"no overlap in time: {spans}", "span"), None
        tol = TIME_RTOL * max(abs(x) for x in span_a + span_b)
        inside_a = (ta >= lo - tol) & (ta <= hi + tol)
        inside_b = (tb >= lo - tol) & (tb <= hi + tol)
        notes.append(f"compared on the overlap [{lo:g}, {hi:g}] s only ({spans}): "
                     f"{int(inside_b.sum())} of {len(tb)} records of B")
        cut = [lo, hi]
        ta, va, tb, vb = ta[inside_a], va[inside_a], tb[inside_b], vb[inside_b]
    if _same_times(ta, tb):
        return (va, vb, tb, np.zeros(va.shape[1:]), notes, False), None, cut
    if not resample:
        what = "record counts differ" if len(ta) != len(tb) else "sample times differ"
        span = _span(tb) or (0.0, 0.0)
        return None, (f"{what}: A {_sampling_text(ta, span)}, B {_sampling_text(tb, span)} "
                      "(--resample compares A at B's times)", "records"), cut
    if not len(ta) or not len(tb):
        return None, (f"nothing to compare: A has {len(ta)} records, B {len(tb)}", "records"), cut
    pick = np.clip(np.searchsorted(ta, tb), 0, len(ta) - 1)
    if _same_times(ta[pick], tb):
        return (va[pick], vb, tb, np.zeros(va.shape[1:]), notes, False), None, cut
    columns = va.reshape(len(ta), -1)
    a = np.column_stack([np.interp(tb, ta, col) for col in columns.T]).reshape((len(tb),) + va.shape[1:])
    bound, note = _interp_bound(ta, columns)
    if note:
        notes.append(note)
    return (a, vb, tb, bound.reshape(va.shape[1:]), notes, True), None, cut


def _units_differ(unit_a, unit_b):
    """The failure note of two different units; None when they agree."""
    if unit_a == unit_b:
        return None
    return f"units differ: A {unit_a or '(none)'}, B {unit_b or '(none)'}: not compared as numbers"


def _compare_observable(ha, hb, name, rtol, atol, overlap=False, resample=False):
    """(dataset entry, whether A was interpolated, the overlap span compared on or None) of one observable."""
    units = _units_differ(ha.unit(name), hb.unit(name))
    if units:
        return _failed(units, "units"), False, None
    va, vb = ha.value(name), hb.value(name)
    if va.shape[1:] != vb.shape[1:]:
        return _failed(f"shape {shape_text(('T',) + va.shape[1:])} vs {shape_text(('T',) + vb.shape[1:])}",
                       "shape"), False, None
    aligned, failure, cut = _align(ha.time(name), va, hb.time(name), vb, overlap, resample)
    if failure:
        entry = _failed(*failure)
        entry["span_a"], entry["span_b"] = (None if span is None else list(span)
                                            for span in (_span(ha.time(name)), _span(hb.time(name))))
        entry["n_records_a"], entry["n_records_b"] = len(va), len(vb)
        return entry, False, cut
    a, b, times, bound, notes, interpolated = aligned
    entry = _differences(a, b, rtol, atol + bound, times)
    if interpolated:
        entry["interp_error_bound"] = float(np.max(bound, initial=0.0))
    if notes:
        entry["note"] = "; ".join(notes + ([entry["note"]] if "note" in entry else []))
    return entry, interpolated, cut


def _compare_model(ha, hb, key, rtol, atol):
    units = _units_differ(ha.model_unit(key), hb.model_unit(key))
    if units:
        return _failed(units, "units")
    ma, mb = ha.model[key], hb.model[key]
    if ma.shape != mb.shape:
        return _failed(f"shape {shape_text(ma.shape)} vs {shape_text(mb.shape)}", "shape")
    return _differences(ma, mb, rtol, atol)


def _compare_protocol(ha, hb, column, rtol, atol, overlap):
    ta, tb = ha.protocol, hb.protocol
    units = _units_differ(ta.units.get(column, ""), tb.units.get(column, ""))
    if units:
        return _failed(units, "units")
    a, b = ta.columns[column], tb.columns[column]
    if a.shape != b.shape and not overlap:
        return _failed(f"{len(a)} steps vs {len(b)} steps", "shape")
    n = min(len(a), len(b))
    if n == 0:
        return _failed(f"{len(a)} steps vs {len(b)} steps: no common step", "shape")
    entry = _differences(a[:n], b[:n], rtol, atol)
    if len(a) != len(b):
        entry["note"] = "; ".join([f"the first {n} steps (A {len(a)}, B {len(b)}; overlap)"]
                                  + ([entry["note"]] if "note" in entry else []))
    return entry


def _protocol_names(history):
    table = history.protocol
    return set() if table is None else {PROTOCOL_PREFIX + k for k in table.columns}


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


def _names(ha, hb, only):
    """(names in A, names in B, names asked for): observables, ``model/<name>`` arrays and
    ``protocol/<column>`` columns."""
    names_a = set(ha.names) | {MODEL_PREFIX + k for k in ha.model} | _protocol_names(ha)
    names_b = set(hb.names) | {MODEL_PREFIX + k for k in hb.model} | _protocol_names(hb)
    wanted = names_a | names_b
    if only is not None:
        unknown = [name for name in only if name not in wanted]
        if unknown:
            raise InputError(
                f"unknown dataset {unknown[0]!r} (available: {', '.join(sorted(wanted)) or 'none'})"
            )
        wanted = set(only)
    return names_a, names_b, wanted


def _compare_datasets(ha, hb, names, rtol, atol, overlap, resample):
    """(entry per name, names interpolated, spans cut by ``overlap``): observables, then model arrays,
    then protocol columns."""
    observables = sorted(n for n in names if not n.startswith((MODEL_PREFIX, PROTOCOL_PREFIX)))
    models = sorted(n for n in names if n.startswith(MODEL_PREFIX))
    columns = sorted(n for n in names if n.startswith(PROTOCOL_PREFIX))
    datasets, interpolated, cuts = {}, [], []
    for name in observables:
        datasets[name], was_interpolated, cut = _compare_observable(ha, hb, name, rtol, atol, overlap, resample)
        if was_interpolated:
            interpolated.append(name)
        if cut:
            cuts.append(cut)
    for name in models:
        datasets[name] = _compare_model(ha, hb, name[len(MODEL_PREFIX):], rtol, atol)
    for name in columns:
        datasets[name] = _compare_protocol(ha, hb, name[len(PROTOCOL_PREFIX):], rtol, atol, overlap)
    return datasets, interpolated, cuts


def compare(a_path, b_path, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, only=None, overlap=False, resample=False):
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
        Restrict to these dataset names (observables, ``model/<name>`` or ``protocol/<column>``).
    overlap : bool
        Compare observables of different spans on their common span only (else
        different spans differ).
    resample : bool
        Compare observables sampled at other times (other record counts) by picking
        or interpolating A at B's times (else they differ).

    Returns
    -------
    dict
        The verdict, ``match`` and ``datasets`` first (module doc, "The result").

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
        names_a, names_b, wanted = _names(ha, hb, only)
        datasets, interpolated, cuts = _compare_datasets(ha, hb, wanted & names_a & names_b, rtol, atol, overlap,
                                                         resample)
        spans = {"a": ha.time_span, "b": hb.time_span}
    result = {
        "a": str(a_path), "b": str(b_path), "rtol": rtol, "atol": atol,
        "match": all(entry["ok"] for entry in datasets.values()),
        "datasets": datasets,
        "only_in_a": sorted((names_a - names_b) & wanted),
        "only_in_b": sorted((names_b - names_a) & wanted),
        "interpolated": interpolated,
        "spans": {side: None if span[0] is None else list(span) for side, span in spans.items()},
        "overlap": bool(overlap), "resample": bool(resample),
        "overlap_span": [min(lo for lo, _ in cuts), max(hi for _, hi in cuts)] if cuts else None,
        "scene_diff": scenes, "scene_note": scene_note,
    }
    if interpolated:
        result["note"] = INTERP_NOTE
    return result
