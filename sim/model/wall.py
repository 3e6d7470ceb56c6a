"""The bin wall as a component: each layer's elastic contact with the wall, a spring to the container.

Physics (``model.wall = "elastic"``). The thesis' bin moved with the shaker (Sec. 4.4, 6.5),
and the grain touches its wall over ``pi D le`` per layer. Before the grain slips on the
wall, that contact is elastic: a shear stiffness ``k_ws`` (``material.wall_stiffness``,
Pa/m: wall shear stress per metre of the grain's displacement relative to the wall). Per
unit cross-section (the chain's form, ``pi D^2 / 4``) layer i is held to the container by

    k_w,i = 4 le_i k_ws / D          (N/m per m^2),

a force ``k_w,i (z - r_i - x_i)`` on the layer (z: the container's, i.e. the floor's,
displacement; r_i: the layer's settlement, the closures of the springs below it). The chain's
static state is unchanged (the springs carry the weight as before; the wall spring is the
contact's incremental stiffness about it). The rest position follows the settlement because a
layer that has settled rests against the wall where it now is: the grain slid down the wall
while it compacted, in the slips that the elastic element leaves out. Anchored at the start
instead, the spring would hold a settled bed up by ``k_w,i`` times its settlement (about a third
of a layer's weight after 11 mm in the wheat bin) and resist the compaction it should not see.

What it changes. With a uniform ``k_ws`` every eigenvalue rises by ``w_w^2 = 4 k_ws /
(rho D)``: ``f_j^2 = f_chain,j^2 + f_w^2``. A uniform fixed-free chain has ``1 : 3 : 5``;
the measured wheat column 3.5 / 7.0 / 11.0 Hz (Table 6-2), ``1 : 2 : 3.14``, is what a
chain of about 2.1 Hz held to its wall at about 2.8 Hz gives (3.6 / 7.0 / 11.0 Hz). The
wall's frictional loss when the grain slips is not in this element; the container friction
dampers (``model.damping_reference = "container"``) carry it, or the Jenkins wall below.

Physics (``model.wall = "jenkins"``). The same spring in series with a Coulomb slider (a
Jenkins element): the grain sticks to the wall while the spring's force stays within the
wall's friction capacity and slips beyond it,

    |k_w,i (z - r_i - p_i - x_i)| <= C_i = 4 le_i mu p_h(y_i) / D     (Pa),

p_i the slider's accumulated slip (``State.wslip``), p_h Janssen's lateral pressure (Eq. 5-1)
at the layer's mid-depth y_i with the wall friction mu and the ratio K of the scene (the same
``material.wall_friction`` / ``dem.wall_friction_angle`` and ``loads.k_method`` /
``loads.lateral_ratio`` as :func:`sim.model.compaction.reference_stress`): the shear the wall
can give the layer, per unit cross-section. Summed over a deep bed it approaches the bed's
weight, which is what braces a deep narrow column against its floor's motion. A slip returns
the trial force to +-C_i (return mapping, exact for the element); the energy the slider takes
over a step, its slip at the step's mean force ``0.5 (f_n + f_n-1) dp``, joins the dissipation
(it closes the spring's energy exactly, so the energy balance still closes).
Limits: the slider starts centred (zero wall force: the chain's springs carry the static
weight as in every scene; Janssen's mobilised wall shear is not a preload here: a slider
started at its capacity, with the chain's preloads reduced by the wall's share, settled the
stored DEM twins as the centred one within a fraction of a per cent, since the sliders reach
their slipping state within the first drive cycles either way), the
capacity is the static Janssen one (not updated as the lateral pressure changes in a cycle),
and cycle-jumping keeps the slips as stepped (it extrapolates the closures only). The modes
and the steady solve take the element as its elastic spring (the stick limit).

Where it acts: :func:`wall_springs` builds the per-layer array (``Chain.ground``); the
modes (:func:`sim.model.eigen.natural_modes`), the steady solve
(:func:`sim.model.banded.floor_driven`), the stability bound
(:func:`sim.model.chain.gershgorin_omega_max`) and the leapfrog kernels (``Variant.wall``:
the force joins each layer's net force, its energy the elastic energy, its work the
container's) take it. The thesis' scenes have no wall (``"none"``, the default): nothing
is built, compiled or written for them.
"""

import math

import numpy as np

from sim.model.janssen import janssen, lateral_ratio
from sim.model.twin import DEM_DEFAULTS, twin_wall_stiffness

#: the wall models ``model.wall`` names
WALLS = ("none", "elastic", "jenkins")


def janssen_constants(scene):
    """(K, mu) of the scene's Janssen pressure: ``loads.lateral_ratio`` or ``loads.k_method`` of the
    internal friction angle; ``material.wall_friction``, else tan of ``dem.wall_friction_angle`` or of
    the internal friction angle."""
    phi = scene.get("material.friction_angle", 25.0)
    loads = scene.section("loads")
    k = loads.get("lateral_ratio") or lateral_ratio(phi, loads.get("k_method", "rankine"))
    mu = scene.get("material.wall_friction")
    if mu is None:
        mu = math.tan(math.radians(scene.get("dem.wall_friction_angle") or phi))
    return k, mu


def janssen_vertical_stress(scene, thickness, rho, g):
    """Pa: Janssen's static vertical stress p_h0 / K (Eq. 5-1) at the bottom of each layer, top first (spring i
    carries layers 0..i: its depth is the sum of their thicknesses), in the scene's bin (``bin.diameter``; K and
    mu by :func:`janssen_constants`)."""
    k, mu = janssen_constants(scene)
    return janssen(np.cumsum(thickness), rho, scene.get("bin.diameter"), k, mu, g) / k


def wall_springs(scene, thickness):
    """Per-layer spring to the container (N/m per m^2), or None without a wall.

    thickness : ndarray, shape (n,)  m, the layers' thicknesses
    """
    if scene.get("model.wall", "none") == "none":
        return None
    k_ws = scene.get("material.wall_stiffness")
    if k_ws is None:  # a DEM twin: the DEM's wall contacts in shear (sim.model.twin)
        k_ws = twin_wall_stiffness({**DEM_DEFAULTS, **scene.section("dem")})
    diameter = scene.get("bin.diameter")
    return 4.0 * np.asarray(thickness, float) * k_ws / diameter



def wall_capacity(scene, thickness, bulk_density, g):
    """Per-layer friction capacity C_i (Pa) of the Jenkins wall, or None for another wall.

    thickness : ndarray, shape (n,)  m, the layers' thicknesses, top first
    bulk_density : float  kg/m^3
    g : float  m/s^2
    """
    if scene.get("model.wall", "none") != "jenkins":
        return None
    le = np.asarray(thickness, float)
    diameter = scene.get("bin.diameter")
    k, mu = janssen_constants(scene)
    depth = np.cumsum(le) - 0.5 * le
    return 4.0 * le * mu * janssen(depth, bulk_density, diameter, k, mu, g) / diameter
