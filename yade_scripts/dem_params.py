"""Parameters of the YADE cross-check scripts: schema, TOML scene, --set and flags, checks.

Standard library only (no YADE, no numpy), so the project's own Python can import it
too. Every key has a kind, a default, a range and a unit (:data:`SCHEMA`); values come
from a TOML scene (the project's layered-model scenes work: their keys the DEM does
not use are ignored with a note), then ``--set key=value``, then the scripts' flags.
Bad input raises :class:`UsageError`, which :func:`main_guard` turns into one line on
stderr and exit status 2.
"""

import difflib
import json
import math
import os
import sys

try:
    import tomllib
except ImportError:  # pragma: no cover - Python < 3.11
    tomllib = None

G = 9.81  # m/s^2, gravity of the DEM scenes


# --------------------------------------------------------------------------
# errors and messages
# --------------------------------------------------------------------------
class UsageError(Exception):
    """Bad input: reported as one line, exit status 2."""


def prog_name():
    return os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else "yade_scripts"


def fail(msg, code=2):
    sys.stderr.write("%s: error: %s\n" % (prog_name(), msg))
    sys.stderr.flush()
    sys.exit(code)


def note(msg):
    sys.stderr.write("%s: %s\n" % (prog_name(), msg))
    sys.stderr.flush()


def main_guard(fn):
    """Run fn(argv); turn UsageError into a one-line message and exit 2."""
    try:
        fn(sys.argv[1:])
    except UsageError as exc:
        fail(str(exc), 2)
    except KeyboardInterrupt:
        fail("interrupted", 130)


# --------------------------------------------------------------------------
# parameter schema
# --------------------------------------------------------------------------
# key: (kind, default, low, high, unit, low_open, help)
# kind: "float", "int", "str", "floatlist"  (floatlist accepts a float or a list)
SCHEMA = {
    "name": ("str", "yade-bin", None, None, "", False, "scene name"),
    "bin.diameter": ("float", 0.055, 0.005, 2.0, "m", True, "bin (cylinder) diameter"),
    "bin.height": ("float", 0.086, 0.002, 5.0, "m", True,
                   "fill depth Y0 (target; dem.count or dem.fill_height override it)"),
    "material.particle_density": ("float", 1439.0, 100.0, 25000.0, "kg/m^3", False,
                                  "particle (solid) density"),
    "material.friction_angle": ("float", 25.0, 0.0, 70.0, "deg", False,
                                "inter-particle friction angle"),
    "excitation.frequency": ("float", 30.0, 0.0, 2000.0, "Hz", True, "vibration frequency"),
    "excitation.amplitude": ("floatlist", None, 0.0, 0.05, "m", False,
                             "displacement amplitude(s) of the container"),
    "excitation.gamma": ("floatlist", None, 0.0, 30.0, "1", False,
                         "peak acceleration(s) A w^2 / g (instead of amplitude)"),
    "excitation.step_duration": ("float", None, 0.0, 100.0, "s", True,
                                 "duration of each amplitude step (default duration / steps)"),
    "run.duration": ("float", 1.5, 0.0, 100.0, "s", True, "vibration duration"),
    "run.record_interval": ("float", 0.005, 1e-5, 10.0, "s", False,
                            "interval between recorded samples"),
    "run.rest": ("float", 0.15, 0.0, 10.0, "s", False,
                 "rest after vibration (container still, local damping on)"),
    "run.relax": ("float", None, 0.0, 10.0, "s", False,
                  "rest before shaking with the shaking's local damping (0), container still; the "
                  "settlement is measured from its end (absent or 0: none, the stored campaigns' "
                  "protocol; absent, the key is not written into the history's scene)"),
    "run.settle_max": ("float", 4.0, 0.01, 100.0, "s", False,
                       "maximum settling time of the deposit"),
    "run.unbalanced_max": ("float", 0.01, 1e-6, 1.0, "1", True,
                           "settled when the unbalanced force is below this"),
    "run.kinetic_max": ("float", 1e-5, 1e-12, 1.0, "1", True,
                        "settled when the 95th percentile of sphere kinetic energy / (m g d) "
                        "is below this"),
    "dem.particle_diameter": ("float", 0.005, 2e-4, 0.2, "m", True, "mean particle diameter"),
    "dem.size_spread": ("float", 0.07, 0.0, 0.5, "1", False,
                        "relative radius spread (uniform, +-)"),
    "dem.count": ("int", None, 10, 500000, "1", False, "number of spheres"),
    "dem.fill_height": ("float", None, 0.002, 5.0, "m", True,
                        "target fill height (sets the count)"),
    "dem.young": ("float", 1e7, 1e4, 1e12, "Pa", False, "Young's modulus (kn = E r)"),
    "dem.poisson": ("float", 0.25, 0.0, 0.5, "1", True, "Poisson ratio (ks = poisson kn)"),
    "dem.en": ("float", 0.5, 0.0, 1.0, "1", True, "normal restitution coefficient"),
    "dem.et": ("float", 1.0, 0.0, 1.0, "1", True, "tangential restitution coefficient"),
    "dem.damping": ("float", 0.2, 0.0, 0.95, "1", False,
                    "local (Cundall) damping while filling and resting"),
    "dem.seed": ("int", 1, 0, 2**31 - 1, "1", False, "random seed of the cloud"),
    "dem.wall_friction_angle": ("float", None, 0.0, 70.0, "deg", False,
                                "wall friction angle (default: material.friction_angle)"),
    "dem.segments": ("int", 32, 8, 512, "1", False, "facets around the cylinder"),
    "dem.timestep_factor": ("float", 0.5, 0.0, 1.0, "1", True,
                            "dt = factor * PWaveTimeStep()"),
    "dem.cloud_fraction": ("float", 0.2, 0.01, 0.5, "1", True,
                           "solid fraction of the initial random cloud"),
    "measure.band_height": ("float", 0.02, 1e-4, 1.0, "m", True,
                            "height of the wall-pressure bands"),
    "measure.wall_margin": ("float", 2.0, 0.0, 50.0, "d", False,
                            "central region: distance from the wall, in particle diameters"),
    "measure.floor_margin": ("float", 2.0, 0.0, 50.0, "d", False,
                             "central region: distance from the floor, in diameters"),
    "measure.surface_margin": ("float", 2.0, 0.0, 50.0, "d", False,
                               "central region: distance below the free surface, in diameters"),
    "measure.surface_radius_fraction": ("float", 0.7, 0.05, 1.0, "1", True,
                                        "free surface measured in r < fraction * R"),
}

