"""Scene schema: every key, its type, range, default, unit and when it is required.

A scene is a TOML document (SI units). The loader (:mod:`sim.scene.load`) checks
each value once, here at the edge: type, finiteness, range, allowed names; unknown
keys are refused with the nearest valid name; a key is required only when the
components the scene selects need it (``required`` is a predicate on the scene).
"""

from dataclasses import dataclass
from typing import Any, Callable

from sim.core.observables import LAYER_OBSERVABLES


@dataclass(frozen=True)
class Key:
    """One scene key.

    kind : "float" | "int" | "str" | "bool" | "floats" (float or list of floats)
           | "strs" (list of strings) | "dt" (float or "auto")
    lo, hi : numeric range; ``lo_open``/``hi_open`` make an end exclusive.
    choices : allowed strings.
    required : predicate ``f(scene) -> bool``; None means optional.
    default : value used when absent (None: absent stays absent).
    needs : which components need the key, in words (``required`` cannot be printed);
            also the conditions the loader's cross-checks impose. Empty: optional.
    """

    kind: str
    unit: str = ""
    doc: str = ""
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple = ()
    default: Any = None
    required: Callable | None = None
    min_len: int = 0
    needs: str = ""


def _get(scene, dotted):
    node = scene
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def _is(dotted, *values):
    return lambda s: _get(s, dotted) in values


def _material_form(s):
    return "chain" not in s


def _all(*preds):
    return lambda s: all(p(s) for p in preds)


def _none_of(*dotted):
    return lambda s: all(_get(s, d) is None for d in dotted)


def _not_twin(s):
    """Not a DEM twin: the scene carries no [dem] table of the YADE scripts."""
    return "dem" not in s


_needs_friction = _all(_material_form, _is("model.damping", "friction", "coulomb"))
_excited = lambda s: _get(s, "excitation.type") not in (None, "none")  # noqa: E731

DAMPING = ("none", "viscous", "friction", "coulomb", "modal")
RECORDABLE = tuple(LAYER_OBSERVABLES)  # the kernel's registry (sim.core.state)
#: the largest stiffness a scene may give (k_A, a chain's springs, the wall's): far above any solid (steel
#: layers of 1 mm: about 2e14 N/m per m^2), and low enough that the eigensolvers of the modes, the modal
#: damping and the step's bound stay finite (beyond about 1e100 they fail, and a run would take years)
STIFFNESS_MAX = 1e20

