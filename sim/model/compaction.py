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
  scaled by ``min(1, (eps / eps_ref)^n)``, eps = (f_max - f_min) / (2 s h) the layer's
  cyclic strain amplitude over the drive cycle (s the spring, h the layer), the amplitude
  function of high-cycle accumulation models (Wichtmann, Niemunis & Triantafyllidis
  2005: accumulated strain proportional to the squared strain amplitude, n = 2;
  ``compaction.strain_exponent``). The shipped n is the fit's on the DEM runs
  (validation/compaction_fit.py, whose grid holds n = 0.5, 1 and 2): the stiff beds at
  Gamma 1 settle alike at E 5e7 and 1e8 Pa, which n = 2 cannot give. The stress
  ratio X cannot see the grains' stiffness: the DEM bed of E 5e7 Pa at Gamma 1 settles a
  quarter of the E 1e7 Pa bed's, its whole curve scaled down (the rate from the first
  cycles, not a delay), while at Gamma 2, where the bed flies and lands, the two are
  close; a chain strains 5 times less in the stiffer bed under the same load, but a
  landing's strain falls only as the square root of the stiffness and stays above
  eps_ref. (Stretched kinetics: the factor multiplies the rate.)
* the flight (``compaction.flight_ref`` s_f > 0; 0 turns it off, and needs ``strain_ref``): the stiff
  beds settle less than the base bed at Gamma 1.5 as well, at 30 and at 60 Hz alike (about two
  thirds of it), and nearly as much at Gamma 2, so above lift-off the stiffness still acts and fades
  as the bed flies longer. With s_f the strain amplitude is the contact-held cycle's, eps =
  min((f_max - f_min) / 2, sigma_ref) / (s h) (a landing's overshoot above the static stress is not
  the grains' cyclic strain), and B's factor is max(min(1, (eps / eps_ref)^n), min(1, o / s_f)),
  o the share of the last drive cycle in which the spring carried no compression (the layer above
  it in flight): rearrangement by a flight and its landing, which the stiffness does not set.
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
diameter, the scale at which a layer of the chain is one layer of grains. How a DEM
twin's chain is built from its [dem] table (fill, layer spring) is :mod:`sim.model.twin`;
its names are re-exported here for the callers that import them from this module.
"""

import math

import numpy as np

from sim.model.wall import janssen_vertical_stress
from sim.model.packing import FRICTION_REF, friction_term  # noqa: F401  FRICTION_REF re-exported
from sim.model.twin import (  # noqa: F401  re-exported: the DEM twin's construction, formerly here
    DEM_DEFAULTS,
    DEPOSIT_FRACTION,
    MEASURED_FILL_NOTE,
    MEASURED_FRACTION_RANGE,
    RULE_FRACTION,
    RULE_FRICTION_SLOPE,
    SURFACE_LOSS,
    TWIN_COORDINATION,
    TWIN_SOLID_FRACTION,
    TWIN_STIFFNESS_CORRECTION,
    WALL_LOSS,
    YADE_DEFAULTS,
    rule_fill,
    twin_count,
    twin_fill,
    twin_fill_notes,
    twin_modulus,
    twin_rigidity,
)

#: kinetics names -> kernel code (``sim.model.laws.compaction.Params.kinetics``)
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
    return janssen_vertical_stress(scene, chain.thickness, chain.material["bulk_density"], scene.get("model.g", 9.81))


#: the shipped calibration (``[compaction]`` defaults): the fit on every stored YADE run by
#: validation/compaction_fit.py (the kinetics node of its grid; DENSEST the densest state), judged by
#: leaving out each group of runs (validation/report/compaction.md)
CALIBRATION = {
    "kinetics": "knight-rate",
    "tau0": 1.0,
    "x0": 0.2,
    "shape": 0.3,
    "x1": 0.8,
    "strain_ref": 4e-05,
    "strain_exponent": 1.0,
    "flight_ref": 1.2,
    "janssen": False,
}

#: :func:`densest_fraction`: phi_inf = fraction + friction_slope (tan(friction) - tan 25 deg)
#: + restitution_slope (en - restitution_ref), fitted with the rate parameters on every stored DEM
#: run by validation/compaction_fit.py (its cross-validation: validation/report/compaction.md)
DENSEST = {"fraction": 0.60453, "friction_slope": 0.032718,
           "restitution_ref": 0.5, "restitution_slope": -0.009881}

#: model options a scene that says only ``consolidation = "compaction"`` gets (those the
#: calibration used): layers that can lift off, contact dashpots of restitution en
IMPLIED_MODEL = {"contact": "unilateral", "damping": "viscous", "damping_reference": "relative"}
#: the largest drive frequency over the bed's fundamental (the DEM twin's, sim.model.eigen) among the DEM runs
#: the calibration was fitted on (the deep r20 bed at 30 Hz; the others 0.03-0.40, tests/test_compaction_report.py
#: recomputes it): every DEM bed moved with its floor. A column driven above its fundamental moves less than its
#: floor, and the cyclic stress of its springs, which drives the law, is of a kind no DEM run checked; such a
#: scene is warned about (:func:`drive_ratio_note`; validation/report/wheat_bin.md: the measured wheat bin)
CALIBRATED_DRIVE_RATIO = 0.43


def drive_ratio_note(chain, f_drive):
    """The warning of a drive above the range the law was calibrated in (:data:`CALIBRATED_DRIVE_RATIO`), or None."""
    from sim.model.eigen import natural_modes

    if not f_drive > 0:
        return None
    f1 = math.sqrt(natural_modes(chain.mass, chain.stiffness, 1, vectors=False, ground=chain.ground)
                   .omega2[0]) / (2 * math.pi)
    if f_drive <= CALIBRATED_DRIVE_RATIO * f1:
        return None
    return (f"`model.consolidation` = \"compaction\": the drive ({f_drive:g} Hz) is {f_drive / f1:.3g} times the "
            f"column's fundamental ({f1:.4g} Hz); the law was calibrated on DEM beds driven at most "
            f"{CALIBRATED_DRIVE_RATIO:g} times theirs, which moved with their floor: this column moves less than "
            "its floor, and its settlement is an extrapolation (validation/report/wheat_bin.md)")


#: the wall a DEM twin (a scene with [dem] and ``bin.diameter``) gets with the law: the calibration's.
#: The DEM's bin wall is frictional, and a Jenkins wall (sim.model.wall; its spring the DEM's wall
#: contacts in shear, sim.model.twin.twin_wall_stiffness) comes closer to the DEM's deep narrow bed,
#: but each twin fitted and cross-validated on its own grid, the twin without a wall predicts the
#: held-out runs better on average (validation/report/compaction.md, "The twin's wall"):
#: the calibration is the wall-less twin's, and ``model.wall = "jenkins"`` is the option
TWIN_WALL = "none"
#: restitution of the layer contacts when the scene has no ``dem.en`` (the DEM runs' value)
DEFAULT_RESTITUTION = 0.5
