"""Shared helper for the YADE cross-check scripts (deposit, vibrate, measure).

Runs inside Debian's YADE Python (``yade -n -x script.py ...``) or inside plain
``/usr/bin/python3`` (``python3 script.py ...``), where YADE's Python modules are
imported from their installed folder and no console or XMLRPC ports are opened.
It must not import the ``sim`` package.

Contents: the parameter schema and its validation (TOML scene + command line),
the scene builder, the measurements, and the HDF5 history writer.
"""

import datetime
import difflib
import json
import math
import os
import sys
import time

YADE_PY = "/usr/lib/x86_64-linux-gnu/yade-double/py"

# one thread unless the caller asked otherwise (must be set before YADE loads)
os.environ.setdefault("OMP_NUM_THREADS", "1")

try:  # under the yade launcher the package is already loaded
    import yade  # noqa: F401
except ImportError:  # plain python3: load YADE's modules directly (no ports)
    sys.path.insert(0, YADE_PY)
    import yade  # noqa: F401

import yade.config  # noqa: E402
from yade import O, geom, pack, utils  # noqa: E402
from yade.wrapper import (  # noqa: E402
    Bo1_Facet_Aabb, Bo1_Sphere_Aabb, Facet, ForceResetter, HarmonicMotionEngine,
    Ig2_Facet_Sphere_ScGeom, Ig2_Sphere_Sphere_ScGeom, InsertionSortCollider,
    InteractionLoop, Ip2_ViscElMat_ViscElMat_ViscElPhys, Law2_ScGeom_ViscElPhys_Basic,
    NewtonIntegrator, Sphere, ViscElMat,
)
import numpy as np  # noqa: E402

# used by the scripts through this module
REEXPORTED = (pack, HarmonicMotionEngine)

try:
    import tomllib
except ImportError:  # pragma: no cover - Python < 3.11
    tomllib = None

G = 9.81
YADE_VERSION = str(yade.config.version)
CREATOR = "yade %s via yade_scripts" % YADE_VERSION
FORMAT_VERSION = 1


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
FOREIGN_SECTIONS = ("layers", "model")
FOREIGN_KEYS = ("material.bulk_density", "material.unit_area_rigidity",
                "material.structure_angle", "excitation.type", "excitation.applied_at",
                "run.dt", "run.record")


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
        for s in args.set:
            key, value = parse_set(s)
            check_value(key, value, " (from --set)")
            over[key] = value
        for key, flag in self.flags.items():
            raw = getattr(args, "k_" + key.replace(".", "_"))
            if raw is None:
                continue
            value = _parse_flag(flag, key, raw)
            over[key] = value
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
# scene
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


def make_materials(p):
    common = dict(young=p["dem.young"], poisson=p["dem.poisson"], en=p["dem.en"],
                  et=p["dem.et"], density=p["material.particle_density"])
    mat = O.materials.append(ViscElMat(frictionAngle=math.radians(p["material.friction_angle"]),
                                       label="grain", **common))
    wmat = O.materials.append(ViscElMat(frictionAngle=math.radians(p["dem.wall_friction_angle"]),
                                        label="wall", **common))
    return mat, wmat


def build_container(p, wmat, height):
    R = p["bin.diameter"] / 2
    facets = geom.facetCylinder((0, 0, height / 2), R, height, segmentsNumber=p["dem.segments"],
                                wallMask=6, material=wmat)
    ids = O.bodies.append(facets)
    return ids


def engines(damping, shaker=None):
    e = [ForceResetter(),
         InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Facet_Aabb()]),
         InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Facet_Sphere_ScGeom()],
                         [Ip2_ViscElMat_ViscElMat_ViscElPhys()],
                         [Law2_ScGeom_ViscElPhys_Basic()])]
    if shaker is not None:
        e.append(shaker)
    e.append(NewtonIntegrator(damping=damping, gravity=(0, 0, -G), label="newton"))
    return e


