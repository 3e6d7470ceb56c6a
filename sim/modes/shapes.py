"""Amplitude peaks of mode shapes (Appendix D ``shape()``), reimplemented.

A layer is a peak when its amplitude ``|phi_i|`` is strictly larger than that of
each neighbouring layer; the top layer (free end) and the bottom layer compare
with their single neighbour, as in ``shape()``. ``shape()`` keeps only the two
lowest peaks per mode; here all are returned, lowest first.

Height convention: Appendix D reports a peak at layer i as ``(n - i) * y0 / n``,
the height of the layer's UPPER face above the floor (the top layer's peak is at
y0). The same convention is used (``height + thickness / 2``) so that the numbers
compare with Ch. 8; a raw chain without geometry reports ``n - i`` (in layer
spacings).
"""

import numpy as np


def peak_indices(shape):
    """Indices (top first) of the amplitude peaks of one mode shape, bottom-most first."""
    a = np.abs(np.asarray(shape, float))
    n = a.size
    if n == 1:
        return [0]
    up = np.concatenate(([-np.inf], a[:-1]))    # the layer above (none for the top)
    down = np.concatenate((a[1:], [-np.inf]))   # the layer below (none for the bottom)
    idx = np.nonzero((a > up) & (a > down))[0]
    return [int(i) for i in idx[::-1]]


def face_heights(chain):
    """Height (m) above the floor of each layer's upper face; raw chain: n - i."""
    if chain.height is None:
        return np.arange(chain.n, 0, -1, dtype=float)
    return chain.height + 0.5 * chain.thickness


def peak_heights(chain, shapes):
    """Per mode, heights above the floor of its amplitude peaks, lowest first.

    shapes : ndarray, shape (count, n)  top layer first
    """
    h = face_heights(chain)
    return [[float(h[i]) for i in peak_indices(s)] for s in np.atleast_2d(shapes)]


def thesis_normalised(shapes):
    """Shapes scaled to 1 at the bottom layer, as Appendix C prints them (Table 6-1)."""
    s = np.atleast_2d(shapes)
    return s / s[:, -1:]
