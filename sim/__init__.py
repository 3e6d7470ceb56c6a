"""Layered simulator of bulk solids in storage bins under vertical vibration.

The physics follows T. Ge (2003), "Behavior of bulk solid materials subject to
vertical vibration in storage bins" (PhD thesis): a chain of layers with masses,
inter-layer springs set by the structure angle (Eq. 4-5, 4-14), friction dampers
(Eq. 4-3) and wedge-in consolidation (Sec. 4.3), stepped in the time domain.
"""

__version__ = "0.1.0"


__all__ = ["__version__", "RunResult", "load_scene", "modes", "open_history", "run", "steady"]

#: the names of sim.api the package offers, imported on first use: ``import sim`` (and with it the
#: command line's entry point, which then catches a Ctrl-C while numpy and h5py load) costs nothing
_API = ("RunResult", "load_scene", "open_history", "run")


def __getattr__(name):
    # ``sim.steady(...)`` and ``sim.modes(...)``: the solver packages, imported on first use
    # (scipy is slow to import); each package module is itself callable (see its __init__)
    import importlib

    if name in ("steady", "modes"):
        return importlib.import_module(f"sim.{name}")
    if name in _API:
        value = getattr(importlib.import_module("sim.api"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'sim' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
