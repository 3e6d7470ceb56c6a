"""The index file of a sweep (HDF5): the table of points and links to one history per point.

Layout::

    /            attrs: format = "sim-sweep", version, status (running | complete |
                 interrupted), scene (the base scene, resolved TOML), source, sets (JSON),
                 keys (JSON list of the swept keys), digest (of scene, sets and points),
                 executor, n_points, created
    /points/parameters/<key>   (N,) float64, or strings for a key with text values
    /points/status             (N,) str  pending | complete | failed | error
    /points/exit_class         (N,) int  0 ok, 2 bad input, 3 numerical failure, 1 crash, -1 not run
    /points/settlement         (N,) m    final settlement (NaN when not computed)
    /points/max_settlement_amplitude (N,) m  protocol scenes: amplitude of maximum settlement
    /points/wall_time          (N,) s    the point's wall time in its worker
    /points/kernel_time        (N,) s    its stepping time
    /points/attempts           (N,) int  runs started (a retried point has more than one)
    /points/error              (N,) str  the failure's one-line message
    /points/history            (N,) str  the point's history, relative to the index
    /histories/pNNNNN          external link to that history's root, once the point ran

The points' histories live in ``SWEEP.points/`` beside the index. One writer (the
process that runs the sweep) takes each result as it arrives and writes the finished
rows every half second (:attr:`SweepIndex.WRITE_EVERY`) and at the end, so an interrupted
sweep keeps every finished point (a killed one all but the last half second's) and a
rerun of the same command resumes: points whose status is complete or failed are not
run again.
"""

import datetime
import hashlib
import json
import math
import os

import numpy as np

from sim.errors import HistoryError, InputError

FORMAT = "sim-sweep"
VERSION = 1
RESULT_COLUMNS = {"settlement": "m", "max_settlement_amplitude": "m", "wall_time": "s", "kernel_time": "s"}
DONE = ("complete", "failed", "error")


def digest(scene_text, sets, points):
    blob = json.dumps({"scene": scene_text, "sets": list(sets), "points": points}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:24]


def points_dir(path):
    return os.path.splitext(os.fspath(path))[0] + ".points"


def history_name(i, n):
    width = max(5, len(str(n - 1)))
    return f"p{i:0{width}d}"


def is_sweep(path):
    """True when ``path`` is a sweep index."""
    import h5py

    try:
        with h5py.File(path, "r") as f:
            return f.attrs.get("format") == FORMAT
    except (OSError, ValueError):
        return False


