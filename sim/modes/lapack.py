"""Method ``lapack`` of :mod:`sim.modes`: the eigen-solve of :mod:`sim.model.eigen`, under its former home."""

from sim.model.eigen import (
    REFINE_BELOW,
    Modes,
    check_count,
    natural_modes,
    scaled_tridiagonal,
    shoot,
    sign_bottom_positive,
    stretch_quotient,
)

__all__ = ["REFINE_BELOW", "Modes", "check_count", "natural_modes", "scaled_tridiagonal", "shoot",
           "sign_bottom_positive", "stretch_quotient"]
