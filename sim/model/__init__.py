"""Model assembly: scene -> per-layer arrays of the layered chain."""

from sim.model.chain import Chain, build_chain
from sim.model.packing import density_ratio, structure_angle_from_ratio

__all__ = ["Chain", "build_chain", "density_ratio", "structure_angle_from_ratio"]
