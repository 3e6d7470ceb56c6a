"""Dampers of the layered chain: viscous, thesis friction (describing function), Coulomb.

Where each damper sits (``model.damping_reference``):

* ``absolute`` (thesis Eq. 4-13, diagonal [C_d]): element i acts on the absolute
  velocity of layer i (a dashpot to the inertial frame); its amplitude is |X_i|;
* ``relative``: element i sits in parallel with spring i (between layer i and the
  layer below, or the floor for the bottom layer); its amplitude is |X_i - X_{i+1}|.

Friction capacity (Eq. 4-1, 4-2): a particle of layer i rests on two particles of
the layer below (Fig. 4-1b), each contact giving ``F_d = sigma_v tan(phi) sin(theta)``
with ``sigma_v`` the overburden (weight per area of layers 0..i, Appendix A's
``i * le * rho * g``). Eq. (4-3) doubles it: ``c_d = 2 (4 F_d / (pi w X))``. We
write the capacity of the layer's friction element as ``C_i = 2 F_d`` so that

* ``eq-4-3``: ``c_i = 4 C_i / (pi w X_i)``, the first-harmonic describing function
  of a dry-friction element of capacity C_i: per cycle it dissipates
  ``pi c w X^2 = 4 C X``, exactly what the ``coulomb`` element of the same
  capacity dissipates; the two forms are interchangeable in energy.
* ``appendix-a``: Appendix A's code: damping FORCE amplitude
  ``min(C_a, w^2 m X)`` with ``C_a = sigma_v tan(phi) sin(2 theta)``, i.e.
  ``c_i = min(C_a / (w X), w m)`` (the code puts this force in fixed quadrature;
  as a describing function it is in phase with each layer's own velocity).

Vanishing amplitude: ``4 C / (pi w X)`` grows without bound as X -> 0. The
coefficient is capped at ``c_cap = m_i * w_max`` (w_max: the chain's Gershgorin
bound), i.e. the layer is effectively stuck: at the drive frequency this is a
damping ratio ``w_max / (2 w)`` >> 1. The cap keeps the implicit (Newmark
gamma = 1/2) damping update monotone (h c / 2m <= h w_max / 2 < 1 at any stable
dt) and removes the 0 * inf at rest; it does not depend on dt.
"""

import math
from dataclasses import dataclass

import numpy as np

from sim.core.friction import FORM_APPENDIX_A, FORM_EQ_4_3, equivalent_coefficients
from sim.model.chain import gershgorin_omega_max
from sim.model.compaction import restitution_damping_ratio
from sim.model.eigen import natural_modes

FORMS = {"eq-4-3": FORM_EQ_4_3, "appendix-a": FORM_APPENDIX_A}


@dataclass
class Damping:
    """Damper description, one element per layer.

    kind : "none" | "viscous" | "friction" | "coulomb" | "modal"
    reference : "absolute" | "relative"
    coefficient : ndarray (n,) or None  N s/m per m^2; viscous coefficient
    capacity : ndarray (n,) or None  Pa; friction capacity C_i (see module doc)
    cap : ndarray (n,) or None  N s/m per m^2; upper bound of the friction coefficient
    form : "eq-4-3" | "appendix-a"
    ratio : float or None  damping ratio (viscous by ratio, modal)
    """

    kind: str
    reference: str = "absolute"
    coefficient: np.ndarray | None = None
    capacity: np.ndarray | None = None
    cap: np.ndarray | None = None
    form: str = "eq-4-3"
    ratio: float | None = None
    mass: np.ndarray | None = None

    @property
    def relative(self):
        return self.reference == "relative"

    @property
    def container(self):
        """Absolute dampers referenced to the container (its floor velocity), not to the ground."""
        return self.reference == "container"

    @property
    def amplitude_dependent(self):
        return self.kind in ("friction", "coulomb")

    def element_amplitudes(self, x, z):
        """Amplitude seen by each element from complex layer amplitudes.

        x : ndarray complex (n,)  layer amplitudes, top first
        z : complex  floor amplitude
        """
        if self.relative:
            below = np.concatenate((x[1:], [z]))
            return np.abs(x - below)
        if self.container:
            return np.abs(x - z)
        return np.abs(x)

    def equivalent(self, amplitude, omega):
        """Equivalent viscous coefficient of each element (describing function).

        amplitude : ndarray (n,)  m, element amplitudes (see ``element_amplitudes``)
        omega : float  rad/s
        """
        if self.kind == "viscous":
            return self.coefficient
        if self.kind == "none":
            return np.zeros_like(amplitude)
        if self.kind == "coulomb":
            form = FORM_EQ_4_3  # the exact describing function of a Coulomb element
        else:
            form = FORMS[self.form]
        out = np.empty_like(np.asarray(amplitude, float))
        equivalent_coefficients(form, self.capacity, self.mass, self.cap, np.asarray(amplitude, float),
                                omega, out)
        return out


