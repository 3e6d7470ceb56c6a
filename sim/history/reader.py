"""Read HDF5 histories written by ``sim run`` (and by the YADE scripts).

The layout follows H5MD: every observable is a ``step``/``time``/``value`` triplet
under ``/observables/<name>``; per-layer constants live in ``/model``; the root
carries ``format="sim-history"`` and ``format_version``. See the README, "History files".

Files are written without SWMR and flushed periodically, so the file of a killed
run opens normally with ``status="running"`` and ``complete=False``. A kill between
two appends may also leave one of ``step``/``time``/``value`` a record longer than
the others; the reader then uses the records all three hold (their common prefix).

A damaged file (cut, or overwritten by a second writer while the first was writing)
can make any h5py access fail: opening, iterating a group, reading an attribute, a
shape or a chunk. Every access of :class:`History` goes through one guard that turns
those errors into a one-line :class:`~sim.errors.HistoryError` ("damaged or truncated
history: <what>: <HDF5's first line>"), also for data read lazily after opening.
Uncompressed records that were zeroed or overwritten read without an HDF5 error, so
``step`` and ``time`` are checked when read: finite and strictly increasing.

Examples
--------
>>> with open_history("run.h5") as h:                       # doctest: +SKIP
...     t, s = h.time("settlement"), h.value("settlement")  # s, m
"""

import functools
import os
from collections import namedtuple

import h5py
import numpy as np

from sim.errors import HistoryError, HistoryNotFoundError, SimError, UnknownNameError
from sim.history.format import FORMAT, FORMAT_VERSION, TRIPLET  # noqa: F401 - also this module's names

#: start of the message of every error caused by a damaged file
DAMAGED = "damaged or truncated history"
#: what h5py raises on a damaged file (HDF5's error classes map onto these): a bad
#: signature, an address past the end of file, an undecodable chunk, a garbled type
H5_ERRORS = (OSError, KeyError, RuntimeError, ValueError, TypeError)
#: the columns of ``/protocol`` in the writer's order (others follow, sorted)
PROTOCOL_COLUMNS = ("amplitude", "floor_amplitude", "top_amplitude", "settlement", "t_end")
#: the measured-amplitude columns of ``/protocol``; its attr ``amplitude_note`` says why they hold NaN
MEASURED_AMPLITUDES = ("floor_amplitude", "top_amplitude")

#: a small table of 1-D columns (``/protocol``): name -> ndarray, name -> unit, group attrs
Table = namedtuple("Table", "columns units attrs")


#: name of the dataset in a checkpoint slot that holds the sha256 of the slot's state and record tails
DIGEST = "sha256"


def checkpoint_digest(arrays, tails):
    """sha256 (32 bytes, as uint8) of a checkpoint slot's state arrays and record tails, by name.

    A resume checks it, so that a slot damaged on disk is refused instead of being stepped on
    from nonsense. It is stored as a small fixed-size dataset of the slot, not as an attribute:
    a string attribute lives in the file's global heap, and some byte damage there made the HDF5
    library loop forever when reading the slot's attributes.
    """
    import hashlib

    h = hashlib.sha256()
    for group in (arrays, tails):
        for name in sorted(group):
            a = np.ascontiguousarray(group[name])
            h.update(name.encode() + b"\0" + str(a.dtype).encode() + str(a.shape).encode() + b"\0")
            h.update(a.tobytes())
    return np.frombuffer(h.digest(), dtype=np.uint8)


def slot_checksum(slot, n_records):
    """"ok" or "damaged": a checkpoint slot against its stored sha256 (:data:`DIGEST`); None when it stores
    none (checkpoints written before the checksum existed) or its record count is not a whole number.
    ``sim info`` reports it and ``sim run --resume`` (sim.history.writer) refuses a damaged slot."""
    if DIGEST not in slot or "tail" not in slot or isinstance(n_records, bool) or not isinstance(n_records, int):
        return None
    group = slot["tail"]
    tails = {}
    for name in group:
        rows = group[name].shape[0]
        tails[name] = group[name][:n_records % rows] if rows else group[name][0:0]
    arrays = {k: slot[k][...] for k in slot if k not in ("tail", DIGEST)}
    return "ok" if np.array_equal(checkpoint_digest(arrays, tails), slot[DIGEST][...]) else "damaged"


