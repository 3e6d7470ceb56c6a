"""Incremental HDF5 history writer (layout after H5MD: step/time/value triplets).

The file is created at the start with ``status = "running"``, ``complete = False``;
records are appended to resizable, chunked, gzip-compressed datasets and the file
is flushed after each append, together with a checkpoint of the full state, so
that a killed run leaves a file that opens and holds every record up to the last
flush (and can be resumed). ``status``/``complete`` are finalised only at the end.
All observables share one ``step``/``time`` pair (hard links).

Never destroying a file. The history is built under a temporary name in the target's
directory and only then published under its own name: without ``force`` by an atomic
no-clobber claim of the name (``O_CREAT | O_EXCL``), so an existing file is never
touched, with ``force`` by ``os.replace`` after checking that no other process holds
the target (HDF5's file lock, which every writer takes). A second ``sim run`` on a
running history therefore fails before it writes a byte. :func:`check_output` states
the policy (scene file, running or resumable history, existing file) before any work
starts; the publish step closes the race between that check and the creation.

Crash safety of compressed chunks: a chunk that is only partly filled at a flush is
rewritten whole at the next one, and a kill during that rewrite can leave it
unreadable. Every checkpoint therefore also stores, uncompressed, the records of
that partial chunk ("tail"), and checkpoints alternate between two slots (the
``current`` attribute names the last complete one), so a kill while writing a
checkpoint leaves the previous one intact. On resume the datasets are cut back to
their last whole chunk (dropping any torn one) and the tail is written again from
the checkpoint, then the run continues bit-identically.
"""

import datetime as _dt
import os
import uuid

import h5py
import numpy as np

from sim import __version__
from sim.errors import HistoryError, OutputExistsError, option
from sim.history.format import FORMAT, FORMAT_VERSION
from sim.history.reader import DIGEST, checkpoint_digest, open_history, slot_checksum, writer_holds_lock



def held_by_another(path):
    """True when another process holds ``path`` open for writing (HDF5's file lock).

    Unknown (locking switched off, or not an HDF5 file) counts as not held.
    """
    return writer_holds_lock(path) is True


def _resumable(path):
    """The status of a history that holds a checkpoint and is not complete, else None."""
    try:
        with open_history(path) as h:
            if h.checkpoint is not None and h.status != "complete":
                return str(h.status)
    except HistoryError:
        pass
    return None


def check_output(path, force=False, protect=()):
    """Refuse an output path that would destroy something; return it as a str.

    Parameters
    ----------
    path : str  the history to write
    force : bool  allow replacing an existing file that is none of the below
    protect : sequence of str  files that must never be written (the scene being read)

    Raises
    ------
    HistoryError  (exit 2) for an empty name, a directory, a missing directory, a
        protected file, a file another run holds, an interrupted history that
        ``--resume`` can continue, or (without ``force``) any existing file.
    """
    path = os.fspath(path)
    if not path.strip():
        raise HistoryError(f"the output file name is empty (give {option('output FILE.h5')})")
    parent = os.path.dirname(os.path.abspath(path))
    if os.path.isdir(path):
        raise HistoryError("is a directory; give a file name for the history", path=path)
    if not os.path.isdir(parent):
        raise HistoryError(f"directory {parent} does not exist", path=path)
    check_writable(parent, path)
    if not os.path.lexists(path):
        return path
    for other in protect:
        if other and os.path.exists(other) and os.path.samefile(path, other):
            raise HistoryError(f"is the scene being read; write the history to another file "
                               f"({option('output OUT.h5')})", path=path)
    if held_by_another(path):
        raise HistoryError(f"another run is writing this file; choose {option('another output')}", path=path)
    status = _resumable(path)
    if status is not None:
        raise HistoryError(f"holds an unfinished run (status {status}) that can be continued with "
                           f"`sim run --resume {path}`; delete the file to start over", path=path)
    if not force:
        raise OutputExistsError(f"exists; use {option('force')} to overwrite it, or choose "
                                f"{option('another output')}", path=path)
    return path


def unwritable(folder, exc, path):
    """The one-line HistoryError of a folder in which a file cannot be created (``exc``: the OSError)."""
    detail = getattr(exc, "strerror", None) or (str(exc).splitlines()[0] if str(exc) else type(exc).__name__)
    return HistoryError(f"the folder {folder} cannot be written (creating a file there fails: {detail}); "
                        "write the history to a folder you can write", path=path)


def check_writable(folder, path):
    """Raise :func:`unwritable` unless a file can be created in ``folder`` (a probe, removed at once).

    Permission bits do not tell (root, read-only mounts, /proc): only creating a file does.
    """
    probe = os.path.join(folder, f".{os.path.basename(path)}.{uuid.uuid4().hex[:12]}.probe")
    try:
        fd = os.open(probe, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o600)
    except OSError as exc:
        raise unwritable(folder, exc, path) from None
    os.close(fd)
    os.unlink(probe)


