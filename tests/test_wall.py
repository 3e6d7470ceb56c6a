"""The wall spring (sim.model.wall) against independent references.

References: the exact eigenvalues of a uniform fixed-free chain shifted by the wall's
4 k_ws / (rho D) (a uniform spring to the container adds the same stiffness to every
mode), a dense complex solve of the floor-driven chain written here, the numpy reference
kernel, and the energy balance of the leapfrog scheme.
"""

import math

import numpy as np
import pytest

from sim.errors import InputError, SceneError
from sim.integrate import simulate
from sim.model.banded import solve as steady_solve
from sim.model.chain import build_chain
from sim.model.damping import build_damping
from sim.modes import modes
from sim.scene.load import scene_from_dict

K_WS = 9.0e3  # Pa/m


def bin_scene(n=12, wall=True, model=None, excitation=None, run=None, height=0.1):
    d = {
        "bin": {"height": height, "diameter": 0.15},
        "material": {"particle_density": 1439.0, "bulk_density": 798.0, "unit_area_rigidity": 6.63e5,
                     "friction_angle": 25.0, **({"wall_stiffness": K_WS} if wall else {})},
        "layers": {"count": n},
        "model": {"wall": "elastic" if wall else "none", **(model or {})},
        "excitation": excitation or {"type": "sine", "frequency": 8.0, "amplitude": 0.3e-3},
        "run": {"duration": 1.0, **(run or {})},
    }
    return scene_from_dict(d)


def exact_omegas(s, m, n, g, count=3):
    """Uniform fixed-free chain (w_j = 2 sqrt(s/m) sin((2j-1) pi / (2(2n+1)))) plus a uniform spring g."""
    j = np.arange(1, count + 1)
    chain = 2.0 * math.sqrt(s / m) * np.sin((2 * j - 1) * math.pi / (2 * (2 * n + 1)))
    return np.sqrt(chain**2 + g / m)


def dense_floor_response(mass, stiff, ground, coef, omega, container):
    """Complex layer amplitudes per unit floor amplitude: springs, wall springs to the container, absolute
    dashpots (to the ground, or to the container), by a dense solve written here."""
    n = mass.size
    a = np.zeros((n, n), complex)
    for i in range(n):
        a[i, i] += stiff[i]
        if i + 1 < n:
            a[i + 1, i + 1] += stiff[i]
            a[i, i + 1] -= stiff[i]
            a[i + 1, i] -= stiff[i]
    a += np.diag(ground - omega**2 * mass + 1j * omega * coef)
    rhs = ground + (1j * omega * coef if container else 0.0)
    rhs = rhs.astype(complex)
    rhs[-1] += stiff[-1]
    return np.linalg.solve(a, rhs)


def test_wall_raises_every_mode_by_the_wall_frequency():
    sc = bin_scene(n=60, height=0.292)
    ch = build_chain(sc)
    g = 4.0 * ch.thickness[0] * K_WS / 0.15
    assert np.allclose(ch.ground, g)
    exact = exact_omegas(ch.stiffness[0], ch.mass[0], ch.n, g) / (2 * math.pi)
    out = modes(sc, count=3)
    assert np.allclose(out["frequencies"], exact, rtol=1e-10), (out["frequencies"], exact)
    # and the wall's own frequency sqrt(4 k_ws / (rho D)) is the shift: f^2 - f_chain^2
    bare = modes(bin_scene(n=60, height=0.292, wall=False), count=3)["frequencies"]
    fw2 = out["frequencies"] ** 2 - bare**2
    assert np.allclose(fw2, 4 * K_WS / (798.0 * 0.15) / (2 * math.pi) ** 2, rtol=1e-9)


def test_inverse_superposition_refuses_a_wall():
    with pytest.raises(InputError, match="--method lapack"):
        modes(bin_scene(), method="inverse-superposition")


@pytest.mark.parametrize("reference", ["absolute", "container"])
def test_steady_solve_with_wall_matches_dense_solve(reference):
    sc = bin_scene(model={"damping": "viscous", "damping_coefficient": 20.0, "damping_reference": reference})
    ch, d = build_chain(sc), build_damping(sc, build_chain(sc))
    for f in (3.0, 8.0, 20.0):
        w = 2 * math.pi * f
        got = steady_solve(ch, d, w, 1e-3)
        ref = 1e-3 * dense_floor_response(ch.mass, ch.stiffness, ch.ground, d.coefficient, w, reference == "container")
        assert np.allclose(got.x, ref, rtol=1e-10, atol=0), f


