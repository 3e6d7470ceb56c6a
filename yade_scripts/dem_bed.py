"""The YADE side of the cross-check scripts: materials, container, engines, the bed.

Runs inside Debian's YADE Python (``yade -n -x script.py ...``) or inside plain
``/usr/bin/python3`` (``python3 script.py ...``), where YADE's Python modules are
imported from their installed folder and no console or XMLRPC ports are opened.
It must not import the ``sim`` package.

:class:`Bed` finds the container and the spheres of the current scene and reads
them into a :class:`dem_measure.Packing`; :func:`full_measure` and
:func:`quick_measure` add YADE's own quantities (kinetic energy, unbalanced force,
clock) to the pure measurements of ``dem_measure``.
"""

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

import dem_measure as dm  # noqa: E402
from dem_history import creator  # noqa: E402
from dem_params import G, UsageError  # noqa: E402

# used by the scripts through this module
REEXPORTED = (pack, HarmonicMotionEngine)

YADE_VERSION = str(yade.config.version)
CREATOR = creator(YADE_VERSION)


# --------------------------------------------------------------------------
# scene
# --------------------------------------------------------------------------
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
        self.wall_set = set(self.walls)
        self.ids = np.array(self.spheres, dtype=np.int64)
        self.floor_ids = np.array(self.floor, dtype=np.int64)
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

    def positions(self):
        return np.array([tuple(O.bodies[i].state.pos) for i in self.spheres], dtype=float)

    def contacts(self):
        """Real interactions as contact rows: (sphere-sphere, sphere-wall)."""
        ss, sw = [], []
        walls = self.wall_set
        for i in O.interactions:
            if not i.isReal:
                continue
            g, ph = i.geom, i.phys
            n, c = g.normal, g.contactPoint
            fn, fs = ph.normalForce, ph.shearForce
            row = (i.id1, i.id2, n[0], n[1], n[2], c[0], c[1], c[2],
                   fn[0], fn[1], fn[2], fs[0], fs[1], fs[2])
            (sw if i.id1 in walls or i.id2 in walls else ss).append(row)
        return dm.contacts(ss), dm.contacts(sw)

    def packing(self):
        """The current state as a :class:`dem_measure.Packing`."""
        ss, sw = self.contacts()
        return dm.Packing(self.positions(), self.radius, self.mass, self.ids, self.floor_ids,
                          self.floor_z(), ss, sw)


# --------------------------------------------------------------------------
# measurements: dem_measure's, plus YADE's own quantities
# --------------------------------------------------------------------------
def full_measure(p, bed):
    """Everything of a rest (or end-of-run) state; returns (scalars dict, arrays dict)."""
    sc, arrays = dm.full_measure(p, bed.packing(), bed.weight)
    sc["kinetic_energy"] = float(utils.kineticEnergy())
    sc["unbalanced_force"] = float(utils.unbalancedForce())
    sc["floor_z"] = bed.floor_z()
    sc["time"] = float(O.time)
    sc["iter"] = int(O.iter)
    return sc, arrays


def quick_measure(p, bed, h0):
    """The per-sample observables of ``dem_measure.quick_measure`` and the kinetic energy."""
    q = dm.quick_measure(p, bed.packing(), h0)
    q["energy_kinetic"] = float(utils.kineticEnergy())
    return q


# --------------------------------------------------------------------------
# run metadata, packings, wall time
# --------------------------------------------------------------------------
def dem_attrs(p, bed):
    """DEM parameters for /yade attrs."""
    return {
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
