"""Structure angle and packing density, thesis Eq. (4-23)..(4-26).

Ge counts equal spheres of diameter ``d`` in a cube of side ``10 d`` for a packing
whose layers meet at the structure angle ``theta`` (Fig. 4-3, 4-4)::

    N_x = 20 / (4 cos theta)
    N_y = 20 / (1 + 2 cos theta sin 60deg)
    N_z = 20 / (1 + sqrt(sin^2 theta - 0.5 tan^2 30deg))            (4-24)
    R   = (10 d)^3 / (N_x N_y N_z pi d^3 / 6)                         (4-25)

``R`` is the particle-to-bulk density ratio. ``N_z`` needs
``sin^2 theta >= tan^2(30deg) / 2 = 1/6``, i.e. theta >= 24.09 deg. The model's
densest state is theta = 60 deg (R = 1.5714; the thesis prints 1.562 because it
uses 10.78 for N_y = 10.72). R is not monotonic over [24.09, 60] deg: it rises to
a maximum 2.6748 at theta = 31.97 deg and then falls to 1.5714 at 60 deg. We use
the branch [31.97, 60] deg, where denser packing means theta closer to 60 deg as
Ch. 4 states; there Eq. (4-26) has exactly one root, found by Brent's bracketing
method. Ratios outside [1.5714, 2.6748] have no structure angle in this model.
The Table 4-1 wheat (1439 / 798 = 1.8033) gives 56.110 deg; the thesis' rounded
ratio 1.804 gives 56.098 deg (it prints 56.1).

The DEM-calibrated packings, the poured fraction of a twin's bed (:mod:`sim.model.twin`)
and the densest fraction of the compaction law (:mod:`sim.model.compaction`), take the
friction angle through one term, :func:`friction_term`.
"""

import math

import numpy as np
from scipy.optimize import brentq, minimize_scalar

THETA_DENSEST = 60.0  # deg, hexagonal packing (Sec. 4.5)
_TAN30_SQ_HALF = 0.5 * math.tan(math.radians(30.0)) ** 2
THETA_DOMAIN_MIN = math.degrees(math.asin(math.sqrt(_TAN30_SQ_HALF)))  # 24.09 deg


def spring_stiffness(k_a, theta_deg):
    """Inter-layer spring of Eq. (4-5, 4-14): ``s = 2 k_A sin^2(theta)`` (N/m per m^2).

    k_a : float  N/m per m^2, unit-area rigidity;  theta_deg : float or ndarray  deg
    """
    if np.ndim(theta_deg) == 0:  # libm's sin for one value, numpy's for arrays (each as before)
        return 2.0 * k_a * math.sin(math.radians(theta_deg)) ** 2
    return 2.0 * k_a * np.sin(np.radians(theta_deg)) ** 2


def density_ratio(theta_deg):
    """Particle-to-bulk density ratio R of Eq. (4-25) at structure angle theta.

    Parameters
    ----------
    theta_deg : float or ndarray  deg, in [THETA_DOMAIN_MIN, 90)

    Returns
    -------
    float or ndarray  (1)
    """
    th = np.radians(np.asarray(theta_deg, dtype=float))
    nx = 20.0 / (4.0 * np.cos(th))
    ny = 20.0 / (1.0 + 2.0 * np.cos(th) * math.sin(math.radians(60.0)))
    nz = 20.0 / (1.0 + np.sqrt(np.maximum(np.sin(th) ** 2 - _TAN30_SQ_HALF, 0.0)))
    r = 1000.0 / (nx * ny * nz * math.pi / 6.0)
    return float(r) if np.ndim(r) == 0 else r


RATIO_DENSEST = density_ratio(THETA_DENSEST)  # 1.5714
THETA_LOOSEST = float(
    minimize_scalar(lambda t: -density_ratio(t), bounds=(THETA_DOMAIN_MIN, THETA_DENSEST),
                    method="bounded", options={"xatol": 1e-10}).x
)  # 31.97 deg: the loosest packing on the physical branch
RATIO_LOOSEST = density_ratio(THETA_LOOSEST)  # 2.6748


def structure_angle_from_ratio(ratio):
    """Solve Eq. (4-26) for theta (deg) given the particle/bulk density ratio.

    Raises ValueError with the solvable range when ``ratio`` is outside
    [RATIO_DENSEST, RATIO_LOOSEST].
    """
    if not (RATIO_DENSEST <= ratio <= RATIO_LOOSEST):
        raise ValueError(
            f"particle/bulk density ratio must be in [{RATIO_DENSEST:.4f}, {RATIO_LOOSEST:.4f}] "
            f"for Eq. (4-26) to have a structure angle, got {ratio:.4g}"
        )
    if ratio == RATIO_DENSEST:
        return THETA_DENSEST
    if ratio == RATIO_LOOSEST:
        return THETA_LOOSEST
    return brentq(lambda t: density_ratio(t) - ratio, THETA_LOOSEST, THETA_DENSEST, xtol=1e-12)


#: the friction angle's reference, tan 25 deg (the campaign's base material; :func:`friction_term`)
FRICTION_REF = math.tan(math.radians(25.0))


def friction_term(friction_angle):
    """tan(friction) - tan(25 deg): how the densest state and the packing rule take the friction angle."""
    return np.tan(np.radians(friction_angle)) - FRICTION_REF


def densest_bulk_density(particle_density):
    """Bulk density of the model's densest packing (theta = 60 deg), kg/m^3."""
    return particle_density / RATIO_DENSEST