class Bed:
    """Ids and geometry of the container and the spheres of the current scene."""

    def __init__(self):
        self.walls, self.floor, self.side, self.spheres = [], [], [], []
        zs = []
        for b in O.bodies:
            if b is None:
                continue
            if isinstance(b.shape, Facet):
                self.walls.append(b.id)
                zs.append(b.state.pos[2])
            elif isinstance(b.shape, Sphere):
                self.spheres.append(b.id)
        zmin = min(zs)
        for b in (O.bodies[i] for i in self.walls):
            verts = [b.state.pos + b.state.ori * v for v in b.shape.vertices]
            if all(abs(v[2] - zmin) < 1e-9 for v in verts):
                self.floor.append(b.id)
            else:
                self.side.append(b.id)
        self.floor_set = set(self.floor)
        self.side_set = set(self.side)
        self.sphere_set = set(self.spheres)
        self.ref_id = self.floor[0]
        self.mass = np.array([O.bodies[i].state.mass for i in self.spheres])
        self.radius = np.array([O.bodies[i].shape.radius for i in self.spheres])
        self.weight = float(self.mass.sum() * G)

    def floor_z(self):
        # floor facets carry their centroid in the floor plane
        return float(O.bodies[self.ref_id].state.pos[2])

    def set_wall_velocity(self, v):
        for i in self.walls:
            O.bodies[i].state.vel = v


def sphere_positions(bed):
    return np.array([tuple(O.bodies[i].state.pos) for i in bed.spheres], dtype=float)


def contact_arrays(bed):
    """Real interactions: sphere-sphere and sphere-wall arrays."""
    ss, sw = [], []
    floor_set, side_set = bed.floor_set, bed.side_set
    for i in O.interactions:
        if not i.isReal:
            continue
        g, ph = i.geom, i.phys
        n = g.normal
        c = g.contactPoint
        fn = ph.normalForce
        fs = ph.shearForce
        row = (i.id1, i.id2, n[0], n[1], n[2], c[0], c[1], c[2],
               fn[0], fn[1], fn[2], fs[0], fs[1], fs[2])
        if i.id1 in floor_set or i.id1 in side_set or i.id2 in floor_set or i.id2 in side_set:
            sw.append(row)
        else:
            ss.append(row)
    ss = np.array(ss, dtype=float).reshape(-1, 14)
    sw = np.array(sw, dtype=float).reshape(-1, 14)
    return ss, sw


# --------------------------------------------------------------------------
# measurements
# --------------------------------------------------------------------------
ANGLE_EDGES = np.arange(0.0, 90.0 + 1e-9, 5.0)


def surface_height(p, bed, pos=None):
    """Free-surface height above the floor.

    Definition: in the central disc r < measure.surface_radius_fraction * R the disc is
    cut into square columns one mean particle diameter wide (columns whose centre lies
    in the disc); in each column the highest sphere top (z + radius) is taken; the
    surface height is the median of these column maxima, minus the floor height.
    """
    if pos is None:
        pos = sphere_positions(bed)
    R = p["bin.diameter"] / 2
    d = p["dem.particle_diameter"]
    rc = p["measure.surface_radius_fraction"] * R
    x, y = pos[:, 0], pos[:, 1]
    top = pos[:, 2] + bed.radius
    inside = x * x + y * y < rc * rc
    n = int(math.ceil(rc / d))
    ix = np.floor(x[inside] / d).astype(int)
    iy = np.floor(y[inside] / d).astype(int)
    tops = top[inside]
    best = {}
    for a, b, t in zip(ix, iy, tops):
        cx, cy = (a + 0.5) * d, (b + 0.5) * d
        if cx * cx + cy * cy >= rc * rc or abs(a) > n or abs(b) > n:
            continue
        k = (a, b)
        if t > best.get(k, -1e300):
            best[k] = t
    if not best:
        return float("nan")
    return float(np.median(list(best.values())) - bed.floor_z())


def central_region(p, bed, h):
    """(r_max, z_low, z_high) of the central region, z above the floor."""
    R = p["bin.diameter"] / 2
    d = p["dem.particle_diameter"]
    rmax = R - p["measure.wall_margin"] * d
    zlo = p["measure.floor_margin"] * d
    zhi = h - p["measure.surface_margin"] * d
    return rmax, zlo, zhi


