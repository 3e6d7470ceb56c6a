"""Compaction by vibration: a per-layer rate law driven by the chain's own stress cycling.

The thesis' wedge-in rule (closure = amplitude difference of adjacent layers) is
refuted by the project's DEM runs (it settles 95-97 % less than YADE). The DEM's
compaction is rearrangement: fast in the first cycles, then ever slower, toward a
densest state; at the same peak floor acceleration Gamma it goes with the NUMBER OF
CYCLES, not with time or with the stroke (the 15 / 30 / 60 Hz runs at one Gamma).
``model.consolidation = "compaction"`` therefore evolves, for the material below each
layer (spring i), its closure q_i (m; the settlement is the sum) by

* the drive: the cyclic stress ratio of the spring over the last drive cycle,
  ``X_i = (f_max - f_min) / (2 sigma_ref,i)``, with f the spring's force (the chain's
  own dynamics: depth, resonance of the bed, loss of contact and the impact after a
  flight all act through it) and sigma_ref the static vertical stress there: the
  overburden the chain's springs carry (default), or Janssen's with the bin diameter
  and wall friction (``compaction.janssen``). The DEM decides against Janssen here: the
  chain's springs carry the whole dynamic load, so dividing it by Janssen's reduced
  static stress makes X grow with depth, and the tall DEM bed (fill 4 bin diameters)
  compacts less at depth, not more (held out: +34 % with Janssen, +15 % without).
  A rigid bed resting on a floor shaken at Gamma < 1 gives X = Gamma at every depth.
* the time scale, Arrhenius in the drive as Philippe & Bideau (2002) found for taps:
  ``tau(X) = tau0 exp(X0 / X)`` cycles (X0: activation stress ratio);
* the kinetics, a function of the reduced age a (cycles / tau at constant drive):
  ``knight`` (Knight et al. 1995, inverse logarithmic; the free-volume law of
  Boutreux & de Gennes 1997 in rate form)
  ``q = q_max (1 - 1 / (1 + B ln(1 + a)))``, i.e.
  ``dq/dN = (B / tau) (q_max - q)^2 / q_max exp(-q / (B (q_max - q)))``;
  or ``stretched`` (Philippe & Bideau 2002) ``q = q_max (1 - exp(-a^beta))``.
  Under a changing drive the reduced age is recovered from q and advanced by
  dN / tau(X) each cycle: exact at constant drive, monotone, never beyond q_max.
* the densest state ``q_max = h (1 - rho_0 / rho_max)`` of each layer (thickness h),
  from ``material.max_bulk_density`` (wheat: measured 890.6 kg/m^3) or, for a DEM twin,
  ``compaction.max_strain``.

X is an intensive, local quantity, so the settlement converges as the layers are
refined (tests/test_compaction.py); the DEM twins still use one layer per particle
diameter, the scale at which a layer of the chain is one layer of grains.

DEM twins (a scene with a ``[dem]`` table, :func:`twin_rigidity`): the layer spring
follows from the DEM's linear contact law by the affine (uniform-strain) estimate of
a random isotropic packing of solid fraction phi with Z contacts per sphere, normal
stiffness k_n = E r and tangential k_t = nu k_n (YADE's ViscElMat): per unit area,
for layers of thickness h,
``s = M / h``, ``M = c (3 Z phi / (pi d)) (k_n / 5 + 2 k_t / 15)`` (constrained modulus).
Assumptions: every contact deforms with the mean strain (no rearrangement, no
sliding), isotropic contact normals. The DEM's own gravity-step test finds its bed
about twice as stiff as this estimate (walls brace it), so ``c`` =
:data:`TWIN_STIFFNESS_CORRECTION` (measured, 1.84-1.99) makes the twin as stiff as the
DEM; ``c = 1`` is the bare affine estimate.
"""

import math

import numpy as np

from sim.loads.pressure import janssen, lateral_ratio

#: kinetics names -> kernel code (``Params.comp_kinetics``)
KINETICS = {"knight": 0, "stretched": 1}


def closed_form(kinetics, shape, qmax, reduced_age):
    """Closure (same unit as ``qmax``) after ``reduced_age`` = cycles / tau at constant drive."""
    a = np.asarray(reduced_age, float)
    if kinetics == "knight":
        return qmax * (1.0 - 1.0 / (1.0 + shape * np.log1p(a)))
    return qmax * (1.0 - np.exp(-(a ** shape)))


def time_scale(tau0, x0, ratio):
    """tau(X) = tau0 exp(X0 / X) in cycles (inf at X = 0)."""
    with np.errstate(divide="ignore", over="ignore"):
        return tau0 * np.exp(x0 / np.asarray(ratio, float))


def restitution_damping_ratio(en):
    """Damping ratio of a linear spring-dashpot contact of normal restitution en (YADE ViscElMat)."""
    if en >= 1.0:
        return 0.0
    if en <= 0.0:
        return 1.0
    ln = math.log(en)
    return -ln / math.sqrt(math.pi**2 + ln * ln)


#: the DEM's own stiffness over the affine estimate: the unloading modulus of the gravity-step test
#: (yade_scripts/stiffness.py, validation/data/yade/stiffness/) is 1.99 (r27) and 1.84 (r20) times
#: twin_modulus(..., correction=1): the walls brace the DEM bed (they took 65-71 % of the added
#: weight), which a per-area chain can only carry as a stiffer spring
TWIN_STIFFNESS_CORRECTION = 1.91


def twin_modulus(dem, solid_fraction, coordination, correction=TWIN_STIFFNESS_CORRECTION):
    """Constrained modulus M (Pa) of the DEM packing: the affine estimate (module doc) x ``correction``."""
    d = dem["particle_diameter"]
    kn = dem["young"] * 0.5 * d
    kt = dem["poisson"] * kn
    return correction * 3.0 * coordination * solid_fraction / (math.pi * d) * (kn / 5.0 + 2.0 * kt / 15.0)