def _detail(exc):
    """First line of an h5py error (a KeyError's text without the quotes)."""
    text = str(exc.args[0] if isinstance(exc, KeyError) and exc.args else exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _damaged(path, detail, what=None):
    return HistoryError(f"{DAMAGED}: {what + ': ' if what else ''}{detail}", path=path)


def _guarded(what=None):
    """Decorate a :class:`History` method: h5py errors inside it become one HistoryError line.

    ``what`` names what was read, formatted with the method's positional arguments
    (``"observables/{0}/{1}"``).
    """
    def decorate(method):
        @functools.wraps(method)
        def guarded(self, *args):
            try:
                return method(self, *args)
            except SimError:
                raise  # said already (its classes also derive from ValueError, KeyError)
            except H5_ERRORS as exc:
                raise _damaged(self.path, _detail(exc), what and what.format(*args)) from None
        return guarded
    return decorate


def _plain(value):
    """An HDF5 attribute value as a plain Python object (str, int, float, bool, list; else its text)."""
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace")
    if isinstance(value, np.ndarray):
        return [_plain(v) for v in value.tolist()]
    if isinstance(value, np.generic):
        return _plain(value.item())
    if value is None or isinstance(value, (str, int, float, bool, list)):
        return value
    return str(value)  # an odd type (e.g. a damaged attribute): text keeps JSON output valid


def _plain_attrs(node):
    """All attributes of an HDF5 node as a dict of plain Python objects."""
    return {key: _plain(node.attrs[key]) for key in sorted(node.attrs)}


def protocol_notes(table):
    """{column: why it holds NaN} of a ``/protocol`` :class:`Table`, for each column with NaN in it.

    The measured amplitudes take the writer's ``amplitude_note``; another column (or a
    file without the note) says how many steps hold no value.
    """
    notes = {}
    for name, column in table.columns.items():
        missing = int(np.isnan(column).sum()) if column.dtype.kind == "f" else 0
        if not missing:
            continue
        note = table.attrs.get("amplitude_note") if name in MEASURED_AMPLITUDES else None
        notes[name] = note if isinstance(note, str) else \
            f"no value stored for {missing} of {len(column)} steps (NaN; the file says not why)"
    return notes


def status_note(history):
    """A note for a history that is not a finished run (interrupted, failed, still running or killed),
    or None: what reads it (export, plot) says so, since its records end early."""
    if history.status == "complete" and history.complete:
        return None
    end = history.time_span[1]
    where = "" if end is None else f"; its records end at t = {end:g} s"
    return (f"{history.path}: not a finished run (status {history.status or 'unknown'}{where}): "
            "`sim info` says why")


def grouped_notes(notes):
    """``[(columns text, reason)]`` of :func:`protocol_notes`: one pair per reason, the columns it names.

    A reason that starts with its own column names (the writer's ``amplitude_note``)
    loses them: ``("floor_amplitude, top_amplitude", "not measured for every step: ...")``.
    """
    pairs = []
    for note in dict.fromkeys(notes.values()):
        names = ", ".join(name for name, text in notes.items() if text == note)
        pairs.append((names, note.removeprefix(names + " ")))
    return pairs


def shape_text(shape):
    """A shape as compact text: ``(T,)``, ``(T,60)``, ``(1001,60)``, ``(60,)``."""
    return "(" + ",".join(str(n) for n in shape) + ("," if len(shape) == 1 else "") + ")"


class History:
    """A history file opened for reading. Use :func:`open_history` to create one.

    The file stays open until :meth:`close` (or the end of the ``with`` block);
    arrays are read on demand, so opening a large history is cheap.

    Attributes
    ----------
    path : str
        The file name, as given.
    names : list of str
        Observable names under ``/observables``, sorted.
    attrs : dict
        Root attributes as plain Python values (``format``, ``format_version``,
        ``creator``, ``created``, ``status``, ``complete``, ...).
    status : str or None
        ``"running"`` (still running, or killed), ``"complete"``, ``"interrupted"``
        or ``"failed"``; None if the writer did not set it.
    complete : bool
        True only when the run finished and the writer closed the file.
    scene_toml : str or None
        The resolved scene text (``/scene`` attr ``toml``); None if absent.
    scene_source : str or None
        The scene file or named scene the run started from; None if absent.
    run_stats : dict
        Attributes of ``/run`` (``steps``, ``dt``, ``wall_time``,
        ``layer_steps_per_s``, ...); empty if the group is absent.
    groups : list of str
        Names of the top-level groups, sorted (e.g. ``checkpoint``, ``model``,
        ``observables``, ``protocol``, ``run``, ``scene``, ``yade``).

    Every method raises :class:`~sim.errors.HistoryError` (one line) when the file
    turns out to be damaged where it reads.
    """

    @_guarded("file structure")
    def __init__(self, path, handle):
        self.path = str(path)
        self._h5 = handle
        self._model = None
        self.attrs = _plain_attrs(handle)
        self._check_format()
        obs = handle.get("observables")
        self._obs = obs if isinstance(obs, h5py.Group) else None
        self.names = sorted(self._obs) if self._obs is not None else []
        self._lengths = {name: self._check_triplet(name) for name in self.names}
        self.status = self.attrs.get("status")
        self.complete = bool(self.attrs.get("complete", False))
        scene = handle.get("scene")
        scene_attrs = _plain_attrs(scene) if scene is not None else {}
        self.scene_toml = scene_attrs.get("toml")
        self.scene_source = scene_attrs.get("source")
        if not isinstance(self.scene_toml, (str, type(None))):
            raise _damaged(self.path, f"scene attr toml is {type(self.scene_toml).__name__}, not text")
        run = handle.get("run")
        self.run_stats = _plain_attrs(run) if run is not None else {}
        self.groups = sorted(k for k in handle if isinstance(handle.get(k), h5py.Group))

    # -- checks made once, at open ------------------------------------------------

    def _error(self, message):
        return HistoryError(message, path=self.path)

    def _check_format(self):
        fmt = self.attrs.get("format")
        if fmt is None:
            raise self._error(f"not a sim history (no 'format' attribute; expected {FORMAT!r})")
        if fmt != FORMAT:
            raise self._error(f"not a sim history (format {fmt!r}, expected {FORMAT!r})")
        version = self.attrs.get("format_version")
        if isinstance(version, bool) or not isinstance(version, int):
            raise self._error(f"format_version must be an integer, got {version!r}")
        if version > FORMAT_VERSION:
            raise self._error(
                f"format_version {version} is newer than this sim reads ({FORMAT_VERSION}); upgrade sim"
            )

    def _check_triplet(self, name):
        """Check one observable group; return its record count (common prefix)."""
        group = self._obs[name]
        if not isinstance(group, h5py.Group):
            raise self._error(f"observables/{name} is not a group of {'/'.join(TRIPLET)}")
        missing = [key for key in TRIPLET if not isinstance(group.get(key), h5py.Dataset)]
        if missing:
            raise self._error(f"observable {name!r} lacks {', '.join(missing)} (needs {'/'.join(TRIPLET)})")
        value = group["value"]
        if value.ndim not in (1, 2):
            raise self._error(f"observable {name!r}: value must be (T,) or (T, n_layers), got shape {value.shape}")
        return min(group[key].shape[0] if group[key].ndim else 0 for key in TRIPLET)

    # -- observables --------------------------------------------------------------

    def _member(self, name, key):
        if name not in self._lengths:
            raise UnknownNameError(f"no observable {name!r} (available: {', '.join(self.names) or 'none'})",
                                   path=self.path)
        return self._obs[name][key]

    @_guarded("observables/{0}/{1}")
    def _read(self, name, key):
        array = np.asarray(self._member(name, key)[: self._lengths[name]])
        if key in ("step", "time"):
            self._check_increasing(f"observables/{name}/{key}", array, " s" if key == "time" else "")
        return array

    def _check_increasing(self, label, array, unit):
        """Raise the damage error if ``array`` is not finite and strictly increasing."""
        with np.errstate(invalid="ignore"):
            bad = ~np.isfinite(array)
            bad[1:] |= ~(np.diff(array) > 0)
        if bad.any():
            k = int(np.argmax(bad))
            seen = f"{array[k - 1]:g}{unit}, then {array[k]:g}{unit}" if k else f"{array[k]:g}{unit}"
            raise _damaged(self.path, f"{label} is not increasing at record {k} ({seen})")

    def time(self, name):
        """Simulated time of each record.

        Returns
        -------
        time : ndarray, shape (T,)  s, float64
        """
        return self._read(name, "time").astype(np.float64, copy=False)

    def step(self, name):
        """Integrator step number of each record.

        Returns
        -------
        step : ndarray, shape (T,)  int64
        """
        return self._read(name, "step").astype(np.int64, copy=False)

    def value(self, name):
        """Recorded values of an observable.

        Returns
        -------
        value : ndarray, shape (T,) or (T, n_layers)  in :meth:`unit`
        """
        return self._read(name, "value")

    @_guarded("observables/{0}/value")
    def unit(self, name):
        """The ``unit`` attribute of ``observables/<name>/value`` ('' if absent)."""
        return _plain(self._member(name, "value").attrs.get("unit", ""))

    @_guarded("observables/{0}/value")
    def shape(self, name):
        """Shape of :meth:`value` without reading it: ``(T,)`` or ``(T, n_layers)``."""
        trailing = tuple(self._member(name, "value").shape[1:])
        return (self._lengths[name],) + trailing

    @property
    def n_records(self):
        """Largest record count of any observable (0 if none); int."""
        return max(self._lengths.values(), default=0)

    @property
    def time_span(self):
        """(earliest, latest) recorded time over all observables, s; (None, None) if nothing is recorded."""
        ends = [(self._read(name, "time")[[0, -1]]) for name in self.names if self._lengths[name]]
        if not ends:
            return None, None
        return float(min(e[0] for e in ends)), float(max(e[1] for e in ends))

    @property
    def t_start(self):
        """Earliest recorded time over all observables, s; None if nothing is recorded."""
        return self.time_span[0]

    @property
    def t_end(self):
        """Latest recorded time over all observables, s; None if nothing is recorded."""
        return self.time_span[1]

    # -- model constants ----------------------------------------------------------

    @property
    @_guarded("model")
    def model(self):
        """Per-layer constants under ``/model``: dict name -> ndarray, shape (n_layers,).

        Empty if the file has no ``/model`` group (YADE histories).
        """
        if self._model is None:
            group = self._h5.get("model")
            model = {}
            if isinstance(group, h5py.Group):
                for key in sorted(group):
                    if isinstance(group[key], h5py.Dataset):
                        model[key] = np.asarray(group[key][()])
            self._model = model
        return self._model

    @_guarded("model/{0}")
    def model_unit(self, name):
        """The ``unit`` attribute of ``/model/<name>`` ('' if absent)."""
        if name not in self.model:
            raise UnknownNameError(f"no model array {name!r} (available: {', '.join(self.model) or 'none'})",
                                   path=self.path)
        return _plain(self._h5["model"][name].attrs.get("unit", ""))

    # -- checkpoint and tables ----------------------------------------------------

    @property
    @_guarded("checkpoint")
    def checkpoint(self):
        """The last complete checkpoint slot (what ``sim run --resume`` restarts from), or None.

        Returns
        -------
        dict or None
            ``n_records``, ``step``, ``time`` (s, ``step * dt``; None without ``dt``)
            and ``wall_time`` (s) of the slot named by ``/checkpoint`` attr ``current``, and
            ``checksum``: "ok", "damaged" (its bytes changed since it was written: ``sim run
            --resume`` refuses it) or None (a slot written without one);
            None if there is no such slot.
        """
        group = self._h5.get("checkpoint")
        if not isinstance(group, h5py.Group) or "current" not in group.attrs:
            return None
        slot = group.get(f"slot{int(group.attrs['current'])}")
        if not isinstance(slot, h5py.Group):
            return None
        attrs = _plain_attrs(slot)
        step, dt = attrs.get("step"), attrs.get("dt")
        numbers = all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in (step, dt))
        return {"n_records": attrs.get("n_records"), "step": step, "time": step * dt if numbers else None,
                "wall_time": attrs.get("wall_time"), "checksum": slot_checksum(slot, attrs.get("n_records"))}

    @property
    @_guarded("protocol")
    def protocol(self):
        """The ``/protocol`` table of a steps run (one row per amplitude step), or None.

        Returns
        -------
        Table or None
            ``columns`` {name: ndarray, shape (n_steps,)} (the numeric 1-D datasets, SI,
            in :data:`PROTOCOL_COLUMNS` order, then any others sorted), ``units``
            {name: unit}, ``attrs`` (e.g.
            ``applied_at``, ``frequency``, ``settlement_limit``, ``max_settlement_amplitude``).
        """
        group = self._h5.get("protocol")
        if not isinstance(group, h5py.Group):
            return None
        names = [k for k in group if isinstance(group.get(k), h5py.Dataset) and group[k].ndim == 1
                 and np.issubdtype(group[k].dtype, np.number)]
        names.sort(key=lambda k: (PROTOCOL_COLUMNS.index(k) if k in PROTOCOL_COLUMNS else len(PROTOCOL_COLUMNS), k))
        columns = {k: np.asarray(group[k][()]) for k in names}
        units = {k: _plain(group[k].attrs.get("unit", "")) for k in names}
        return Table(columns, units, _plain_attrs(group))

    # -- lifetime -----------------------------------------------------------------

    def close(self):
        """Close the file; arrays already returned stay valid."""
        try:
            self._h5.close()
        except H5_ERRORS:
            pass  # read-only: nothing is lost, and the damage was reported where it was read

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()

    def __repr__(self):
        return f"<History {self.path!r} status={self.status!r} {len(self.names)} observables>"


