"""Natural frequencies and mode shapes of the layered chain (Ch. 6, Appendix C, D).

``[K]{X} = w^2 [M]{X}`` (Eq. 6-1) with the fixed-free stiffness matrix of Eq. (6-3):
top layer free, bottom layer on the floor. Two solvers share one result type:

* ``lapack`` (default): :func:`sim.model.eigen.natural_modes` (the chain's own
  eigen-solve, which the dampers use too): scipy's ``eigh_tridiagonal`` on
  ``M^-1/2 K M^-1/2``, low eigenvalues refined to high relative accuracy from the
  factored form ``K = D^T S D``;
* ``inverse-superposition``: :func:`sim.modes.inverse.inverse_superposition`, the
  algorithm of Sec. 6.3 (Eq. 6-10..6-21) as programmed in Appendix C.

:func:`sim.modes.shapes.peak_heights` finds the amplitude peaks of each shape
(Appendix D's ``shape()``).

The package is callable: ``sim.modes(scene, count=3, ...)`` is
:func:`sim.modes.api.modes` (frequencies, shapes and peaks of a scene), while
``sim.modes.natural_modes`` and the other solvers stay attributes of it.
"""

import sys
import types

from sim.modes.api import METHODS, modes
from sim.modes.inverse import inverse_superposition
from sim.modes.lapack import Modes, natural_modes
from sim.modes.shapes import peak_heights, peak_indices, thesis_normalised

__all__ = ["METHODS", "Modes", "inverse_superposition", "modes", "natural_modes", "peak_heights",
           "peak_indices", "thesis_normalised"]


class _CallableModule(types.ModuleType):
    """This package, callable as :func:`sim.modes.api.modes` (module ``__class__`` assignment)."""

    def __call__(self, *args, **kwargs):
        return modes(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
