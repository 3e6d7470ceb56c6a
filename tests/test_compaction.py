"""Compaction law, container-referenced dampers and DEM twins against independent references.

References: the kinetics' closed form at constant drive, a hand calculation of the
twin stiffness, the rigid-body ballistic flight of a bed on a shaken floor, the
closed-form response of a one-layer base-excited oscillator, the numpy oracle of
the kernel, and the energy balance.
"""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from sim.model.laws.compaction import compacted
from sim.integrate import simulate
from sim.model.compaction import closed_form, restitution_damping_ratio, time_scale, twin_fill, twin_modulus
from sim.scene.load import load_scene, scene_from_dict

G = 9.81


def twin(wall="none", **over):
    """A DEM twin of the r27 bin (the [dem] table of yade_scripts/scenes), compaction only; without its wall
    (the references here are the bare chain's) unless ``wall`` is None (the twin's default wall)."""
    d = {"bin": {"diameter": 0.055, "height": 0.086},  # the YADE scene's target fill (the bed stands higher)
         "material": {"particle_density": 1439.0, "friction_angle": 25.0},
         "excitation": {"frequency": 30.0, "gamma": 1.0},
         "model": {"consolidation": "compaction", **({"wall": wall} if wall else {})},
         "run": {"duration": 1.0, "record_interval": 0.005},
         "dem": {"particle_diameter": 0.005, "young": 1.0e7, "poisson": 0.25, "en": 0.5}}
    for key, value in over.items():
        sect, _, name = key.partition("__")
        d.setdefault(sect, {})[name] = value
    return scene_from_dict(d)


@pytest.mark.parametrize("kinetics,shape", [("knight", 0.3), ("stretched", 0.45)])
def test_rate_law_steps_follow_the_closed_form(kinetics, shape):
    qmax, da = 1e-3, 0.37
    code = 0 if kinetics == "knight" else 1
    q = 0.0
    for _ in range(200):
        q = compacted(code, shape, q, qmax, da)
    assert q == pytest.approx(float(closed_form(kinetics, shape, qmax, 200 * da)), rel=1e-9)
    assert q < qmax


def test_knight_rate_at_constant_drive_is_knight_with_the_activated_rate():
    """knight-rate at a constant X (rigid bed, Gamma 0.5): from the closures at t1 the closed form of
    knight with B exp(-X0 / X) and tau = tau0 predicts those at t2; with knight's activation of
    tau instead the same closures are far off (the two forms differ)."""
    x0, shape, tau0, gamma = 0.8, 0.4, 1.5, 0.5
    sc = twin(excitation__gamma=gamma, run__duration=2.0, dem__young=1e9, compaction__janssen=False,
              compaction__tau0=tau0, compaction__x0=x0, compaction__shape=shape, compaction__max_strain=0.1,
              compaction__kinetics="knight-rate", compaction__x1=0.0, compaction__strain_ref=0.0,
              run__record=["consolidation"])
    sim, out = simulate(sc)
    t, q = out["time"], out["consolidation"]
    i1, i2 = np.searchsorted(t, [0.5 - 1e-9, 1.9 - 1e-9])
    qmax = 0.1 * sim.chain.thickness
    b = shape * np.exp(-x0 / gamma)
    age1 = np.expm1(q[i1] / (b * (qmax - q[i1])))
    age2 = age1 + (t[i2] - t[i1]) * 30.0 / tau0
    predicted = closed_form("knight", b, qmax, age2)
    np.testing.assert_allclose(q[i2], predicted, rtol=0.02)
    slow = closed_form("knight", shape, qmax, age1 + (t[i2] - t[i1]) * 30.0 / (tau0 * np.exp(x0 / gamma)))
    assert np.min(np.abs(slow / q[i2] - 1.0)) > 0.1


