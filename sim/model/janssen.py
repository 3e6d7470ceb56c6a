"""Static stress of a stored bulk solid in a cylindrical bin, Janssen (1895), Eq. (5-1).

Plain numpy on arrays in SI units; every input is checked by the caller (the scene
schema, :mod:`sim.loads.api`). The wall loads of Ch. 5 (:mod:`sim.loads.pressure`) start
from it, and the compaction law takes its vertical stress ``p_h0 / K`` as the reference
of its drive (:func:`sim.model.compaction.reference_stress`).

* Janssen: ``p_h0 = rho g R / mu (1 - exp(-K mu y / R))`` with the hydraulic radius
  ``R = D / 4`` of a cylinder. Its limits: ``rho g K y`` near the surface and
  ``rho g R / mu`` deep in the bin. ``mu = 0`` is the frictionless wall, ``rho g K y``.
* K: Rankine's active ratio ``(1 - sin phi) / (1 + sin phi)`` as the thesis
  (Eq. 5-1; Appendix B's 0.403 is Rankine at phi = 25.2 deg, Appendix A's angle;
  25 deg gives 0.406), or Eurocode 1 part 4 (EN 1991-4, Eq. 4.7)
  ``K = 1.1 (1 - sin phi)``.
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
