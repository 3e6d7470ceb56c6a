"""Inverse superposition (Sec. 6.3, Eq. 6-10..6-21), as programmed in Appendix C.

For mode j (0-based) the iteration starts from the unit vector ``e_j`` (Eq. 6-10),
made M-orthogonal to the modes already found (Eq. 6-20, 6-21), and repeats

    K x = y1,   y = M x,   lambda = x^T y1 / x^T y          (Eq. 6-12..6-15)

renormalising ``x`` to unit Euclidean length and re-orthogonalising it each
time (Appendix C ``nvecy``; Eq. 6-17 scales by the M-norm instead, which changes
only the length). It stops when ``|lambda_k - lambda_{k-1}| / lambda_k < tol``
(Eq. 6-16) or after more than ``max_iter`` solves, and mass-normalises the last
``x`` (Eq. 6-19).

Tolerance. Eq. (6-16) states ``eps = 1e-8``; the listed program stops at
``fabs(dif) < 0.005 || count > 30``. The default here is the PROGRAM's 0.005
and 30, because that is what produced the printed numbers (Sec. 6.4, Table 6-1:
2.2400, 6.2783, 9.0611 Hz and the 3rd eigenvector {0.459, -1.147, 1}); pass
``tol=1e-8`` (the text) or tighter for accurate modes. The eigenvalue is a
Rayleigh quotient and converges twice as fast as the vector, so at 0.005 the
frequencies are near but the higher shapes are visibly off.

``K x = y`` is solved exactly as Appendix C ``eqsolv`` does, by the chain's
flexibility: spring i carries the load of layers 0..i, and a layer moves by the
stretches of all springs below it (O(n), any spring values).
"""

import numpy as np

from sim.checks import check_int, check_tol
from sim.model.eigen import Modes, check_count, sign_bottom_positive

#: Appendix C's stopping rule: |dif| < 0.005 or count > 30
THESIS_TOL = 0.005
THESIS_MAX_ITER = 30


def flexibility_solve(stiffness, y):
    """Solve ``K x = y`` for the fixed-free chain (top first, spring i below layer i)."""
    stretch = np.cumsum(y) / stiffness
    return np.cumsum(stretch[::-1])[::-1]


def _deflate(x, found, mass):
    """Remove the components along the mass-normalised ``found`` modes (Eq. 6-20, 6-21)."""
    if found:
        phi = np.asarray(found)
        x = x - (phi @ (mass * x)) @ phi
    return x


def inverse_superposition(mass, stiffness, count=None, tol=THESIS_TOL, max_iter=THESIS_MAX_ITER):
    """Lowest ``count`` modes by inverse superposition.

    Parameters
    ----------
    mass, stiffness : ndarray, shape (n,)  as :func:`sim.model.eigen.natural_modes`
    count : int or None  number of modes (default: all)
    tol : float  relative eigenvalue change that stops the iteration (Eq. 6-16)
    max_iter : int  the iteration also stops after more than ``max_iter`` solves

    Returns
    -------
    Modes  with ``iterations`` (solves per mode) and ``converged`` (tol reached)
    """
    mass = np.asarray(mass, float)
    stiffness = np.asarray(stiffness, float)
    n = mass.size
    count = check_count(count, n)
    tol = check_tol(tol)
    max_iter = check_int("--max-iter", max_iter)
    found, lams, its, conv = [], [], [], []
    for j in range(count):
        x1 = np.zeros(n)
        x1[j] = 1.0
        x1 = _deflate(x1, found, mass)
        lam_prev, k = None, 0
        while True:
            y1 = mass * x1
            x = flexibility_solve(stiffness, y1)
            k += 1
            lam = float(x @ y1) / float(x @ (mass * x))
            if lam_prev is not None:
                dif = (lam - lam_prev) / lam
                if abs(dif) < tol or k > max_iter:
                    break
            lam_prev = lam
            x1 = x / np.linalg.norm(x)
            x1 = _deflate(x1, found, mass)
            x1 /= np.linalg.norm(x1)
        phi = x / np.sqrt(float(x @ (mass * x)))
        found.append(phi)
        lams.append(lam)
        its.append(k)
        conv.append(abs(dif) < tol)
    shapes = sign_bottom_positive(np.asarray(found))
    return Modes(np.asarray(lams), shapes, np.asarray(its), np.asarray(conv), method="inverse-superposition")