# keys of the project's layered-model scenes that the DEM does not use (ignored)
FOREIGN_SECTIONS = ("layers", "model", "compaction", "loads", "arch", "description")
FOREIGN_KEYS = ("dem.measured_fill", "material.bulk_density", "material.unit_area_rigidity",
                "material.structure_angle", "material.max_bulk_density", "material.wall_friction",
                "material.solid_fraction", "material.coordination_number", "excitation.type",
                "excitation.applied_at", "excitation.ramp_time", "run.dt", "run.dt_safety", "run.record",
                "run.steps_per_period", "run.contact_steps", "run.flush_interval", "run.energy",
                "run.memory_limit", "run.disk_limit")


def _fmt_range(spec):
    kind, _d, lo, hi, unit, low_open, _h = spec
    left = "(" if low_open else "["
    u = (" " + unit) if unit and unit != "1" else ""
    if kind == "int":
        return "%s%d, %d]%s" % (left, lo, hi, u)
    return "%s%g, %g]%s" % (left, lo, hi, u)


def _check_scalar(key, value, where):
    spec = SCHEMA[key]
    kind, _d, lo, hi, unit, low_open, _h = spec
    if kind == "str":
        if not isinstance(value, str):
            raise UsageError("%s must be a string, got %r%s" % (key, value, where))
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise UsageError("%s must be a number in %s, got %r%s"
                         % (key, _fmt_range(spec), value, where))
    if kind == "int":
        if isinstance(value, float):
            if not value.is_integer():
                raise UsageError("%s must be an integer in %s, got %r%s"
                                 % (key, _fmt_range(spec), value, where))
            value = int(value)
    else:
        value = float(value)
    if not math.isfinite(value) or value > hi or value < lo or (low_open and value == lo):
        raise UsageError("%s must be in %s, got %r%s" % (key, _fmt_range(spec), value, where))
    return value


