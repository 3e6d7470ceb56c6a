"""The DEM twin of a scene: the chain a ``[dem]`` table describes (its fill and its layer spring).

A scene may carry the ``[dem]`` table of ``yade_scripts/scenes/``: the same file then
drives ``sim run`` and the YADE scripts. :func:`twin_fill` gives the height the YADE
deposit reaches (the measured fill, or the packing rule fitted on the project's DEM
deposits) and its overall solid fraction; :func:`twin_rigidity` the layer spring.

Layer spring (:func:`twin_rigidity`): it follows from the DEM's linear contact law by
the affine (uniform-strain) estimate of a random isotropic packing of solid fraction phi
with Z contacts per sphere, normal stiffness k_n = E r and tangential k_t = nu k_n
(YADE's ViscElMat): per unit area, for layers of thickness h,
``s = M / h``, ``M = c (3 Z phi / (pi d)) (k_n / 5 + 2 k_t / 15)`` (constrained modulus).
Assumptions: every contact deforms with the mean strain (no rearrangement, no
sliding), isotropic contact normals. The DEM's own gravity-step test finds its bed
about twice as stiff as this estimate (walls brace it), so ``c`` =
:data:`TWIN_STIFFNESS_CORRECTION` (measured, 1.84-1.99) makes the twin as stiff as the
DEM; ``c = 1`` is the bare affine estimate.

Wall spring (:func:`twin_wall_stiffness`, the Jenkins wall's elastic part, sim.model.wall):
the DEM's wall contacts in shear, ``k_ws = N_A k_t`` (Pa/m) with ``k_t = nu k_n``, ``k_n = E r``
and ``N_A`` wall contacts per m^2 of wall, :data:`TWIN_WALL_CONTACTS` / d^2 (measured).
"""

import math

from sim.model.packing import friction_term

#: DEM twins: poured solid fraction and coordination number when the scene gives none
TWIN_SOLID_FRACTION = 0.58
TWIN_COORDINATION = 4.1
#: YADE's defaults of the [dem] keys the chain uses (yade_scripts/dem_params.py)
DEM_DEFAULTS = {"particle_diameter": 0.005, "young": 1.0e7, "poisson": 0.25, "en": 0.5}
#: the YADE scripts' defaults of the other keys a twin needs (dem_params.SCHEMA): a twin whose
#: file leaves them out describes the same DEM run as the scripts make from it
YADE_DEFAULTS = {"bin.diameter": 0.055, "bin.height": 0.086, "material.particle_density": 1439.0,
                 "material.friction_angle": 25.0, "excitation.frequency": 30.0}

#: the DEM's own stiffness over the affine estimate: the unloading modulus of the gravity-step test
#: (yade_scripts/stiffness.py, validation/data/yade/stiffness/) is 1.99 (r27) and 1.84 (r20) times
#: twin_modulus(..., correction=1): the walls brace the DEM bed (they took 65-71 % of the added
#: weight), which a per-area chain can only carry as a stiffer spring
TWIN_STIFFNESS_CORRECTION = 1.91

#: the DEM's sphere-wall contacts per d^2 of wall below the surface band, at rest before shaking:
#: 0.49-0.61 over the stored runs (``yade/before/wall_contacts`` of validation/data/yade, bands more
#: than 2 d below the surface; bins D/d 8-16, friction 15-35 deg, E 1e7-1e8 Pa), mean 0.54
TWIN_WALL_CONTACTS = 0.54


def twin_modulus(dem, solid_fraction, coordination, correction=TWIN_STIFFNESS_CORRECTION):
    """Constrained modulus M (Pa) of the DEM packing: the affine estimate (module doc) x ``correction``."""
    d = dem["particle_diameter"]
    kn = dem["young"] * 0.5 * d
    kt = dem["poisson"] * kn
    return correction * 3.0 * coordination * solid_fraction / (math.pi * d) * (kn / 5.0 + 2.0 * kt / 15.0)


def twin_wall_stiffness(dem, contacts=TWIN_WALL_CONTACTS):
    """Shear stiffness k_ws (Pa/m) of the DEM bed's contact with its wall: N_A nu E r (module doc)."""
    d = dem["particle_diameter"]
    return contacts / (d * d) * dem["poisson"] * dem["young"] * 0.5 * d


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