def open_history(path):
    """Open a history file for reading.

    Parameters
    ----------
    path : str or os.PathLike
        An HDF5 file in the sim-history layout (``format_version`` <= 1).

    Returns
    -------
    History
        Also a context manager: ``with open_history(p) as h: ...``.

    Raises
    ------
    HistoryError
        One line naming the file: missing, not HDF5, damaged or truncated, not a
        sim history, a newer ``format_version``, or an observable group lacking
        ``step``/``time``/``value``. The :class:`History` methods raise it too
        when they find damage while reading.
    """
    path = os.fspath(path)
    if not os.path.exists(path):
        raise HistoryNotFoundError("no such file", path=path)
    if os.path.isdir(path):
        raise HistoryError("is a directory, not a history file", path=path)
    try:
        is_hdf5 = h5py.is_hdf5(path)
    except OSError as exc:
        raise HistoryError(f"cannot read: {exc.strerror or exc}", path=path) from None
    if not is_hdf5:
        raise HistoryError("not an HDF5 file", path=path)
    try:
        # no file lock: a running `sim run` holds it, and reading its flushed records is useful
        handle = h5py.File(path, "r", locking=False)
    except H5_ERRORS as exc:
        raise _damaged(path, _detail(exc)) from None
    try:
        return History(path, handle)
    except BaseException:
        try:
            handle.close()
        except H5_ERRORS:
            pass  # the error being raised says what is wrong
        raise


def file_locking_disabled():
    """True if HDF5 file locking is switched off in this process (``HDF5_USE_FILE_LOCKING``)."""
    return os.environ.get("HDF5_USE_FILE_LOCKING", "").strip().upper() in ("FALSE", "0")


def writer_holds_lock(path):
    """Whether a process holds ``path`` open for writing (HDF5's file lock), if that can be known.

    A writer (``sim run``) holds an exclusive lock while the file is open; the kernel
    drops it when the process dies, also on SIGKILL. The probe opens the file read-only
    with locking and closes it at once.

    Returns
    -------
    bool or None
        True if the lock is held, False if not, None if it cannot tell: locking is
        switched off here (``HDF5_USE_FILE_LOCKING=FALSE``), this process has the
        file open already, or the file does not open at all. A writer that ran with
        locking off holds no lock and reads as False.
    """
    if file_locking_disabled():
        return None
    try:
        h5py.File(os.fspath(path), "r", locking=True).close()
    except BlockingIOError:
        return True
    except H5_ERRORS:
        return None
    return False
