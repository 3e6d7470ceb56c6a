"""Incremental HDF5 history writer (layout after H5MD: step/time/value triplets).

The file is created at the start with ``status = "running"``, ``complete = False``;
records are appended to resizable, chunked, gzip-compressed datasets and the file
is flushed after each append, together with a checkpoint of the full state, so
that a killed run leaves a file that opens and holds every record up to the last
flush (and can be resumed). ``status``/``complete`` are finalised only at the end.
All observables share one ``step``/``time`` pair (hard links).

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

import h5py
import numpy as np

from sim import __version__
from sim.errors import HistoryError

FORMAT = "sim-history"
FORMAT_VERSION = 1
_SHARED = "settlement"  # the group owning the shared step/time datasets


def _now():
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


class HistoryWriter:
    """Write one run's history.

    Parameters
    ----------
    path : str  output file (overwritten)
    scalars : dict name -> unit  scalar observables, in record-column order
    layers : dict name -> unit  per-layer observables (T, n)
    n_layers : int
    """

    def __init__(self, path, scalars, layers, n_layers):
        self.path = str(path)
        self.scalars = dict(scalars)
        self.layers = dict(layers)
        self.n = n_layers
        self.f = None
        self.n_records = 0
        #: records per chunk, the same for every dataset (so one tail length serves all)
        self.rows = max(16, min(4096, 65536 // max(self.n, 1)))

    # -- creation ---------------------------------------------------------------
    def create(self, scene_toml, scene_source, model_arrays, attrs=None):
        try:
            self.f = h5py.File(self.path, "w")
        except OSError as exc:
            raise HistoryError(f"cannot create history: {exc}", path=self.path) from None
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
                                     chunks=(rows, self.n), compression="gzip", compression_opts=4, shuffle=True)
            v.attrs["unit"] = unit
        for k, val in (attrs or {}).items():
            f.attrs[k] = val
        self.flush()

    # -- reopening for --resume -------------------------------------------------
    def reopen(self):
        """Open an existing history for appending and restore it to its checkpoint.

        Returns (arrays, attrs) of the last complete checkpoint.
        """
        try:
            self.f = h5py.File(self.path, "r+")
        except OSError as exc:
            raise HistoryError(f"cannot reopen history for resume: {exc}", path=self.path) from None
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
        for name, ds in datasets.items():
            ds.resize(sealed, axis=0)  # drops the (possibly torn) partial chunk
            ds.resize(n, axis=0)
            if tail:
                ds[sealed:n] = slot["tail"][name][:tail]
        self.n_records = n
        self.f.attrs["status"] = "running"
        self.f.attrs["complete"] = False
        arrays = {k: slot[k][...] for k in slot if k != "tail"}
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
        for name, ds in datasets.items():
            if name not in tg:
                tg.create_dataset(name, shape=(self.rows,) + ds.shape[1:], dtype=ds.dtype)
            if tail:
                tg[name][:tail] = ds[n - tail:n]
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
            self.f.close()
            self.f = None

    def close(self):
        if self.f is not None:
            try:
                self.f.close()
            finally:
                self.f = None
