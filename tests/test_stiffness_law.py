"""`material.stiffness_law` (sim.model.stiffness) against closed forms: the continuous column whose modulus
grows linearly with depth (natural frequencies at the zeros of J0), Janssen's saturated stress deep in a bin,
and the uniform chain it reduces to with a zero exponent."""

import math

import numpy as np
import pytest
from scipy.special import jn_zeros

from sim.api import load_scene as api_load_scene, modes
from sim.model.chain import build_chain
from sim.model.janssen import lateral_ratio
from sim.scene.load import load_scene, scene_from_dict


def column(law="stress-power", exponent=1.0, count=400, **bin_keys):
    mat = {"particle_density": 1439.0, "bulk_density": 798.0, "unit_area_rigidity": 1.0e6,
           "stiffness_law": law, "stiffness_exponent": exponent}
    return scene_from_dict({"bin": {"height": 1.0, **bin_keys}, "material": mat, "layers": {"count": count},
                            "excitation": {"type": "none"}, "model": {"consolidation": "none", "damping": "none"},
                            "run": {"duration": 0.1}})


def test_a_modulus_linear_in_depth_rings_at_the_zeros_of_j0():
    """rho u_tt = (E(z) u_z)_z with E = a z (z below the free surface), fixed at the floor: u = J0(2 w sqrt(rho z /
    a)), so w_k is proportional to the k-th zero of J0 (1 : 2.295 : 3.598). The overburden (no bin diameter) and
    exponent 1 make each spring proportional to its depth; the discrete chain converges to it as 1 / n."""
    f = modes(column(), count=3)["frequencies"]
    z = jn_zeros(0, 3)
    np.testing.assert_allclose(f / f[0], z / z[0], rtol=2e-3)
    coarse = modes(column(count=100), count=3)["frequencies"]
    assert abs(coarse[2] / coarse[0] - z[2] / z[0]) > 2 * abs(f[2] / f[0] - z[2] / z[0])  # it converges


def test_a_zero_exponent_is_the_uniform_chain():
    a, b = build_chain(column(exponent=0.0, count=50)), build_chain(column(law="uniform", count=50))
    np.testing.assert_array_equal(a.stiffness, b.stiffness)


def test_deep_in_a_bin_the_stiffness_follows_janssens_saturated_stress():
    """Janssen's vertical stress tends to rho g D / (4 mu K) with depth (Eq. 5-1): the deepest spring of a bin 20
    diameters deep is that stress's power, and every spring is the power of Eq. 5-1's stress at its depth."""
    d, mu, n, ref = 0.05, 0.4, 1.0 / 3.0, 500.0
    sc = scene_from_dict({"bin": {"height": 1.0, "diameter": d},
                          "material": {"particle_density": 1439.0, "bulk_density": 798.0, "friction_angle": 25.0,
                                       "unit_area_rigidity": 1.0e6, "wall_friction": mu,
                                       "stiffness_law": "stress-power", "stiffness_exponent": n,
                                       "stiffness_reference_stress": ref},
                          "layers": {"count": 200}, "excitation": {"type": "none"},
                          "model": {"consolidation": "none", "damping": "none"}, "run": {"duration": 0.1}})
    ch = build_chain(sc)
    uniform = build_chain(api_load_scene(sc, ['material.stiffness_law="uniform"']))
    k = lateral_ratio(25.0)
    deep = 798.0 * 9.81 * d / (4 * mu * k)
    assert ch.stiffness[-1] / uniform.stiffness[-1] == pytest.approx((deep / ref) ** n, rel=1e-6)
    r, y = d / 4, np.cumsum(ch.thickness)  # Eq. 5-1 written out at each spring's depth
    sigma = 798.0 * 9.81 * r / (mu * k) * (1 - np.exp(-k * mu * y / r))
    np.testing.assert_allclose(ch.stiffness / uniform.stiffness, (sigma / ref) ** n, rtol=1e-9)
    assert ch.stiffness[0] / uniform.stiffness[0] < 0.5 * ch.stiffness[-1] / uniform.stiffness[-1]


def test_the_wheat_bins_modes_meet_the_measurement():
    """The shipped wheat-model-bin (Hertz-Mindlin exponent, k_A and the wall fitted to Table 6-2's modes)."""
    f = modes(load_scene("wheat-model-bin"), count=3)["frequencies"]
    np.testing.assert_allclose(f, [3.5, 7.0, 11.0], rtol=0.01)
    assert math.isclose(load_scene("wheat-model-bin").get("material.stiffness_exponent"), 1 / 3)


def test_a_scene_without_the_law_writes_none_of_its_keys():
    """A component a scene does not use writes nothing: the resolved scene (what a history stores) of a uniform
    scene holds no key of the law, and its history is as before the law existed; a scene with it holds all."""
    from sim.api import dump_toml

    plain = dump_toml(load_scene("wheat-model-bin-thesis").data)
    assert "unit_area_rigidity" in plain and "stiffness_" not in plain
    used = dump_toml(load_scene("wheat-model-bin").data)
    assert all(k in used for k in ("stiffness_law", "stiffness_exponent", "stiffness_reference_stress"))