@pytest.mark.parametrize("reference", ["absolute", "container"])
def test_time_domain_steady_amplitude_matches_dense_solve(reference):
    f = 8.0
    sc = bin_scene(n=8, model={"damping": "viscous", "damping_coefficient": 40.0, "damping_reference": reference,
                               "gravity": False},
                   run={"duration": 6.0, "dt": 2e-5, "record_interval": 2e-5, "record": ["displacement"]})
    _, out = simulate(sc)
    ch = build_chain(sc)
    last = out["time"] > out["time"][-1] - 5.0 / f
    amp = (out["displacement"][last].max(axis=0) - out["displacement"][last].min(axis=0)) / 2
    ref = np.abs(dense_floor_response(ch.mass, ch.stiffness, ch.ground, np.full(ch.n, 40.0), 2 * math.pi * f,
                                      reference == "container")) * 0.3e-3
    assert np.all(np.abs(amp - ref) / ref < 5e-3), (amp, ref)


def test_energy_balance_with_wall():
    sc = bin_scene(n=30, model={"damping": "viscous", "damping_ratio": 0.05},
                   excitation={"type": "sine", "frequency": 30.0, "amplitude": 0.2e-3}, run={"duration": 1.0})
    _, out = simulate(sc)
    w = out["work_input"]
    e = out["energy_kinetic"] + out["energy_elastic"] + out["energy_dissipated"]
    assert w[-1] > 0
    assert np.max(np.abs(w - e)) < 1e-4 * w[-1]


#: one of each kernel path the wall passes through (each set compiles a kernel of its own):
#: the diagonal kernel without and with dampers, to the ground and to the container, with a law (and with
#: one and container dampers);
#: the general kernel's relative dashpots (the compaction law's), relative Coulomb and modal
_MODELS = [
    {"damping": "none"},
    {"damping": "viscous", "damping_ratio": 0.05, "damping_reference": "container"},
    {"damping": "friction", "consolidation": "wedge-in", "contact": "unilateral"},
    # friction against the container: its estimators run relative to the container, the law's amplitude is
    # absolute (the floor's own estimator added)
    {"damping": "friction", "damping_reference": "container", "consolidation": "wedge-in"},
    {"consolidation": "compaction", "contact": "unilateral"},
    {"damping": "coulomb", "damping_reference": "relative"},
    {"damping": "modal", "damping_ratio": 0.05},
]


@pytest.mark.parametrize("model", _MODELS, ids=lambda m: "-".join(str(v) for v in m.values()))
def test_kernel_with_wall_matches_numpy_reference(model):
    sc = bin_scene(n=8, height=0.05, model=model,
                   excitation={"type": "sine", "frequency": 30.0, "amplitude": 0.5e-3, "ramp_time": 0.02},
                   run={"record_interval": 1e-3, "record": ["displacement", "velocity", "contact_force"]})
    a_sim, a = simulate(sc, n_steps=6_000, backend="numba")
    b_sim, b = simulate(sc, n_steps=6_000, backend="numpy")
    assert a_sim.variant.wall and b_sim.variant.wall
    for name in ["displacement", "velocity", "work_input", "energy_dissipated", "energy_elastic", "settlement"]:
        scale = np.max(np.abs(b[name])) + 1e-300
        assert np.max(np.abs(a[name] - b[name])) <= 1e-11 * scale, name


def test_no_wall_builds_and_writes_nothing():
    sc = bin_scene(wall=False)
    ch = build_chain(sc)
    assert ch.ground is None and "wall_stiffness" not in ch.model_arrays()
    sim, _ = simulate(sc, n_steps=10)
    assert not sim.variant.wall
    assert "wall_stiffness" in build_chain(bin_scene()).model_arrays()


@pytest.mark.parametrize("model,run,match", [
    ({}, {"integrator": "rk4"}, "central-difference"),
])
def test_wall_refuses_what_its_kernel_does_not_step(model, run, match):
    with pytest.raises(SceneError, match=match):
        bin_scene(model=model, run=run)


def test_wall_needs_its_stiffness_and_the_diameter():
    d = {"bin": {"height": 0.1}, "material": {"particle_density": 1439.0, "bulk_density": 798.0,
                                              "unit_area_rigidity": 6.63e5, "wall_stiffness": K_WS},
         "layers": {"count": 5}, "model": {"wall": "elastic"}, "run": {"duration": 1.0}}
    with pytest.raises(SceneError, match="bin.diameter"):
        scene_from_dict(d)
    d["bin"]["diameter"] = 0.15
    del d["material"]["wall_stiffness"]
    with pytest.raises(SceneError, match="wall_stiffness"):
        scene_from_dict(d)