@pytest.mark.parametrize("exponent, eps_ref", [(2.0, 1e-6), (1.0, 4e-6), (0.5, 2e-5)])
def test_strain_amplitude_scales_each_springs_b_by_its_strain_over_the_reference_to_the_exponent(exponent, eps_ref):
    """compaction.strain_ref, strain_exponent: on a rigid bed at Gamma 0.5 spring i cycles with the stress
    amplitude Gamma x its overburden, so its strain amplitude is eps_i = Gamma sigma_i / (s_i h_i); from the
    closures at t1 knight's closed form with B min(1, (eps_i / eps_ref)^n) predicts those at t2."""
    x0, shape, tau0, gamma = 0.8, 0.4, 1.5, 0.5
    sc = twin(excitation__gamma=gamma, run__duration=2.0, dem__young=1e9, compaction__janssen=False,
              compaction__tau0=tau0, compaction__x0=x0, compaction__shape=shape, compaction__max_strain=0.1,
              compaction__kinetics="knight", compaction__x1=0.0, compaction__strain_ref=eps_ref,
              compaction__strain_exponent=exponent, model__theta_relation="fixed", run__record=["consolidation"])
    sim, out = simulate(sc)
    t, q = out["time"], out["consolidation"]
    i1, i2 = np.searchsorted(t, [0.5 - 1e-9, 1.9 - 1e-9])
    ch = sim.chain
    qmax = 0.1 * ch.thickness
    eps = gamma * ch.overburden / (ch.stiffness * ch.thickness)
    b = shape * np.minimum(1.0, (eps / eps_ref) ** exponent)
    assert b.min() < 0.5 * shape  # the factor acts (the top springs strain least)
    other = shape * np.minimum(1.0, (eps / eps_ref) ** (3.0 - exponent))  # another exponent: another B
    assert np.max(np.abs(other / b - 1.0)) > 0.2
    age1 = np.expm1(q[i1] / (b * (qmax - q[i1])))
    predicted = closed_form("knight", b, qmax, age1 + (t[i2] - t[i1]) * 30.0 / time_scale(tau0, x0, gamma))
    np.testing.assert_allclose(q[i2], predicted, rtol=0.03)
    # without the factor the same closures are far off
    plain = closed_form("knight", shape, qmax, age1 + (t[i2] - t[i1]) * 30.0 / time_scale(tau0, x0, gamma))
    assert np.max(np.abs(plain / q[i2] - 1.0)) > 0.1


def test_rate_law_at_constant_drive_in_the_kernel_matches_its_closed_form():
    # a very stiff twin (f1 about 1.4 kHz) on a floor at Gamma 0.5: after the ramp every
    # spring cycles with X = Gamma (rigid bed; overburden reference, so X is exactly the
    # acceleration ratio); from the closures at t1 the closed form predicts those at t2
    sc = twin(excitation__gamma=0.5, run__duration=2.0, dem__young=1e9, compaction__janssen=False,
              compaction__tau0=2.0, compaction__x0=1.5, compaction__shape=0.3, compaction__max_strain=0.1,
              compaction__kinetics="knight", compaction__x1=0.0, compaction__strain_ref=0.0,
              run__record=["consolidation"])
    sim, out = simulate(sc)
    t, q = out["time"], out["consolidation"]
    i1, i2 = np.searchsorted(t, [0.5 - 1e-9, 1.9 - 1e-9])
    qmax = 0.1 * sim.chain.thickness
    age1 = np.expm1(q[i1] / (0.3 * (qmax - q[i1])))  # invert q = qmax (1 - 1 / (1 + B ln(1 + a)))
    cycles = (t[i2] - t[i1]) * 30.0
    expected = closed_form("knight", 0.3, qmax, age1 + cycles / time_scale(2.0, 1.5, 0.5))
    assert np.all(q[i2] > q[i1])
    # 3 %: the closure follows the rate law through a one-cycle filter, so the law is
    # evaluated about a cycle behind (a lag of order 1 / cycles, here about 2 %)
    assert np.allclose(q[i2] - q[i1], expected - q[i1], rtol=0.03)


def test_twin_stiffness_against_a_hand_calculation():
    # kn = E r = 1e7 x 0.0025 = 25,000 N/m; kt = 0.25 kn = 6,250 N/m;
    # M = 3 Z phi / (pi d) (kn / 5 + 2 kt / 15) = 3 x 4.1 x 0.58 / (pi x 0.005) x (5,000 + 833.33)
    hand = 3 * 4.1 * 0.58 / (math.pi * 0.005) * (5000.0 + 833.333333)
    dem = {"particle_diameter": 0.005, "young": 1e7, "poisson": 0.25}
    assert twin_modulus(dem, 0.58, 4.1, correction=1.0) == pytest.approx(hand, rel=1e-6)
    from sim.model.compaction import TWIN_STIFFNESS_CORRECTION as corr

    hand *= corr  # the DEM's measured stiffness over the affine estimate
    assert hand / corr == pytest.approx(2.6493e6, rel=1e-4)
    sc = twin()
    sim, _ = simulate(sc, n_steps=1)
    ch = sim.chain
    fill, phi_o = twin_fill(sc.data)
    # the deposit's 0.57 pi R^2 h / <V> spheres, 1771 for this bin, stand at N <V> / (phi_o pi R^2)
    count = round(0.57 * 0.086 / (math.pi / 6 * 0.005**3 * (1 + 0.07**2)) * math.pi * 0.0275**2)
    assert count == 1771
    assert fill == pytest.approx(count * math.pi / 6 * 0.005**3 * (1 + 0.07**2) / (phi_o * math.pi * 0.0275**2))
    assert ch.n == round(fill / 0.005)  # one layer per particle diameter
    assert np.allclose(ch.stiffness, hand / ch.thickness, rtol=1e-9)  # s = M / h
    assert np.allclose(ch.mass, 1439.0 * phi_o * ch.thickness)  # the bed's true weight