def twin_rigidity(dem, solid_fraction, coordination, thickness, theta_deg):
    """k_A (N/m per m^2) such that the layer spring 2 k_A sin^2(theta) is M / h (M: :func:`twin_modulus`)."""
    s = twin_modulus(dem, solid_fraction, coordination) / thickness
    return s / (2.0 * math.sin(math.radians(theta_deg)) ** 2)


#: overall solid fraction of a poured DEM bed up to its measured surface (mean top of the central
#: spheres, as the YADE scripts measure settlement), relative to its bulk fraction phi:
#: phi_o = phi (1 - A d/D)(1 - B d/H), the looser layers at the wall and under the surface.
#: A, B from the project's three stored deposits (r27, r20, tall: phi_o / 0.58 = 0.8747, 0.8310,
#: 0.8864 measured; this form gives 0.8747, 0.8301, 0.8864)
WALL_LOSS, SURFACE_LOSS = 1.145, 0.458
#: yade_scripts' sphere count for a target fill h: 0.57 pi R^2 h / <V> (dem_params.particle_count)
DEPOSIT_FRACTION = 0.57


def twin_fill(data):
    """(fill height H in m, overall solid fraction phi_o) that the DEM deposit of a twin reaches.

    ``data``: the scene as nested dicts (``scene.data``), with [dem] and [bin].
    The YADE scripts pour ``dem.count`` spheres, or as many as fill ``dem.fill_height``
    (else ``bin.height``) at a solid fraction of 0.57; the poured bed is looser at the
    wall and under the surface, so it stands higher: H = N <V> / (phi_o pi R^2) with
    phi_o = phi (1 - A d / D)(1 - B d / H), which is linear in H.
    """
    dem, mat = data["dem"], data.get("material", {})
    d, spread = dem.get("particle_diameter", DEM_DEFAULTS["particle_diameter"]), dem.get("size_spread", 0.07)
    radius = 0.5 * data["bin"]["diameter"]
    mean_vol = math.pi / 6.0 * d**3 * (1.0 + spread * spread)
    count = dem.get("count")
    if count is None:
        target = dem.get("fill_height") or data["bin"]["height"]
        count = max(10, round(DEPOSIT_FRACTION * math.pi * radius**2 * target / mean_vol))
    phi = mat.get("solid_fraction", TWIN_SOLID_FRACTION)
    solid_height = count * mean_vol / (math.pi * radius**2)
    # H phi_o = solid height with phi_o = phi (1 - A d/D)(1 - B d/H): H = solid / (phi (1 - A d/D)) + B d
    fill = solid_height / (phi * (1.0 - WALL_LOSS * d / (2.0 * radius))) + SURFACE_LOSS * d
    return fill, solid_height / fill


def reference_stress(scene, chain):
    """sigma_ref (Pa) of each spring: Janssen's vertical stress at its depth, or the overburden.

    Spring i carries layers 0..i; its depth below the surface is the sum of their
    thicknesses. Janssen: sigma_v = p_h0 / K with the wall friction ``material.
    wall_friction`` (default tan of ``dem.wall_friction_angle`` or of the internal
    friction angle) and K by ``loads.k_method`` / ``loads.lateral_ratio``.
    """
    comp = scene.section("compaction")
    overburden = chain.overburden
    if not comp["janssen"] or "diameter" not in scene.section("bin"):
        return overburden.copy()
    mat = scene.section("material")
    phi = mat.get("friction_angle", 25.0)
    loads = scene.section("loads")
    k = loads.get("lateral_ratio") or lateral_ratio(phi, loads.get("k_method", "rankine"))
    mu = mat.get("wall_friction")
    if mu is None:
        mu = math.tan(math.radians(scene.get("dem.wall_friction_angle") or phi))
    depth = np.cumsum(chain.thickness)
    g = scene.get("model.g", 9.81)
    return janssen(depth, chain.material["bulk_density"], scene.get("bin.diameter"), k, mu, g) / k


#: the shipped calibration (``[compaction]`` defaults): fitted to the stated subset of the
#: stored YADE runs by validation/compaction_report.py (see its page for the fit)
CALIBRATION = {
    "kinetics": "stretched",
    "tau0": 1.0,
    "x0": 1.953,
    "shape": 0.3796,
    "x1": 0.9259,
    "max_strain": 0.08794,
    "janssen": False,
}

#: model options a scene that says only ``consolidation = "compaction"`` gets (those the
#: calibration used): layers that can lift off, contact dashpots of restitution en
IMPLIED_MODEL = {"contact": "unilateral", "damping": "viscous", "damping_reference": "relative"}
#: restitution of the layer contacts when the scene has no ``dem.en`` (the DEM runs' value)
DEFAULT_RESTITUTION = 0.5
#: DEM twins: poured solid fraction and coordination number when the scene gives none
TWIN_SOLID_FRACTION = 0.58
TWIN_COORDINATION = 4.1
#: YADE's defaults of the [dem] keys the chain uses (yade_scripts/dem_params.py)
DEM_DEFAULTS = {"particle_diameter": 0.005, "young": 1.0e7, "poisson": 0.25, "en": 0.5}
#: the YADE scripts' defaults of the other keys a twin needs (dem_params.SCHEMA): a twin whose
#: file leaves them out describes the same DEM run as the scripts make from it
YADE_DEFAULTS = {"bin.diameter": 0.055, "bin.height": 0.086, "material.particle_density": 1439.0,
                 "material.friction_angle": 25.0, "excitation.frequency": 30.0}
