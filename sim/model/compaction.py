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
  or ``stretched`` (Philippe & Bideau 2002) ``q = q_max (1 - exp(-a^beta))``;
  or ``knight-rate``: knight's form with the drive acting on the rate of the logarithm,
  ``B exp(-X0 / X)`` in place of B, and tau = tau0: a slow drive then creeps
  logarithmically from the first cycle (as the DEM beds do at Gamma 0.5: a third of
  their 3 s settlement within the first 5 cycles) instead of waiting tau0 exp(X0 / X)
  cycles, and a strong one saturates within tens of cycles.
  Under a changing drive the reduced age is recovered from q and advanced by
  dN / tau(X) each cycle: exact at constant drive, monotone, never beyond q_max.
* the strain amplitude (``compaction.strain_ref`` eps_ref > 0; 0 turns it off): B is
  scaled by ``min(1, (eps / eps_ref)^2)``, eps = (f_max - f_min) / (2 s h) the layer's
  cyclic strain amplitude over the drive cycle (s the spring, h the layer), the amplitude
  function of high-cycle accumulation models (Wichtmann, Niemunis & Triantafyllidis
  2005: accumulated strain proportional to the squared strain amplitude). The stress
  ratio X cannot see the grains' stiffness: the DEM bed of E 5e7 Pa at Gamma 1 settles a
  quarter of the E 1e7 Pa bed's, its whole curve scaled down (the rate from the first
  cycles, not a delay), while at Gamma 2, where the bed flies and lands, the two are
  close; a chain strains 5 times less in the stiffer bed under the same load, but a
  landing's strain falls only as the square root of the stiffness and stays above
  eps_ref. (Stretched kinetics: the factor multiplies the rate.)
* the densest state ``q_max = h (1 - rho_0 / rho_max)`` of each layer (thickness h),
  from ``material.max_bulk_density`` (wheat: measured 890.6 kg/m^3); without it, from
  the densest solid fraction the bed can reach, ``q_max = h (1 - phi_0 / phi_inf)`` with
  phi_0 = bulk_density / particle_density the bed's own initial fraction and phi_inf =
  ``compaction.densest_fraction`` (default :func:`densest_fraction` of the material).
  The DEM decides for a densest fraction over a fixed strain: a narrow bin's poured bed
  is looser (its wall layer), and it settles more, in proportion (r20 against r27 at the
  same drive: 1.38 times the relative settlement; the room 1 - phi_0 / phi_inf: 1.3-1.4
  times); a tall bed, denser as poured, settles less in proportion. ``compaction.
  max_strain`` still fixes q_max / h directly.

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

from sim.model.janssen import janssen, lateral_ratio

#: kinetics names -> kernel code (``Params.comp_kinetics``)
KINETICS = {"knight": 0, "stretched": 1, "knight-rate": 2}


def densest_fraction(friction_angle, restitution, params=None):
    """phi_inf: the densest overall solid fraction of a vibrated bed of this material (calibrated).

    ``friction_angle`` (deg, internal = wall) and ``restitution`` (normal, en) of the
    grains, scalars or arrays. ``params``: ``fraction``, ``friction_slope`` and
    ``restitution_slope`` in place of :data:`DENSEST`'s (a fit tries its own). See
    :data:`DENSEST` for the form and the runs that fixed it.
    """
    d = dict(DENSEST, **(params or {}))
    return (d["fraction"] + d["friction_slope"] * friction_term(friction_angle)
            + d["restitution_slope"] * (np.asarray(restitution) - d["restitution_ref"]))


def friction_term(friction_angle):
    """tan(friction) - tan(25 deg): how the densest state and the packing rule take the friction angle."""
    return np.tan(np.radians(friction_angle)) - FRICTION_REF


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
#: spheres, as the YADE scripts measure settlement): the packing rule
#: phi_o = phi(friction) (1 - A d/D)(1 - B d/H), the looser layers at the wall and under the surface,
#: phi(friction) = RULE_FRACTION + RULE_FRICTION_SLOPE (tan(friction) - tan 25 deg).
#: Least squares over the 15 deposits of validation/data/yade (bins D/d 8-16, fills 62-294 mm,
#: friction 15-35 deg, restitution 0.3-0.8, E 1e7 and 5e7 Pa, seeds 1-3): rms 0.9 %, worst -2.5 %
#: (restitution 0.8, which pours denser: one deposit, so no restitution term); the former rule
#: (phi 0.58, A 1.145, B 0.458, from three deposits) is off by 1.6 % rms, 3.9 % worst, on them
WALL_LOSS, SURFACE_LOSS = 0.7598, 0.6285
RULE_FRACTION, RULE_FRICTION_SLOPE = 0.5612, -0.0647
#: yade_scripts' sphere count for a target fill h: 0.57 pi R^2 h / <V> (dem_params.particle_count)
DEPOSIT_FRACTION = 0.57