def test_restitution_damping_ratio():
    assert restitution_damping_ratio(0.5) == pytest.approx(0.2155, abs=1e-4)
    # a two-mass contact of restitution e: the half-cycle decay exp(-zeta pi / sqrt(1 - zeta^2)) = e
    z = restitution_damping_ratio(0.3)
    assert math.exp(-z * math.pi / math.sqrt(1 - z * z)) == pytest.approx(0.3, rel=1e-12)


def ballistic_flight(gamma):
    """Flight time per cycle (in periods) of a completely inelastic rigid body on z = A sin(phase).

    It leaves the floor where the floor decelerates at g, sin(phase) = 1 / Gamma, and
    lands where its parabola meets the floor again.
    """
    p0 = math.asin(1.0 / gamma)

    def gap(p):  # body minus floor, in units of A, phase measured in rad
        t = p - p0
        body = math.sin(p0) + math.cos(p0) * t - 0.5 * t * t / gamma
        return body - math.sin(p)

    grid = p0 + np.linspace(0.05, 2 * math.pi, 2000)
    first = next(p for p in grid if gap(p) < 0.0)  # the body is above the floor until it lands
    land = brentq(gap, first - (grid[1] - grid[0]), first)
    return (land - p0) / (2 * math.pi)


def main_flights(force, t, period, after):
    """Longest run of zero floor force in each drive period after ``after`` s, in periods."""
    out = []
    c0 = int(after / period) + 1
    while (c0 + 1) * period < t[-1]:
        open_ = force[(t >= c0 * period) & (t < (c0 + 1) * period)] <= 0.0
        best = run = 0
        for flying in open_:
            run = run + 1 if flying else 0
            best = max(best, run)
        out.append(best / open_.size)
        c0 += 1
    return np.array(out)


def test_flight_time_of_a_stiff_chain_matches_the_rigid_body_at_gamma_2():
    # a stiff bed (E 1e9) with nearly plastic contacts (e 0.02): its flight from take-off
    # (floor deceleration g) to landing is the rigid body's parabola; later micro-bounces
    # are not the flight, so the longest run of zero floor force per period is compared
    sc = twin(excitation__gamma=2.0, run__duration=1.0, model__restitution=0.02, model__consolidation="none",
              model__contact="unilateral", model__damping="viscous", model__damping_reference="relative",
              dem__young=1e9, layers__count=1, run__record_interval=2e-5, run__record=["contact_force"])
    sim, out = simulate(sc)
    flights = main_flights(out["contact_force"][:, -1], out["time"], 1.0 / 30.0, after=0.5)
    assert flights.size >= 10
    assert np.mean(flights) == pytest.approx(ballistic_flight(2.0), rel=0.02)
    assert np.std(flights) < 0.01


def flight_twin(gamma, flight_ref, **over):
    """One stiff, nearly plastic layer (the rigid body of ballistic_flight) under knight's kinetics at
    tau = tau0 (x0 = 0), its strain factor negligible (eps_ref at the key's top), the flight factor on."""
    return twin(excitation__gamma=gamma, run__duration=2.0, model__restitution=0.02, dem__young=1e9,
                layers__count=1, compaction__janssen=False, compaction__tau0=50.0, compaction__x0=0.0,
                compaction__shape=0.4, compaction__max_strain=0.1, compaction__kinetics="knight",
                compaction__x1=0.0, compaction__strain_ref=0.1, compaction__flight_ref=flight_ref,
                model__theta_relation="fixed", run__record_interval=2e-5,
                run__record=["consolidation", "contact_force"], **over)