def friction_capacity(chain, form):
    """Capacity C_i (Pa) of each layer's friction element for ``form``."""
    phi = math.radians(chain.material["friction_angle"])
    theta = np.radians(chain.theta)
    sigma = chain.overburden
    if form == "appendix-a":
        return sigma * math.tan(phi) * np.sin(2.0 * theta)
    return 2.0 * sigma * math.tan(phi) * np.sin(theta)


def omega_first(chain):
    """Fundamental angular frequency of the chain (rad/s), from :func:`sim.model.eigen.natural_modes`."""
    return float(math.sqrt(max(natural_modes(chain.mass, chain.stiffness, count=1, vectors=False, ground=chain.ground).omega2[0], 0.0)))


def build_damping(scene, chain):
    """Damper of a validated scene for its chain.

    ``damping_ratio`` for ``viscous`` sets the ratio of the FIRST mode: absolute
    (mass-proportional) ``c_i = 2 zeta w_1 m_i``; relative (stiffness-proportional)
    ``c_i = 2 zeta s_i / w_1``.
    """
    m = scene.section("model")
    kind, ref = m["damping"], m["damping_reference"]
    if kind == "none":
        return Damping("none", ref, mass=chain.mass)
    if kind in ("viscous", "modal"):
        ratio = m.get("damping_ratio")
        if kind == "modal":
            return Damping("modal", ref, ratio=ratio, mass=chain.mass)
        if "restitution" in m:
            # contact dashpots: a two-layer contact of reduced mass m/2 and spring s with restitution e
            coef = 2.0 * restitution_damping_ratio(m["restitution"]) * np.sqrt(chain.stiffness * chain.mass / 2.0)
        elif ratio is None:
            coef = np.full(chain.n, float(m["damping_coefficient"]))
        else:
            w1 = omega_first(chain)
            coef = 2.0 * ratio * w1 * chain.mass if ref != "relative" else 2.0 * ratio * chain.stiffness / w1
        return Damping("viscous", ref, coefficient=coef, ratio=ratio, mass=chain.mass)
    form = m["friction_form"] if kind == "friction" else "eq-4-3"
    cap = chain.mass * gershgorin_omega_max(chain.mass, chain.stiffness_max, chain.ground)
    return Damping(kind, ref, capacity=friction_capacity(chain, form), cap=cap, form=form, mass=chain.mass)


def modal_operators(chain, ratio, dt):
    """Implicit update of modal damping: C = M Phi diag(2 zeta w_j) Phi^T M (Phi mass-normalised).

    Every mode j gets the damping ratio ``ratio``. Returns A, B (n, n) with
    v_{n+1/2} = A v_{n-1/2} + B F_n, from (M/h + C/2) v+ = (M/h - C/2) v- + F.
    """
    modes = natural_modes(chain.mass, chain.stiffness, ground=chain.ground)
    mphi = chain.mass[:, None] * modes.shapes.T
    c = mphi @ np.diag(2.0 * ratio * np.sqrt(np.maximum(modes.omega2, 0.0))) @ mphi.T
    m = np.diag(chain.mass)
    lhs = m / dt + 0.5 * c
    return np.linalg.solve(lhs, m / dt - 0.5 * c), np.linalg.solve(lhs, np.eye(chain.n))
