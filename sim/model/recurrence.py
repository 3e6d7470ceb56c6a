"""The thesis' steady-state recurrence (Eq. 4-20, 4-22), ported from Appendix A.

The chain's own steady response, on its arrays: method ``thesis`` of :mod:`sim.steady`
and the time domain's Appendix A friction (:mod:`sim.model.drive`) both march it here.

The TOP amplitude X_0 is prescribed (Eq. 4-15) and each layer equation gives the
amplitude of the layer below it:

    X_1     = ((p^2 m_0 + k_0) X_0 + q_0) / k_0                          (4-20)
    X_{i+1} = ((p^2 m_i + k_{i-1} + k_i) X_i - k_{i-1} X_{i-1} + q_i) / k_i   (4-22)

with ``p = i w`` (Appendix A ``comp1``, so ``p^2 = -w^2``) and ``k_i`` the spring
below layer i. Continuing Eq. (4-22) at the bottom layer gives the floor motion
``Z = X_n`` that produces the prescribed top (the thesis stops at X_{n-1}).

Damping term ``q_i`` (a force amplitude per unit area):

* friction (Appendix A): ``q_i = i * min(fd1_i, w^2 m_i Re X_i)`` with
  ``fd1_i = rho g (i+1) le tan(phi) sin(2 theta)`` (the ``appendix-a`` capacity
  of :func:`sim.model.damping.friction_capacity`): a force in FIXED quadrature
  with the top motion, not with each layer's velocity, and ``Re`` because the
  code stores ``fd2`` in a real variable;
* viscous, absolute: ``q_i = i w c_i X_i``; relative: ``k_i = s_i + i w c_i``.
  These are exactly the equations :mod:`sim.model.banded` solves.

The march is a three-term recurrence run in the direction in which it is an
initial-value problem: it amplifies the part of each rounding error that grows
downward, which is harmless while the true response itself grows (a single
evanescent wave above the cut-off) and ruinous when the response must stay
bounded over many layers (the validation report measures where).

Above the chain's cut-off frequency (:func:`cutoff_frequency`) every solution of
the layer equations grows or decays exponentially with depth; with the top
prescribed the march follows the growing one, so the floor amplitude it returns
grows like ``|lambda|^n`` and overflows for a long chain. The recurrence returns
what it computed (possibly inf or nan); :func:`sim.model.bounds.check_response`
refuses such results.
"""

from dataclasses import dataclass

import numpy as np

from sim.errors import InputError


@dataclass
class ThesisResult:
    """x : complex (n,) layer amplitudes, top first; z : complex floor amplitude;
    force : complex (n,) damping force amplitudes q_i."""

    x: np.ndarray
    z: complex
    force: np.ndarray


def cutoff_frequency(chain):
    """Cut-off frequency of the chain (Hz): ``sqrt(s_i / m_i) / pi``, lowest over the layers.

    A uniform chain of masses m on springs s passes waves up to ``w = 2 sqrt(s / m)``;
    above it the response is evanescent (grows or decays geometrically from layer to layer).
    """
    return float(np.min(np.sqrt(chain.stiffness / chain.mass)) / np.pi)


def is_appendix_a(damping):
    """The scene's damper is Appendix A's friction (force in quadrature with the top): this model only."""
    return damping.kind == "friction" and damping.form == "appendix-a" and not damping.relative


def check_damping(damping):
    """InputError for a damper the recurrence does not model (it takes none, viscous, Appendix A friction)."""
    if damping.container and damping.kind != "none":
        raise InputError('method `thesis` models dampers referenced to the ground (Eq. 4-13); '
                         'damping_reference = "container" needs --method banded')
    if damping.kind not in ("none", "viscous") and not is_appendix_a(damping):
        raise InputError(f"method `thesis` models `model.damping` = none, viscous or friction with "
                         f"`model.friction_form` = appendix-a and absolute reference (Appendix A); got "
                         f"{damping.kind} ({damping.form}, {damping.reference})")


def damping_terms(chain, damping, omega):
    """(absolute viscous c (n,), complex springs k (n,), friction capacity or None).

    Raises InputError for a damper the recurrence does not model.
    """
    check_damping(damping)
    k = chain.stiffness.astype(complex)
    zero = np.zeros(chain.n)
    if damping.kind == "none":
        return zero, k, None
    if damping.kind == "viscous":
        if damping.relative:
            return zero, k + 1j * omega * damping.coefficient, None
        return damping.coefficient, k, None
    return zero, k, damping.capacity  # Appendix A friction (check_damping)


def recurrence(chain, damping, omega, top):
    """March Eq. (4-20, 4-22) down from the prescribed top amplitude.

    Parameters
    ----------
    chain : Chain
    damping : Damping
    omega : float  rad/s
    top : complex  m, amplitude of the top layer X_0

    Returns
    -------
    ThesisResult
    """
    c, k, capacity = damping_terms(chain, damping, omega)
    m = chain.mass
    n = chain.n
    x = np.empty(n + 1, complex)
    q = np.zeros(n, complex)
    x[0] = top
    above_k, above_x = 0.0, 0.0
    for i in range(n):
        if capacity is not None:
            q[i] = 1j * min(capacity[i], omega * omega * m[i] * x[i].real)
        else:
            q[i] = 1j * omega * c[i] * x[i]
        x[i + 1] = ((-omega * omega * m[i] + above_k + k[i]) * x[i] - above_k * above_x + q[i]) / k[i]
        above_k, above_x = k[i], x[i]
    return ThesisResult(x[:n], complex(x[n]), q)
