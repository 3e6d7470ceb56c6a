"""Arch destruction by vibration (Ch. 7) and the optimal vibrator frequencies (Ch. 8, Appendix D).

* :mod:`sim.arch.criterion`: the formulas, Eq. (7-17) damping ratio from a measured
  amplitude ratio, Eq. (7-23) H(alpha), Eq. (7-26, 7-27) required acceleration,
  Eq. (7-28) thrust;
* :func:`sim.arch.api.arch`: a scene's ``[arch]`` table -> criteria per candidate
  frequency and the natural frequencies whose mode-shape peaks meet the arch.
"""

from sim.arch.api import arch, parameters
from sim.arch.criterion import (OUTLETS, corrective_factor, damping_from_amplitude_ratio, net_stress_term,
                                required_acceleration, thrust)

__all__ = ["OUTLETS", "arch", "corrective_factor", "damping_from_amplitude_ratio", "net_stress_term",
           "parameters", "required_acceleration", "thrust"]
