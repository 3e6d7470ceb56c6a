"""Chain assembly: a validated scene -> per-layer arrays (Ch. 4, Eq. 4-10..4-14).

Conventions used everywhere in the package:

* layers are indexed from the TOP (index 0, the free surface) to the BOTTOM
  (index n-1, resting on the floor), as in the thesis (layer 1 = top);
* spring ``i`` sits below layer ``i``: it joins layer i to layer i+1, and spring
  n-1 joins the bottom layer to the floor. The stiffness matrix is therefore
  fixed-free, diagonal ``s_{i-1} + s_i`` (``s_0`` at the top), as Eq. (4-14);
* displacements are upward, measured from the static equilibrium under gravity;
  spring ``i`` carries the weight of layers 0..i as a preload ``P_i``;
* the material form is PER UNIT CROSS-SECTIONAL AREA (as Appendix A and D): mass
  in kg/m^2, stiffness in N/m per m^2, forces in N/m^2 (Pa). Multiply by
  the floor area (pi D^2 / 4) for the whole bin. A raw ``[chain]`` is in kg and N/m.

Inter-layer stiffness (Eq. 4-5, 4-14): ``s = 2 k_A sin^2(theta)``, one value per
contact between adjacent layers, independent of the layer thickness: the thesis'
layer is one kernel (Table 4-1: 5 mm, 60 layers in 292 mm), and so is ``k_A``,
measured on a two-layer column (Sec. 4.5). ``material.stiffness_law = "stress-power"`` multiplies
each spring by a power of the static stress it carries (:mod:`sim.model.stiffness`).
"""

from dataclasses import dataclass, field

import numpy as np

from sim.core.vector import net_forces, spring_forces  # noqa: F401  (the chain's vector forms, shared)
from sim.errors import SceneError
from sim.model.packing import (RATIO_DENSEST, THETA_DENSEST, density_ratio, spring_stiffness,
                               structure_angle_from_ratio)
from sim.model.stiffness import stiffness_factor
from sim.model.wall import wall_capacity, wall_springs
from sim.model.twin import TWIN_COORDINATION, TWIN_SOLID_FRACTION, twin_fill, twin_rigidity


@dataclass
class Chain:
    """Per-layer arrays of the layered model, top layer first.

    mass : ndarray, shape (n,)  kg/m^2 (raw chain: kg)
    stiffness : ndarray, shape (n,)  N/m per m^2; spring below each layer
    stiffness_max : ndarray, shape (n,)  the stiffest each spring can become
        (consolidation raises theta toward 60 deg); used for the stable dt
    preload : ndarray, shape (n,)  Pa; static compressive force of each spring
    weight : ndarray, shape (n,)  Pa; gravity force on each layer, taken as
        preload differences so that the static state is exactly balanced
    thickness, height : ndarray, shape (n,)  m; layer thickness, centre above floor
    theta : ndarray, shape (n,) or None  deg, structure angle
    ground : ndarray, shape (n,) or None  N/m per m^2; each layer's spring to the container
        (the wall, :mod:`sim.model.wall`), None without a wall
    wall_capacity : ndarray, shape (n,) or None  Pa; the friction capacity of each layer's slider
        on the wall (``model.wall = "jenkins"``), None for another wall
    """

    mass: np.ndarray
    stiffness: np.ndarray
    stiffness_max: np.ndarray
    preload: np.ndarray
    weight: np.ndarray
    thickness: np.ndarray | None = None
    height: np.ndarray | None = None
    theta: np.ndarray | None = None
    overburden: np.ndarray | None = None
    per_area: bool = True
    ground: np.ndarray | None = None
    wall_capacity: np.ndarray | None = None
    material: dict = field(default_factory=dict)

    @property
    def n(self):
        return self.mass.size

    @property
    def mass_unit(self):
        return "kg/m^2" if self.per_area else "kg"

    @property
    def stiffness_unit(self):
        return "N/m^3" if self.per_area else "N/m"

    @property
    def force_unit(self):
        return "Pa" if self.per_area else "N"

    def stiffness_matrix(self):
        """Dense fixed-free stiffness matrix (tests, small chains), with the wall springs on its diagonal."""
        k = laplacian_dense(self.stiffness)
        return k + np.diag(self.ground) if self.ground is not None else k

    def model_arrays(self):
        """name -> (array, unit) written to /model of a history."""
        out = {
            "mass": (self.mass, self.mass_unit),
            "stiffness": (self.stiffness, self.stiffness_unit),
            "preload": (self.preload, self.force_unit),
        }
        if self.thickness is not None:
            out["layer_thickness"] = (self.thickness, "m")
            out["height"] = (self.height, "m")
        if self.theta is not None:
            out["structure_angle"] = (self.theta, "deg")
        if self.ground is not None:
            out["wall_stiffness"] = (self.ground, self.stiffness_unit)
        if self.wall_capacity is not None:
            out["wall_capacity"] = (self.wall_capacity, self.force_unit)
        return out


