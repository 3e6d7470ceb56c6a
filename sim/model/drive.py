"""The floor motion a top prescription needs, and the thesis code's friction force table.

With ``excitation.applied_at = "top"`` (Eq. 4-15) the scene prescribes the TOP
amplitude; the floor is driven with the complex amplitude that gives it in the
steady state of the scene's own model (:func:`floor_for_top`). Appendix A's friction
(``friction_form = "appendix-a"``, absolute) is a frequency-domain construct that the
time domain applies open loop, from the recurrence's steady state at each drive
level (:func:`quadrature_table`).
"""

import math

import numpy as np

from sim.errors import NumericalError, SceneError
from sim.model.banded import solve
from sim.model.bounds import check_top_prescription
from sim.model.recurrence import is_appendix_a, recurrence

#: True for Appendix A friction as the thesis code does it (absolute, fixed quadrature)
is_quadrature = is_appendix_a


def floor_for_top(chain, damping):
    """A function (top amplitude m, frequency Hz) -> complex floor phasor, in the scene's own model.

    Appendix A friction (quadrature force) is the thesis recurrence itself (Eq. 4-20,
    4-22, continued one layer to the floor); every other damper uses the banded,
    self-consistent describing-function solve.

    The steady response is held to the bounds of ``sim steady``
    (:func:`sim.model.bounds.check_top_prescription`): above the chain's cut-off a
    prescribed top needs a floor that grows geometrically with depth (3.6e63 m for
    0.44 mm at 300 Hz on the 60-layer model bin), which a run would otherwise take as
    its drive and finish "complete" with a top nowhere near the prescribed one. Such a
    prescription is a :class:`sim.errors.NumericalError` (exit 3) naming the cut-off.
    """
    if is_quadrature(damping):
        method, respond = "thesis", lambda w, amplitude: recurrence(chain, damping, w, amplitude)
    else:
        method, respond = "banded", lambda w, amplitude: solve(chain, damping, w, amplitude, applied_at="top")

    def floor(amplitude, frequency):
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            r = respond(2.0 * math.pi * frequency, amplitude)
        try:
            check_top_prescription(chain, method, frequency, amplitude, r.x, r.z)
        except NumericalError as exc:
            raise NumericalError(f'`excitation.applied_at` = "top": no floor motion can drive this top; {exc}') from None
        return complex(r.z)

    return floor


def quadrature_table(chain, damping, excitation, source=None):
    """Appendix A friction force amplitudes per drive level, from the thesis recurrence.

    The code's damping force ``min(C_a, w^2 m Re X_i)`` in quadrature with the top is
    a frequency-domain construct: made a feedback on a running estimate of Re X_i in
    the time domain it is unstable (the loop gain through the chain's resonances
    exceeds 1; tried, it grows 1e12-fold per second). It is therefore applied open
    loop, with the amplitudes of the recurrence's steady state at each level of the
    drive, blended through the same ramps: the time-domain steady state is then the
    recurrence solution exactly (the chain is linear in the floor motion and these
    forces), and the settlement follows each layer's amplitude as in the thesis.
    The thesis model has no other damping, so free vibration started by the ramps
    would never decay; ``model.transient_damping`` (a damping ratio at the drive
    frequency) adds a dashpot on the velocity relative to the recurrence's steady
    motion Im(X_i e^{i phi}) (open loop too): it damps free vibration and vanishes
    in steady state. A dashpot on the velocity minus a lock-in estimate of its
    drive-frequency part was tried first and did not converge (feedback again).

    Returns
    -------
    force, re, im : ndarray, shape (levels + 1, n)  force amplitude (Pa) and the steady
        amplitudes Re X_i, Im X_i (m) per drive level; row 0 is the chain at rest
    """
    if excitation.applied_at != "top" or excitation.kind not in ("sine", "steps"):
        raise SceneError('friction_form = "appendix-a" (the code\'s quadrature force) is defined for a sine '
                         'or amplitude steps with the top amplitude prescribed; use excitation.applied_at = '
                         '"top" with type "sine" or "steps", or friction_form = "eq-4-3"',
                         key="model.friction_form", source=source)
    zero = np.zeros(chain.n)
    rows = [(zero, zero, zero)]
    for amp in excitation.prescribed:
        res = recurrence(chain, damping, 2.0 * math.pi * excitation.frequency, amp)
        rows.append((res.force.imag.copy(), res.x.real.copy(), res.x.imag.copy()))
    force, re, im = (np.ascontiguousarray(np.array(col)) for col in zip(*rows))
    return force, re, im
