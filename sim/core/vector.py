"""Whole-array (numpy) forms of the chain's forces and energies, for the numpy twins of the kernel phases.

Conventions as :mod:`sim.core.kernel`: layers top first, spring i below layer i (the last
one on the floor), displacements up from the static state, forces compressive positive.
"""

import numpy as np


def spring_forces(x, z, preload, stiffness, closure, unilateral):
    """Compressive force of each spring (Pa) at displacements ``x`` (top first) and floor ``z``."""
    below = np.append(x[1:], z)
    f = preload + stiffness * (below - x - closure)
    return np.maximum(f, 0.0) if unilateral else f


def net_forces(fs, weight):
    """Net elastic and gravity force on each layer (Pa): the spring below minus the one above, minus weight."""
    return fs - np.concatenate(([0.0], fs[:-1])) - weight


def energies(x, v_minus, v_plus, fs, mass, weight, preload, stiff, unilateral):
    """Leapfrog kinetic energy and elastic + gravity energy relative to the static state."""
    d = (fs - preload) / stiff
    spring = np.where(unilateral & (fs <= 0.0), -0.5 * preload**2 / stiff, d * (preload + 0.5 * stiff * d))
    return 0.5 * np.sum(mass * v_minus * v_plus), np.sum(spring) + np.sum(weight * x)
