"""Settlement of the steady-state model (Sec. 4.3, Appendix A) and the densest-packing cap.

Closure of layer pair i (layers i and i+1, top first) is ``| |X_i| - |X_{i+1}| |``:
the difference of the two amplitudes (Sec. 4.3), over the n-1 pairs of adjacent
LAYERS, as Appendix A sums it (the bottom layer-floor pair is not counted).

Densest packing. A layer of thickness ``le`` can close at most
``le (1 - rho0 / rho_max)``, ``rho_max`` = :func:`sim.model.chain.max_bulk_density`.
Two caps are provided, because the thesis needs one that the listed code lacks:

* ``layer`` (default, physical): each pair's closure is capped at the upper
  layer's limit; the total is the sum of the capped closures;
* ``column`` (Figs. 4-5..4-7): the TOTAL is capped at the column's limit
  ``Y0 (1 - rho0 / rho_max)`` (30 mm in the thesis); the pairs are not.

"Amplitude of maximum settlement" (Table 4-2): the smallest prescribed amplitude
at which the uncapped total reaches the column limit
(:func:`max_settlement_amplitude`). With per-layer caps the total approaches the
limit only asymptotically (the top pairs close far less than the bottom ones),
so the thesis' values are only reproduced with the column reading.
"""

from dataclasses import dataclass

import numpy as np

from sim.errors import NumericalError
from sim.model.chain import max_bulk_density

CAPS = ("layer", "column", "none")


@dataclass
class Settlement:
    """pairs : (n-1,) m, closure of each layer pair (capped per ``cap``), top first;
    total : m; uncapped : m, total without any cap; limit : m or None, column limit."""

    pairs: np.ndarray
    total: float
    uncapped: float
    limit: float | None

    @property
    def at_limit(self):
        return self.limit is not None and self.uncapped >= self.limit


def pair_closures(x):
    """``| |X_i| - |X_{i+1}| |`` for the n-1 pairs of adjacent layers (m)."""
    a = np.abs(np.asarray(x))
    return np.abs(a[:-1] - a[1:])


def closure_fraction(chain):
    """``1 - rho0 / rho_max``, or None when the chain has no densest packing."""
    rho_max = max_bulk_density(chain.material) if chain.material else None
    if rho_max is None or chain.thickness is None:
        return None
    return max(0.0, 1.0 - chain.material["bulk_density"] / rho_max)


def column_limit(chain):
    """The column's densest-packing settlement ``Y0 (1 - rho0 / rho_max)`` (m), or None."""
    frac = closure_fraction(chain)
    return None if frac is None else float(np.sum(chain.thickness) * frac)


def settlement(chain, x, cap="layer"):
    """Settlement of the layer amplitudes ``x`` (complex (n,), top first)."""
    pairs = pair_closures(x)
    uncapped = float(np.sum(pairs))
    limit = column_limit(chain)
    frac = closure_fraction(chain)
    if cap == "layer" and frac is not None:
        pairs = np.minimum(pairs, chain.thickness[:-1] * frac)
        total = float(np.sum(pairs))
    elif cap == "column" and limit is not None:
        total = min(uncapped, limit)
    else:
        total = uncapped
    return Settlement(pairs, total, uncapped, limit)


def max_settlement_amplitude(total_of, target, start=1e-4, rtol=1e-6, max_doublings=60, upper=None):
    """Smallest amplitude ``a`` with ``total_of(a) >= target``, by bisection.

    total_of : callable  amplitude (m) -> uncapped total settlement (m), assumed
        nondecreasing (it is linear in the recurrence up to the friction switch)
    target : float  m, usually :func:`column_limit`
    upper : float or None  m, largest amplitude tried (the doubling stops there)
    """
    lo, hi = 0.0, start if upper is None else min(start, upper)
    for _ in range(max_doublings):
        if total_of(hi) >= target:
            break
        if upper is not None and hi >= upper:
            raise NumericalError(f"settlement stays below {target:g} m up to the largest amplitude, {hi:g} m")
        lo, hi = hi, 2.0 * hi if upper is None else min(2.0 * hi, upper)
    else:
        raise NumericalError(f"settlement stays below {target:g} m up to an amplitude of {hi:g} m")
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        if total_of(mid) >= target:
            hi = mid
        else:
            lo = mid
    return hi
