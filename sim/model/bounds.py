"""Bounds on a steady response of the chain: what no scene could drive.

Held by ``sim steady`` (:func:`sim.steady.api.steady`) on each result and by the time
domain on the floor it derives for a prescribed top (:func:`sim.model.drive.floor_for_top`).

Bounds on a result (the floor is an output where the top is prescribed, an input,
already checked, where the floor is):

* a non-finite amplitude anywhere: :class:`sim.errors.NumericalError` (exit 3).
  Above the chain's cut-off frequency (:func:`sim.model.recurrence.cutoff_frequency`)
  the solutions of the layer equations grow or decay geometrically with depth; a
  prescribed top needs the growing one, and the recurrence amplifies it layer by
  layer until it overflows (wheat-protocol-30hz-thesis at 1 MHz);
* a floor amplitude above :data:`MAX_AMPLITUDE` (the upper end of the scene key
  ``excitation.amplitude``, 1 m: the largest motion a scene, and so ``sim run``, may
  prescribe, already beyond any bin on a shaker) or above :data:`ABSURD_RATIO`
  (1e6) times the top (the same verdict for a tiny top, where 1 m is never reached):
  NumericalError. wheat-protocol-30hz-thesis at 200 Hz asks for 2e35 m;
* any layer amplitude above :data:`MAX_AMPLITUDE`, for either boundary: NumericalError
  (an undamped chain driven at a natural frequency: three-dof at 2.23986 Hz moves
  its top 825 m for a 1 mm floor).
"""

import math

import numpy as np

from sim.errors import NumericalError
from sim.model.recurrence import cutoff_frequency
from sim.scene.schema import SCHEMA

#: m, largest floor amplitude accepted: the range of the scene key (module doc)
MAX_AMPLITUDE = SCHEMA["excitation"]["amplitude"].hi
#: floor / top amplitude ratio refused as absurd (module doc)
ABSURD_RATIO = 1e6


def _runaway(chain, frequency, method, applied_at):
    """Why a response runs away at ``frequency`` (one clause of an error message)."""
    if applied_at != "top":
        return "the chain resonates at a natural frequency with too little damping to bound it"
    fc = cutoff_frequency(chain)
    if frequency > fc:
        how = ("the recurrence amplifies it layer by layer" if method == "thesis"
               else "its floor amplitude grows with each layer")
        return (f"{frequency:g} Hz is above the chain's cut-off frequency {fc:.4g} Hz, where the layer equations' "
                f"solutions grow or decay geometrically with depth: a prescribed top needs the growing one, and "
                f'{how}; prescribe the floor (excitation.applied_at = "floor") or stay below {fc:.4g} Hz')
    return ("the top barely responds to the floor at this frequency (near a zero of the floor-to-top transfer); "
            'prescribe the floor (excitation.applied_at = "floor")')


def check_response(chain, method, frequency, amplitude, applied_at, x, z, bounds=True):
    """NumericalError for a non-finite response or (``bounds``) an absurd one (module doc).

    Returns the floor / top amplitude ratio of a top-prescribed response (else None).
    """
    where = f"steady state at {frequency:g} Hz, {applied_at} amplitude {amplitude:g} m"
    finite = np.isfinite(x)
    if not (finite.all() and np.isfinite(z)):
        bad = np.flatnonzero(~finite)
        what = []
        if bad.size:
            what.append((f"layers {bad[0]}..{bad[-1]}" if bad.size > 1 else f"layer {bad[0]}") + " (top = 0)")
        if not np.isfinite(z):
            what.append("the floor")
        raise NumericalError(f"{where}: the response overflows, {' and '.join(what)} not finite; "
                             f"{_runaway(chain, frequency, method, applied_at)}")
    top, floor = abs(x[0]), abs(z)
    ratio = floor / top if top > 0 else (0.0 if floor == 0 else math.inf)
    if bounds and applied_at == "top" and (floor > MAX_AMPLITUDE or ratio > ABSURD_RATIO):
        bound = (f"{MAX_AMPLITUDE:g} m (the largest `excitation.amplitude` a scene may prescribe)"
                 if floor > MAX_AMPLITUDE else f"{ABSURD_RATIO:g} times the top")
        raise NumericalError(f"{where}: the floor amplitude {floor:.3g} m ({ratio:.3g} times the top) exceeds "
                             f"{bound}; {_runaway(chain, frequency, method, applied_at)}")
    peak = int(np.argmax(np.abs(x)))
    if bounds and abs(x[peak]) > MAX_AMPLITUDE:
        raise NumericalError(f"{where}: layer {peak} (top = 0) moves {abs(x[peak]):.3g} m, more than "
                             f"{MAX_AMPLITUDE:g} m (the largest `excitation.amplitude` a scene may prescribe): "
                             f"{abs(x[peak]) / amplitude:.3g} times the prescribed amplitude; "
                             f"{_runaway(chain, frequency, method, 'floor')}")
    return ratio if applied_at == "top" else None


def check_top_prescription(chain, method, frequency, amplitude, x, z):
    """NumericalError for the steady response of a prescribed top that no scene could drive (module doc).

    The time domain's floor for ``excitation.applied_at = "top"`` (:func:`sim.model.drive.floor_for_top`)
    is held to the same bounds as ``sim steady``'s answer: non-finite, a floor above
    :data:`MAX_AMPLITUDE` or :data:`ABSURD_RATIO` times the top, a layer above MAX_AMPLITUDE.
    """
    check_response(chain, method, frequency, amplitude, "top", x, z)
