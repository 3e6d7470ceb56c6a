"""Method ``thesis`` of :mod:`sim.steady`: the recurrence of :mod:`sim.model.recurrence` (Eq. 4-20,
4-22, Appendix A), under its former home.
"""

from sim.model.recurrence import (
    ThesisResult,
    check_damping,
    cutoff_frequency,
    damping_terms,
    is_appendix_a,
    recurrence,
)

__all__ = ["ThesisResult", "check_damping", "cutoff_frequency", "damping_terms", "is_appendix_a", "recurrence"]