def check_value(key, value, where=""):
    kind = SCHEMA[key][0]
    if kind == "floatlist":
        vals = value if isinstance(value, list) else [value]
        if not vals:
            raise UsageError("%s must not be empty%s" % (key, where))
        spec = SCHEMA[key]
        out = []
        for v in vals:
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise UsageError("%s must be a number (or list of numbers) in %s, got %r%s"
                                 % (key, _fmt_range(spec), value, where))
            v = float(v)
            if not math.isfinite(v) or v < spec[2] or v > spec[3]:
                raise UsageError("%s must be in %s, got %r%s"
                                 % (key, _fmt_range(spec), v, where))
            out.append(v)
        return out
    return _check_scalar(key, value, where)


def unknown_key(key):
    near = difflib.get_close_matches(key, list(SCHEMA), n=1)
    hint = ("; did you mean %s?" % near[0]) if near else ""
    return UsageError("unknown key %s%s" % (key, hint))


def flatten_toml(data, prefix=""):
    out = {}
    for k, v in data.items():
        key = prefix + k
        if isinstance(v, dict):
            out.update(flatten_toml(v, key + "."))
        else:
            out[key] = v
    return out


def read_scene(path):
    if tomllib is None:
        raise UsageError("reading a TOML scene needs Python 3.11 (tomllib)")
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise UsageError("--scene: file not found: %s" % path)
    except OSError as exc:
        raise UsageError("--scene: cannot read %s: %s" % (path, exc.strerror))
    except tomllib.TOMLDecodeError as exc:
        raise UsageError("--scene: %s is not valid TOML: %s" % (path, exc))
    flat = {}
    ignored = []
    for key, value in flatten_toml(data).items():
        if key.split(".")[0] in FOREIGN_SECTIONS or key in FOREIGN_KEYS:
            ignored.append(key)
            continue
        if key not in SCHEMA:
            raise unknown_key(key)
        flat[key] = value
    return flat, ignored


#: sections a stored packing fixes: its spheres were made with them
PACKING_SECTIONS = ("bin.", "material.", "dem.")


def packing_params(stored, over, free=lambda key: True):
    """A stored packing's parameters with the ``over`` settings applied.

    Keys of :data:`PACKING_SECTIONS` are fixed by the packing: a different value is noted
    and ignored. Other keys that ``free(key)`` accepts are checked and set.
    """
    p = dict(stored)
    for k, v in over.items():
        if k.startswith(PACKING_SECTIONS):
            if v is not None and stored.get(k) is not None and check_value(k, v) != stored[k]:
                note("%s = %r ignored: fixed by the packing (%r)" % (k, v, stored[k]))
        elif free(k):
            p[k] = check_value(k, v)
    return p


def parse_set(text):
    if "=" not in text:
        raise UsageError("--set expects key=value (value in TOML syntax), got %r" % text)
    key, raw = text.split("=", 1)
    key = key.strip()
    if key not in SCHEMA:
        raise unknown_key(key)
    raw = raw.strip()
    try:
        value = tomllib.loads("v = " + raw)["v"]
    except Exception:
        value = raw  # bare string
    return key, value


def resolve(overrides):
    """Validate overrides {key: value} and fill defaults; returns dict key -> value."""
    p = {}
    for key, value in overrides.items():
        if key not in SCHEMA:
            raise unknown_key(key)
        if value is None:
            continue
        p[key] = check_value(key, value)
    for key, spec in SCHEMA.items():
        p.setdefault(key, spec[1])
    if p["excitation.amplitude"] is not None and p["excitation.gamma"] is not None:
        raise UsageError("give excitation.amplitude or excitation.gamma, not both "
                         "(got amplitude %r and gamma %r)"
                         % (p["excitation.amplitude"], p["excitation.gamma"]))
    if p["dem.wall_friction_angle"] is None:
        p["dem.wall_friction_angle"] = p["material.friction_angle"]
    d = p["dem.particle_diameter"]
    if d * 2.0 >= p["bin.diameter"]:
        raise UsageError("dem.particle_diameter must be below half bin.diameter (%g m), got %g"
                         % (p["bin.diameter"] / 2, d))
    return p


def to_toml(p):
    """The resolved parameters as TOML text (keys with no value are left out)."""
    sections = {}
    top = []
    for key in SCHEMA:
        v = p.get(key)
        if v is None:
            continue
        if "." in key:
            sec, k = key.split(".", 1)
            sections.setdefault(sec, []).append((k, v))
        else:
            top.append((key, v))

    def fmt(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, int):
            return str(v)
        if isinstance(v, float):
            return repr(v)
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(fmt(x) for x in v) + "]"
        return json.dumps(str(v))

    lines = ["%s = %s" % (k, fmt(v)) for k, v in top]
    for sec, items in sections.items():
        lines.append("")
        lines.append("[%s]" % sec)
        for k, v in items:
            lines.append("%s = %s" % (k, fmt(v)))
    return "\n".join(lines) + "\n"


