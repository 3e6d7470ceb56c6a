"""Checks of solver options, shared by the solvers (:mod:`sim.modes`, :mod:`sim.steady`, the chain's
steady response in :mod:`sim.model`).

Each check is done once, where the Python API receives the value, so a Python
caller and the command line get the same :class:`sim.errors.InputError`. The
messages name the command-line flag, the allowed range and the value received:
"`--tol` must be a finite number > 0, got nan".
"""

import math

import numpy as np

from sim.errors import InputError


def describe_range(lo=None, hi=None, lo_open=False, hi_open=False, unit=""):
    """'> 0', '>= 0', 'in (0, 1]' or 'in [0, 1] m': the allowed range as the messages write it."""
    if hi is None:
        text = "any number" if lo is None else f"{'>' if lo_open else '>='} {lo:g}"
    else:
        a = "-inf" if lo is None else f"{lo:g}"
        text = f"in {'(' if lo_open else '['}{a}, {hi:g}{')' if hi_open else ']'}"
    return f"{text} {unit}" if unit else text


def check_number(flag, value, lo=None, hi=None, lo_open=False, hi_open=False, unit=""):
    """``value`` as a float, if it is a finite number in the range; InputError otherwise."""
    ok = not isinstance(value, bool) and isinstance(value, (int, float, np.integer, np.floating))
    if ok:
        value = float(value)
        ok = (math.isfinite(value)
              and (lo is None or value > lo or (value == lo and not lo_open))
              and (hi is None or value < hi or (value == hi and not hi_open)))
    if not ok:
        shown = f"{value:g}" if isinstance(value, float) else repr(value)
        raise InputError(f"`{flag}` must be a finite number {describe_range(lo, hi, lo_open, hi_open, unit)}, "
                         f"got {shown}")
    return value


def check_key(flag, value, key):
    """``value`` checked against the range of a scene :class:`sim.scene.schema.Key`."""
    return check_number(flag, value, key.lo, key.hi, key.lo_open, key.hi_open, key.unit)


def check_tol(tol, flag="--tol"):
    """A convergence tolerance: finite and > 0."""
    return check_number(flag, tol, lo=0.0, lo_open=True)


def check_int(flag, value, lo=1, hi=None, why=""):
    """An integer in [lo, hi] (hi None: no upper bound); ``why`` explains the bound."""
    ok = not isinstance(value, bool) and isinstance(value, (int, np.integer))
    ok = ok and value >= lo and (hi is None or value <= hi)
    if not ok:
        allowed = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        shown = f"{value:g}" if isinstance(value, float) else value
        raise InputError(f"`{flag}` must be an integer {allowed}{f' ({why})' if why else ''}, got {shown}")
    return int(value)


def check_choice(flag, value, choices):
    """One of ``choices`` (a bad name lists them)."""
    if value not in choices:
        raise InputError(f"`{flag}` must be one of {', '.join(choices)}, got {value!r}")
    return value
