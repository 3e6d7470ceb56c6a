"""HDF5 history of a YADE run, in the project's layout (observables + ``/yade``).

Needs h5py and numpy, not YADE (``tests/test_yade_history.py`` writes histories with
it under the project's own Python). The format constants (``format``,
``format_version``, the step/time/value triplet, dtypes, the observables and their
units) are those of the package's ``sim/history/format.py``, loaded by path: the YADE
scripts run under Debian's Python and cannot import ``sim``, and that file imports
nothing.
"""

import datetime
import importlib.util
import json
import os

import numpy as np

from dem_measure import STATE_UNITS
from dem_params import UsageError, to_toml

#: the package's format module, shared with sim's writer and reader
FORMAT_FILE = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                           "sim", "history", "format.py")


def _load_format(path=FORMAT_FILE):
    spec = importlib.util.spec_from_file_location("sim_history_format", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


fmt = _load_format()

#: records buffered between two writes to the file
BUFFER = 50
#: records per chunk of the resizable datasets
CHUNK = 1024


def creator(yade_version):
    """The root ``creator`` attribute of a history written by these scripts."""
    return "yade %s via yade_scripts" % yade_version


def observable_names(deposit=False):
    """Names of the observables a script writes, in order (``deposit.py``: all)."""
    return [name for name in fmt.YADE_OBSERVABLES
            if deposit or name not in fmt.YADE_DEPOSIT_ONLY]


def utc_now():
    return datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0).isoformat()


class History:
    """Incremental writer of the project's history layout (observables + /yade).

    Parameters
    ----------
    path : str  the file to write (created, or truncated)
    p : dict  the resolved parameters (stored as TOML in ``/scene``)
    source : str  what the run started from (``/scene`` attr ``source``)
    names : sequence of str  the observables, names of ``fmt.YADE_OBSERVABLES``
    creator : str  the root ``creator`` attribute (see :func:`creator`)
    """

    def __init__(self, path, p, source, names, creator):
        import h5py
        self.path = path
        d = os.path.dirname(os.path.abspath(path))
        if not os.path.isdir(d):
            raise UsageError("--history: folder does not exist: %s" % d)
        unknown = [n for n in names if n not in fmt.YADE_OBSERVABLES]
        if unknown:
            raise ValueError("unknown observables %s (known: %s)"
                             % (", ".join(unknown), ", ".join(fmt.YADE_OBSERVABLES)))
        try:
            self.f = h5py.File(path, "w")
        except OSError as exc:
            raise UsageError("--history: cannot write %s: %s" % (path, exc))
        f = self.f
        f.attrs["format"] = fmt.FORMAT
        f.attrs["format_version"] = fmt.FORMAT_VERSION
        f.attrs["creator"] = creator
        f.attrs["created"] = utc_now()
        f.attrs["status"] = "running"
        f.attrs["complete"] = False
        sc = f.create_group(fmt.SCENE_GROUP)
        sc.attrs["toml"] = to_toml(p)
        sc.attrs["source"] = source
        obs = f.create_group(fmt.OBSERVABLES_GROUP)
        # the shared step/time pair lives in the group of SHARED_OWNER when there is one
        self.names = sorted(names, key=lambda n: n != fmt.SHARED_OWNER)
        step, time_ = fmt.TRIPLET[:2]
        first = None
        self.ds = {}
        for name in self.names:
            g = obs.create_group(name)
            if first is None:
                g.create_dataset(step, shape=(0,), maxshape=(None,), dtype=fmt.STEP_DTYPE,
                                 chunks=(CHUNK,))
                g.create_dataset(time_, shape=(0,), maxshape=(None,), dtype=fmt.TIME_DTYPE,
                                 chunks=(CHUNK,))
                g[time_].attrs[fmt.UNIT_ATTR] = fmt.TIME_UNIT
                first = g
            else:
                g[step] = first[step]   # hard links to one shared pair
                g[time_] = first[time_]
            v = g.create_dataset(fmt.TRIPLET[2], shape=(0,), maxshape=(None,),
                                 dtype=fmt.VALUE_DTYPE, chunks=(CHUNK,))
            v.attrs[fmt.UNIT_ATTR] = fmt.YADE_OBSERVABLES[name]
            self.ds[name] = v
        self.step_ds = first[step]
        self.time_ds = first[time_]
        self.yade = f.create_group(fmt.YADE_GROUP)
        self.n = 0
        self.buf = []
        f.flush()

    def append(self, step, t, values):
        """One sample: values {name: value}; missing observables are written as NaN."""
        self.buf.append((step, t, values))
        if len(self.buf) >= BUFFER:
            self.flush()

    def flush(self):
        if not self.buf:
            self.f.flush()
            return
        k = len(self.buf)
        n0 = self.n
        self.step_ds.resize((n0 + k,))
        self.time_ds.resize((n0 + k,))
        self.step_ds[n0:] = [b[0] for b in self.buf]
        self.time_ds[n0:] = [b[1] for b in self.buf]
        for name, ds in self.ds.items():
            ds.resize((n0 + k,))
            ds[n0:] = [b[2].get(name, float("nan")) for b in self.buf]
        self.n += k
        self.buf = []
        self.f.flush()

    def set_attrs(self, attrs, group=None):
        g = self.yade if group is None else self.yade.require_group(group)
        for k, v in attrs.items():
            if v is None:
                continue
            g.attrs[k] = v

    def write_state(self, group, scalars, arrays):
        """A measured state: scalars as attrs (with ``scalar_units``), arrays as datasets."""
        g = self.yade.require_group(group)
        for k, v in scalars.items():
            g.attrs[k] = v
        g.attrs["scalar_units"] = json.dumps({k: STATE_UNITS.get(k, "1") for k in scalars})
        for name, (arr, unit) in arrays.items():
            ds = g.create_dataset(name, data=np.asarray(arr))
            ds.attrs[fmt.UNIT_ATTR] = unit
        self.f.flush()

    def close(self, status="complete"):
        if status not in fmt.STATUSES:
            raise ValueError("status must be one of %s, got %r" % (", ".join(fmt.STATUSES), status))
        self.flush()
        self.f.attrs["status"] = status
        self.f.attrs["complete"] = (status == "complete")
        self.f.close()