def solid_fraction(p, bed, h, pos=None, spacing=0.2):
    """Solid fraction of the central region (away from wall, floor and free surface).

    The region is r < R - wall_margin d, floor_margin d < z < h - surface_margin d
    (z above the floor).  It is sampled on a regular grid of points (spacing
    `spacing` particle diameters, offset by half a cell); the fraction is the share of
    points that lie inside a sphere.  NaN when the region is empty (bed too shallow).
    """
    from scipy.spatial import cKDTree
    if pos is None:
        pos = sphere_positions(bed)
    rmax, zlo, zhi = central_region(p, bed, h)
    if not (rmax > 0 and zhi > zlo):
        return float("nan")
    s = spacing * p["dem.particle_diameter"]
    zf = bed.floor_z()
    xs = (np.arange(-rmax, rmax, s) + 0.5 * s)
    zs = (np.arange(zlo, zhi, s) + 0.5 * s)
    zs = zs[zs < zhi]
    X, Y = np.meshgrid(xs, xs, indexing="ij")
    m = X * X + Y * Y < rmax * rmax
    xy = np.column_stack([X[m], Y[m]])
    pts = np.empty((len(xy) * len(zs), 3))
    pts[:, 0] = np.tile(xy[:, 0], len(zs))
    pts[:, 1] = np.tile(xy[:, 1], len(zs))
    pts[:, 2] = np.repeat(zs + zf, len(xy))
    if len(pts) == 0:
        return float("nan")
    rbig = float(bed.radius.max())
    tree = cKDTree(pos)
    dist, idx = tree.query(pts, k=4, distance_upper_bound=rbig)
    ok = np.isfinite(dist)
    rad = np.zeros_like(dist)
    rad[ok] = bed.radius[idx[ok]]
    inside = (ok & (dist < rad)).any(axis=1)
    return float(inside.mean())


def angle_stats(ss):
    """Structure angle statistics of sphere-sphere contacts (angle above horizontal)."""
    out = {}
    if len(ss) == 0:
        for k in ("mean", "median", "force_weighted", "load_weighted"):
            out[k] = float("nan")
        out["histogram"] = np.zeros(len(ANGLE_EDGES) - 1, dtype=np.int64)
        out["count"] = 0
        out["fabric"] = np.full((3, 3), np.nan)
        return out
    n = ss[:, 2:5]
    nz = np.abs(n[:, 2])
    ang = np.degrees(np.arcsin(np.clip(nz, 0.0, 1.0)))
    fn = np.linalg.norm(ss[:, 8:11], axis=1)
    fz = fn * nz  # vertical component of the normal force (vertical load carried)
    out["mean"] = float(ang.mean())
    out["median"] = float(np.median(ang))
    out["force_weighted"] = float((ang * fn).sum() / fn.sum()) if fn.sum() > 0 else float("nan")
    out["load_weighted"] = float((ang * fz).sum() / fz.sum()) if fz.sum() > 0 else float("nan")
    out["histogram"] = np.histogram(ang, bins=ANGLE_EDGES)[0].astype(np.int64)
    out["count"] = int(len(ss))
    out["fabric"] = (n[:, :, None] * n[:, None, :]).mean(axis=0)
    return out