#: keys of which a scene gives one: a later layer (--set, a flag) that gives one drops the other
EXCLUSIVE = {"excitation.amplitude": "excitation.gamma", "excitation.gamma": "excitation.amplitude"}


class OneLineParser:
    """argparse wrapper whose errors are one line, exit status 2."""

    def __init__(self, description):
        import argparse

        class P(argparse.ArgumentParser):
            def error(self, message):  # noqa: D401
                raise UsageError(message)

        self.ap = P(prog=prog_name(), description=description)
        self.ap.add_argument("--scene", metavar="FILE.toml",
                             help="TOML scene ([bin], [material], [excitation], [run], [dem], "
                                  "[measure]); the project's layered scenes work too")
        self.ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                             help="override a scene key (value in TOML syntax), repeatable")
        self.flags = {}

    def add(self, flag, key, **kw):
        spec = SCHEMA[key]
        kind = spec[0]
        typ = {"float": str, "int": str, "str": str, "floatlist": str}[kind]
        unit = (" [%s]" % spec[4]) if spec[4] and spec[4] != "1" else ""
        self.ap.add_argument(flag, dest="k_" + key.replace(".", "_"), type=typ, default=None,
                             help="%s%s, range %s (sets %s)" % (spec[6], unit, _fmt_range(spec), key),
                             **kw)
        self.flags[key] = flag

    def add_argument(self, *a, **kw):
        return self.ap.add_argument(*a, **kw)

    def parse(self, argv, base=None):
        """Returns (args, overrides) where overrides = scene file < --set < flags."""
        args = self.ap.parse_args(argv)
        over = dict(base or {})
        ignored = []
        if args.scene:
            flat, ignored = read_scene(args.scene)
            for key, value in flat.items():
                check_value(key, value, " (in %s)" % args.scene)
            over.update(flat)
        layer = {key: 0 for key in over}  # 0 scene file, 1 --set, 2 flags

        def put(key, value, level):
            # a later layer's amplitude replaces an earlier layer's gamma, and the other way round
            other = EXCLUSIVE.get(key)
            if other in over and layer[other] < level:
                del over[other]
            over[key], layer[key] = value, level

        for s in args.set:
            key, value = parse_set(s)
            check_value(key, value, " (from --set)")
            put(key, value, 1)
        for key, flag in self.flags.items():
            raw = getattr(args, "k_" + key.replace(".", "_"))
            if raw is None:
                continue
            put(key, _parse_flag(flag, key, raw), 2)
        if ignored:
            note("ignored keys of the layered model: " + ", ".join(ignored))
        return args, over


def _parse_flag(flag, key, raw):
    spec = SCHEMA[key]
    kind = spec[0]
    try:
        if kind == "int":
            f = float(raw)
            if not f.is_integer():
                raise ValueError
            value = int(f)
        elif kind == "float":
            value = float(raw)
        elif kind == "floatlist":
            parts = [x for x in raw.replace(";", ",").split(",") if x.strip()]
            value = [float(x) for x in parts]
            if len(value) == 1:
                value = value[0]
        else:
            value = raw
    except ValueError:
        what = "an integer" if kind == "int" else "a number"
        if kind == "floatlist":
            what = "a number or comma-separated numbers"
        raise UsageError("%s must be %s in %s, got %r" % (flag, what, _fmt_range(spec), raw))
    try:
        return check_value(key, value)
    except UsageError as exc:
        raise UsageError(str(exc).replace(key, flag, 1))

# --------------------------------------------------------------------------
# derived parameters
# --------------------------------------------------------------------------
def particle_count(p):
    """Sphere count: dem.count, else from the fill height (expected fraction 0.57)."""
    if p["dem.count"] is not None:
        return int(p["dem.count"])
    h = p["dem.fill_height"] if p["dem.fill_height"] is not None else p["bin.height"]
    d = p["dem.particle_diameter"]
    R = p["bin.diameter"] / 2
    s = p["dem.size_spread"]
    mean_vol = math.pi / 6 * d ** 3 * (1 + s * s)  # <r^3> for a uniform spread
    n = 0.57 * math.pi * R * R * h / mean_vol
    return max(10, int(round(n)))

