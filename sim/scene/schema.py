"""Scene schema: every key, its type, range, default, unit and when it is required.

A scene is a TOML document (SI units). The loader (:mod:`sim.scene.load`) checks
each value once, here at the edge: type, finiteness, range, allowed names; unknown
keys are refused with the nearest valid name; a key is required only when the
components the scene selects need it (``required`` is a predicate on the scene).
"""

from dataclasses import dataclass
from typing import Any, Callable


@dataclass(frozen=True)
class Key:
    """One scene key.

    kind : "float" | "int" | "str" | "bool" | "floats" (float or list of floats)
           | "strs" (list of strings) | "dt" (float or "auto")
    lo, hi : numeric range; ``lo_open``/``hi_open`` make an end exclusive.
    choices : allowed strings.
    required : predicate ``f(scene) -> bool``; None means optional.
    default : value used when absent (None: absent stays absent).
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


_needs_friction = _all(_material_form, _is("model.damping", "friction", "coulomb"))
_excited = lambda s: _get(s, "excitation.type") not in (None, "none")  # noqa: E731

DAMPING = ("none", "viscous", "friction", "coulomb", "modal")
RECORDABLE = ("displacement", "velocity", "contact_force", "consolidation", "structure_angle")

SCHEMA: dict[str, dict[str, Key] | Key] = {
    "name": Key("str", doc="scene name"),
    "description": Key("str", doc="free text"),
    "bin": {
        "diameter": Key("float", "m", "bin diameter", lo=0, lo_open=True),
        "height": Key("float", "m", "fill depth Y0", lo=0, lo_open=True, required=_material_form),
    },
    "material": {
        "particle_density": Key("float", "kg/m^3", "kernel density", lo=0, lo_open=True,
                                required=_all(_material_form, _none_of("material.structure_angle"))),
        "bulk_density": Key("float", "kg/m^3", "initial bulk density", lo=0, lo_open=True,
                            required=_material_form),
        "friction_angle": Key("float", "deg", "internal friction angle phi", lo=0, hi=90, hi_open=True,
                              required=_needs_friction),
        "unit_area_rigidity": Key("float", "N/m per m^2", "inter-layer rigidity k_A", lo=0, lo_open=True,
                                  required=_material_form),
        "structure_angle": Key("float", "deg", "theta; omit to derive it from the density ratio (Eq. 4-26)",
                               lo=0, hi=90, lo_open=True, hi_open=True),
        "max_bulk_density": Key("float", "kg/m^3", "densest packing (default: Eq. 4-26 at theta = 60 deg)",
                                lo=0, lo_open=True),
    },
    "layers": {
        "count": Key("int", "", "number of layers", lo=1, hi=10_000_000),
        "thickness": Key("float", "m", "layer thickness (alternative to count)", lo=0, lo_open=True),
    },
    "chain": {
        "mass": Key("floats", "kg", "layer masses, top first (one value: uniform)", lo=0, lo_open=True,
                    required=lambda s: "chain" in s),
        "stiffness": Key("floats", "N/m", "spring below each layer, top first; the last one sits on the floor",
                         lo=0, lo_open=True, required=lambda s: "chain" in s),
        "count": Key("int", "", "number of layers when mass and stiffness are single values", lo=1, hi=10_000_000),
    },
    "excitation": {
        "type": Key("str", "", "drive", choices=("none", "sine", "steps", "sweep"), default="none"),
        "frequency": Key("float", "Hz", "drive frequency", lo=0, lo_open=True,
                         required=_is("excitation.type", "sine", "steps")),
        "amplitude": Key("float", "m", "displacement amplitude", lo=0, hi=1.0,
                         required=_is("excitation.type", "sine", "sweep")),
        "amplitudes": Key("floats", "m", "amplitude of each step", lo=0, hi=1.0, min_len=1,
                          required=_is("excitation.type", "steps")),
        "hold": Key("floats", "s", "hold time of each step (one value: all steps)", lo=0, lo_open=True,
                    required=_is("excitation.type", "steps")),
        "ramp_time": Key("float", "s", "smooth (cosine) ramp at the start and between steps", lo=0, default=None),
        "f_start": Key("float", "Hz", "sweep start frequency", lo=0, lo_open=True,
                       required=_is("excitation.type", "sweep")),
        "f_end": Key("float", "Hz", "sweep end frequency", lo=0, lo_open=True,
                     required=_is("excitation.type", "sweep")),
        "sweep": Key("str", "", "sweep law", choices=("linear", "log"), default="linear"),
        "sweep_time": Key("float", "s", "sweep duration (default: run.duration)", lo=0, lo_open=True),
        "applied_at": Key("str", "", "floor = base excitation; top = top amplitude prescribed (Eq. 4-15)",
                          choices=("floor", "top"), default="floor"),
    },
    "model": {
        "contact": Key("str", "", "linear (bilateral, thesis) or unilateral (compression only)",
                       choices=("linear", "unilateral"), default="linear"),
        "gravity": Key("bool", "", "gravity preload and weight", default=True),
        "g": Key("float", "m/s^2", "gravitational acceleration", lo=0, hi=100, default=9.81),
        "damping": Key("str", "", "damper model", choices=DAMPING, default="none"),
        "damping_reference": Key("str", "", "absolute (thesis, diagonal) or relative (between layers)",
                                 choices=("absolute", "relative"), default="absolute"),
        "damping_ratio": Key("float", "", "viscous/modal damping ratio of mode 1", lo=0, hi=10),
        "damping_coefficient": Key("float", "N s/m per m^2", "viscous coefficient (alternative to ratio)", lo=0),
        "friction_form": Key("str", "", "eq-4-3 (8F/(pi w X)) or appendix-a (min(friction, inertial))",
                             choices=("eq-4-3", "appendix-a"), default="eq-4-3"),
        "consolidation": Key("str", "", "irreversible wedge-in closure", choices=("none", "wedge-in"),
                             default="none"),
        "transient_damping": Key("float", "", "appendix-a friction: damping ratio (at the drive frequency) of a "
                                 "dashpot relative to the recurrence's steady motion; zero in steady state",
                                 lo=0, hi=10, default=0.0),
        "closure_cap": Key("str", "", "densest-packing cap on each layer's closure, or on the column total "
                           "(the thesis' reading, Figs. 4-5..4-7)", choices=("layer", "column"), default="layer"),
        "relaxation_time": Key("float", "s", "time constant of the closure approaching its level", lo=0,
                               default=0.0),
        "amplitude_window": Key("float", "periods", "averaging window of the amplitude estimate", lo=0.25,
                                hi=1000, default=1.0),
        "theta_relation": Key("str", "", "how theta follows consolidation: density (Eq. 4-26, Ch. 4: rises "
                              "toward 60 deg), contact (Ch. 5: tan theta shrinks with the layer spacing) or fixed",
                              choices=("density", "contact", "fixed"), default="density"),
    },
    "run": {
        "duration": Key("float", "s", "simulated time", lo=0, lo_open=True, hi=1e7, required=lambda s: True),
        "dt": Key("dt", "s", '"auto" or a time step', lo=0, lo_open=True, default="auto"),
        "dt_safety": Key("float", "", "fraction of the stability limit used by dt = auto", lo=0, hi=1,
                         lo_open=True, default=0.8),
        "steps_per_period": Key("int", "", "minimum steps per excitation period for dt = auto", lo=10,
                                hi=100000, default=100),
        "contact_steps": Key("int", "", "minimum steps per contact duration (unilateral contact, dt = auto)",
                             lo=2, hi=1000, default=8),
        "record_interval": Key("float", "s", "time between records", lo=0, lo_open=True, default=1e-3),
        "record": Key("strs", "", "per-layer observables to write", choices=RECORDABLE, default=()),
        "flush_interval": Key("float", "s", "wall time between flushes to disk", lo=0.01, hi=5.0, default=2.0),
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

