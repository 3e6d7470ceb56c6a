"""The thesis' physics in the time domain: friction dampers, Coulomb element, wedge-in,
the Ch. 4 protocol (Table 4-2), against independent references. The thesis-compatible
protocol runs are those of the thesis page (``quick_page``), which runs the same scenes."""

import math

import numpy as np
import pytest

from conftest import quick_page

from sim.integrate import simulate
from sim.model import build_chain
from sim.model.damping import build_damping
from sim.scene import load_scene
from sim.scene.load import scene_from_dict
from sim.steady.banded import solve
from sim.steady.settlement import settlement

# Table 4-2: amplitude (mm) of maximum settlement, thesis' predicted column
TABLE_4_2_PREDICTED = {23: 0.93, 30: 0.44, 48: 0.18}


def exact_den_hartog(f0, k, m, friction, omega):
    """Steady amplitude of m x'' + k x + F sign(x') = f0 cos(w t), continuous (non-sticking) motion.

    J. P. Den Hartog (1931), "Forced vibrations with combined Coulomb and viscous
    friction", Trans. ASME 53, APM-107; Mechanical Vibrations (4th ed.), Sec. 8.3:
    X k / f0 = sqrt(1 / (1 - r^2)^2 - (V U)^2),  U = F / f0,
    V = sinh(pi / r) / (r (1 + cosh(pi / r))),  r = w / w_n.
    """
    r = omega / math.sqrt(k / m)
    v = math.sinh(math.pi / r) / (r * (1.0 + math.cosh(math.pi / r)))
    return f0 / k * math.sqrt(1.0 / (1.0 - r * r) ** 2 - (v * friction / f0) ** 2)


def _wheat(overrides):
    return load_scene("wheat-model-bin-thesis", overrides)


@pytest.mark.slow
@pytest.mark.parametrize("amp", [0.02e-3, 0.05e-3, 0.1e-3, 0.2e-3, 0.44e-3])
@pytest.mark.parametrize("applied_at", ["floor", "top"])
@pytest.mark.parametrize("freq", [23.0, 30.0, 48.0])
def test_time_domain_steady_state_matches_banded(applied_at, freq, amp):
    """Settlement to 2 %, amplitudes of the layers above 10 % of the largest to 2 %.

    Smaller layer amplitudes are not bounded here: with the top prescribed, the layers
    between 1 % and 10 % of the largest differ by up to 11 % (validation report).
    """
    sc = _wheat(['model.damping="friction"', 'model.contact="linear"', 'model.consolidation="wedge-in"',
                 'model.theta_relation="fixed"', "model.relaxation_time=0.4", "material.max_bulk_density=1400",
                 f"excitation.frequency={freq}",
                 f"excitation.amplitude={amp}", f'excitation.applied_at="{applied_at}"', "run.duration=3"])
    sim, out = simulate(sc)
    chain, damping = build_chain(sc), build_damping(sc, build_chain(sc))
    ref = solve(chain, damping, 2 * math.pi * freq, amp, applied_at)
    s_ref = settlement(chain, ref.x, cap="layer").total
    assert abs(out["settlement"][-1] - s_ref) <= 0.02 * s_ref, (out["settlement"][-1], s_ref)
    est = sim.state.amp
    xa = np.abs(ref.x)
    big = xa >= 0.1 * xa.max()
    assert np.all(np.abs(est[big] - xa[big]) <= 0.02 * xa[big])


def _single_layer(damping, amp, freq):
    return scene_from_dict({
        "bin": {"height": 0.005, "diameter": 0.15},
        "material": {"particle_density": 1439.0, "bulk_density": 798.0, "unit_area_rigidity": 6.63e5,
                     "friction_angle": 25.0},
        "layers": {"count": 1},
        "excitation": {"type": "sine", "frequency": freq, "amplitude": amp},
        "model": {"damping": damping, "contact": "linear"},
        "run": {"duration": 4.0, "record_interval": 2e-5, "dt": 2e-5},
    })


def _steady_amplitude_and_loss(out, freq, cycles=20):
    t = out["time"]
    sel = t >= t[-1] - cycles / freq
    x = out["top_displacement"][sel]
    amp = (x.max() - x.min()) / 2
    d = out["energy_dissipated"][sel]
    return amp, (d[-1] - d[0]) / ((t[sel][-1] - t[sel][0]) * freq)


def test_friction_damper_dissipates_like_coulomb_per_cycle():
    """Per cycle both dissipate 4 C X at their steady amplitude X (to 3 %).

    Above the layer's resonance (76 Hz), with an amplitude at which 4 C / (pi w X) is
    below the coefficient cap m w_max (sim.model.damping), i.e. continuous slip.
    """
    freq, amp = 150.0, 3e-4
    for damping in ("friction", "coulomb"):
        sc = _single_layer(damping, amp, freq)
        chain = build_chain(sc)
        cap = build_damping(sc, chain).capacity[0]
        _, out = simulate(sc)
        x, loss = _steady_amplitude_and_loss(out, freq)
        assert loss == pytest.approx(4 * cap * x, rel=0.03), damping