def test_settled_layers_rest_on_the_wall_where_they_settled():
    # static equilibrium about the settled state: the closures move each layer's rest position down
    # by the closures below it, and the wall spring rests there. Over the last drive cycles of a
    # compacting bed below lift-off (Gamma 0.5, so the chain is linear about its mean) the mean wall
    # force is then nearly zero; anchored at the start it would hold the bed up by sum g r
    f = 30.0
    sc = bin_scene(n=10, height=0.08, model={"consolidation": "compaction", "contact": "unilateral"},
                   excitation={"type": "sine", "frequency": f, "gamma": 0.5},
                   run={"duration": 1.0, "record_interval": 1.0 / (f * 20),
                        "record": ["displacement", "consolidation"]})
    _, out = simulate(sc)
    ground = build_chain(sc).ground
    rest = np.cumsum(out["consolidation"][:, ::-1], axis=1)[:, ::-1]
    last = out["time"] > out["time"][-1] - 5.0 / f
    held = ground * rest[-1]
    assert out["settlement"][-1] > 1e-4 and held.sum() > 0
    fw = ground * (out["floor_displacement"][last, None] - rest[last] - out["displacement"][last])
    assert abs(fw.sum(axis=1).mean()) < 0.05 * held.sum()


# ----------------------------------------------------------------------------- the Jenkins wall
def jenkins_scene(k_ws=1.0e7, mu=None, n=8, height=0.05, model=None, amplitude=0.5e-3, record=()):
    """The bin of :func:`bin_scene` with a Jenkins wall (``k_ws`` Pa/m; ``mu`` the wall friction)."""
    d = bin_scene(n=n, height=height, model={"wall": "jenkins", **(model or {})},
                  excitation={"type": "sine", "frequency": 30.0, "amplitude": amplitude, "ramp_time": 0.02},
                  run={"record_interval": 1e-3, "record": list(record)}).data
    d["material"]["wall_stiffness"] = k_ws
    if mu is not None:
        d["material"]["wall_friction"] = mu
    return scene_from_dict(d)


def test_jenkins_capacity_is_janssens_wall_shear_per_layer():
    # C_i = 4 le mu p_h(y_i) / D with Janssen's p_h at mid-depth, written out here
    sc = jenkins_scene(n=10, height=0.3)
    ch = build_chain(sc)
    le, rho, d, mu = ch.thickness[0], 798.0, 0.15, math.tan(math.radians(25.0))
    k = (1 - math.sin(math.radians(25.0))) / (1 + math.sin(math.radians(25.0)))
    y = (np.arange(10) + 0.5) * le
    p_h = rho * 9.81 * (d / 4) / mu * (1 - np.exp(-k * mu * y / (d / 4)))
    assert np.allclose(ch.wall_capacity, 4 * le * mu * p_h / d, rtol=1e-12)
    # the wall can carry at most the column's weight, and carries most of it deep in a narrow bin
    assert ch.wall_capacity.sum() < ch.weight.sum()
    assert "wall_capacity" in ch.model_arrays() and "wall_capacity" not in build_chain(bin_scene()).model_arrays()


#: the two passes the slider lives in: the diagonal kernel's velocity pass (without and with a damper
#: to the container) and the general kernel's wall forces (the compaction law's relative dashpots)
_JENKINS_MODELS = [_MODELS[0], _MODELS[1], _MODELS[3]]


@pytest.mark.parametrize("model", _JENKINS_MODELS, ids=lambda m: "-".join(str(v) for v in m.values()))
def test_kernel_with_jenkins_wall_matches_numpy_reference(model):
    sc = jenkins_scene(model=model, record=("displacement", "velocity", "contact_force"))
    a_sim, a = simulate(sc, n_steps=6_000, backend="numba")
    b_sim, b = simulate(sc, n_steps=6_000, backend="numpy")
    assert a_sim.variant.slip and b_sim.variant.slip
    assert np.max(np.abs(a_sim.state.wslip)) > 1e-6  # the sliders did slip
    assert np.allclose(a_sim.state.wslip, b_sim.state.wslip, rtol=1e-9, atol=1e-15)
    for name in ["displacement", "velocity", "work_input", "energy_dissipated", "energy_elastic", "settlement"]:
        scale = np.max(np.abs(b[name])) + 1e-300
        assert np.max(np.abs(a[name] - b[name])) <= 1e-11 * scale, name


