"""Arch-destruction criterion (Ch. 7, Eq. 7-17, 7-23, 7-26..7-28): plain formulas, SI units.

An arch spanning the outlet of a hopper is supported only by the shear on its
edges (Fig. 7-1, Eq. 7-1..7-5). A vibrator on the hopper's base plate, run at a
natural frequency of the layered material (Eq. 7-6..7-22), adds an inertial force
``U_ij U_1j a_v rho h / (2 xi_j)`` per unit mass of the arch layer ``i`` (Eq. 7-25),
and the arch breaks when weight plus inertia, divided by Jenike's corrective
factor H(alpha) (Eq. 7-23), exceeds the edge shear. Solving for the vibrator's
acceleration amplitude gives Eq. (7-26) (rectangular outlet, width B) and
Eq. (7-27) (circular outlet, diameter D); Eq. (7-28) is the thrust that supplies it.

Units and readings (see THESIS_NOTES, "Arch destruction"):

* the hopper angle alpha enters Eq. (7-23) in DEGREES, ``(130 + alpha) / 65`` for
  circular outlets (s = 1) and ``(200 + alpha) / 200`` for rectangular ones (s = 0),
  Jenike's form; with alpha in radians, as the text says, Table 7-2 comes out 23 %
  low (H = 2.01 instead of 2.62 at 40 deg);
* ``h`` is the height of material above the arch (the fill above the outlet less
  the arch height, 0.220 - 0.025 = 0.195 m in Ch. 7), not the modal column;
* the denominator ``U_ij U_ij`` printed in Eq. (7-26, 7-27) is Table 7-1's
  ``U_ij x U_1j`` (arch layer times bottom layer, Eq. 7-25); its absolute value is
  used, a mode's sign being arbitrary.
"""

import math

#: outlet shape -> Jenike exponent s of Eq. (7-23) and the shear-perimeter factor of Eq. (7-26, 7-27)
OUTLETS = {
    "circular": (1.0, 2.0),     # Eq. (7-27): 2 H f_c / (D rho)
    "rectangular": (0.0, 1.0),  # Eq. (7-26): H f_c / (B rho)
}


def corrective_factor(alpha, shape="circular"):
    """Jenike's H(alpha) of Eq. (7-23), alpha in degrees (dimensionless).

    1 / H = (65 / (130 + alpha))^s (200 / (200 + alpha))^(1 - s), s = 1 circular, 0 rectangular.
    """
    s = OUTLETS[shape][0]
    return ((130.0 + alpha) / 65.0) ** s * ((200.0 + alpha) / 200.0) ** (1.0 - s)


def damping_from_amplitude_ratio(ratio):
    """Damping ratio from a measured top/bottom amplitude ratio at resonance, Eq. (7-17).

    A_T / A_B = sqrt((1 + 4 xi^2) / (4 xi^2))  =>  xi = 1 / (2 sqrt(ratio^2 - 1)), ratio > 1.
    """
    return 0.5 / math.sqrt(ratio * ratio - 1.0)


def net_stress_term(f_c, size, rho, alpha, shape="circular", g=9.81):
    """The bracket of Eq. (7-26) / (7-27), m/s^2: ``k H(alpha) f_c / (size rho) - g``.

    Negative or zero: the arch cannot stand under its own weight (no vibration needed).
    """
    return OUTLETS[shape][1] * corrective_factor(alpha, shape) * f_c / (size * rho) - g


def required_acceleration(xi, product, f_c, size, rho, h, alpha, shape="circular", g=9.81):
    """Vibrator acceleration amplitude (m/s^2) that breaks the arch, Eq. (7-26) / (7-27).

    Parameters
    ----------
    xi : float  modal damping ratio of the resonant mode
    product : float  U_ij U_1j, m^2/kg (mass-normalised per unit area; Table 7-1 lists numbers)
    f_c : float  Pa, unconfined strength
    size : float  m, outlet diameter D (circular) or width B (rectangular)
    rho : float  kg/m^3, bulk density
    h : float  m, material height above the arch
    alpha : float  deg, hopper angle
    g : float  m/s^2

    Returns 0 when the arch cannot stand at rest (bracket <= 0), where the printed
    absolute value would give a meaningless positive number.
    """
    bracket = net_stress_term(f_c, size, rho, alpha, shape, g)
    if bracket <= 0.0:
        return 0.0
    return 2.0 * xi * bracket / (abs(product) * rho * h)


def thrust(a_v, rho, h, area):
    """Vibrator thrust (N) for an acceleration amplitude a_v (m/s^2), Eq. (7-28): a_v rho h S."""
    return a_v * rho * h * area