def test_coulomb_oscillator_reaches_den_hartog_amplitude():
    freq, amp = 150.0, 3e-4  # friction / forcing U = C / (k Z) = 0.11: non-sticking
    sc = _single_layer("coulomb", amp, freq)
    chain = build_chain(sc)
    cap = build_damping(sc, chain).capacity[0]
    _, out = simulate(sc)
    x, _ = _steady_amplitude_and_loss(out, freq)
    k, m = chain.stiffness[0], chain.mass[0]
    exact = exact_den_hartog(k * amp, k, m, cap, 2 * math.pi * freq)
    assert x == pytest.approx(exact, rel=0.02)


def test_zero_amplitude_no_settlement_no_drift():
    sc = load_scene("wheat-protocol-30hz", ["excitation.amplitudes=[0.0]", "run.duration=400"])
    sim, out = simulate(sc, n_steps=1_000_000)
    assert np.all(out["settlement"] == 0.0)
    assert np.all(sim.state.x == 0.0) and np.all(sim.state.v == 0.0)


@pytest.mark.parametrize("form", ["eq-4-3", "coulomb"])
@pytest.mark.parametrize("amp", [1e-9, 1e-6, 1e-4, 2e-3, 5e-3])
def test_friction_stable_from_1e_6_to_5_mm(form, amp):
    damping = ['model.damping="coulomb"'] if form == "coulomb" else ['model.damping="friction"']
    sc = _wheat([*damping, 'model.consolidation="wedge-in"', f"excitation.amplitude={amp}", "run.duration=1.0"])
    sim, out = simulate(sc)
    for name in ("top_displacement", "settlement", "energy_kinetic"):
        assert np.all(np.isfinite(out[name]))
    assert np.max(out["energy_kinetic"] + out["energy_elastic"]) <= 1.01 * np.max(out["work_input"]) + 1e-12
    assert np.all(np.diff(out["settlement"]) >= 0.0)  # irreversible


@pytest.mark.quick_page("thesis.md")
@pytest.mark.parametrize("freq", [23, 30, 48])
def test_table_4_2_thesis_compatible_protocol(freq):
    """``run_to_file`` of the scene ``wheat-protocol-<freq>hz-thesis`` as it ships (the thesis page's run)."""
    name = f"wheat-protocol-{freq}hz-thesis"
    summary = quick_page("thesis.md").result["protocols"][name]
    assert summary["complete"] and summary["duration"] == pytest.approx(load_scene(name).get("run.duration"),
                                                                        abs=summary["dt"])
    a = summary["max_settlement_amplitude"] * 1e3
    assert a == pytest.approx(TABLE_4_2_PREDICTED[freq], rel=0.12)
    assert summary["protocol"][-1]["settlement"] == pytest.approx(0.030, rel=2e-3)  # 30 mm, 10.3 %


@pytest.mark.parametrize("relation", ["density", "contact", "fixed"])
def test_theta_follows_the_closure(relation):
    """Recorded theta against its relation at the recorded closure (q = closure / thickness)."""
    from sim.model.packing import structure_angle_from_ratio

    sc = load_scene("wheat-protocol-30hz-thesis", [
        'excitation.type="sine"', "excitation.amplitude=0.3e-3", "run.duration=2", f'model.theta_relation="{relation}"',
        'model.closure_cap="layer"', "material.particle_density=1439.0", "material.structure_angle=56.0",
        'run.record=["consolidation", "structure_angle"]'])
    _, out = simulate(sc)
    chain = build_chain(sc)
    q = out["consolidation"][-1, :-1] / chain.thickness[:-1]
    theta = out["structure_angle"][-1, :-1]
    assert q.max() > 0.01
    if relation == "fixed":
        expected = np.full_like(q, 56.0)
    elif relation == "contact":
        expected = np.degrees(np.arctan((1 - q) * math.tan(math.radians(56.0))))
    else:
        rho0 = chain.material["bulk_density"]
        eq = np.array([structure_angle_from_ratio(1439.0 * (1 - qi) / rho0) for qi in q])
        expected = np.minimum(56.0 + eq - structure_angle_from_ratio(1439.0 / rho0), 60.0)
    assert np.max(np.abs(theta - expected)) < 1e-3
    direction = {"density": 1, "contact": -1, "fixed": 0}[relation]
    assert np.sign(np.round(theta.mean() - 56.0, 6)) == direction