@pytest.mark.parametrize("k_ws", [9.0e3, 1.0e7, 1.0e9])
def test_jenkins_wall_closes_the_energy_balance_and_never_exceeds_its_capacity(k_ws):
    # the slips' loss at the step's mean force closes the spring's energy exactly, so the balance
    # holds to round-off however stiff the wall (a stiff wall slips within every step)
    sc = jenkins_scene(k_ws=k_ws)
    sim, out = simulate(sc, n_steps=6_000)
    w = out["work_input"]
    e = out["energy_kinetic"] + out["energy_elastic"] + out["energy_dissipated"]
    assert out["energy_dissipated"][-1] > 0.01 * w[-1]  # the wall friction took a share
    assert np.max(np.abs(w - e)) < 1e-10 * w[-1]
    assert np.all(np.abs(sim.state.wforce) <= sim.const.wcap * (1 + 1e-12))


def test_jenkins_wall_that_never_slips_is_the_elastic_wall():
    # below its capacity everywhere (a soft wall and a small drive) the slider never moves, and the
    # run is the elastic wall's to the last bit
    sc = jenkins_scene(k_ws=K_WS, amplitude=0.05e-3, record=("displacement",))
    el = bin_scene(n=8, height=0.05, excitation={"type": "sine", "frequency": 30.0, "amplitude": 0.05e-3,
                                                 "ramp_time": 0.02},
                   run={"record_interval": 1e-3, "record": ["displacement"]})
    a_sim, a = simulate(sc, n_steps=3_000)
    _, b = simulate(el, n_steps=3_000)
    assert np.all(a_sim.state.wslip == 0.0)
    assert np.array_equal(a["displacement"], b["displacement"])


def test_jenkins_wall_without_friction_is_no_wall():
    # a vanishing wall friction leaves a vanishing capacity: the layers move as with no wall at all
    sc = jenkins_scene(mu=1e-12, record=("displacement",))
    _, a = simulate(sc, n_steps=3_000)
    _, b = simulate(bin_scene(n=8, height=0.05, wall=False, excitation={"type": "sine", "frequency": 30.0,
                                                                       "amplitude": 0.5e-3, "ramp_time": 0.02},
                              run={"record_interval": 1e-3, "record": ["displacement"]}), n_steps=3_000)
    scale = np.max(np.abs(b["displacement"]))
    assert np.max(np.abs(a["displacement"] - b["displacement"])) < 1e-8 * scale


def test_a_dem_twins_jenkins_wall_is_its_wall_contacts_in_shear():
    # k_ws = N_A nu E r (N_A = TWIN_WALL_CONTACTS / d^2, the DEM's measured wall contacts), written out here
    from sim.model.compaction import TWIN_WALL
    from sim.model.twin import TWIN_WALL_CONTACTS

    d = {"bin": {"diameter": 0.04, "height": 0.26}, "material": {"particle_density": 1439.0, "friction_angle": 25.0},
         "excitation": {"frequency": 30.0, "gamma": 1.0}, "model": {"consolidation": "compaction"},
         "run": {"duration": 0.1}, "dem": {"particle_diameter": 0.005, "young": 5.0e7, "poisson": 0.25, "en": 0.5}}
    # a twin with the law gets the calibration's wall (sim.model.compaction.TWIN_WALL)
    assert scene_from_dict(d).get("model.wall") == TWIN_WALL
    d["model"]["wall"] = "jenkins"
    ch = build_chain(scene_from_dict(d))
    k_ws = TWIN_WALL_CONTACTS / 0.005**2 * 0.25 * 5.0e7 * 0.0025
    assert np.allclose(ch.ground, 4 * ch.thickness * k_ws / 0.04, rtol=1e-12)
    assert ch.wall_capacity is not None and np.all(np.diff(ch.wall_capacity) > 0)  # deeper, more wall shear
    # a deep narrow bed: the capacity approaches the weight (Janssen's saturation)
    assert 0.5 < ch.wall_capacity.sum() / ch.weight.sum() < 1.0
    # the user's own wall wins; a twin without the law keeps the bare chain
    d["model"]["wall"] = "none"
    assert build_chain(scene_from_dict(d)).ground is None
    del d["model"]["wall"]
    d["model"]["consolidation"] = "none"
    assert scene_from_dict(d).get("model.wall") == "none"