def test_flight_factor_scales_b_by_the_open_share_of_the_cycle():
    """compaction.flight_ref: a rigid layer at Gamma 2 is open (in flight, zero floor force in the recorded
    history) for a share o of each cycle, near the ballistic flight's (the landing's micro-bounces add a
    little), and its strain factor is negligible, so B is scaled by o / s_f: from the closure at t1
    knight's closed form with B o / s_f predicts the one at t2; with B alone it is far off."""
    flight_ref, shape, tau0 = 2.0, 0.4, 50.0
    sim, out = simulate(flight_twin(2.0, flight_ref))
    t, q, f = out["time"], out["consolidation"][:, -1], out["contact_force"][:, -1]
    o = float(np.mean(f[t > 0.5] <= 0.0))
    assert o == pytest.approx(ballistic_flight(2.0), rel=0.15)
    i1, i2 = np.searchsorted(t, [0.5 - 1e-9, 1.9 - 1e-9])
    qmax = 0.1 * sim.chain.thickness[-1]

    def predicted(b):
        age1 = np.expm1(q[i1] / (b * (qmax - q[i1])))
        return closed_form("knight", b, qmax, age1 + (t[i2] - t[i1]) * 30.0 / tau0)

    assert q[i2] == pytest.approx(predicted(shape * o / flight_ref), rel=0.03)
    assert abs(predicted(shape) / q[i2] - 1.0) > 0.2


def test_flight_factor_does_nothing_below_lift_off():
    """Below lift-off no spring opens and the stress span stays below the static stress, so the law with
    compaction.flight_ref is the strain-amplitude law without it, to round-off."""
    runs = [simulate(twin(excitation__gamma=0.6, run__duration=0.6, dem__young=1e8, compaction__strain_ref=4e-5,
                          compaction__flight_ref=ref, run__record=["consolidation"]))[1] for ref in (0.0, 0.5)]
    assert runs[0]["settlement"][-1] > 0.0
    np.testing.assert_allclose(runs[1]["consolidation"], runs[0]["consolidation"], rtol=1e-12, atol=1e-18)


def test_container_damper_matches_the_base_excited_oscillator():
    m, k, c, f = 2.0, 8e4, 400.0, 50.0
    w = 2 * math.pi * f
    exact = abs((k + 1j * w * c) / (k - m * w * w + 1j * w * c))  # |X / Z|, dashpot to the moving base
    ground = abs(k / (k - m * w * w + 1j * w * c))  # the same dashpot to the fixed ground
    sc = scene_from_dict({"chain": {"mass": m, "stiffness": k, "count": 1},
                          "model": {"gravity": False, "damping": "viscous", "damping_coefficient": c,
                                    "damping_reference": "container"},
                          "excitation": {"type": "sine", "frequency": f, "amplitude": 1e-3},
                          "run": {"duration": 4.0, "record_interval": 1e-4}})
    sim, out = simulate(sc)
    top = out["top_displacement"][out["time"] > 3.0]
    amp = 0.5 * (top.max() - top.min()) / 1e-3
    assert amp == pytest.approx(exact, rel=2e-3)
    assert abs(exact - ground) > 0.2 * exact  # the two references differ clearly here
    from sim.steady import solve

    res = solve(sim.chain, sim.damping, w, 1e-3)
    assert abs(res.x[0]) / 1e-3 == pytest.approx(exact, rel=1e-12)
    # energy: the container's work through the dashpot closes the balance
    bal = out["work_input"] - out["energy_kinetic"] - out["energy_elastic"] - out["energy_dissipated"]
    assert np.max(np.abs(bal)) < 1e-6 * np.max(np.abs(out["work_input"]))
    assert np.all(np.diff(out["energy_dissipated"]) >= -1e-15)