def twin_fill(data):
    """(fill height H in m, overall solid fraction phi_o) of a twin's DEM bed.

    ``data``: the scene as nested dicts (``scene.data``), with [dem] and [bin].
    The YADE scripts pour ``dem.count`` spheres, or as many as fill ``dem.fill_height``
    (else ``bin.height``) at a solid fraction of 0.57. When the scene gives the fill the
    DEM bed was measured at, ``dem.measured_fill`` (its surface height at rest before
    shaking), the twin stands that high and phi_o follows from the count. Otherwise the
    packing rule: the poured bed is looser at the wall and under the surface, so it
    stands higher, H = N <V> / (phi_o pi R^2) with phi_o = phi (1 - A d / D)(1 - B d / H),
    which is linear in H (:func:`rule_fill`).
    """
    measured = data["dem"].get("measured_fill")
    fill = measured if measured is not None else rule_fill(data)
    return fill, _solid_height(data) / fill


def twin_count(data):
    """Sphere count of a twin's DEM bed: ``dem.count``, else what the YADE scripts pour."""
    dem = data["dem"]
    if dem.get("count") is not None:
        return dem["count"]
    target = dem.get("fill_height") or data["bin"]["height"]
    return max(10, round(DEPOSIT_FRACTION * math.pi * (0.5 * data["bin"]["diameter"]) ** 2 * target
                         / _mean_volume(dem)))


def _mean_volume(dem):
    d, spread = dem.get("particle_diameter", DEM_DEFAULTS["particle_diameter"]), dem.get("size_spread", 0.07)
    return math.pi / 6.0 * d**3 * (1.0 + spread * spread)


def _solid_height(data):
    """Height (m) the twin's spheres would fill at a solid fraction of 1."""
    return twin_count(data) * _mean_volume(data["dem"]) / (math.pi * (0.5 * data["bin"]["diameter"]) ** 2)


def rule_fill(data):
    """The packing rule's fill height (m) of a twin's bed: H phi_o = solid height (module constants)."""
    d = data["dem"].get("particle_diameter", DEM_DEFAULTS["particle_diameter"])
    mat = data.get("material", {})
    phi = mat.get("solid_fraction")
    if phi is None:
        phi = RULE_FRACTION + RULE_FRICTION_SLOPE * float(
            friction_term(mat.get("friction_angle", YADE_DEFAULTS["material.friction_angle"])))
    # H phi_o = solid height with phi_o = phi (1 - A d/D)(1 - B d/H): H = solid / (phi (1 - A d/D)) + B d
    return _solid_height(data) / (phi * (1.0 - WALL_LOSS * d / data["bin"]["diameter"])) + SURFACE_LOSS * d


#: a measured fill whose overall solid fraction (count over fill) is outside this range
#: contradicts the count: no poured or vibrated bed of spheres is that loose or that dense
MEASURED_FRACTION_RANGE = (0.40, 0.66)
#: a measured fill this far from the packing rule's is reported (the twin uses the measured one)
MEASURED_FILL_NOTE = 0.03


def twin_fill_notes(data):
    """Warnings about a twin whose measured fill departs from the packing rule (empty when none)."""
    dem = data.get("dem", {})
    if "measured_fill" not in dem or "diameter" not in data.get("bin", {}):
        return []
    rule = rule_fill(data)
    measured = dem["measured_fill"]
    if abs(measured - rule) <= MEASURED_FILL_NOTE * rule:
        return []
    count = twin_count(data)
    return [f"the DEM twin stands at the measured fill `dem.measured_fill` = {measured * 1e3:.1f} mm (overall solid "
            f"fraction {twin_fill(data)[1]:.3f}), not at the packing rule's {rule * 1e3:.1f} mm for {count} spheres "
            f"({(measured / rule - 1) * 100:+.1f} %)"]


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


#: the shipped calibration (``[compaction]`` defaults): the fit on every stored YADE run by
#: validation/compaction_fit.py (the kinetics node of its grid; DENSEST the densest state), judged by
#: leaving out each group of runs (validation/report/compaction.md)
CALIBRATION = {
    "kinetics": "knight-rate",
    "tau0": 1.0,
    "x0": 0.1,
    "shape": 0.3,
    "x1": 0.8,
    "strain_ref": 3e-05,
    "janssen": False,
}

#: the friction angle's reference, tan 25 deg (the campaign's base material; :func:`friction_term`)
FRICTION_REF = math.tan(math.radians(25.0))
#: :func:`densest_fraction`: phi_inf = fraction + friction_slope (tan(friction) - tan 25 deg)
#: + restitution_slope (en - restitution_ref), fitted with the rate parameters on every stored DEM
#: run by validation/compaction_fit.py (its cross-validation: validation/report/compaction.md)
DENSEST = {"fraction": 0.60202, "friction_slope": 0.017295,
           "restitution_ref": 0.5, "restitution_slope": -0.035894}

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