def laplacian_dense(s):
    """Fixed-free chain matrix with spring ``s[i]`` below node i (node n-1 on ground)."""
    diag, off = tridiagonal(s)
    return np.diag(diag) + np.diag(off, 1) + np.diag(off, -1)


def tridiagonal(s):
    """Diagonal and off-diagonal of the fixed-free stiffness matrix."""
    diag = s.copy()
    diag[1:] += s[:-1]
    return diag, -s[:-1]


def gershgorin_omega_max(mass, stiffness, ground=None):
    """Upper bound (rad/s) of the chain's highest natural frequency.

    Gershgorin's theorem on M^-1 K (similar to M^-1/2 K M^-1/2): every eigenvalue
    lies below max_i (|K_ii| + sum_j |K_ij|) / m_i = (2 (s_{i-1} + s_i) + g_i) / m_i,
    ``g_i`` a spring to the container (the wall, on the diagonal only). It is exact in
    the limit for a uniform chain (2 sqrt(s/m)) and stays a valid bound however much
    the stiffness varies from layer to layer.
    """
    above = np.concatenate(([0.0], stiffness[:-1]))
    diag = 2.0 * (above + stiffness) + (ground if ground is not None else 0.0)
    return float(np.sqrt(np.max(diag / mass)))


def _structure_angle(mat, source):
    """Structure angle (deg) from the scene, or from Eq. (4-26)."""
    if "structure_angle" in mat:
        return mat["structure_angle"]
    ratio = mat["particle_density"] / mat["bulk_density"]
    try:
        return structure_angle_from_ratio(ratio)
    except ValueError as exc:
        raise SceneError(f"`material.bulk_density`: {exc}", key="material.bulk_density", source=source) from None


def max_bulk_density(mat):
    """Densest packing (kg/m^3): the scene's value, or Eq. (4-26) at theta = 60 deg."""
    if "max_bulk_density" in mat:
        return mat["max_bulk_density"]
    if "particle_density" in mat:
        return mat["particle_density"] / RATIO_DENSEST
    return None


def build_chain(scene):
    """Assemble the chain of a validated :class:`~sim.scene.Scene`."""
    model = scene.section("model")
    g = model["g"] if model["gravity"] else 0.0
    if "chain" in scene.data:
        ch = scene.section("chain")
        count = ch.get("count") or len(ch["mass"] if isinstance(ch["mass"], list) else ch["stiffness"])
        mass = np.broadcast_to(np.asarray(ch["mass"], float), (count,)).copy()
        stiff = np.broadcast_to(np.asarray(ch["stiffness"], float), (count,)).copy()
        preload = g * np.cumsum(mass)
        return Chain(mass, stiff, stiff.copy(), preload, _weights(preload), per_area=False)

    mat, lay, binsec = scene.section("material"), scene.section("layers"), scene.section("bin")
    height = binsec["height"]
    twin = "dem" in scene.data and "unit_area_rigidity" not in mat and "diameter" in binsec
    if twin:  # a DEM twin: the fill its deposit reaches (sim.model.twin.twin_fill)
        height = twin_fill(scene.data)[0]
    n = lay["count"] if "count" in lay else max(1, round(height / lay["thickness"]))
    le = height / n
    rho = mat["bulk_density"]
    theta = _structure_angle(mat, scene.source)
    k_a = mat.get("unit_area_rigidity")
    if k_a is None:  # a DEM twin: the layer spring from the contact law (sim.model.twin)
        k_a = twin_rigidity(scene.section("dem"), mat.get("solid_fraction", TWIN_SOLID_FRACTION),
                            mat.get("coordination_number", TWIN_COORDINATION), le, theta)
    mass = np.full(n, rho * le)
    thickness = np.full(n, le)
    centre = height - (np.arange(n) + 0.5) * le
    # material.stiffness_law: uniform, or a power of each spring's static stress (sim.model.stiffness)
    factor = stiffness_factor(scene, thickness, mass, model["g"])
    stiff = spring_stiffness(k_a, theta) * factor
    if model["consolidation"] == "wedge-in" and model["theta_relation"] == "density":
        stiff_max = spring_stiffness(k_a, THETA_DENSEST) * factor
        stiff_max = np.maximum(stiff_max, stiff)
    else:
        stiff_max = stiff.copy()
    preload = g * np.cumsum(mass)
    rho_max = max_bulk_density(mat)
    material = {
        "bulk_density": rho,
        "particle_density": mat.get("particle_density"),
        "max_bulk_density": rho_max,
        "unit_area_rigidity": k_a,
        "friction_angle": mat.get("friction_angle"),
        "theta0": theta,
        "density_ratio": density_ratio(theta),
    }
    return Chain(mass, stiff, stiff_max, preload, _weights(preload), thickness=thickness, height=centre,
                 theta=np.full(n, theta), overburden=model["g"] * np.cumsum(mass), per_area=True,
                 material=material, ground=wall_springs(scene, thickness),
                 wall_capacity=wall_capacity(scene, thickness, rho, model["g"]))


def _weights(preload):
    """Gravity force per layer as differences of the preloads (exact static balance)."""
    w = preload.copy()
    w[1:] -= preload[:-1]
    return w
