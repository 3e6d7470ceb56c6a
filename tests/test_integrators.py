"""The compiled Runge-Kutta schemes of ``run.integrator`` (sim.core.rk) against exact solutions.

A chain started on its exact steady state under a sine floor drive (no ramp) follows it
exactly: the error of a run is the scheme's alone. Exact amplitudes come from a dense
complex solve of (K - w^2 M + i w C) X = F with each damper layout's own C and F,
written here independently of the kernel.
"""

import math

import numpy as np
import pytest

from sim.core.rk import stability_polynomial, stability_radius
from sim.errors import NumericalError, SceneError
from sim.integrate import INTEGRATORS, Simulation, simulate
from sim.scene.load import dump_toml, load_scene, scene_from_text

F = 12.0          # Hz
A = 1e-3          # m
MASS = [40.0, 55.0, 70.0]
STIFF = [4e5, 6e5, 9e5]
COEF = [300.0, 300.0, 300.0]   # N s/m, one value for every dashpot (the scene key is one number)


def chain_scene(reference, integrator, spp, duration=0.5, energy=True, coef=COEF[0]):
    raw = {"name": "rk-check",
           "chain": {"mass": MASS, "stiffness": STIFF},
           "model": {"contact": "linear", "gravity": True, "damping": "viscous", "damping_coefficient": coef,
                     "damping_reference": reference},
           "excitation": {"type": "sine", "frequency": F, "amplitude": A, "ramp_time": 0.0},
           "run": {"duration": duration, "dt": 1.0 / (F * spp), "record_interval": 1.0 / (F * spp),
                   "integrator": integrator, "energy": energy}}
    return scene_from_text(dump_toml(raw), "<rk-check>")


def exact_amplitudes(reference):
    """Complex steady amplitudes of the three layers (top first) per the damper layout."""
    n, w = len(MASS), 2 * math.pi * F
    k, c = np.zeros((n, n)), np.zeros((n, n))
    for i in range(n):  # spring/damper i joins layer i to layer i + 1 (or the floor)
        for mat, val, rel in ((k, STIFF[i], True), (c, COEF[i], reference == "relative")):
            mat[i, i] += val
            if rel and i + 1 < n:
                mat[i + 1, i + 1] += val
                mat[i, i + 1] -= val
                mat[i + 1, i] -= val
    rhs = np.zeros(n, complex)
    rhs[-1] = STIFF[-1] * A
    if reference == "relative":
        rhs[-1] += 1j * w * COEF[-1] * A
    if reference == "container":
        rhs += 1j * w * np.array(COEF) * A  # every dashpot pulls toward the moving container
    return np.linalg.solve(k - w * w * np.diag(MASS) + 1j * w * c, rhs)


def run_error(reference, integrator, spp):
    sc = chain_scene(reference, integrator, spp)
    x = exact_amplitudes(reference)
    sim, out = simulate(sc, x0=np.imag(x), v0=2 * math.pi * F * np.real(x))
    exact = np.imag(x[0] * np.exp(2j * math.pi * F * out["time"]))
    return float(np.max(np.abs(out["top_displacement"] - exact)) / abs(x[0])), sim, out


@pytest.mark.parametrize("name", ["rk4", "dop853"])
def test_stability_radius_matches_the_tableau(name):
    """The class's radius is the half-disk radius of its stability polynomial, which is the
    truncated exponential to the scheme's order."""
    cls = INTEGRATORS[name]
    assert stability_radius(cls.A, cls.B) == pytest.approx(cls.radius, abs=2e-3)
    poly = stability_polynomial(cls.A, cls.B)
    assert np.allclose(poly[:cls.order + 1], [1.0 / math.factorial(k) for k in range(cls.order + 1)], rtol=1e-10)


@pytest.mark.parametrize("reference", ["absolute", "container", "relative"])
@pytest.mark.parametrize("name,spp,order", [("rk4", 40, 4), ("dop853", 10, 8)])
def test_order_against_the_exact_steady_state(reference, name, spp, order):
    """Halving the step divides the error by 2^order (within half an order)."""
    e1, _, _ = run_error(reference, name, spp)
    e2, _, _ = run_error(reference, name, 2 * spp)
    assert e1 < 1e-3
    assert math.log2(e1 / e2) == pytest.approx(order, abs=0.5)


