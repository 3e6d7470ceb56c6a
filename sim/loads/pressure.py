"""Lateral wall pressure of a stored bulk solid, static and after vibration (Ch. 5, Appendix B).

Plain numpy on arrays in SI units; every input is checked by the caller
(:mod:`sim.loads.api`, the scene schema).

* Static pressure, Janssen (1895), Eq. (5-1), and the lateral ratio K:
  :mod:`sim.model.janssen` (the compaction law takes its vertical stress too),
  re-exported here: :func:`janssen`, :func:`lateral_ratio`, :data:`K_METHODS`, :data:`G`.
* Contact change, Eq. (5-6): ``p_h1 = dh p_h0 / (h - dh)``; the lateral force
  grows as the layer spacing h shrinks by its consolidation dh at constant
  vertical force (Eq. 5-2..5-5).
* Lateral expansion, Eq. (5-9): ``p_h2 = k_A S dh sin(theta) cos(theta) / S1``
  with ``S = pi D^2 / 4`` and ``S1 = pi D h`` (Eq. 5-8), i.e.
  ``k_A D dh sin(theta) cos(theta) / (4 h)``.
* Total, Eq. (5-10): ``p_h = p_h0 + p_h1 + p_h2``. (Appendix B's program adds only
  p_h0 and p_h2; the text's Eq. 5-10 is what is computed here, the components are
  reported separately.)
"""

import numpy as np

from sim.model.janssen import G, K_METHODS, janssen, lateral_ratio

__all__ = ["G", "K_METHODS", "contact_change", "expansion", "janssen", "lateral_ratio", "window_average"]


def contact_change(p0, thickness, dh):
    """Pressure increase from the change of contact direction, Eq. (5-6).

    Parameters
    ----------
    p0 : ndarray, shape (n,)  Pa, static pressure p_h0
    thickness : ndarray, shape (n,)  m, layer spacing h before vibration
    dh : ndarray, shape (n,)  m, consolidation of each layer, 0 <= dh < h

    Returns
    -------
    ndarray, shape (n,)  Pa
    """
    return dh * p0 / (thickness - dh)


def expansion(dh, thickness, diameter, rigidity, theta):
    """Pressure increase from the resisted lateral expansion, Eq. (5-9).

    Parameters
    ----------
    dh : ndarray, shape (n,)  m, consolidation of each layer
    thickness : ndarray, shape (n,)  m, layer thickness h (loading area pi D h, Eq. 5-8)
    diameter : float  m
    rigidity : float  N/m per m^2, unit-area rigidity k_A
    theta : ndarray, shape (n,) or float  deg, structure angle

    Returns
    -------
    ndarray, shape (n,)  Pa
    """
    t = np.radians(theta)
    s = np.pi * diameter ** 2 / 4.0
    s1 = np.pi * diameter * thickness
    return rigidity * s * dh * np.sin(t) * np.cos(t) / s1


def window_average(values, window):
    """Means over consecutive windows of ``window`` layers (the last one may be shorter).

    Parameters
    ----------
    values : ndarray, shape (n,)
    window : int >= 1

    Returns
    -------
    ndarray, shape (ceil(n / window),)
    """
    v = np.asarray(values, dtype=float)
    starts = np.arange(0, v.size, window)
    return np.add.reduceat(v, starts) / np.diff(np.append(starts, v.size))
