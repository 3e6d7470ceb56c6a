"""Steady-state (frequency-domain) response and settlement (Ch. 4, Appendix A).

* :func:`sim.steady.banded.solve`: the layer equations as one tridiagonal complex
  system per frequency, floor or top prescribed, amplitude-dependent dampers
  solved self-consistently (default, method ``banded``);
* :func:`sim.steady.thesis.recurrence`: the thesis' top-down recurrence
  (Eq. 4-20, 4-22), a faithful port of Appendix A (method ``thesis``);
* :mod:`sim.steady.settlement`: pair closures, the densest-packing cap and the
  amplitude of maximum settlement (Table 4-2).
"""

from sim.steady.banded import SteadyResult, floor_driven, floor_for_top, solve
from sim.steady.settlement import Settlement, column_limit, max_settlement_amplitude, pair_closures, settlement
from sim.steady.thesis import ThesisResult, recurrence

METHODS = ("banded", "thesis")

__all__ = ["METHODS", "Settlement", "SteadyResult", "ThesisResult", "column_limit", "floor_driven",
           "floor_for_top", "max_settlement_amplitude", "pair_closures", "recurrence", "settlement", "solve"]
