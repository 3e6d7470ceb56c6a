"""Lateral wall pressure of a stored bulk solid, static and after vibration (Ch. 5, Appendix B).

Plain numpy on arrays in SI units; every input is checked by the caller
(:mod:`sim.loads.api`, the scene schema).

* Static pressure, Janssen (1895), Eq. (5-1):
  ``p_h0 = rho g R / mu (1 - exp(-K mu y / R))`` with the hydraulic radius
  ``R = D / 4`` of a cylinder. Its limits: ``rho g K y`` near the surface and
  ``rho g R / mu`` deep in the bin. ``mu = 0`` is the frictionless wall, ``rho g K y``.
* K: Rankine's active ratio ``(1 - sin phi) / (1 + sin phi)`` as the thesis
  (Eq. 5-1; Appendix B's 0.403 is Rankine at phi = 25.2 deg, Appendix A's angle;
  25 deg gives 0.406), or Eurocode 1 part 4 (EN 1991-4, Eq. 4.7)
  ``K = 1.1 (1 - sin phi)``.
* Contact change, Eq. (5-6): ``p_h1 = dh p_h0 / (h - dh)``; the lateral force
  grows as the layer spacing h shrinks by its consolidation dh at constant
  vertical force (Eq. 5-2..5-5).
* Lateral expansion, Eq. (5-9): ``p_h2 = k_A S dh sin(theta) cos(theta) / S1``
  with ``S = pi D^2 / 4`` and ``S1 = pi D h`` (Eq. 5-8), i.e.
  ``k_A D dh sin(theta) cos(theta) / (4 h)``.
* Total, Eq. (5-10): ``p_h = p_h0 + p_h1 + p_h2``. (Appendix B's program adds only
  p_h0 and p_h2; the text's Eq. 5-10 is what is computed here, the components are
  reported separately.)
"""

import numpy as np

G = 9.81  # m/s^2 (Appendix B uses 9.8)

#: ``loads.k_method`` -> K(phi in rad)
K_METHODS = {
    "rankine": lambda phi: (1.0 - np.sin(phi)) / (1.0 + np.sin(phi)),
    "en1991-4": lambda phi: 1.1 * (1.0 - np.sin(phi)),
}


def lateral_ratio(friction_angle, method="rankine"):
    """Lateral to vertical pressure ratio K.

    Parameters
    ----------
    friction_angle : float  deg, internal friction angle phi
    method : "rankine" | "en1991-4"

    Returns
    -------
    float
    """
    return float(K_METHODS[method](np.radians(friction_angle)))


def janssen(depth, bulk_density, diameter, k, wall_friction, g=G):
    """Static lateral pressure, Eq. (5-1).

    Parameters
    ----------
    depth : ndarray, shape (n,)  m below the grain surface
    bulk_density : float  kg/m^3
    diameter : float  m, hydraulic radius D / 4
    k : float  lateral to vertical pressure ratio
    wall_friction : float  >= 0, coefficient of wall friction mu

    Returns
    -------
    ndarray, shape (n,)  Pa
    """
    y = np.asarray(depth, dtype=float)
    r = diameter / 4.0
    if wall_friction == 0.0:
        return bulk_density * g * k * y
    # -expm1 keeps the shallow limit rho g K y exact to round-off
    return bulk_density * g * r / wall_friction * -np.expm1(-k * wall_friction * y / r)


def contact_change(p0, thickness, dh):
    """Pressure increase from the change of contact direction, Eq. (5-6).

    Parameters
    ----------
    p0 : ndarray, shape (n,)  Pa, static pressure p_h0
    thickness : ndarray, shape (n,)  m, layer spacing h before vibration
    dh : ndarray, shape (n,)  m, consolidation of each layer, 0 <= dh < h

    Returns
    -------
    ndarray, shape (n,)  Pa
    """
    return dh * p0 / (thickness - dh)


def expansion(dh, thickness, diameter, rigidity, theta):
    """Pressure increase from the resisted lateral expansion, Eq. (5-9).

    Parameters
    ----------
    dh : ndarray, shape (n,)  m, consolidation of each layer
    thickness : ndarray, shape (n,)  m, layer thickness h (loading area pi D h, Eq. 5-8)
    diameter : float  m
    rigidity : float  N/m per m^2, unit-area rigidity k_A
    theta : ndarray, shape (n,) or float  deg, structure angle

    Returns
    -------
    ndarray, shape (n,)  Pa
    """
    t = np.radians(theta)
    s = np.pi * diameter ** 2 / 4.0
    s1 = np.pi * diameter * thickness
    return rigidity * s * dh * np.sin(t) * np.cos(t) / s1


def window_average(values, window):
    """Means over consecutive windows of ``window`` layers (the last one may be shorter).

    Parameters
    ----------
    values : ndarray, shape (n,)
    window : int >= 1

    Returns
    -------
    ndarray, shape (ceil(n / window),)
    """
    v = np.asarray(values, dtype=float)
    starts = np.arange(0, v.size, window)
    return np.add.reduceat(v, starts) / np.diff(np.append(starts, v.size))
