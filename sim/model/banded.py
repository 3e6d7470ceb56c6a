"""Steady-state response as a tridiagonal complex system (``scipy.linalg.solve_banded``).

The chain's own steady response, on its arrays: method ``banded`` of :mod:`sim.steady`
and the time domain's floor for a prescribed top (:func:`sim.model.drive.floor_for_top`)
both solve it here.

The layer equations of Sec. 4.3 at frequency w, top first, spring i below layer i
(spring n-1 on the floor, amplitude Z):

    (-w^2 m_i + i w c_i) X_i + k_{i-1} (X_i - X_{i-1}) + k_i (X_i - X_{i+1}) = 0,   X_n = Z

with ``c_i`` the absolute damper of layer i and ``k_i = s_i + i w c_i`` when the
damper sits in parallel with spring i (relative reference). One O(n) banded
solve per frequency, for either boundary:

* ``floor`` (base excitation): Z = amplitude, the floor term moves to the
  right-hand side; the matrix is tridiagonal;
* ``top`` (Eq. 4-15): X_0 = amplitude. Ordering the unknowns as X_1..X_{n-1}, Z
  makes the system triangular: solving it IS the recurrence of Appendix A and
  inherits its instability. Instead the floor problem is solved with Z = 1 and
  scaled by ``X_0 / X_0(Z = 1)`` (exact for a linear system).

Amplitude-dependent dampers (friction, Coulomb) use the describing function
:meth:`sim.model.damping.Damping.equivalent`, ``c_i(|X_i|)``, made consistent with
the response by a fixed-point iteration with under-relaxation
``c <- c + r (c(|X|) - c)`` until the largest relative change of the
coefficients is below ``tol``; failure raises :class:`sim.errors.NumericalError`.
"""

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_banded

from sim.checks import check_int, check_number, check_tol
from sim.errors import InputError, NumericalError

BOUNDARIES = ("floor", "top")


@dataclass
class SteadyResult:
    """Steady-state response at one frequency and amplitude.

    x : ndarray complex, shape (n,)  m, layer amplitudes, top first
    z : complex  m, floor amplitude
    c : ndarray, shape (n,)  N s/m per m^2, equivalent viscous coefficient of each element
    iterations : int  linear solves used
    converged : bool
    omega : float  rad/s
    """

    x: np.ndarray
    z: complex
    c: np.ndarray
    iterations: int
    converged: bool
    omega: float

    @property
    def top_amplitude(self):
        return float(abs(self.x[0]))

    @property
    def floor_amplitude(self):
        return float(abs(self.z))


def check_options(tol, max_iter, relaxation):
    """(tol, max_iter, relaxation) of the fixed point, checked: tol > 0, max_iter >= 1, relaxation in (0, 1]."""
    return (check_tol(tol), check_int("--max-iter", max_iter),
            check_number("--relaxation", relaxation, lo=0.0, hi=1.0, lo_open=True))


def floor_driven(mass, stiffness, omega, c_abs, z=1.0, container=False, ground=None):
    """Layer amplitudes (complex (n,)) for floor amplitude ``z`` (the tridiagonal solve).

    stiffness : ndarray, shape (n,)  complex springs ``k_i`` (relative dampers included)
    c_abs : ndarray, shape (n,)  absolute dampers; with ``container`` they resist the
        velocity relative to the floor, i w c (X_i - Z), so each also loads its layer by i w c Z
    ground : ndarray, shape (n,) or None  each layer's spring to the container (the wall,
        :mod:`sim.model.wall`): g_i (X_i - Z), so each also loads its layer by g_i Z
    """
    n = mass.size
    k = np.asarray(stiffness, complex)
    ab = np.zeros((3, n), complex)
    ab[1] = -omega * omega * mass + 1j * omega * c_abs + k
    ab[1, 1:] += k[:-1]
    ab[0, 1:] = -k[:-1]
    ab[2, :-1] = -k[:-1]
    rhs = np.zeros(n, complex)
    if container:
        rhs += 1j * omega * np.asarray(c_abs) * z
    if ground is not None:
        ab[1] += ground
        rhs += ground * z
    rhs[-1] += k[-1] * z
    return solve_banded((1, 1), ab, rhs, check_finite=False)


