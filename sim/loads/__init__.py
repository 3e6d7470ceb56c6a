"""Loads on the bin wall: static Janssen pressure and the vibration-induced components of Ch. 5.

:mod:`sim.loads.pressure` holds the formulas on plain arrays (Eq. 5-1, 5-6, 5-9,
5-10); :mod:`sim.loads.api` takes a scene or a history, finds the per-layer
consolidation and assembles what ``sim pressure`` prints.
"""

from sim.loads.pressure import (
    K_METHODS,
    contact_change,
    expansion,
    janssen,
    lateral_ratio,
    window_average,
)

__all__ = ["K_METHODS", "contact_change", "expansion", "janssen", "lateral_ratio", "window_average"]