def full_measure(p, bed):
    """Everything of a rest (or end-of-run) state; returns (scalars dict, arrays dict)."""
    pos = sphere_positions(bed)
    ss, sw = contact_arrays(bed)
    zf = bed.floor_z()
    h = surface_height(p, bed, pos)
    phi = solid_fraction(p, bed, h, pos, spacing=0.1)
    R = p["bin.diameter"] / 2
    rho_s = p["material.particle_density"]
    sc = {}
    sc["surface_height"] = h
    sc["solid_fraction"] = phi
    sc["bulk_density"] = phi * rho_s
    # overall bulk density: total mass / (pi R^2 h)
    sc["bulk_density_overall"] = float(bed.mass.sum() / (math.pi * R * R * h))
    st = angle_stats(ss)
    for k in ("mean", "median", "force_weighted", "load_weighted"):
        sc["structure_angle_" + k] = st[k]
    sc["contacts_sphere_sphere"] = st["count"]
    sc["coordination_number"] = 2.0 * st["count"] / len(bed.spheres)
    # central region angle statistics
    rmax, zlo, zhi = central_region(p, bed, h)
    if len(ss):
        cz = ss[:, 7] - zf
        cr2 = ss[:, 5] ** 2 + ss[:, 6] ** 2
        cen = ss[(cr2 < rmax * rmax) & (cz > zlo) & (cz < zhi)]
    else:
        cen = ss
    stc = angle_stats(cen)
    for k in ("mean", "median", "force_weighted", "load_weighted"):
        sc["structure_angle_central_" + k] = stc[k]
    sc["contacts_central"] = stc["count"]
    # forces on the container: the force on the wall is minus the force on the sphere
    # (ViscEl law: body id2 receives +F, id1 receives -F, F = Fn + Fs)
    floor_fz = 0.0
    wall_fz = 0.0
    band = p["measure.band_height"]
    nb = max(1, int(math.ceil(h / band))) if math.isfinite(h) else 1
    edges = np.arange(nb + 1) * band
    fh = np.zeros(nb)
    fv = np.zeros(nb)
    ncont = np.zeros(nb, dtype=np.int64)
    for row in sw:
        id1, id2 = int(row[0]), int(row[1])
        f = row[8:11] + row[11:14]
        if id1 in bed.sphere_set:   # wall is id2: force on the wall = +F
            fw, wid = f, id2
        else:                       # wall is id1: force on the wall = -F
            fw, wid = -f, id1
        if wid in bed.floor_set:
            floor_fz += -fw[2]      # downward push on the floor, positive
        else:
            wall_fz += -fw[2]
            cz = row[7] - zf
            k = int(cz // band)
            if 0 <= k < nb:
                fh[k] += math.hypot(fw[0], fw[1])
                fv[k] += -fw[2]
                ncont[k] += 1
    band_top = np.minimum(edges[1:], h) if math.isfinite(h) else edges[1:]
    band_top = np.maximum(band_top, edges[:-1] + 1e-12)
    area = 2 * math.pi * R * (band_top - edges[:-1])   # wall area of each band (top band cut at h)
    pressure = fh / area
    centers = 0.5 * (edges[:-1] + band_top)
    # vertical stress across horizontal planes at the band centres:
    # sum over sphere-sphere contacts whose branch crosses the plane of the downward
    # force of the upper sphere on the lower one, over the section pi R^2
    sigv = np.zeros(nb)
    if len(ss):
        idx = {bid: k for k, bid in enumerate(bed.spheres)}
        i1 = np.array([idx[int(a)] for a in ss[:, 0]])
        i2 = np.array([idx[int(b)] for b in ss[:, 1]])
        z1 = pos[i1, 2] - zf
        z2 = pos[i2, 2] - zf
        f = ss[:, 8:11] + ss[:, 11:14]       # force on body 2
        # force on the lower body of the pair, z component
        f_low_z = np.where(z2 < z1, f[:, 2], -f[:, 2])
        lo = np.minimum(z1, z2)
        hi = np.maximum(z1, z2)
        for k, zc in enumerate(centers):
            cross = (lo < zc) & (hi >= zc)
            sigv[k] = -f_low_z[cross].sum() / (math.pi * R * R)
    with np.errstate(divide="ignore", invalid="ignore"):
        kapp = np.where(sigv > 0, pressure / sigv, np.nan)
    sc["floor_force"] = floor_fz
    sc["wall_vertical_force"] = wall_fz
    sc["weight"] = bed.weight
    sc["floor_force_ratio"] = floor_fz / bed.weight
    sc["container_force_ratio"] = (floor_fz + wall_fz) / bed.weight
    lower = (centers < 0.5 * h) & np.isfinite(kapp)
    sc["apparent_K_lower"] = (float(pressure[lower].sum() / sigv[lower].sum())
                              if lower.any() and sigv[lower].sum() > 0 else float("nan"))
    sc["wall_pressure_mean"] = float(fh.sum() / (2 * math.pi * R * h)) if h > 0 else float("nan")
    sc["kinetic_energy"] = float(utils.kineticEnergy())
    sc["unbalanced_force"] = float(utils.unbalancedForce())
    sc["floor_z"] = zf
    sc["time"] = float(O.time)
    sc["iter"] = int(O.iter)
    arrays = {
        "band_bottom": (edges[:-1], "m"),
        "band_top": (band_top, "m"),
        "band_center": (centers, "m"),
        "wall_force_horizontal": (fh, "N"),
        "wall_force_vertical": (fv, "N"),
        "wall_contacts": (ncont, "1"),
        "wall_pressure": (pressure, "Pa"),
        "vertical_stress": (sigv, "Pa"),
        "apparent_K": (kapp, "1"),
        "angle_bin_edges": (ANGLE_EDGES, "deg"),
        "angle_histogram": (st["histogram"], "1"),
        "angle_histogram_central": (stc["histogram"], "1"),
        "fabric_tensor": (st["fabric"], "1"),
        "fabric_tensor_central": (stc["fabric"], "1"),
    }
    return sc, arrays


SCALAR_UNITS = {
    "surface_height": "m", "solid_fraction": "1", "bulk_density": "kg/m^3",
    "bulk_density_overall": "kg/m^3", "floor_force": "N", "wall_vertical_force": "N",
    "weight": "N", "floor_force_ratio": "1", "container_force_ratio": "1",
    "apparent_K_lower": "1", "wall_pressure_mean": "Pa", "kinetic_energy": "J",
    "unbalanced_force": "1", "floor_z": "m", "time": "s", "iter": "1",
    "contacts_sphere_sphere": "1", "contacts_central": "1", "coordination_number": "1",
}
for _k in ("mean", "median", "force_weighted", "load_weighted"):
    SCALAR_UNITS["structure_angle_" + _k] = "deg"
    SCALAR_UNITS["structure_angle_central_" + _k] = "deg"


def quick_measure(p, bed, h0):
    """The per-sample observables (cheap enough to take every record interval)."""
    pos = sphere_positions(bed)
    h = surface_height(p, bed, pos)
    phi = solid_fraction(p, bed, h, pos)
    ss, _sw = contact_arrays(bed)
    st = angle_stats(ss)
    return {
        "settlement": (h0 - h) if h0 is not None else 0.0,
        "surface_height": h,
        "solid_fraction": phi,
        "structure_angle_mean": st["mean"],
        "structure_angle_median": st["median"],
        "structure_angle_load_weighted": st["load_weighted"],
        "coordination_number": 2.0 * st["count"] / len(bed.spheres),
        "energy_kinetic": float(utils.kineticEnergy()),
    }


OBS_UNITS = {
    "settlement": "m", "floor_displacement": "m", "surface_height": "m",
    "solid_fraction": "1", "structure_angle_mean": "deg", "structure_angle_median": "deg",
    "structure_angle_load_weighted": "deg", "coordination_number": "1",
    "energy_kinetic": "J", "unbalanced_force": "1",
}


# --------------------------------------------------------------------------
# HDF5 history
# --------------------------------------------------------------------------
def utc_now():
    return datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0).isoformat()