@pytest.mark.parametrize("model", [
    {"consolidation": "compaction"},
    {"consolidation": "compaction", "damping": "friction", "damping_reference": "container"},
    {"consolidation": "compaction", "contact": "linear", "damping": "none"},
    {"consolidation": "none", "damping": "viscous", "damping_ratio": 0.1, "damping_reference": "container"},
    {"consolidation": "compaction", "kinetics": "knight-rate"},
    {"consolidation": "compaction", "strain_ref": 2e-5},
    {"consolidation": "compaction", "kinetics": "stretched", "strain_ref": 2e-5},
    {"consolidation": "compaction", "strain_ref": 4e-5, "strain_exponent": 0.5},
    {"consolidation": "compaction", "strain_ref": 4e-5, "flight_ref": 0.5},
])
def test_kernel_matches_numpy_reference(model):
    model = dict(model)
    comp = {f"compaction__{k}": model.pop(k) for k in ("kinetics", "strain_ref", "strain_exponent", "flight_ref")
            if k in model}
    sc = twin(excitation__gamma=1.5, run__duration=0.3, run__record_interval=1e-3, **comp,
              run__record=["displacement", "contact_force"] + (["consolidation"] if model["consolidation"] !=
                                                               "none" else []),
              **{f"model__{k}": v for k, v in model.items()})
    a_sim, a = simulate(sc, n_steps=6000, backend="numba")
    b_sim, b = simulate(sc, n_steps=6000, backend="numpy")
    names = ["displacement", "work_input", "energy_dissipated", "settlement"]
    assert a["settlement"][-1] > 0 or model["consolidation"] == "none"
    for name in names:
        scale = np.max(np.abs(b[name])) + 1e-300
        assert np.max(np.abs(a[name] - b[name])) <= 1e-10 * scale, name


def test_energy_balance_with_compaction_and_flight_closes_at_second_order():
    # unilateral contact closes the balance to O(h^2) at the steps where a contact opens
    # or closes (the bed flies and lands every cycle at Gamma 2); compaction adds nothing
    residual = []
    for dt in (8e-6, 4e-6):
        sim, out = simulate(twin(excitation__gamma=2.0, run__duration=0.5, run__dt=dt))
        w = out["work_input"]
        e = out["energy_kinetic"] + out["energy_elastic"] + out["energy_dissipated"]
        assert out["settlement"][-1] > 0
        residual.append(np.max(np.abs(w - e)) / np.max(np.abs(w)))
    assert residual[0] < 5e-3
    assert residual[0] / residual[1] > 3.0


def test_zero_amplitude_settles_exactly_nothing():
    sim, out = simulate(twin(excitation__gamma=0.0, run__duration=0.5))
    assert np.all(out["settlement"] == 0.0)


def test_settlement_converges_as_layers_are_refined():
    # the twin's spring is M / h: thinner layers describe the same bed, and the stress
    # ratio that drives compaction is intensive, so the settlement converges. Measured at
    # 10, 20, 40, 80, 160 layers: Gamma 0.5, 2.11-2.20 mm; Gamma 1.5, 8.87-8.91 mm. At
    # Gamma 1 (the bed just lifts off) it scatters by +-13 %: the landings excite a mode
    # near a harmonic of the drive whose frequency moves with the discretisation. (The
    # wedge-in rule falls tenfold from 60 to 6,000 layers.)
    for gamma in (0.5, 1.5):
        values = np.array([simulate(twin(layers__count=count, run__duration=1.0, excitation__gamma=gamma))[1][
            "settlement"][-1] for count in (10, 20, 40, 80, 160)])
        assert values.min() > 0
        assert (values.max() - values.min()) / values.mean() < 0.05, gamma


def test_compaction_alone_implies_the_calibrated_model_options():
    from sim.model.compaction import TWIN_WALL

    sc = twin(wall=None)
    m = sc.section("model")
    assert (m["contact"], m["damping"], m["damping_reference"], m["restitution"], m["wall"]) == (
        "unilateral", "viscous", "relative", 0.5, TWIN_WALL)
    from sim.model.compaction import CALIBRATION

    comp = sc.section("compaction")
    assert all(comp[k] == v for k, v in CALIBRATION.items() if k != "max_strain")
    assert sc.get("excitation.type") == "sine"
    assert sc.get("excitation.amplitude") == pytest.approx(G / (2 * math.pi * 30.0) ** 2)
    # the user's own choices win
    own = twin(model__damping="friction", model__damping_reference="container")
    assert own.section("model")["damping"] == "friction" and "restitution" not in own.section("model")


def test_bad_twin_and_compaction_input_is_refused():
    from sim.errors import SceneError

    with pytest.raises(SceneError, match="excitation.gamma"):
        twin(excitation__amplitude=1e-4)
    with pytest.raises(SceneError, match="one value"):
        twin(excitation__gamma=[1.0, 2.0])
    with pytest.raises(SceneError, match="container"):
        twin(model__damping="coulomb", model__damping_reference="container")
    with pytest.raises(SceneError, match="gravity"):
        twin(model__gravity=False)
    with pytest.raises(SceneError, match="compaction.kinetics"):
        twin(compaction__kinetics="linear")


