"""The fitted parameters: dotted scene keys, their start values, bounds and scales.

Any key of the scene schema (:data:`sim.scene.schema.ALL_KEYS`) that holds one real
number can be fitted; nothing here knows particular keys. The start is the scene's
value (after ``--set``); the bounds are the schema's range of the key (an open end,
e.g. ``(0, inf)`` of ``material.unit_area_rigidity``, is kept: the trust-region
reflective iterates stay strictly inside), a side the schema leaves open is
``(0, inf)`` for a positive start; ``--bounds KEY=LO:HI`` narrows them (within the
schema's range). The optimiser works in units of the start value (``x = p / |p0|``;
a zero start uses the width of the bounds, or 1), so keys of very different
magnitude (k_A ~ 1e5 N/m per m^2 beside a time of 0.4 s) converge alike.
"""

import math
from dataclasses import dataclass

from sim.errors import InputError, SceneError
from sim.scene.load import _nearest  # the loader's "did you mean" hint, so --params reads as --set
from sim.scene.schema import ALL_KEYS

#: schema kinds whose keys can hold one real number
REAL_KINDS = ("float", "floats", "dt")
#: what to call a key of another kind in a message
KIND_WORDS = {"int": "an integer key", "str": "a string key", "bool": "a true/false key",
              "strs": "a list-of-names key"}


@dataclass(frozen=True)
class Parameter:
    """One fitted key.

    key : str  dotted scene key
    start : float  the scene's value, in the key's unit
    lo, hi : float  bounds (may be -inf / inf)
    unit : str  the schema's unit
    """

    key: str
    start: float
    lo: float
    hi: float
    unit: str = ""

    @property
    def scale(self):
        """The optimiser's unit of this key: |start|, else the width of the bounds, else 1."""
        if self.start != 0.0:
            return abs(self.start)
        width = self.hi - self.lo
        return width if math.isfinite(width) and width > 0 else 1.0


def parse_keys(specs):
    """``--params`` values (``a,b`` and/or repeated) -> list of keys, in order, each once."""
    keys = [k.strip() for spec in specs or () for k in spec.split(",") if k.strip()]
    if not keys:
        raise InputError("--params must name at least one scene key to fit, e.g. --params "
                         "material.unit_area_rigidity,model.relaxation_time")
    seen = set()
    for key in keys:
        if key in seen:
            raise InputError(f"--params names `{key}` twice")
        seen.add(key)
    return keys


def parse_bounds(specs, keys):
    """``--bounds KEY=LO:HI`` values -> {key: (lo or None, hi or None)} (empty side: the default)."""
    out = {}
    for spec in specs or ():
        key, eq, rng = spec.partition("=")
        key = key.strip()
        lo_text, colon, hi_text = rng.partition(":")
        if not eq or not colon:
            raise InputError(f"--bounds expects KEY=LO:HI (either side may be empty), got `{spec}`")
        if key not in keys:
            raise InputError(f"--bounds names `{key}`, which is not among --params ({', '.join(keys)})")
        if key in out:
            raise InputError(f"--bounds gives `{key}` twice")
        sides = []
        for text in (lo_text.strip(), hi_text.strip()):
            try:
                sides.append(float(text) if text else None)
            except ValueError:
                raise InputError(f"--bounds {spec}: `{text}` is not a number") from None
            if sides[-1] is not None and math.isnan(sides[-1]):
                raise InputError(f"--bounds {spec}: a bound must be a number, got nan")
        if None not in sides and not sides[0] < sides[1]:
            raise InputError(f"--bounds {spec}: LO must be below HI, got {sides[0]:g} and {sides[1]:g}")
        out[key] = tuple(sides)
    return out


def _schema_range(spec):
    lo = "-inf" if spec.lo is None else f"{spec.lo:g}"
    hi = "inf" if spec.hi is None else f"{spec.hi:g}"
    unit = f" {spec.unit}" if spec.unit else ""
    return f"{'(' if spec.lo_open else '['}{lo}, {hi}{')' if spec.hi_open else ']'}{unit}"


def resolve(scene, keys, bounds=None):
    """The Parameters of ``keys`` in ``scene``; every check made before any model run.

    Parameters
    ----------
    scene : Scene  the scene after ``--set`` (its values are the start)
    keys : list of str  dotted keys
    bounds : dict key -> (lo or None, hi or None), optional  from :func:`parse_bounds`

    Raises
    ------
    SceneError  an unknown key (with the nearest valid name), a key that does not hold
        one real number or is not set in the scene
    InputError  bounds outside the schema's range or excluding the start value
    """
    bounds = bounds or {}
    out = []
    for key in keys:
        spec = ALL_KEYS.get(key)
        if spec is None:
            raise SceneError(f"--params: unknown key `{key}`{_nearest(key, list(ALL_KEYS))}", key=key)
        if spec.kind not in REAL_KINDS:
            raise SceneError(f"--params: `{key}` is {KIND_WORDS.get(spec.kind, 'not a real-valued key')}; only keys "
                             "holding one real number can be fitted", key=key)
        value = scene.get(key)
        if value is None:
            raise SceneError(f"--params: `{key}` is not set in the scene (no default); give its start value "
                             f"with --set {key}=VALUE", key=key)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SceneError(f"--params: `{key}` holds {value!r} in the scene, not one number; only keys holding one "
                             f"real number can be fitted (give one with --set {key}=VALUE)", key=key)
        start = float(value)
        lo = spec.lo if spec.lo is not None else (0.0 if start > 0 else -math.inf)
        hi = spec.hi if spec.hi is not None else math.inf
        user_lo, user_hi = bounds.get(key, (None, None))
        if user_lo is not None:
            if user_lo < lo:
                raise InputError(f"--bounds {key}: LO must be within the schema's range {_schema_range(spec)}, "
                                 f"got {user_lo:g}")
            lo = user_lo
        if user_hi is not None:
            if user_hi > hi:
                raise InputError(f"--bounds {key}: HI must be within the schema's range {_schema_range(spec)}, "
                                 f"got {user_hi:g}")
            hi = user_hi
        if not lo < hi:
            raise InputError(f"--bounds {key}: the range [{lo:g}, {hi:g}] is empty")
        if not lo <= start <= hi:
            raise InputError(f"--bounds {key}={lo:g}:{hi:g} excludes the start value {start:g} (the scene's value "
                             f"after --set); move the bounds or --set {key}=START")
        out.append(Parameter(key, start, float(lo), float(hi), spec.unit))
    return out