class History:
    """Incremental writer of the project's history layout (observables + /yade)."""

    def __init__(self, path, p, source, names):
        import h5py
        self.h5py = h5py
        self.path = path
        d = os.path.dirname(os.path.abspath(path))
        if not os.path.isdir(d):
            raise UsageError("--history: folder does not exist: %s" % d)
        tmp = path
        try:
            self.f = h5py.File(tmp, "w")
        except OSError as exc:
            raise UsageError("--history: cannot write %s: %s" % (path, exc))
        f = self.f
        f.attrs["format"] = "sim-history"
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["creator"] = CREATOR
        f.attrs["created"] = utc_now()
        f.attrs["status"] = "running"
        f.attrs["complete"] = False
        sc = f.create_group("scene")
        sc.attrs["toml"] = to_toml(p)
        sc.attrs["source"] = source
        obs = f.create_group("observables")
        self.names = list(names)
        first = None
        self.ds = {}
        for name in self.names:
            g = obs.create_group(name)
            if first is None:
                g.create_dataset("step", shape=(0,), maxshape=(None,), dtype="int64", chunks=(1024,))
                g.create_dataset("time", shape=(0,), maxshape=(None,), dtype="float64", chunks=(1024,))
                g["time"].attrs["unit"] = "s"
                first = g
            else:
                g["step"] = first["step"]   # hard links to one shared pair
                g["time"] = first["time"]
            v = g.create_dataset("value", shape=(0,), maxshape=(None,), dtype="float64",
                                 chunks=(1024,))
            v.attrs["unit"] = OBS_UNITS.get(name, "1")
            self.ds[name] = v
        self.step_ds = first["step"]
        self.time_ds = first["time"]
        self.yade = f.create_group("yade")
        self.n = 0
        self.buf = []
        f.flush()

    def append(self, step, t, values):
        self.buf.append((step, t, values))
        if len(self.buf) >= 50:
            self.flush()

    def flush(self):
        if not self.buf:
            self.f.flush()
            return
        k = len(self.buf)
        n0 = self.n
        self.step_ds.resize((n0 + k,))
        self.time_ds.resize((n0 + k,))
        self.step_ds[n0:] = [b[0] for b in self.buf]
        self.time_ds[n0:] = [b[1] for b in self.buf]
        for name, ds in self.ds.items():
            ds.resize((n0 + k,))
            ds[n0:] = [b[2].get(name, float("nan")) for b in self.buf]
        self.n += k
        self.buf = []
        self.f.flush()

    def set_attrs(self, attrs, group=None):
        g = self.yade if group is None else self.yade.require_group(group)
        for k, v in attrs.items():
            if v is None:
                continue
            g.attrs[k] = v

    def write_state(self, group, scalars, arrays):
        g = self.yade.require_group(group)
        for k, v in scalars.items():
            g.attrs[k] = v
        g.attrs["scalar_units"] = json.dumps({k: SCALAR_UNITS.get(k, "1") for k in scalars})
        for name, (arr, unit) in arrays.items():
            ds = g.create_dataset(name, data=np.asarray(arr))
            ds.attrs["unit"] = unit
        self.f.flush()

    def close(self, status="complete"):
        self.flush()
        self.f.attrs["status"] = status
        self.f.attrs["complete"] = (status == "complete")
        self.f.close()