def test_sim_fit_recovers_compaction_parameters_of_a_synthetic_history(tmp_path, capsys):
    import json

    from sim.cli.main import main

    scene = tmp_path / "twin.toml"
    # the former calibration's kinetics and densest state: with the inverse-logarithmic kinetics or
    # another densest state these two short runs leave the fit (1 % finite differences on a rough
    # response) stopped by xtol 1-2 % off the truth (x0 1.96 or 2.03)
    scene.write_text(twin(run__duration=1.0, compaction__x0=2.0, compaction__x1=1.0, compaction__kinetics="stretched",
                          compaction__shape=0.3796, compaction__max_strain=0.08794).to_toml())
    for name, gamma in (("a.h5", 1.5), ("b.h5", 0.7)):
        assert main(["run", str(scene), "-o", str(tmp_path / name), "--quiet", "--set",
                     f"excitation.amplitude={gamma * G / (2 * math.pi * 30.0) ** 2!r}"]) == 0
    capsys.readouterr()
    code = main(["fit", str(scene), str(tmp_path / "a.h5"), str(tmp_path / "b.h5"), "--params",
                 "compaction.x0,compaction.x1", "--json", "--set", "compaction.x0=2.5", "--set", "compaction.x1=1.3"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0
    assert out["parameters"]["compaction.x0"]["value"] == pytest.approx(2.0, rel=0.01)
    assert out["parameters"]["compaction.x1"]["value"] == pytest.approx(1.0, rel=0.01)


def test_bench_against_times_both_scenes(capsys):
    import json

    from sim.cli.main import main

    assert main(["bench", "wheat-model-bin-thesis", "--steps", "2000", "--set", "run.duration=0.5", "--against",
                 'model.consolidation="none"', "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["against"] == ['model.consolidation="none"']
    assert out["scene_layer_steps_per_s"] > 0 and out["against_layer_steps_per_s"] > 0
    assert out["cost"] == pytest.approx(1 - out["scene_layer_steps_per_s"] / out["against_layer_steps_per_s"])
    assert main(["bench", "wheat-model-bin-thesis", "--steps", "2000", "--against", "model.nope=1"]) == 2


# ----------------------------------------------------------------------------- densest state, measured fill
def _simulation(scene):
    from sim.integrate import Simulation

    return Simulation(scene)


def test_densest_fraction_sets_each_layers_densest_closure():
    """q_max / h = 1 - phi_0 / phi_inf, phi_0 = bulk_density / particle_density (module doc)."""
    for phi_inf in (0.58, 0.62):
        sim = _simulation(twin(compaction__densest_fraction=phi_inf))
        mat = sim.scene.section("material")
        phi0 = mat["bulk_density"] / mat["particle_density"]
        np.testing.assert_allclose(sim.bundles.law.const.closure_max, sim.chain.thickness * (1 - phi0 / phi_inf), rtol=1e-14)
    # max_strain still wins, and a measured densest bulk density wins over the fraction
    sim = _simulation(twin(compaction__max_strain=0.05, compaction__densest_fraction=0.62))
    np.testing.assert_allclose(sim.bundles.law.const.closure_max, 0.05 * sim.chain.thickness, rtol=1e-14)
    sc = load_scene("wheat-protocol-30hz-compaction")
    assert "densest_fraction" not in sc.section("compaction")  # it has material.max_bulk_density: not used


def test_default_densest_fraction_follows_the_material():
    from sim.model.compaction import densest_fraction

    for fr, en in ((15.0, 0.5), (25.0, 0.5), (35.0, 0.3)):
        sc = twin(material__friction_angle=fr, dem__en=en)
        assert sc.section("compaction")["densest_fraction"] == pytest.approx(densest_fraction(fr, en), rel=1e-15)


def test_a_looser_bed_has_more_room_to_compact():
    """The same material poured looser (a measured fill higher for the same count) settles more."""
    loose = twin(dem__count=1771, dem__measured_fill=0.100, excitation__gamma=1.5, run__duration=0.5)
    dense = twin(dem__count=1771, dem__measured_fill=0.094, excitation__gamma=1.5, run__duration=0.5)
    s_loose, s_dense = (simulate(sc)[1]["settlement"][-1] for sc in (loose, dense))
    assert s_loose > 1.1 * s_dense > 0


def test_densest_fraction_below_the_bed_is_refused():
    from sim.errors import SceneError

    with pytest.raises(SceneError, match="compaction.densest_fraction.*must exceed the bed's initial solid fraction"):
        _simulation(twin(compaction__densest_fraction=0.45))


def test_measured_fill_sets_the_twins_height_and_fraction():
    count, fill = 1771, 0.0967
    sc = twin(dem__count=count, dem__measured_fill=fill)
    sim = _simulation(sc)
    assert float(np.sum(sim.chain.thickness)) == pytest.approx(fill, rel=1e-12)
    d, spread, radius = 0.005, 0.07, 0.0275
    solid = count * math.pi / 6 * d**3 * (1 + spread**2) / (math.pi * radius**2)
    mat = sc.section("material")
    assert mat["bulk_density"] == pytest.approx(1439.0 * solid / fill, rel=1e-12)
    assert twin_fill(sc.data) == pytest.approx((fill, solid / fill), rel=1e-12)


def test_a_measured_fill_off_the_packing_rule_is_reported():
    from sim.model.compaction import rule_fill

    near = twin(dem__count=1771)
    rule = rule_fill(near.data)
    assert _simulation(twin(dem__count=1771, dem__measured_fill=rule * 1.01)).warnings == []
    notes = _simulation(twin(dem__count=1771, dem__measured_fill=rule * 1.10)).warnings
    assert len(notes) == 1 and "dem.measured_fill" in notes[0] and "+10.0 %" in notes[0]


@pytest.mark.parametrize("fill", [0.02, 0.5])
def test_a_measured_fill_that_contradicts_the_count_is_refused(fill):
    from sim.errors import SceneError

    with pytest.raises(SceneError, match=r"`dem.measured_fill` must be in \[.* mm for 1771 spheres"):
        twin(dem__count=1771, dem__measured_fill=fill)


def test_a_column_driven_far_above_its_fundamental_does_not_carry_the_drive():
    """The wheat page's evidence for Table 4-2 (validation/wheat_report.py): one hold at the measured amplitude
    of maximum (30 Hz, 0.44 mm, Gamma 1.59) in the protocol scene. With the measured modes' column (fundamental
    3.5 Hz, the drive nearly nine times above it) the law settles little; the same column 100 times stiffer
    (its fundamental near the drive, toward the DEM beds the law was fitted on, which ring above it) settles
    several times more: the chain's springs, whose cyclic stress drives the law, carry the floor's shaking only
    where the column follows the floor."""
    from sim.api import load_scene as api_load_scene, modes

    out = {}
    for factor in (1.0, 100.0):
        base = load_scene("wheat-protocol-30hz-compaction")
        sc = api_load_scene(base, {"material.unit_area_rigidity": factor * base.get("material.unit_area_rigidity"),
                                   "excitation.amplitudes": [0.44e-3], "excitation.hold": 2.0, "run.duration": 2.1})
        out[factor] = (modes(sc, count=1)["frequencies"][0], simulate(sc)[1]["settlement"][-1])
    (f_soft, s_soft), (f_stiff, s_stiff) = out[1.0], out[100.0]
    assert 30.0 / f_soft > 5 and 30.0 / f_stiff < 2
    assert s_stiff > 5 * s_soft > 0


def test_a_drive_above_the_calibrated_range_is_warned_about():
    """The protocol scenes (the measured modes' column, 3.5 Hz) and Hao's bin (about 1.2 Hz) are driven far above their
    fundamental, beyond the DEM runs the law was calibrated on (sim.model.compaction.CALIBRATED_DRIVE_RATIO); a DEM
    twin (fundamental about 200 Hz) at 30 Hz is not, nor the same column without the law."""
    from sim.api import modes
    from sim.integrate import Simulation

    for name in ("wheat-protocol-30hz-compaction", "hao-bin-physical"):
        ratio = 30.0 / modes(load_scene(name), count=1)["frequencies"][0]
        assert ratio > 5
        notes = [w for w in Simulation(load_scene(name)).warnings if "fundamental" in w]
        assert len(notes) == 1 and f"is {ratio:.3g} times the column's fundamental" in notes[0], notes
    assert not [w for w in Simulation(twin()).warnings if "fundamental" in w]
    plain = load_scene("wheat-protocol-30hz-compaction", ['model.consolidation="none"'])
    assert not [w for w in Simulation(plain).warnings if "fundamental" in w]