def _check(damping, omega, amplitude, applied_at):
    if applied_at not in BOUNDARIES:
        raise InputError(f"`excitation.applied_at` must be one of {', '.join(BOUNDARIES)}, got {applied_at!r}")
    if not (np.isfinite(omega) and omega > 0.0):
        raise InputError(f"frequency must be a positive finite number, got {omega / (2 * np.pi):g} Hz")
    if not (np.isfinite(amplitude) and amplitude >= 0.0):
        raise InputError(f"amplitude must be a finite number >= 0 m, got {amplitude:g}")
    check_damping(damping)


def check_damping(damping):
    """InputError for a damper without per-element coefficients (modal): no steady solver takes it."""
    if damping.kind == "modal":
        raise InputError("`model.damping` = modal has no per-element coefficient; the steady solvers take "
                         "none, viscous, friction or coulomb")


def solve(chain, damping, omega, amplitude, applied_at="floor", tol=1e-9, max_iter=500, relaxation=0.5):
    """Steady-state amplitudes of every layer for a prescribed floor or top amplitude.

    Parameters
    ----------
    chain : Chain
    damping : Damping
    omega : float  rad/s
    amplitude : float  m, real amplitude of the prescribed boundary (phase reference)
    applied_at : "floor" | "top"
    tol : float > 0  relative change of the coefficients that ends the iteration
    max_iter : int >= 1  linear solves allowed (amplitude-dependent dampers)
    relaxation : float in (0, 1]  under-relaxation factor of the fixed point

    Returns
    -------
    SteadyResult
    """
    _check(damping, omega, amplitude, applied_at)
    tol, max_iter, relaxation = check_options(tol, max_iter, relaxation)
    s = chain.stiffness

    def respond(c):
        c_abs, k = (np.zeros(chain.n), s + 1j * omega * c) if damping.relative else (c, s.astype(complex))
        x1 = floor_driven(chain.mass, k, omega, c_abs, container=damping.container, ground=chain.ground)
        if applied_at == "floor":
            return amplitude * x1, complex(amplitude)
        if x1[0] == 0 or not np.isfinite(x1[0]):
            raise NumericalError(f"top amplitude does not respond to the floor at {omega / (2 * np.pi):g} Hz "
                                 f"(X_0/Z = {x1[0]}); prescribe the floor instead")
        scale = amplitude / x1[0]
        return scale * x1, complex(scale)

    c = damping.equivalent(np.full(chain.n, float(amplitude)), omega)
    if not damping.amplitude_dependent:
        x, z = respond(c)
        return SteadyResult(x, z, np.asarray(c, float), 1, True, omega)
    change = np.inf
    for it in range(1, max_iter + 1):
        x, z = respond(c)
        target = damping.equivalent(damping.element_amplitudes(x, z), omega)
        change = float(np.max(np.abs(target - c)) / max(np.max(np.abs(target)), np.finfo(float).tiny))
        c = c + relaxation * (target - c)
        if change < tol:
            x, z = respond(c)
            return SteadyResult(x, z, c, it + 1, True, omega)
    raise NumericalError(f"steady state did not converge at {omega / (2 * np.pi):g} Hz, amplitude {amplitude:g} m: "
                         f"coefficients still change by {change:.2g} (relative) after {max_iter} solves; "
                         f"lower --relaxation or raise --max-iter")


def floor_for_top(chain, damping, omega, top_amplitude, **options):
    """Complex floor amplitude Z (m) whose steady response has top amplitude ``top_amplitude`` (real).

    The phase of Z is relative to the top motion. ``options`` go to :func:`solve`.
    """
    return solve(chain, damping, omega, top_amplitude, applied_at="top", **options).z
