"""How the layer springs' stiffness varies with depth (``material.stiffness_law``).

* ``uniform`` (default, the thesis): every spring is ``2 k_A sin^2(theta)`` (Eq. 4-5, 4-14).
* ``stress-power``: spring i is that times ``(sigma_i / sigma_ref)^n``, sigma_i the static
  vertical stress the spring carries, sigma_ref ``material.stiffness_reference_stress`` and n
  ``material.stiffness_exponent``. A granular packing stiffens with its confining stress:
  Hertz-Mindlin contacts give a modulus proportional to sigma^(1/3); sands and grains measured
  in resonant columns give sigma^(0.4-0.6) (Hardin & Richart 1963; Hardin & Drnevich 1972).
  sigma is Janssen's (Eq. 5-1, :mod:`sim.model.janssen`; ``material.wall_friction`` and
  ``loads.lateral_ratio`` as the wall loads) in a bin with a diameter, the overburden
  without one. Janssen's stress saturates with depth at rho g D / (4 mu K), so the column
  stiffens near its surface and is nearly uniform deep down; with the overburden
  (``n = 1``) the modulus grows linearly with depth, and a continuous fixed-free column of
  that kind has its natural frequencies at the zeros of J0, 1 : 2.295 : 3.598 (tests), where a
  uniform one has 1 : 3 : 5.

Plain numpy; the scene schema checks the keys.
"""

import numpy as np

LAWS = ("uniform", "stress-power")
#: the stress-power law's exponent and reference stress (Pa) when the scene gives none (the keys have no
#: schema default, so that a scene that does not use the law writes none of them into its history)
DEFAULT_EXPONENT = 0.5
DEFAULT_REFERENCE_STRESS = 1000.0


def static_stress(scene, thickness, mass, g):
    """Pa: the static vertical stress each spring carries (spring i below layer i, top first):
    Janssen's at its depth with a bin diameter, else the overburden g (m_0 + ... + m_i)."""
    from sim.model.wall import janssen_vertical_stress

    if not scene.get("bin.diameter"):
        return g * np.cumsum(mass)
    return janssen_vertical_stress(scene, thickness, float(mass[0] / thickness[0]), g)


def stiffness_factor(scene, thickness, mass, g):
    """Each spring's factor on the uniform stiffness (ones for ``uniform``)."""
    mat = scene.section("material")
    if mat.get("stiffness_law", "uniform") == "uniform":
        return np.ones(len(mass))
    sigma = static_stress(scene, thickness, mass, g)
    return ((sigma / mat.get("stiffness_reference_stress", DEFAULT_REFERENCE_STRESS))
            ** mat.get("stiffness_exponent", DEFAULT_EXPONENT))