SCHEMA: dict[str, dict[str, Key] | Key] = {
    "name": Key("str", doc="scene name, stored in every history (default: the file name without .toml)"),
    "description": Key("str", doc="free text, listed by `sim scenes`"),
    "bin": {
        "diameter": Key("float", "m", "inside diameter of the (cylindrical) bin; the per-unit-area chain "
                        "does not use it (see the notes of docs/keys.md)", lo=0, lo_open=True),
        "height": Key("float", "m", "fill depth Y0: height of the grain surface above the floor at rest, before "
                       "vibration (Table 4-1: 292 mm)", lo=0, lo_open=True, required=_material_form,
                       needs="material form (no [chain])"),
    },
    "material": {
        "particle_density": Key("float", "kg/m^3", "density of one kernel (solid, no voids); with bulk_density it "
                                "gives the structure angle (Eq. 4-24..4-26) and the densest packing",
                                lo=0, lo_open=True,
                                required=_all(_material_form, _none_of("material.structure_angle")),
                                needs="material form without `material.structure_angle`; also "
                                "consolidation without `material.max_bulk_density`"),
        "bulk_density": Key("float", "kg/m^3", "bulk density as filled, before vibration; each layer's mass per m^2 is "
                            "bulk_density x layer thickness (DEM twin: default particle_density x "
                            "solid_fraction)", lo=0, lo_open=True, required=_all(_material_form, _not_twin),
                            needs="material form (no [chain]) without [dem]"),
        "solid_fraction": Key("float", "", "DEM twin: solid fraction of the poured packing, when bulk_density is "
                              "absent (default 0.58: the central solid fraction of the project's stored YADE "
                              "deposits, 0.580 and 0.570)", lo=0.2, hi=0.74),
        "coordination_number": Key("float", "", "DEM twin: contacts per sphere of the poured packing, for the "
                                   "layer stiffness from the contact law (default 4.1: the stored r27 deposit, "
                                   "4.08)", lo=1, hi=12),
        "friction_angle": Key("float", "deg", "internal friction angle phi; sets each layer's friction capacity, "
                              "overburden x tan(phi) x sin(theta) per contact (Eq. 4-1, 4-2)", lo=0, hi=90,
                              hi_open=True, required=_needs_friction,
                              needs='`model.damping` = "friction" or "coulomb" (material form)'),
        "unit_area_rigidity": Key("float", "N/m per m^2", "inter-layer rigidity k_A: stiffness of the contact "
                                  "between two adjacent kernel layers per m^2 of cross-section (Sec. 4.5, "
                                  "wheat 6.63e5); each spring is 2 k_A sin^2(theta) (Eq. 4-5, 4-14)",
                                  lo=0, lo_open=True, hi=STIFFNESS_MAX,
                                  required=_all(_material_form, _not_twin),
                                  needs="material form (no [chain]) without [dem] (a DEM twin derives it from "
                                  "the contact law, sim.model.twin.twin_rigidity)"),
        "structure_angle": Key("float", "deg", "structure angle theta between the line joining a kernel to one it "
                               "rests on and the horizontal (Fig. 4-1b); omit to derive it from particle_density / "
                               "bulk_density (Eq. 4-26: 56.1 deg for 1439/798)",
                               lo=0, hi=90, lo_open=True, hi_open=True),
        "max_bulk_density": Key("float", "kg/m^3", "densest bulk density vibration can reach; it caps the wedge-in "
                                "closure (default: Eq. 4-26 at theta = 60 deg; measured 890.6 for wheat, Sec. 4.5)",
                                lo=0, lo_open=True),
        "wall_stiffness": Key("float", "Pa/m", "shear stiffness of the grain's contact with the bin wall before it "
                              "slips: wall shear stress per metre of displacement relative to the wall; each layer "
                              "is held to the container by 4 le k / D per m^2 of cross-section (sim.model.wall)",
                              lo=0, lo_open=True, hi=STIFFNESS_MAX,
                              required=lambda s: _is("model.wall", "elastic", "jenkins")(s) and "dem" not in s,
                              needs='`model.wall` = "elastic" or "jenkins" (with `bin.diameter`); a DEM twin '
                                    "(a [dem] table) defaults to its wall contacts' shear stiffness, "
                                    "N_A nu E r (sim.model.twin)"),
        "stiffness_law": Key("str", "", "how the layer springs' stiffness varies with depth: uniform (the thesis, "
                             "every spring 2 k_A sin^2(theta)); stress-power, each that times (sigma / "
                             "`stiffness_reference_stress`)^`stiffness_exponent`, sigma the static vertical stress "
                             "the spring carries (Janssen's with `bin.diameter`, the overburden without): a packing "
                             "stiffens with its confining stress, Hertz-Mindlin contacts as sigma^(1/3), measured "
                             "grains and sands as sigma^(0.4-0.6) (sim.model.stiffness); absent: uniform (a scene "
                             "that does not use the law writes none of its keys)",
                             choices=("uniform", "stress-power")),
        "stiffness_exponent": Key("float", "", "exponent n of the stress-power stiffness law (Hertz-Mindlin 1/3; "
                                  "measured grains 0.4-0.6); absent: 0.5", lo=0, hi=1.5,
                                  needs='`material.stiffness_law` = "stress-power"'),
        "stiffness_reference_stress": Key("float", "Pa", "static stress at which the stress-power law's spring is "
                                          "2 k_A sin^2(theta); absent: 1000 Pa", lo=0, lo_open=True,
                                          needs='`material.stiffness_law` = "stress-power"'),
        "wall_friction": Key("float", "", "coefficient of friction mu of the bulk solid on the bin wall, for the "
                             "lateral pressure (Eq. 5-1; Table 5-1: 0.43 for wheat); default tan(friction_angle)",
                             lo=0),
    },
    "layers": {
        "count": Key("int", "", "number of layers in the fill depth; a physical choice, one kernel per layer "
                      "in the thesis, not a mesh refinement (see the notes of docs/keys.md)", lo=1,
                      hi=10_000_000, needs="material form: exactly one of `layers.count` and `layers.thickness`"),
        "thickness": Key("float", "m", "layer thickness, the alternative to count (count = round(height / thickness)); "
                          "one kernel diameter in the thesis (Table 4-1: 5 mm)", lo=0, lo_open=True,
                          needs="material form: exactly one of `layers.count` and `layers.thickness`"),
    },
    "chain": {
        "mass": Key("floats", "kg", "layer masses, top first (one value: all equal); a raw [chain] replaces "
                    "[material]/[layers] for verification problems (Sec. 6.4)", lo=0, lo_open=True,
                    required=lambda s: "chain" in s, needs="[chain] scenes"),
        "stiffness": Key("floats", "N/m", "spring below each layer, top first; the last one joins the bottom layer to "
                         "the floor (one value: all equal)", lo=0, lo_open=True, hi=STIFFNESS_MAX,
                         required=lambda s: "chain" in s,
                         needs="[chain] scenes"),
        "count": Key("int", "", "number of layers when mass and stiffness are single values (with lists: their "
                     "length)", lo=1, hi=10_000_000, needs="[chain] whose mass and stiffness are single values"),
    },
    "excitation": {
        "type": Key("str", "", "the vibration: none; sine (one frequency and amplitude); steps (a staircase of "
                     "amplitudes at one frequency, the Sec. 4.4 test protocol); sweep (the frequency moves "
                     "from f_start to f_end at one amplitude, to find resonances)",
                     choices=("none", "sine", "steps", "sweep"), default="none"),
        "frequency": Key("float", "Hz", "vibration frequency of a sine or of the steps", lo=0, lo_open=True,
                         required=_is("excitation.type", "sine", "steps"),
                         needs='`excitation.type` = "sine" or "steps"'),
        "amplitude": Key("float", "m", "displacement amplitude (half the peak-to-peak stroke) of the floor, or of the "
                         "grain surface when applied_at = top; acceleration = amplitude x (2 pi f)^2",
                         lo=0, hi=1.0, required=_is("excitation.type", "sine", "sweep"),
                         needs='`excitation.type` = "sine" or "sweep"'),
        "amplitudes": Key("floats", "m", "displacement amplitude of each step, in order (Sec. 4.4: 15 steps, "
                          "0.011 to 2.22 mm)", lo=0, hi=1.0, min_len=1, required=_is("excitation.type", "steps"),
                          needs='`excitation.type` = "steps"'),
        "hold": Key("floats", "s", "how long each step is held after its ramp (one value: every step; "
                    "Sec. 4.4 held 15 min = 900 s)", lo=0, lo_open=True, required=_is("excitation.type", "steps"),
                    needs='`excitation.type` = "steps"'),
        "ramp_time": Key("float", "s", "length of the smooth (cosine) ramp that starts the vibration from rest and "
                          "moves from one step to the next (default: 3 periods of the first frequency)", lo=0,
                          default=None),
        "f_start": Key("float", "Hz", "frequency at the start of a sweep", lo=0, lo_open=True,
                       required=_is("excitation.type", "sweep"), needs='`excitation.type` = "sweep"'),
        "f_end": Key("float", "Hz", "frequency at the end of a sweep; after sweep_time the drive stays there "
                     "(f_end below f_start sweeps down)", lo=0, lo_open=True,
                     required=_is("excitation.type", "sweep"), needs='`excitation.type` = "sweep"'),
        "sweep": Key("str", "", "how a sweep moves the frequency: linear (the same number of Hz every second) "
                      "or log (the same ratio every second: as long from 5 to 10 Hz as from 20 to 40 Hz)",
                      choices=("linear", "log"), default="linear"),
        "sweep_time": Key("float", "s", "time a sweep takes from f_start to f_end (default: run.duration)", lo=0,
                            lo_open=True),
        "gamma": Key("floats", "", "peak floor acceleration A w^2 / g, the alternative to amplitude for a sine "
                     "(as in the YADE scenes; one value)", lo=0, hi=100, min_len=1),
        "step_duration": Key("float", "s", "YADE scripts only: duration of each amplitude step", lo=0, lo_open=True),
        "applied_at": Key("str", "", "floor: the shaker moves the floor by the amplitude (base excitation, as in "
                          "the Sec. 4.4 tests); top: the amplitude is that of the grain surface (thesis "
                          "Eq. 4-15) and the floor gets the motion that produces it in steady state",
                          choices=("floor", "top"), default="floor"),
    },
    "model": {
        "contact": Key("str", "", "linear: the springs between layers also pull (the thesis); unilateral: layers "
                       "only push on each other, so they can lift off and land again (compression only)",
                       choices=("linear", "unilateral"), default="linear"),
        "gravity": Key("bool", "", "weight of the grain: the springs carry the overburden as a static preload "
                       "(false: vibration about a weightless rest state)", default=True),
        "g": Key("float", "m/s^2", "gravitational acceleration (also used for the friction overburden)", lo=0,
                 hi=100, default=9.81),
        "damping": Key("str", "", "energy loss in the grain: none; viscous (a dashpot, set by damping_ratio or "
                       "damping_coefficient); friction (the thesis' dry-friction damper as an amplitude-"
                       "dependent dashpot, Eq. 4-3); coulomb (a true stick-slip friction element of the same "
                       "capacity); modal (every natural mode damped by damping_ratio)", choices=DAMPING,
                       default="none"),
        "wall": Key("str", "", "the bin wall: none (the thesis' chain); elastic, each layer held to the container "
                    "by the grain's elastic contact with the wall, a spring of `material.wall_stiffness` "
                    "(sim.model.wall); jenkins, that spring in series with a slider that slips when its force "
                    "reaches the wall's friction capacity, 4 le mu p_h / D with Janssen's lateral pressure p_h "
                    "(Eq. 5-1; `material.wall_friction`, `loads.lateral_ratio`): the wall friction that braces a "
                    "deep bed", choices=("none", "elastic", "jenkins"), default="none"),
        "damping_reference": Key("str", "", "what a damper resists: absolute, each layer's own velocity (the thesis' "
                                 "diagonal damping matrix, Eq. 4-13); relative, the velocity of a layer against "
                                 "the one below (a dashpot beside each spring); container, each layer's velocity relative to "
                                 "the bin (floor and walls move together: wall friction)",
                                 choices=("absolute", "relative", "container"), default="absolute"),
        "restitution": Key("float", "", "viscous damping of the contacts between layers set by a coefficient of "
                           "restitution e (a DEM contact's en): c = 2 zeta(e) sqrt(s m / 2), zeta(e) = "
                           "-ln e / sqrt(pi^2 + ln^2 e) (relative dashpots)", lo=0, hi=1, lo_open=True),
        "damping_ratio": Key("float", "", "damping as a fraction of critical (0.05 = 5 %): for viscous, that of the "
                               "lowest mode (c = 2 zeta w1 m absolute, 2 zeta s / w1 relative); for modal, that "
                               "of every mode", lo=0, hi=10,
                               needs='`model.damping` = "modal"; "viscous" needs it or `model.damping_coefficient`'),
        "damping_coefficient": Key("float", "N s/m per m^2", "dashpot coefficient per m^2 of cross-section, "
                                     "the same for every layer (the alternative to damping_ratio)", lo=0,
                                     needs='`model.damping` = "viscous" without `model.damping_ratio`'),
        "friction_form": Key("str", "", "eq-4-3: the friction damper dissipates per cycle what a dry-friction "
                             "slider of the layer's capacity C would, c = 4 C / (pi w X) (Eq. 4-3); "
                             "appendix-a: the thesis program's force min(C, w^2 m X) (Appendix A; "
                             "top-prescribed sine or steps only)",
                             choices=("eq-4-3", "appendix-a"), default="eq-4-3"),
        "consolidation": Key("str", "", "settlement: wedge-in, each pair of adjacent layers closes irreversibly by "
                             "their relative vibration amplitude, up to the densest packing (Sec. 4.2, 4.3); "
                             "none, the layers never settle; compaction, the DEM-calibrated rate law of "
                             "[compaction] driven by each layer's cyclic stress ratio (sim.model.compaction)",
                             choices=("none", "wedge-in", "compaction"), default="none"),
        "transient_damping": Key("float", "", "appendix-a friction only: a damping ratio (at the drive frequency) that "
                                 "lets the start-up and step transients die out; it resists only the departure from "
                                 "the thesis' steady motion, so the steady state is unchanged (0: they never decay)",
                                 lo=0, hi=10, default=0.0),
        "closure_cap": Key("str", "", "where the densest-packing limit applies: layer, every pair of layers closes "
                           "at most to max_bulk_density; column, only the total settlement is capped (the thesis' "
                           "reading, 30 mm in Figs. 4-5..4-7)", choices=("layer", "column"), default="layer"),
        "relaxation_time": Key("float", "s", "time constant of the settlement approaching the level the present "
                               "vibration sets (0: at once)", lo=0, default=0.0),
        "amplitude_window": Key("float", "periods", "averaging time, in drive periods, of the running estimate of each "
                                "layer's vibration amplitude that friction and wedge-in use: longer is smoother, "
                                "shorter follows steps and sweeps faster", lo=0.25,
                                hi=1000, default=1.0),
        "theta_relation": Key("str", "", "how the structure angle, and with it the spring (Eq. 4-5), follows the "
                              "settlement: density (Eq. 4-26 at the new density, Ch. 4: rises toward 60 deg, "
                              "stiffer); contact (Ch. 5, Fig. 5-1: tan theta falls with the layer spacing, softer); "
                              "fixed (the thesis program)",
                              choices=("density", "contact", "fixed"), default="density"),
    },
    "compaction": {
        "kinetics": Key("str", "", "knight: q = q_max (1 - 1 / (1 + B ln(1 + a))), inverse logarithmic (Knight et al. "
                        "1995); stretched: q = q_max (1 - exp(-a^beta)) (Philippe & Bideau 2002); a = cycles / tau; "
                        "knight-rate: knight with tau = tau0 and the drive acting on the rate of the logarithm, "
                        "B exp(-X0 / X) in place of B (a slow drive creeps logarithmically from the first cycle)",
                        choices=("knight", "stretched", "knight-rate")),
        "tau0": Key("float", "cycles", "time scale tau0 of tau = tau0 exp(X0 / X) at a large stress ratio X",
                    lo=0, lo_open=True, hi=1e12),
        "x0": Key("float", "", "activation stress ratio X0 of tau = tau0 exp(X0 / X) (knight-rate: of B exp(-X0 / X))",
                  lo=0, hi=1e3),
        "shape": Key("float", "", "B (knight) or beta (stretched) of the kinetics", lo=0, lo_open=True, hi=100),
        "x1": Key("float", "", "saturation stress ratio X1: a drive X compacts at most to q_max (1 - exp(-X / X1)) "
                  "(0: to q_max at any drive)", lo=0, hi=1e3),
        "strain_ref": Key("float", "", "reference cyclic strain amplitude eps_ref: B is scaled by min(1, (eps / "
                          "eps_ref)^n), eps = (f_max - f_min) / (2 s h) the layer's strain amplitude over the drive "
                          "cycle (the amplitude function of high-cycle accumulation models, Wichtmann 2005); a stiffer "
                          "bed strains less at the same drive and compacts less (0: off)", lo=0, hi=0.1),
        "strain_exponent": Key("float", "", "exponent n of the strain amplitude factor min(1, (eps / eps_ref)^n) "
                               "(2: high-cycle accumulation's squared strain amplitude, Wichtmann 2005)",
                               lo=0, lo_open=True, hi=4),
        "flight_ref": Key("float", "", "reference open fraction s_f of the flight factor: with it the strain amplitude "
                          "is the contact-held cycle's (the force span capped at the static stress) and B's factor "
                          "is at least min(1, o / s_f), o the share of the drive cycle the spring carried no "
                          "compression (the layer above in flight; needs strain_ref; 0: off)", lo=0, hi=10),
        "max_strain": Key("float", "", "densest state as the largest volumetric strain of a layer, q_max / h (default: "
                          "1 - bulk_density / max_bulk_density when max_bulk_density is given, else "
                          "1 - phi_0 / densest_fraction)", lo=0, lo_open=True, hi=0.5),
        "densest_fraction": Key("float", "", "densest overall solid fraction phi_inf the bed reaches, used when neither "
                                "`max_strain` nor `material.max_bulk_density` is given: q_max / h = 1 - phi_0 / phi_inf, "
                                "phi_0 = bulk_density / particle_density (default: the DEM calibration for the "
                                "material's friction angle and restitution, sim.model.compaction.densest_fraction)",
                                lo=0.3, hi=0.74),
        "janssen": Key("bool", "", "take the stress ratio against Janssen's static vertical stress (bin diameter, "
                       "wall friction) instead of the overburden"),
    },
    "dem": {
        "particle_diameter": Key("float", "m", "mean sphere diameter; the twin's layer thickness", lo=2e-4, hi=0.2),
        "size_spread": Key("float", "", "relative radius spread (uniform, +-)", lo=0, hi=0.5),
        "count": Key("int", "", "YADE: number of spheres", lo=10, hi=500000),
        "fill_height": Key("float", "m", "YADE: target fill height (sets the count)", lo=0.002, hi=5.0),
        "measured_fill": Key("float", "m", "the DEM bed's measured fill: its surface height at rest before shaking; the "
                             "twin stands this high and carries `dem.count` spheres (its solid fraction follows); "
                             "without it, the packing rule of sim.model.twin.twin_fill", lo=0.002, hi=5.0),
        "young": Key("float", "Pa", "Young's modulus of the spheres (contact k_n = E r)", lo=1e4, hi=1e12),
        "poisson": Key("float", "", "tangential to normal contact stiffness ratio (YADE ViscElMat)", lo=0, hi=0.5,
                       lo_open=True),
        "en": Key("float", "", "normal restitution coefficient of the contacts", lo=0, hi=1, lo_open=True),
        "et": Key("float", "", "YADE: tangential restitution coefficient", lo=0, hi=1, lo_open=True),
        "damping": Key("float", "", "YADE: local damping while filling and resting", lo=0, hi=0.95),
        "seed": Key("int", "", "YADE: random seed of the cloud", lo=0, hi=2**31 - 1),
        "wall_friction_angle": Key("float", "deg", "wall friction angle (default: material.friction_angle)", lo=0,
                                   hi=70),
        "segments": Key("int", "", "YADE: facets around the cylinder", lo=8, hi=512),
        "timestep_factor": Key("float", "", "YADE: dt = factor x PWaveTimeStep()", lo=0, hi=1, lo_open=True),
        "cloud_fraction": Key("float", "", "YADE: solid fraction of the initial random cloud", lo=0.01, hi=0.5),
    },
    "measure": {
        name: Key("float", unit, "YADE measurements only", lo=0)
        for name, unit in (("band_height", "m"), ("wall_margin", "d"), ("floor_margin", "d"),
                           ("surface_margin", "d"), ("surface_radius_fraction", ""))
    },
    "loads": {
        "k_method": Key("str", "", "lateral to vertical pressure ratio K of `sim pressure`: rankine, "
                        "(1 - sin phi) / (1 + sin phi) as the thesis (Eq. 5-1); en1991-4, 1.1 (1 - sin phi) as "
                        "Eurocode 1 part 4", choices=("rankine", "en1991-4"), default="rankine"),
        "lateral_ratio": Key("float", "", "K given directly, in place of `loads.k_method` (Appendix B: 0.403, "
                             "Rankine at 25.2 deg)", lo=0, lo_open=True),
        "window": Key("int", "", "`sim pressure` averages the per-layer pressure over windows of this many "
                      "adjacent layers (Sec. 5.3: 10)", lo=1, hi=10_000_000, default=10),
        "heights": Key("floats", "m", "heights above the floor at which `sim pressure` samples the windowed "
                       "profile for its average (measurement points); default: the mean over all layers", lo=0),
        "consolidation_total": Key("float", "m", "scale the computed per-layer consolidation so that it sums to "
                                   "this total (calibration to a measured settlement, e.g. Hao's 50 mm); "
                                   "default: unscaled", lo=0, lo_open=True),
    },
    "run": {
        "duration": Key("float", "s", "simulated time of a run", lo=0, lo_open=True, hi=1e7, required=lambda s: True,
                         needs="always"),
        "dt": Key("dt", "s", '"auto" (the largest stable step, see dt_safety) or a fixed time step', lo=0,
                   lo_open=True, default="auto"),
        "dt_safety": Key("float", "", "fraction of the stability limit 2 / w_max that dt = auto uses", lo=0, hi=1,
                         lo_open=True, default=0.8),
        "steps_per_period": Key("int", "", "dt = auto takes at least this many steps per vibration period", lo=10,
                                hi=100000, default=100),
        "integrator": Key("str", "", "time integrator: central-difference (2nd order, any scene); rk4 (classical "
                          "Runge-Kutta, 4th order) or dop853 (8th-order Dormand-Prince solution at a fixed step) for "
                          "smooth scenes only (linear contact, no or viscous damping, no consolidation): they reach "
                          "1e-4 to 1e-8 relative error at a fraction of the central difference's cost",
                          choices=("central-difference", "rk4", "dop853"), default="central-difference"),
        "cycle_jumping": Key("str", "", "long holds by cycle-jumping (sim.cycles): step a few cycles of a steady "
                             "drive, extrapolate the slow state (closures, structure angle, stiffness, energy sums) "
                             "over many cycles, verify on the next cycle; valid for a sine or steps drive whose "
                             "period is a whole number of steps, a consolidation law and the central difference; "
                             "auto: in the holds of 1000 cycles or more where it is valid; on: in every hold long "
                             "enough, refused with the reason where it is not valid; off: every cycle stepped. No "
                             "record is written for the jumped cycles", choices=("auto", "on", "off"), default="auto"),
        "cycle_jumping_tol": Key("float", "", "cycle-jumping: the largest error estimate of one jump (from the "
                                 "change of the settlement rate across it), relative to the settlement the jump "
                                 "adds (sim.cycles)", lo=0, lo_open=True, hi=0.5, default=0.1),
        "contact_steps": Key("int", "", "with unilateral contact, dt = auto resolves each landing of a layer with at "
                              "least this many steps",
                             lo=2, hi=1000, default=8),
        "rest": Key("float", "s", "YADE scripts only: rest after the vibration", lo=0),
        "relax": Key("float", "s", "YADE scripts only: rest without local damping before the vibration (the "
                     "settlement counts from its end)", lo=0),
        "settle_max": Key("float", "s", "YADE scripts only: longest settling of the deposit", lo=0, lo_open=True),
        "unbalanced_max": Key("float", "", "YADE scripts only: settled below this unbalanced force", lo=0,
                              lo_open=True),
        "kinetic_max": Key("float", "", "YADE scripts only: settled below this kinetic energy", lo=0, lo_open=True),
        "record_interval": Key("float", "s", "simulated time between rows written to the history", lo=0, lo_open=True,
                                default=1e-3),
        "record": Key("strs", "", "per-layer observables to write besides the scalar ones (settlement, energies, "
                       "floor and top motion)", choices=RECORDABLE, default=()),
        "flush_interval": Key("float", "s", "wall-clock time between writes to disk (a crash loses at most this much)",
                               lo=0.01, hi=5.0, default=2.0),
        "energy": Key("bool", "", "energy bookkeeping: the kinetic, elastic and dissipated energy and the floor's "
                      "work, recorded and used by the runaway check; false leaves it out of the kernel (faster) and "
                      "the energy observables out of the history", default=True),
        "memory_limit": Key("float", "GB", "largest memory a run may need (estimated before it starts); "
                            "default: 80 % of the memory available when it starts", lo=0, lo_open=True),
        "disk_limit": Key("float", "GB", "largest history a run may write (estimated before it starts, "
                          "uncompressed bound); default: the free space of the output's file system less 5 %",
                          lo=0, lo_open=True),
        "wall_time_limit": Key("float", "s", "longest wall-clock time a run may take, estimated before it "
                               "starts from its steps and layers at the kernel's nominal rate (5e7 layer-steps/s); "
                               "a longer run is refused; default 86400 (24 h)", lo=0, lo_open=True),
    },
    "arch": {
        "hopper_angle": Key("float", "deg", "hopper wall slope alpha from the vertical; Jenike's corrective factor "
                            "H(alpha) of Eq. (7-23) takes it in degrees ((130 + alpha) / 65 circular, "
                            "(200 + alpha) / 200 rectangular), which reproduces Table 7-2", lo=0, hi=90,
                            lo_open=True, hi_open=True, required=lambda s: "arch" in s, needs="[arch] scenes"),
        "outlet_shape": Key("str", "", "circular: outlet diameter D, Eq. (7-27); rectangular: outlet width B, "
                            "Eq. (7-26)", choices=("circular", "rectangular"), default="circular"),
        "outlet_size": Key("float", "m", "outlet diameter D (circular) or width B (rectangular); at most "
                           "`bin.diameter`", lo=0, lo_open=True, required=lambda s: "arch" in s,
                           needs="[arch] scenes"),
        "height": Key("float", "m", "height of the arch above the outlet (the chain's floor); below `arch.fill_height`",
                      lo=0, required=lambda s: "arch" in s, needs="[arch] scenes"),
        "fill_height": Key("float", "m", "height of the material surface above the outlet; h of Eq. (7-25..7-28) "
                           "is fill_height - height, the material above the arch (default `bin.height`)",
                           lo=0, lo_open=True),
        "unconfined_strength": Key("float", "Pa", "unconfined yield strength f_c of the consolidated material "
                                   "(Eq. 7-4, 7-31: 958 Pa for the ground feed)", lo=0,
                                   required=lambda s: "arch" in s, needs="[arch] scenes"),
        "frequencies": Key("floats", "Hz", "candidate vibrator frequencies to assess", lo=0, lo_open=True,
                           min_len=1, required=lambda s: "arch" in s, needs="[arch] scenes"),
        "damping_ratios": Key("floats", "", "modal damping ratio xi at each candidate frequency (one value: all); "
                              "the alternative to amplitude_ratios", lo=0, lo_open=True, hi=1,
                              needs="[arch]: exactly one of `arch.damping_ratios` and `arch.amplitude_ratios`"),
        "amplitude_ratios": Key("floats", "", "measured top/bottom displacement amplitude ratio A_T / A_B at each "
                                "candidate frequency (one value: all); xi = 1 / (2 sqrt(ratio^2 - 1)) (Eq. 7-17; "
                                "0.21 / 0.048 mm at 33 Hz gives 0.12)", lo=1, lo_open=True,
                                needs="[arch]: exactly one of `arch.damping_ratios` and `arch.amplitude_ratios`"),
        "mode_products": Key("floats", "", "U_ij x U_1j (arch layer x bottom layer component of the mass-normalised "
                             "mode) at each candidate frequency, as Table 7-1 lists them; used unless "
                             "use_modes", lo=0, lo_open=True,
                             needs="[arch] without `arch.use_modes` = true"),
        "use_modes": Key("bool", "", "take U_ij x U_1j from the scene's own mass-normalised modes (the mode nearest "
                         "each candidate frequency) instead of `arch.mode_products` (on feed-hopper-bin they ask 73-80 times "
                         "Table 7-1's acceleration, which matches the measurement: validation/report/arch.md)",
                         default=False),
        "peak_tolerance": Key("float", "m", "Ch. 8 selection: a natural frequency is optimal when its first or "
                              "second mode-shape peak lies within this distance of the arch height "
                              "(default one layer thickness)", lo=0, lo_open=True),
        "mode_count": Key("int", "", "natural modes searched for optimal frequencies (default: all layers)",
                          lo=1, hi=100000),
        "max_frequency": Key("float", "Hz", "highest natural frequency the Ch. 8 selection considers (the vibrator's "
                             "usable range: 10-200 Hz in Sec. 8.2; default: no limit)", lo=0, lo_open=True),
    },
}


def iter_keys(schema=SCHEMA, prefix=""):
    """Yield (dotted_name, Key) for every key of the schema."""
    for name, spec in schema.items():
        if isinstance(spec, dict):
            yield from iter_keys(spec, prefix + name + ".")
        else:
            yield prefix + name, spec


ALL_KEYS = dict(iter_keys())
SECTIONS = tuple(k for k, v in SCHEMA.items() if isinstance(v, dict))

