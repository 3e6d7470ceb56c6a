"""Equivalent viscous coefficient of the friction dampers (see sim.model.damping).

``eq-4-3``:     c = 4 C / (pi w X)            (Eq. 4-3 with C = 2 F_d)
``appendix-a``: c = min(C / (w X), w m)       (Appendix A: force min(friction, inertial))
both capped at ``cap`` (vanishing amplitude). Scalar loop so that the time-stepping
kernel and the steady-state solver share one definition.
"""

import math

from sim.core.jit import jit

FORM_EQ_4_3 = 0
FORM_APPENDIX_A = 1


@jit(inline="always")
def coefficient(form, capacity, mass, cap, amplitude, omega):
    """Equivalent viscous coefficient of one element (N s/m per m^2)."""
    if form == FORM_APPENDIX_A:
        c = omega * mass
        if amplitude * omega * c > capacity:
            c = capacity / (omega * amplitude)
    else:
        denom = math.pi * omega * amplitude
        if 4.0 * capacity >= cap * denom:
            return cap
        c = 4.0 * capacity / denom
    return c if c < cap else cap


@jit()
def equivalent_coefficients(form, capacity, mass, cap, amplitude, omega, out):
    """Vector form of :func:`coefficient` (writes into ``out``)."""
    for i in range(amplitude.size):
        out[i] = coefficient(form, capacity[i], mass[i], cap[i], amplitude[i], omega)
    return out