def dem_attrs(p, bed):
    """DEM parameters for /yade attrs."""
    a = {
        "particle_count": len(bed.spheres),
        "seed": int(p["dem.seed"]),
        "yade_version": YADE_VERSION,
        "threads": int(os.environ.get("OMP_NUM_THREADS", "1")),
        "timestep": float(O.dt),
        "particle_diameter": p["dem.particle_diameter"],
        "size_spread": p["dem.size_spread"],
        "young": p["dem.young"],
        "poisson": p["dem.poisson"],
        "en": p["dem.en"],
        "et": p["dem.et"],
        "local_damping_rest": p["dem.damping"],
        "friction_angle": p["material.friction_angle"],
        "wall_friction_angle": p["dem.wall_friction_angle"],
        "particle_density": p["material.particle_density"],
        "bin_diameter": p["bin.diameter"],
        "segments": int(p["dem.segments"]),
        "total_mass": float(bed.mass.sum()),
        "weight": bed.weight,
        "contact_model": "ViscElMat linear spring-dashpot, Coulomb friction",
        "normal_stiffness_mean": float(p["dem.young"] * bed.radius.mean()),
    }
    return a


def params_from_tags():
    """Parameters stored in a packing by deposit.py (O.tags['yade_scripts_params'])."""
    try:
        raw = O.tags["yade_scripts_params"]
    except Exception:
        return None
    return json.loads(raw)


def load_packing(path):
    if not os.path.isfile(path):
        raise UsageError("packing: file not found: %s" % path)
    try:
        O.load(path)
    except Exception as exc:
        raise UsageError("packing: cannot load %s: %s" % (path, str(exc).splitlines()[0] if str(exc) else type(exc).__name__))
    stored = params_from_tags()
    if stored is None:
        raise UsageError("packing: %s was not written by deposit.py (no stored parameters)" % path)
    return stored


class Clock:
    """Wall time spent stepping (O.run) versus measuring."""

    def __init__(self):
        self.step_wall = 0.0
        self.steps = 0
        self.t0 = time.time()

    def run(self, n):
        t = time.time()
        O.run(int(n), True)
        self.step_wall += time.time() - t
        self.steps += int(n)

    def total(self):
        return time.time() - self.t0
