"""Model assembly: scene -> per-layer arrays of the layered chain, and the physics built on them.

The solvers and drivers (:mod:`sim.steady`, :mod:`sim.modes`, :mod:`sim.loads`,
:mod:`sim.integrate`, ...) use this package and it imports none of them: what both need
(the chain's natural modes, its steady response and the bounds on it, Janssen's stress)
lives here (tests/test_layers.py).
"""

from sim.model.chain import Chain, build_chain
from sim.model.packing import density_ratio, structure_angle_from_ratio

__all__ = ["Chain", "build_chain", "density_ratio", "structure_angle_from_ratio"]
