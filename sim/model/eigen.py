"""Natural modes of the chain by LAPACK: scipy ``eigh_tridiagonal`` on ``M^-1/2 K M^-1/2`` (Eq. 6-1..6-3).

The eigen-solve itself, on plain arrays: the modal solvers (:mod:`sim.modes`, method
``lapack``) and the dampers that need the chain's modes (:mod:`sim.model.damping`) call it.

Relative accuracy of the low modes. A tridiagonal eigensolver returns every
eigenvalue with an ABSOLUTE error of order ``eps * ||A||``; for a long chain the
lowest eigenvalue is ``||A|| * (pi / 2n)^2``, so its relative error grows like
``n^2 eps`` (6e-8 at n = 10,000). The stiffness matrix is a product
``K = D^T S D`` (``D``: the differences ``x_i - x_{i+1}`` with the floor at 0,
``S``: the springs), so ``lambda = ||S^1/2 D M^-1/2 v||^2 / ||v||^2`` for a unit
eigenvector ``v``. That Rayleigh quotient is computed from spring stretches, not
from differences of large diagonal terms, and its error is quadratic in the
eigenvector's: evaluated on the LAPACK vectors it restores full relative accuracy.
It is applied to every mode whose vector is computed and, when only frequencies
are asked for, to the low modes whose estimated relative error exceeds
``REFINE_BELOW``.
"""

from dataclasses import dataclass

import numpy as np
from scipy.linalg import eigh_tridiagonal

from sim.checks import check_int
from sim.core.jit import jit
from sim.model.chain import tridiagonal

#: refine every eigenvalue whose LAPACK relative error may exceed this
REFINE_BELOW = 1e-12


@dataclass
class Modes:
    """Natural modes, ascending.

    omega2 : ndarray, shape (count,)  rad^2/s^2, eigenvalues w_j^2
    shapes : ndarray, shape (count, n) or None  mass-normalised (phi^T M phi = 1),
        top layer first, sign chosen so that the bottom layer is positive (the
        thesis normalises to the bottom layer, Table 6-1)
    iterations : ndarray of int, shape (count,) or None  per mode (iterative solvers)
    converged : ndarray of bool, shape (count,) or None
    method : str
    """

    omega2: np.ndarray
    shapes: np.ndarray | None
    iterations: np.ndarray | None = None
    converged: np.ndarray | None = None
    method: str = "lapack"

    @property
    def frequencies(self):
        """Natural frequencies (Hz)."""
        return np.sqrt(np.maximum(self.omega2, 0.0)) / (2.0 * np.pi)


def check_count(count, n):
    """Number of modes to compute: ``count`` in [1, n], default all."""
    if count is None:
        return n
    return check_int("--count", count, 1, n, "the number of layers")


def scaled_tridiagonal(mass, stiffness, ground=None):
    """Diagonal and off-diagonal of ``M^-1/2 K M^-1/2`` (``ground``: springs to the container, on the diagonal)."""
    d, e = tridiagonal(np.asarray(stiffness, float))
    if ground is not None:
        d = d + ground
    r = 1.0 / np.sqrt(np.asarray(mass, float))
    return d * r * r, e * r[:-1] * r[1:]


def stretch_quotient(mass, stiffness, vectors, ground=None):
    """Rayleigh quotient ``phi^T K phi / phi^T M phi`` from spring stretches (and the wall springs' own).

    vectors : ndarray, shape (k, n)  displacement shapes (any normalisation), top first
    """
    x = np.atleast_2d(vectors)
    below = np.concatenate((x[:, 1:], np.zeros((x.shape[0], 1))), axis=1)
    stretch = x - below
    energy = np.sum(stiffness * stretch**2, axis=1)
    if ground is not None:
        energy = energy + np.sum(ground * x**2, axis=1)
    return energy / np.sum(mass * x**2, axis=1)


def shoot(mass, stiffness, omega2, ground=None):
    """Free-vibration shapes for trial eigenvalues, marched down from the free top.

    Spring i carries the inertia force of layers 0..i less their wall springs' pull,
    ``T_i = sum (w^2 m_j - g_j) x_j``, and stretches by ``T_i / s_i``: the march works on stretches, never on
    differences of large terms, so a low mode keeps its relative accuracy.
    omega2 : ndarray, shape (k,)  returns ndarray, shape (k, n), top first
    """
    w2 = np.asarray(omega2, float)
    x = np.empty((w2.size, mass.size))
    wall = ground is not None
    _march(np.asarray(mass, float), np.asarray(stiffness, float), w2,
           np.asarray(ground, float) if wall else np.zeros(1), wall, x)
    return x


@jit()
def _march(mass, stiffness, w2, ground, wall, x):
    """:func:`shoot`'s march, compiled: a loop over the layers in Python took a minute at 1e7 layers
    (the Rayleigh refinement of a long chain's lowest modes, before a run's own checks)."""
    for j in range(w2.size):
        xi, tension = 1.0, 0.0
        for i in range(mass.size):
            x[j, i] = xi
            tension += (w2[j] * mass[i] - (ground[i] if wall else 0.0)) * xi
            xi = xi - tension / stiffness[i]


def sign_bottom_positive(shapes):
    """Shapes (k, n) with each row's sign chosen so that its bottom layer is positive (Table 6-1)."""
    sign = np.where(shapes[:, -1] < 0.0, -1.0, 1.0)
    return shapes * sign[:, None]


def natural_modes(mass, stiffness, count=None, vectors=True, ground=None):
    """Lowest ``count`` natural modes of the fixed-free chain.

    Parameters
    ----------
    mass : ndarray, shape (n,)  kg/m^2 (raw chain: kg), top first
    stiffness : ndarray, shape (n,)  N/m per m^2 (raw chain: N/m); spring below each layer
    count : int or None  number of modes (default: all)
    vectors : bool  also compute the mass-normalised shapes
    ground : ndarray, shape (n,) or None  each layer's spring to the container (the wall,
        :mod:`sim.model.wall`); None: the thesis' chain

    Returns
    -------
    Modes
    """
    mass = np.asarray(mass, float)
    stiffness = np.asarray(stiffness, float)
    n = mass.size
    count = check_count(count, n)
    d, e = scaled_tridiagonal(mass, stiffness, ground)
    select = "a" if count == n else "i"
    rng = None if count == n else (0, count - 1)
    if not vectors:
        lam = eigh_tridiagonal(d, e, eigvals_only=True, select=select, select_range=rng)
        norm = float(np.max(np.abs(d)) + 2.0 * np.max(np.abs(e), initial=0.0))
        k = int(np.searchsorted(lam, np.finfo(float).eps * norm / REFINE_BELOW))
        if k:
            lam = lam.copy()
            lam[:k] = stretch_quotient(mass, stiffness, shoot(mass, stiffness, lam[:k], ground), ground)
        return Modes(lam, None)
    _, v = eigh_tridiagonal(d, e, select=select, select_range=rng)
    shapes = (v / np.sqrt(mass)[:, None]).T  # phi = M^-1/2 v is mass-normalised
    return Modes(stretch_quotient(mass, stiffness, shapes, ground), sign_bottom_positive(shapes))