@pytest.mark.parametrize("reference", ["absolute", "container", "relative"])
def test_energy_balance_closes_at_the_schemes_order(reference):
    """E - E0 = W - D: the work and dissipation integrals are integrated with the state."""
    def residual(spp):
        _, _, out = run_error(reference, "rk4", spp)
        e = out["energy_kinetic"] + out["energy_elastic"]
        r = (e - e[0]) - (out["work_input"] - out["energy_dissipated"])
        return float(np.max(np.abs(r)) / np.max(np.abs(out["energy_dissipated"])))
    r1, r2 = residual(160), residual(320)
    assert r1 < 1e-5 and r1 / r2 > 2 ** 3


def test_records_are_the_central_differences_at_small_steps():
    """Two independent implementations of the same equations converge to each other."""
    sc_rk = chain_scene("relative", "dop853", 20, duration=0.3)
    sc_cd = chain_scene("relative", "central-difference", 4000, duration=0.3)
    _, a = simulate(sc_rk)
    _, b = simulate(sc_cd)
    t = a["time"]
    top_b = np.interp(t, b["time"], b["top_displacement"])
    assert np.max(np.abs(a["top_displacement"] - top_b)) < 1e-3 * np.max(np.abs(top_b))


@pytest.mark.parametrize("override,component", [
    ('model.contact="unilateral"', "contact"), ('model.damping="friction"', "damping"),
    ('model.consolidation="wedge-in"', "consolidation")])
def test_non_smooth_scenes_are_refused(override, component):
    with pytest.raises(SceneError, match=f"run.integrator.*{component}"):
        load_scene("wheat-model-bin-thesis", ['model.contact="linear"', 'model.damping="none"', 'model.consolidation="none"',
                                       override, 'run.integrator="rk4"'])


def test_a_step_above_the_limit_is_refused_and_blows_up_when_forced():
    """Undamped: stable up to 2.83 / w on the imaginary axis; 1.2 x that blows up (exit 3)."""
    limit = Simulation(chain_scene("absolute", "rk4", 20, coef=0.0)).dt_limit
    raw_dt = 1.2 * limit * 2.83 / INTEGRATORS["rk4"].radius
    text = dump_toml({"name": "x", "chain": {"mass": MASS, "stiffness": STIFF},
                      "model": {"contact": "linear", "damping": "none"},
                      "excitation": {"type": "sine", "frequency": F, "amplitude": A},
                      "run": {"duration": 400 * raw_dt, "dt": raw_dt, "record_interval": raw_dt,
                              "integrator": "rk4"}})
    too_big = scene_from_text(text, "<x>")
    with pytest.raises(SceneError, match="stability limit"):
        Simulation(too_big)
    with pytest.raises(NumericalError):
        simulate_forced(too_big)


def simulate_forced(sc):
    sim = Simulation(sc, allow_unstable=True)
    sim.set_initial()
    rec = sim.make_recorder(64, sink=lambda *a: None)
    sim.advance(sim.n_steps, rec)


def test_the_numpy_reference_is_central_difference_only():
    with pytest.raises(SceneError, match="central difference only"):
        Simulation(chain_scene("absolute", "rk4", 20), backend="numpy")


def test_cli_run_with_rk4_names_its_integrator(tmp_path, capsys):
    import json

    from sim.cli.main import main

    path = tmp_path / "rk.toml"
    path.write_text(dump_toml({"name": "rk", "chain": {"mass": MASS, "stiffness": STIFF},
                               "model": {"contact": "linear", "damping": "viscous", "damping_ratio": 0.1},
                               "excitation": {"type": "sine", "frequency": F, "amplitude": A},
                               "run": {"duration": 0.2, "integrator": "dop853"}}))
    assert main(["run", str(path), "-o", str(tmp_path / "rk.h5"), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["status"] == "complete"
    import h5py

    with h5py.File(tmp_path / "rk.h5") as f:
        assert f["run"].attrs["integrator"] == "dop853"


def test_cli_refuses_rk4_on_the_model_bin(tmp_path, capsys):
    from sim.cli.main import main

    code = main(["run", "wheat-model-bin-thesis", "--set", 'run.integrator="rk4"', "-o", str(tmp_path / "x.h5")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "run.integrator" in err[0]
    assert not (tmp_path / "x.h5").exists()
