"""Drives: sine, amplitude steps, sweeps; floor or top prescribed."""

import math

import numpy as np
import pytest

from sim.integrate import simulate
from sim.scene import load_scene
from sim.scene.load import scene_from_dict


def _drive(excitation, duration=2.0):
    from sim.excitation import build_excitation

    sc = scene_from_dict({"chain": {"mass": 1.0, "stiffness": 1e4, "count": 3}, "model": {"gravity": False},
                          "excitation": excitation, "run": {"duration": duration}})
    return build_excitation(sc)


@pytest.mark.parametrize("excitation", [
    {"type": "sine", "frequency": 10.0, "amplitude": 1e-3},
    {"type": "steps", "frequency": 10.0, "amplitudes": [1e-3, 3e-3, 2e-3], "hold": 0.4},
    {"type": "sweep", "f_start": 5.0, "f_end": 40.0, "amplitude": 1e-3, "sweep": "linear"},
    {"type": "sweep", "f_start": 5.0, "f_end": 40.0, "amplitude": 1e-3, "sweep": "log"},
])
def test_velocity_is_the_derivative_and_the_floor_starts_at_rest(excitation):
    ex = _drive(excitation)
    t = np.linspace(0.0, 2.0, 400_001)
    z, zd, _, _ = ex.sample(t)
    assert z[0] == 0.0 and abs(zd[0]) < 1e-12
    fd = np.gradient(z, t)
    assert np.max(np.abs(fd[2:-2] - zd[2:-2])) < 1e-4 * np.max(np.abs(zd))


@pytest.mark.parametrize("law", ["linear", "log"])
def test_sweep_instantaneous_frequency(law):
    f0, f1, big_t = 5.0, 40.0, 2.0
    ex = _drive({"type": "sweep", "f_start": f0, "f_end": f1, "amplitude": 1e-3, "sweep": law}, big_t)
    t = np.linspace(0.0, big_t, 2_000_001)
    phase = ex._phase(t)
    f_num = np.gradient(phase, t) / (2 * math.pi)
    tau = t / big_t
    exact = f0 + (f1 - f0) * tau if law == "linear" else f0 * (f1 / f0) ** tau
    assert np.max(np.abs(f_num[1:-1] - exact[1:-1]) / exact[1:-1]) < 1e-6


def test_steps_reach_each_level_and_hold_it():
    amps = [1e-3, 3e-3, 2e-3]
    ex = _drive({"type": "steps", "frequency": 10.0, "amplitudes": amps, "hold": 0.4, "ramp_time": 0.1})
    for k, a in enumerate(amps):
        t = ex.starts[k] + ex.ramp + np.linspace(0.0, 0.4, 4001)
        z, _, _, _ = ex.sample(t)
        assert np.max(np.abs(z)) == pytest.approx(a, rel=1e-6)


@pytest.mark.parametrize("kind", ["sine", "sweep"])
def test_top_prescribed_reaches_the_top_amplitude(kind):
    """Linear chain with viscous damping: the time-domain top amplitude is the prescribed one."""
    a_top = 0.1e-3
    ex = {"excitation.type": f'"{kind}"', "excitation.applied_at": '"top"', "excitation.amplitude": a_top}
    if kind == "sweep":
        ex.update({"excitation.f_start": 29.0, "excitation.f_end": 31.0, "run.duration": 20.0})
    else:
        ex.update({"excitation.frequency": 30.0, "run.duration": 6.0})
    sc = load_scene("wheat-model-bin-thesis", [f"{k}={v}" for k, v in ex.items()] + [
        'model.damping="viscous"', "model.damping_ratio=0.2", 'model.consolidation="none"',
        'model.contact="linear"', "layers.count=20"])
    _, out = simulate(sc)
    t, top = out["time"], out["top_displacement"]
    sel = t > t[-1] - 3 / 30.0
    amp = (top[sel].max() - top[sel].min()) / 2
    assert amp == pytest.approx(a_top, rel=0.01 if kind == "sweep" else 0.005)
