"""Wedge-in consolidation: how a layer's spring and structure angle follow its closure (Sec. 4.3, Ch. 5).

A layer thinned by the closure fraction q (closure / initial thickness) has the
density rho0 / (1 - q). :func:`stiffness_table` tabulates, against q up to the
densest packing, the structure angle and the spring ``2 k_A sin^2 theta`` that the
time-stepping kernel interpolates when a closure grows.
"""

import functools
import math

import numpy as np

from sim.model.packing import (RATIO_DENSEST, RATIO_LOOSEST, THETA_DENSEST, spring_stiffness,
                               structure_angle_from_ratio)

#: the relations a scene can choose (``model.theta_relation``)
THETA_RELATIONS = ("density", "contact", "fixed")


@functools.lru_cache(maxsize=64)
def _density_angles(rho_p, rho0, q_max, size):
    """Eq. (4-26)'s theta (deg) at ``size`` closure fractions 0..q_max of a fill of density rho0.

    2049 root solves: cached, so that the runs of a sweep over the drive or the stiffness
    (the same densities) build their chains in milliseconds. Read-only.
    """
    q = np.linspace(0.0, q_max, size)
    ratio = np.clip(rho_p * (1.0 - q) / rho0, RATIO_DENSEST, RATIO_LOOSEST)
    th = np.array([structure_angle_from_ratio(r) for r in ratio])
    th.flags.writeable = False
    return th


def stiffness_table(chain, relation, size=2049):
    """Spring stiffness and theta against the closure fraction.

    ``density`` (Ch. 4: denser packing -> theta closer to 60 deg): a layer thinned by a
    fraction q has density rho0 / (1 - q), ratio R = rho_p / rho and theta from Eq.
    (4-26). When the scene gives theta explicitly the Eq. (4-26) change is added to it
    (theta0 + theta(R) - theta(R0)); theta is capped at 60 deg. ``contact`` (Ch. 5):
    tan(theta) = (1 - q) tan(theta0), the contact angle falls. ``fixed``: theta0.

    Returns
    -------
    stiffness : ndarray, shape (size,)  N/m per m^2
    theta : ndarray, shape (size,)  deg
    step : float  closure-fraction spacing of the rows
    """
    mat = chain.material
    rho0, rho_max = mat["bulk_density"], mat["max_bulk_density"]
    q_max = max(1.0 - rho0 / rho_max, 1e-12)
    q = np.linspace(0.0, q_max, size)
    theta0 = mat["theta0"]
    rho_p = mat.get("particle_density")
    if relation == "contact":
        # Ch. 5 (Figs. 5-1, 5-2): the layer spacing shrinks from h to h - dh while the
        # horizontal spacing AB stays, so tan(theta) = h / AB falls with the closure
        th = np.degrees(np.arctan((1.0 - q) * math.tan(math.radians(theta0))))
    elif relation == "density" and rho_p:
        th = _density_angles(rho_p, rho0, q_max, size)
        th = np.minimum(theta0 + th - th[0], THETA_DENSEST)
    else:
        th = np.full(size, theta0)
    return spring_stiffness(mat["unit_area_rigidity"], th), th, q_max / (size - 1)