def free_name(path):
    """``path`` if it does not exist, else the first free ``stem-1.h5``, ``stem-2.h5``, ..."""
    if not os.path.lexists(path):
        return path
    stem, ext = os.path.splitext(path)
    k = 1
    while os.path.lexists(f"{stem}-{k}{ext}"):
        k += 1
    return f"{stem}-{k}{ext}"


def _now():
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


class HistoryWriter:
    """Write one run's history.

    Parameters
    ----------
    path : str or None  output file; None keeps the history in memory (``self.f``
        stays readable until :meth:`close`)
    scalars : dict name -> unit  scalar observables, in record-column order
    layers : dict name -> unit  per-layer observables (T, n)
    n_layers : int
    force : bool  replace an existing file (never one another process holds)
    """

    def __init__(self, path, scalars, layers, n_layers, force=False):
        self.path = None if path is None else str(path)
        self.force = force
        self.keep_open = path is None
        self.scalars = dict(scalars)
        self.layers = dict(layers)
        self.n = n_layers
        self.f = None
        self.n_records = 0
        #: records per chunk, the same for every dataset (so one tail length serves all);
        #: a per-layer chunk holds at most ~64k values (512 kB) whatever the layer count
        self.rows = max(1, min(4096, 65536 // max(self.n, 1)))
        self.layer_chunk = min(self.n, 65536)

    # -- creation ---------------------------------------------------------------
    def create(self, scene_toml, scene_source, model_arrays, attrs=None):
        if self.path is None:
            self.f = h5py.File(f"memory-{uuid.uuid4().hex}.h5", "w", driver="core", backing_store=False)
            tmp = None
        else:
            tmp = os.path.join(os.path.dirname(os.path.abspath(self.path)),
                               f".{os.path.basename(self.path)}.{uuid.uuid4().hex[:12]}.partial")
            try:
                self.f = h5py.File(tmp, "w")
            except OSError as exc:
                raise unwritable(os.path.dirname(tmp), exc, self.path) from None
        try:
            self._write_header(scene_toml, scene_source, model_arrays, attrs)
            if tmp is not None:
                self._publish(tmp)
        except BaseException:
            self.f.close()
            self.f = None
            if tmp is not None and os.path.exists(tmp):
                os.unlink(tmp)
            raise

    def _publish(self, tmp):
        """Give the finished header its name (see the module docstring); the file stays open."""
        if self.force:
            check_output(self.path, force=True)
            os.replace(tmp, self.path)
            return
        try:
            fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            raise OutputExistsError(f"exists (created by another process meanwhile); choose "
                                    f"{option('another output')}", path=self.path) from None
        except OSError as exc:
            raise HistoryError(f"cannot create history: {exc.strerror or exc}", path=self.path) from None
        os.close(fd)
        os.replace(tmp, self.path)

    def _write_header(self, scene_toml, scene_source, model_arrays, attrs):
        f = self.f
        f.attrs.update({"format": FORMAT, "format_version": FORMAT_VERSION, "creator": f"sim {__version__}",
                        "created": _now(), "status": "running", "complete": False})
        sc = f.create_group("scene")
        sc.attrs["toml"] = scene_toml
        sc.attrs["source"] = scene_source
        model = f.create_group("model")
        for name, (arr, unit) in model_arrays.items():
            d = model.create_dataset(name, data=np.asarray(arr, float))
            d.attrs["unit"] = unit
        obs = f.create_group("observables")
        rows = self.rows
        first = True
        for name, unit in list(self.scalars.items()) + list(self.layers.items()):
            g = obs.create_group(name)
            if first:
                g.create_dataset("step", shape=(0,), maxshape=(None,), dtype="i8", chunks=(rows,))
                t = g.create_dataset("time", shape=(0,), maxshape=(None,), dtype="f8", chunks=(rows,))
                t.attrs["unit"] = "s"
                first = False
                self._shared = g
            else:
                g["step"] = self._shared["step"]
                g["time"] = self._shared["time"]
            if name in self.scalars:
                v = g.create_dataset("value", shape=(0,), maxshape=(None,), dtype="f8", chunks=(rows,),
                                     compression="gzip", compression_opts=4, shuffle=True)
            else:
                v = g.create_dataset("value", shape=(0, self.n), maxshape=(None, self.n), dtype="f8",
                                     chunks=(rows, self.layer_chunk), compression="gzip", compression_opts=4, shuffle=True)
            v.attrs["unit"] = unit
        for k, val in (attrs or {}).items():
            f.attrs[k] = val
        self.flush()

    # -- reopening for --resume -------------------------------------------------
    def reopen(self):
        """Open an existing history for appending and restore it to its checkpoint.

        Returns (arrays, attrs) of the last complete checkpoint.
        """
        if held_by_another(self.path):
            raise HistoryError("another run is writing this file; it cannot be resumed now", path=self.path)
        try:
            self.f = h5py.File(self.path, "r+")
        except OSError as exc:
            detail = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise HistoryError(f"cannot reopen history for resume (damaged or unwritable): {detail}",
                               path=self.path) from None
        try:
            return self._restore()
        except HistoryError:
            self.close()
            raise
        except (OSError, KeyError, ValueError, RuntimeError) as exc:
            self.close()
            detail = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise HistoryError(f"damaged history, cannot resume: {detail}", path=self.path) from None

    def _restore(self):
        cp = self.f.get("checkpoint")
        if cp is None or "current" not in cp.attrs:
            raise HistoryError("no checkpoint in this history: it cannot be resumed", path=self.path)
        slot = cp[f"slot{int(cp.attrs['current'])}"]
        n = int(slot.attrs["n_records"])
        tail = n % self.rows
        sealed = n - tail
        obs = self.f["observables"]
        self._shared = obs[next(iter(self.scalars))]
        datasets = {"step": self._shared["step"], "time": self._shared["time"]}
        datasets.update({name: obs[name]["value"] for name in list(self.scalars) + list(self.layers)})
        # checkpoints written before the checksum existed are taken as they are (checksum None)
        if slot_checksum(slot, n) == "damaged":
            raise HistoryError("the checkpoint is damaged (its checksum does not match what it holds): it "
                               "cannot be resumed; start a new run", path=self.path)
        arrays = {k: slot[k][...] for k in slot if k not in ("tail", DIGEST)}
        for name, ds in datasets.items():
            ds.resize(sealed, axis=0)  # drops the (possibly torn) partial chunk
            ds.resize(n, axis=0)
            if tail:
                ds[sealed:n] = slot["tail"][name][:tail]
        self.n_records = n
        self.f.attrs["status"] = "running"
        self.f.attrs["complete"] = False
        return arrays, dict(slot.attrs)

    # -- appending ----------------------------------------------------------------
    def append(self, steps, times, scalar_rows, layer_rows):
        """Append R records. scalar_rows (R, n_scalars) in ``scalars`` order; layer_rows (L, R, n)."""
        r = len(steps)
        if r == 0:
            return
        a, b = self.n_records, self.n_records + r
        obs = self.f["observables"]
        for ds, data in ((self._shared["step"], steps), (self._shared["time"], times)):
            ds.resize((b,))
            ds[a:b] = data
        for j, name in enumerate(self.scalars):
            ds = obs[name]["value"]
            ds.resize((b,))
            ds[a:b] = scalar_rows[:, j]
        for j, name in enumerate(self.layers):
            ds = obs[name]["value"]
            ds.resize((b, self.n))
            ds[a:b] = layer_rows[j]
        self.n_records = b

    def checkpoint(self, arrays, attrs):
        """Store the full integrator state and the partial-chunk tail in the spare slot."""
        cp = self.f.require_group("checkpoint")
        current = int(cp.attrs.get("current", 1))
        slot = cp.require_group(f"slot{1 - current}")
        for name, arr in arrays.items():
            self._put(slot, name, np.asarray(arr))
        n = self.n_records
        tail = n % self.rows
        tg = slot.require_group("tail")
        obs = self.f["observables"]
        datasets = {"step": self._shared["step"], "time": self._shared["time"]}
        datasets.update({name: obs[name]["value"] for name in list(self.scalars) + list(self.layers)})
        tails = {}
        for name, ds in datasets.items():
            if name not in tg:
                tg.create_dataset(name, shape=(self.rows,) + ds.shape[1:], dtype=ds.dtype)
            tails[name] = ds[n - tail:n] if tail else ds[0:0]
            if tail:
                tg[name][:tail] = tails[name]
        self._put(slot, DIGEST, checkpoint_digest({k: np.asarray(v) for k, v in arrays.items()}, tails))
        slot.attrs.update(attrs)
        slot.attrs["n_records"] = n
        self.f.flush()  # the slot is complete on disk before it becomes current
        cp.attrs["current"] = 1 - current
        cp.attrs["n_records"] = n

    @staticmethod
    def _put(group, name, arr):
        if name in group and group[name].shape == arr.shape:
            group[name][...] = arr
        else:
            if name in group:
                del group[name]
            group.create_dataset(name, data=arr)

    def flush(self):
        self.f.flush()

    def series(self, name):
        """(time s, value) of an observable as written so far (flushed or not)."""
        g = self.f["observables"][name]
        return g["time"][: self.n_records], g["value"][: self.n_records]

    def write_group(self, name, columns, units, attrs=None):
        """A small table (e.g. /protocol): one dataset per column."""
        if name in self.f:
            del self.f[name]
        g = self.f.create_group(name)
        for col, data in columns.items():
            d = g.create_dataset(col, data=np.asarray(data))
            if col in units:
                d.attrs["unit"] = units[col]
        g.attrs.update(attrs or {})

    def finalize(self, status, stats=None):
        """Set the run statistics and the final status, and close."""
        if self.f is None:
            return
        try:
            run = self.f.require_group("run")
            for k, v in (stats or {}).items():
                run.attrs[k] = v
            self.f.attrs["status"] = status
            self.f.attrs["complete"] = status == "complete"
            self.f.flush()
        finally:
            if not self.keep_open:
                self.f.close()
                self.f = None

    def close(self):
        if self.f is not None:
            try:
                self.f.close()
            finally:
                self.f = None
