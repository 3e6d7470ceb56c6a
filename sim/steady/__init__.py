"""Steady-state (frequency-domain) response and settlement (Ch. 4, Appendix A).

* :func:`sim.model.banded.solve`: the layer equations as one tridiagonal complex
  system per frequency, floor or top prescribed, amplitude-dependent dampers
  solved self-consistently (method ``banded``);
* :func:`sim.model.recurrence.recurrence`: the thesis' top-down recurrence
  (Eq. 4-20, 4-22), a faithful port of Appendix A (method ``thesis``);

  both are the chain's own steady response, in :mod:`sim.model` because the time
  domain's drive needs them too (the floor for a prescribed top); ``sim.steady.banded``
  and ``sim.steady.thesis`` keep their names;
* :mod:`sim.steady.settlement`: pair closures, the densest-packing cap and the
  amplitude of maximum settlement (Table 4-2);
* :func:`sim.steady.api.steady`: a scene's settlement at its frequencies and
  amplitudes, method chosen from the scene, results checked (what ``sim steady``
  prints).

The package is callable: ``sim.steady(scene, frequency=..., amplitude=...)`` is
:func:`sim.steady.api.steady`, while ``sim.steady.banded``, ``from sim.steady
import solve`` and the other names keep working.
"""

import sys
import types

from sim.steady.api import METHODS, default_method, steady
from sim.steady.banded import SteadyResult, floor_driven, floor_for_top, solve
from sim.steady.settlement import Settlement, column_limit, max_settlement_amplitude, pair_closures, settlement
from sim.steady.thesis import ThesisResult, cutoff_frequency, recurrence

__all__ = ["METHODS", "Settlement", "SteadyResult", "ThesisResult", "column_limit", "cutoff_frequency",
           "default_method", "floor_driven", "floor_for_top", "max_settlement_amplitude", "pair_closures",
           "recurrence", "settlement", "solve", "steady"]


class _CallableModule(types.ModuleType):
    """This package, callable as :func:`sim.steady.api.steady` (module ``__class__`` assignment)."""

    def __call__(self, *args, **kwargs):
        return steady(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