class SweepIndex:
    """The open index of one sweep (the single writer)."""

    #: seconds between writes of the finished rows (and at the end): a killed sweep loses at
    #: most this much of its table, and those points run again when it is resumed
    WRITE_EVERY = 0.5
    COLUMNS = ("status", "exit_class", "attempts", "error") + tuple(RESULT_COLUMNS)

    def __init__(self, f, path):
        import time

        self.f, self.path = f, os.fspath(path)
        self.n = int(f.attrs["n_points"])
        self.keys = json.loads(f.attrs["keys"])
        g = f["points"]
        # the table in memory; rows are written to the file in spans (see :meth:`_write`)
        self.cols = {c: (g[c].asstr()[...].astype(object) if g[c].dtype.kind == "O" else g[c][...])
                     for c in self.COLUMNS}
        self.rel = g["history"].asstr()[...]
        self.dirty = set()
        self.clock = time.perf_counter
        self.last = self.clock()

    # ------------------------------------------------------------------ creation / resume
    @classmethod
    def open(cls, path, scene_text, source, sets, points, executor):
        """Create the index, or reopen it to resume the same sweep.

        Raises InputError (exit 2) when ``path`` exists and is not this sweep's index: a
        file the user wrote is never overwritten.
        """
        import h5py

        path = os.fspath(path)
        dig = digest(scene_text, sets, points)
        folder = points_dir(path)
        if os.path.lexists(path):
            if not is_sweep(path):
                raise InputError(f"{path} exists and is not a sweep index; choose another -o (nothing is overwritten)")
            f = h5py.File(path, "r+")
            if f.attrs.get("digest") != dig:
                f.close()
                raise InputError(f"{path} is the index of another sweep (its scene, --set values or points differ); "
                                 "rerun that sweep's command to resume it, or choose another -o")
            f.attrs["status"] = "running"
            f.attrs["executor"] = executor
            os.makedirs(folder, exist_ok=True)
            return cls(f, path)
        if os.path.isdir(folder) and os.listdir(folder):
            raise InputError(f"{folder} exists and holds files, but {path} does not: choose another -o "
                             "(nothing is overwritten)")
        parent = os.path.dirname(os.path.abspath(path))
        if not os.path.isdir(parent):
            raise InputError(f"{path}: directory {parent} does not exist")
        os.makedirs(folder, exist_ok=True)
        f = h5py.File(path, "w")
        n = len(points)
        keys = list(dict.fromkeys(k for p in points for k in p))
        f.attrs.update(format=FORMAT, version=VERSION, status="running", scene=scene_text, source=source,
                       sets=json.dumps(list(sets)), keys=json.dumps(keys), digest=dig, executor=executor,
                       n_points=n, created=datetime.datetime.now().isoformat(timespec="seconds"))
        g = f.create_group("points")
        par = g.create_group("parameters")
        text = h5py.string_dtype()
        for key in keys:
            values = [p.get(key) for p in points]
            if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
                par.create_dataset(key, data=np.array(values, float))
            else:
                par.create_dataset(key, data=[json.dumps(v) if not isinstance(v, str) else v for v in values],
                                   dtype=text)
        g.create_dataset("status", data=["pending"] * n, dtype=text)
        g.create_dataset("exit_class", data=np.full(n, -1, np.int64))
        for col, unit in RESULT_COLUMNS.items():
            g.create_dataset(col, data=np.full(n, np.nan)).attrs["unit"] = unit
        g.create_dataset("attempts", data=np.zeros(n, np.int64))
        g.create_dataset("error", data=[""] * n, dtype=text)
        rel = os.path.basename(folder)
        g.create_dataset("history", data=[f"{rel}/{history_name(i, n)}.h5" for i in range(n)], dtype=text)
        f.create_group("histories")
        f.flush()
        return cls(f, path)

    # ------------------------------------------------------------------ rows
    def history_path(self, i):
        """Absolute path of point i's history."""
        return os.path.join(os.path.dirname(os.path.abspath(self.path)), self.rel[i])

    def pending(self):
        """Indices of the points not yet run to an end (pending, or started and lost)."""
        return [i for i in range(self.n) if self.cols["status"][i] not in DONE]

    def started(self, i):
        self.cols["attempts"][i] += 1
        self.dirty.add(i)

    def record(self, row):
        """Take one result row; the rows are written every :data:`WRITE_EVERY` s and at the end."""
        i = int(row["index"])
        c = self.cols
        c["status"][i] = row["status"]
        c["exit_class"][i] = int(row["exit_class"])
        for col in RESULT_COLUMNS:
            v = row.get(col)
            c[col][i] = float(v) if v is not None else math.nan
        c["error"][i] = str(row.get("error", ""))[:2000]
        self.dirty.add(i)
        if self.clock() - self.last > self.WRITE_EVERY:
            self._write()

    def _write(self):
        """Write the span of rows that changed since the last write, link the finished histories, flush."""
        import h5py

        if self.dirty:
            lo, hi = min(self.dirty), max(self.dirty) + 1
            g = self.f["points"]
            for col in self.COLUMNS:
                g[col][lo:hi] = self.cols[col][lo:hi]
            links = self.f["histories"]
            for i in sorted(self.dirty):
                name = history_name(i, self.n)
                if self.cols["status"][i] in ("complete", "failed") and name not in links:
                    links[name] = h5py.ExternalLink(self.rel[i], "/")
            self.dirty.clear()
        self.f.flush()
        self.last = self.clock()

    def close(self, status):
        if self.f:
            self._write()
            self.f.attrs["status"] = status
            self.f.flush()
            self.f.close()
            self.f = None


def read_sweep(path):
    """The table of a sweep index: dict with ``keys``, ``parameters`` {key: array}, the result
    columns, ``status``, ``exit_class``, ``error``, ``history`` (absolute paths), ``attrs``."""
    import h5py

    if not is_sweep(path):
        raise HistoryError("is not a sweep index (sim sweep -o writes one)", path=path)
    with h5py.File(path, "r") as f:
        g = f["points"]
        attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
        out = {"keys": json.loads(f.attrs["keys"]), "attrs": attrs}
        par = {}
        for key in out["keys"]:
            d = g["parameters"][key]
            par[key] = d.asstr()[...] if d.dtype.kind == "O" else d[...]
        out["parameters"] = par
        for col in RESULT_COLUMNS:
            out[col] = g[col][...]
        out["status"] = g["status"].asstr()[...]
        out["error"] = g["error"].asstr()[...]
        out["exit_class"] = g["exit_class"][...]
        out["attempts"] = g["attempts"][...]
        base = os.path.dirname(os.path.abspath(path))
        out["history"] = [os.path.join(base, h) for h in g["history"].asstr()[...]]
    return out
