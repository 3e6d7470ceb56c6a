"""Method ``banded`` of :mod:`sim.steady`: the tridiagonal solve of :mod:`sim.model.banded`, under its
former home.
"""

from sim.model.banded import (
    BOUNDARIES,
    SteadyResult,
    check_damping,
    check_options,
    floor_driven,
    floor_for_top,
    solve,
)

__all__ = ["BOUNDARIES", "SteadyResult", "check_damping", "check_options", "floor_driven", "floor_for_top",
           "solve"]
