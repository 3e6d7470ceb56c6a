"""Steady-state solvers against exact responses, a dense solve and the thesis (Table 4-2)."""

import json
import math
import warnings

import numpy as np
import pytest

from conftest import cli_runner
from sim.cli.main import main
from sim.errors import InputError, NumericalError
from sim.model.chain import build_chain
from sim.model.damping import build_damping
from sim.scene import load_scene
from sim.steady import (column_limit, floor_driven, floor_for_top, max_settlement_amplitude, pair_closures,
                        recurrence, settlement, solve)
from sim.steady.api import steady, validity

SINE = ['excitation.type="sine"', "excitation.frequency=30.0", "excitation.amplitude=0.44e-3"]
RHO_MAX_30MM = 797.57 * 0.292 / (0.292 - 0.030)
THESIS = SINE + ["model.g=9.8", 'model.damping="friction"', 'model.friction_form="appendix-a"',
                 f"material.max_bulk_density={RHO_MAX_30MM!r}", 'excitation.applied_at="top"']
TABLE_4_2 = {23: 0.93e-3, 30: 0.44e-3, 48: 0.18e-3}       # predicted
PORT_4_2 = {23: 0.84e-3, 30: 0.455e-3, 48: 0.164e-3}      # recomputed, faithful port


def model(scene="wheat-column", sets=()):
    sc = load_scene(scene, list(sets))
    ch = build_chain(sc)
    return ch, build_damping(sc, ch)


def viscous(n=60, zeta=0.05):
    return model(sets=SINE + ['model.damping="viscous"', f"model.damping_ratio={zeta}", f"layers.count={n}"])


def dense_response(ch, c, omega, amplitude, top):
    """All n layer equations plus one boundary row, unknowns X_0..X_{n-1}, Z: numpy.linalg.solve."""
    n, s, m = ch.n, ch.stiffness, ch.mass
    a = np.zeros((n + 1, n + 1), complex)
    for i in range(n):
        a[i, i] = -omega**2 * m[i] + 1j * omega * c[i] + s[i] + (s[i - 1] if i else 0.0)
        a[i, i + 1] = -s[i]
        if i:
            a[i, i - 1] = -s[i - 1]
    a[n, 0 if top else n] = 1.0
    b = np.zeros(n + 1, complex)
    b[n] = amplitude
    u = np.linalg.solve(a, b)
    return u[:n], u[n]


def exact_sdof(m, s, c, omega):
    """Top/floor transfer of one layer on one spring, absolute damper."""
    return s / (s - omega**2 * m + 1j * omega * c)


@pytest.mark.parametrize("f", [23, 30, 48])
def test_table_4_2(f):
    ch, d = model(sets=THESIS)
    assert column_limit(ch) == pytest.approx(0.030, rel=1e-12)
    w = 2 * math.pi * f
    amp = max_settlement_amplitude(lambda a: settlement(ch, recurrence(ch, d, w, a).x).uncapped, column_limit(ch))
    assert amp == pytest.approx(TABLE_4_2[f], rel=0.12)
    assert amp == pytest.approx(PORT_4_2[f], rel=5e-3)  # the reference is rounded to 2-3 digits


def test_floor_motion_of_the_thesis_top():
    """0.44 mm at the top at 30 Hz needs about 4.8 mm at the floor (Eq. 4-22 one layer further)."""
    ch, d = model(sets=THESIS)
    assert abs(recurrence(ch, d, 2 * math.pi * 30, 0.44e-3).z) == pytest.approx(4.78e-3, rel=1e-3)


@pytest.mark.parametrize("applied_at", ["floor", "top"])
def test_sdof_exact(applied_at):
    ch, d = model("three-dof", ['chain.count=1', 'model.damping="viscous"', "model.damping_coefficient=300.0"])
    w = 2 * math.pi * 3.0
    r = solve(ch, d, w, 1e-3, applied_at)
    h = exact_sdof(100.0, 1e5, 300.0, w)
    if applied_at == "floor":
        assert r.x[0] == pytest.approx(1e-3 * h, rel=1e-14)
    else:
        assert r.z == pytest.approx(1e-3 / h, rel=1e-14)


def test_recurrence_matches_banded_viscous_60_layers():
    ch, d = viscous()
    w = 2 * math.pi * 30
    r, b = recurrence(ch, d, w, 1e-3), solve(ch, d, w, 1e-3, "top")
    assert np.max(np.abs(r.x - b.x)) / np.max(np.abs(b.x)) < 1e-8
    assert abs(r.z - b.z) / abs(b.z) < 1e-8


@pytest.mark.parametrize("applied_at", ["floor", "top"])
def test_banded_against_dense_2000_layers_150hz(applied_at):
    ch, d = viscous(2000)
    w = 2 * math.pi * 150
    b = solve(ch, d, w, 1e-3, applied_at)
    x, z = dense_response(ch, d.coefficient, w, 1e-3, applied_at == "top")
    assert np.max(np.abs(b.x - x) / np.abs(x)) < 1e-9
    assert abs(b.z - z) / abs(z) < 1e-9


def test_recurrence_overflows_where_banded_does_not():
    """Above the cut-off a floor drive decays like |lambda|^-n: 2000 layers at 1000 Hz overflow the march."""
    ch, d = viscous(2000)
    w = 2 * math.pi * 1000
    assert w > 2 * math.sqrt(ch.stiffness[0] / ch.mass[0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        r = recurrence(ch, d, w, 1.0)
    assert not np.isfinite(r.z)
    b = solve(ch, d, w, 1e-3, "floor")
    assert np.all(np.isfinite(b.x)) and abs(b.x[-1]) < 1e-3 and abs(b.x[0]) == 0.0  # underflows to exactly 0


@pytest.mark.parametrize("reference", ["absolute", "relative"])
def test_friction_self_consistent(reference):
    ch, d = model(sets=SINE + ['model.damping="friction"', f'model.damping_reference="{reference}"'])
    w = 2 * math.pi * 30
    r = solve(ch, d, w, 0.44e-3, "floor", tol=1e-11)
    assert r.converged
    target = d.equivalent(d.element_amplitudes(r.x, r.z), w)
    np.testing.assert_allclose(r.c, target, rtol=1e-9)
    z = floor_for_top(ch, d, w, 2e-4, tol=1e-11)
    back = solve(ch, d, w, abs(z), "floor", tol=1e-11)
    assert back.top_amplitude == pytest.approx(2e-4, rel=1e-6)


def test_nonconvergence_raises():
    ch, d = model(sets=SINE + ['model.damping="friction"'])
    with pytest.raises(NumericalError, match="did not converge"):
        solve(ch, d, 2 * math.pi * 30, 0.44e-3, max_iter=2)


def test_floor_driven_is_tridiagonal_solve():
    ch, d = viscous(40)
    w = 2 * math.pi * 12
    x = floor_driven(ch.mass, ch.stiffness.astype(complex), w, d.coefficient, z=2.0)
    xd, _ = dense_response(ch, d.coefficient, w, 2.0, top=False)
    np.testing.assert_allclose(x, xd, rtol=1e-12)


def test_settlement_caps():
    ch, _ = model(sets=THESIS)
    le = 0.292 / 60
    x = np.linspace(1e-3, 0.0, 60) ** 2 * 1e3  # closures grow downward
    pairs = pair_closures(x)
    assert pairs.size == 59 and pairs == pytest.approx(np.abs(np.diff(x)))
    capped = settlement(ch, x, "layer")
    assert np.all(capped.pairs <= le * 0.030 / 0.292 + 1e-18)
    assert capped.uncapped == pytest.approx(np.sum(pairs))
    assert settlement(ch, 100 * x, "column").total == pytest.approx(0.030)
    assert settlement(ch, x, "none").total == capped.uncapped


def test_max_settlement_amplitude_linear():
    assert max_settlement_amplitude(lambda a: 3.0 * a, 0.03, rtol=1e-10) == pytest.approx(0.01, rel=1e-9)
    with pytest.raises(NumericalError, match="stays below"):
        max_settlement_amplitude(lambda a: 0.0, 1.0, max_doublings=5)


@pytest.mark.parametrize("kwargs, match", [({"omega": -1.0}, "frequency"), ({"omega": float("nan")}, "frequency"),
                                           ({"amplitude": -1.0}, "amplitude"),
                                           ({"applied_at": "side"}, "applied_at"),
                                           ({"relaxation": 0.0}, "relaxation")])
def test_solve_bad_input(kwargs, match):
    ch, d = viscous(10)
    args = {"omega": 10.0, "amplitude": 1e-3, **kwargs}
    with pytest.raises(InputError, match=match):
        solve(ch, d, **args)


def test_cli_json_thesis(capsys):
    argv = ["steady", "wheat-column", "--method", "thesis", "--frequency", "30", "--json",
            "--max-settlement-amplitude"] + [a for s in THESIS for a in ("--set", s)]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    (r,) = out["results"]
    assert set(r) >= {"frequency", "amplitude", "settlement", "top_amplitude", "floor_amplitude"}
    assert r["floor_amplitude"] == pytest.approx(4.78e-3, rel=1e-3)
    assert out["max_settlement_amplitude"][0]["amplitude"] == pytest.approx(PORT_4_2[30], rel=2e-3)


def test_cli_json_banded_defaults_from_scene(capsys):
    assert main(["steady", "wheat-model-bin-thesis", "--json", "--amplitude", "0.1e-3", "--amplitude", "0.2e-3"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [r["amplitude"] for r in out["results"]] == [1e-4, 2e-4]
    assert all(r["frequency"] == 30.0 and r["floor_amplitude"] == r["amplitude"] for r in out["results"])


@pytest.mark.parametrize("argv, match", [
    (["--frequency", "-1"], "--frequency"),
    (["--frequency", "0"], "--frequency"),
    (["--frequency", "nan"], "--frequency"),
    (["--amplitude=-1e-3"], "--amplitude"),
    (["--method", "thesis"], "applied_at"),
    (["--set", 'model.damping="modal"'], "modal"),
    (["--set", "model.damping_ratio=0.05", "--set", 'model.damping="modal"', "--relaxation", "2"], "modal"),
])
def test_cli_errors(capsys, argv, match):
    assert main(["steady", "wheat-model-bin-thesis", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert match in err and len(err.splitlines()) == 1


# -- defects of `sim steady` found by running it (each test failed before its fix) --------------

THESIS_30 = "wheat-protocol-30hz-thesis"


_cli = cli_runner("steady")

@pytest.mark.parametrize("freq, what", [("1e6", "overflows"), ("200", "exceeds 1 m")])
@pytest.mark.parametrize("json_flag", [[], ["--json"]])
def test_cli_thesis_above_cutoff_is_a_numerical_error(capsys, freq, what, json_flag):
    """Above the 157 Hz cut-off the top-prescribed recurrence grows without bound: exit 3, no NaN."""
    code, out, err = _cli(capsys, THESIS_30, "--method", "thesis", "--frequency", freq, "--amplitude", "1e-4",
                          *json_flag)
    assert code == 3
    assert out == ""
    (line,) = err.strip().splitlines()
    assert what in line and "cut-off" in line and f"{float(freq):g} Hz" in line and "0.0001 m" in line


def test_cli_json_is_strict(capsys):
    code, out, _ = _cli(capsys, THESIS_30, "--json", "--frequency", "30", "--frequency", "48")
    assert code == 0
    json.loads(out, parse_constant=lambda token: pytest.fail(f"non-JSON token {token}"))


def test_cli_default_method_follows_appendix_a_scene(capsys):
    """Appendix A friction with the top prescribed is the recurrence's model: the default method.

    The two largest protocol steps (1.52 and 2.22 mm at the top, 16 and 23 mm at the floor)
    move two adjacent layers more than their spacing against each other: warned (validity).
    """
    code, out, err = _cli(capsys, THESIS_30, "--max-settlement-amplitude", "--json")
    assert code == 0
    res = json.loads(out)
    (w,) = res["warnings"]
    assert res["method"] == "thesis" and w.startswith("30 Hz: two adjacent layers move") and "2 of 15 solutions" in w
    assert err == f"sim steady: warning: {w}\n"
    (best,) = res["max_settlement_amplitude"]
    assert best["amplitude"] == pytest.approx(PORT_4_2[30], rel=2e-3)
    assert best["floor_amplitude"] == pytest.approx(4.945e-3, rel=1e-3)  # 10.9 x the top: no warning


def test_cli_explicit_banded_on_appendix_a_warns(capsys):
    code, out, err = _cli(capsys, THESIS_30, "--method", "banded", "--json")
    assert code == 0
    res = json.loads(out)
    assert res["method"] == "banded"
    assert any("appendix-a" in w for w in res["warnings"])
    assert any("times the prescribed top" in w for w in res["warnings"])
    assert all(f"warning: {w}" in err for w in res["warnings"])


def test_cli_default_method_banded_for_floor_drive(capsys):
    code, out, _ = _cli(capsys, "wheat-model-bin-thesis", "--json")
    assert code == 0
    assert json.loads(out)["method"] == "banded" and json.loads(out)["warnings"] == []


@pytest.mark.parametrize("argv, expected", [
    (["--max-iter", "-1"], "`--max-iter` must be an integer >= 1, got -1"),
    (["--max-iter", "0"], "`--max-iter` must be an integer >= 1, got 0"),
    (["--tol", "nan"], "`--tol` must be a finite number > 0, got nan"),
    (["--tol", "0"], "`--tol` must be a finite number > 0, got 0"),
    (["--tol", "inf"], "`--tol` must be a finite number > 0, got inf"),
    (["--relaxation", "0"], "`--relaxation` must be a finite number in (0, 1], got 0"),
    (["--relaxation", "1.5"], "`--relaxation` must be a finite number in (0, 1], got 1.5"),
    (["--relaxation", "nan"], "`--relaxation` must be a finite number in (0, 1], got nan"),
    (["--amplitude", "10"], "`--amplitude` must be a finite number in [0, 1] m, got 10"),
    (["--amplitude", "inf"], "`--amplitude` must be a finite number in [0, 1] m, got inf"),
    (["--frequency", "0"], "`--frequency` must be a finite number > 0 Hz, got 0"),
])
@pytest.mark.parametrize("scene", ["wheat-model-bin-thesis", THESIS_30])
def test_cli_bad_options_exit_2(capsys, scene, argv, expected):
    code, out, err = _cli(capsys, scene, *argv)
    assert code == 2 and out == ""
    assert err.strip() == f"sim steady: error: {expected}"


def test_cli_text_units(capsys):
    code, out, err = _cli(capsys, THESIS_30, "--max-settlement-amplitude", "--frequency", "30")
    assert code == 0
    header, *rows, best = out.strip().splitlines()
    assert header.split() == ["f", "(Hz)", "amp", "(mm)", "settl", "(mm)", "top", "(mm)", "floor", "(mm)"]
    assert len(rows) == 15 and best.endswith(" mm)") and "30 Hz: 0.4553 mm" in best
    assert "column limit 30.0015 mm" in err


def test_a_steps_scene_overridden_to_a_sine_takes_the_sines_amplitude():
    """`excitation.amplitudes` of a steps scene no longer applies once the type is a sine."""
    from sim.steady.api import steady

    sc = load_scene("wheat-protocol-30hz", ['excitation.type="sine"', "excitation.amplitude=3e-4"])
    out = steady(sc)
    assert [r["amplitude"] for r in out["results"]] == [3e-4]
    steps = steady(load_scene("wheat-protocol-30hz"))
    assert len(steps["results"]) == len(load_scene("wheat-protocol-30hz").get("excitation.amplitudes"))


# ---------------------------------------------------------------------------------------
# validity of a steady solution (issue 19.4)

UNDAMPED_2HZ = ['model.damping="none"']


def exact_validity(ch, x, z):
    """(relative amplitude over the spacing, dynamic force over the preload) of each spring, top first."""
    rel = np.abs(np.append(x[1:], z) - x)
    return rel / ch.thickness, ch.stiffness * rel / ch.preload


def test_an_impossible_steady_solution_is_warned(capsys):
    """wheat-model-bin undamped at 2 Hz, 1 mm floor: a 296 mm top in a 292 mm column, layers passing
    through each other and every unilateral spring pulling: two warnings, on stderr too."""
    ch, _ = model("wheat-model-bin-thesis", UNDAMPED_2HZ)
    x, z = dense_response(ch, np.zeros(ch.n), 2 * math.pi * 2.0, 1e-3, top=False)
    cross, pull = exact_validity(ch, x, z)
    assert abs(x[0]) > 0.292 and cross.max() > 1 and np.all(pull > 1)
    res = steady(load_scene("wheat-model-bin-thesis", UNDAMPED_2HZ), frequency=2.0, amplitude=1e-3)
    crossing, separation = res["warnings"]
    assert crossing.startswith(f"2 Hz: two adjacent layers move {cross.max():.3g} times their spacing against each "
                               f"other (layer {int(np.argmax(cross))}, top = 0, against the floor")
    assert f"the top moves {abs(x[0]):.3g} m in a 0.292 m column" in crossing
    assert separation.startswith("2 Hz: with unilateral contact the steady solution pulls on the springs: the "
                                 f"dynamic force exceeds the static preload in 60 of 60 springs, up to "
                                 f"{pull.max():.3g} times it (below layer {int(np.argmax(pull))}, top = 0")
    code, out, err = _cli(capsys, "wheat-model-bin-thesis", "--frequency", "2", "--amplitude", "1e-3", "--set",
                          'model.damping="none"')
    assert code == 0 and err.count("sim steady: warning: 2 Hz:") == 2


def test_linear_contact_may_pull_but_not_cross():
    """Linear springs pull (no separation warning); 0.1 mm at 2 Hz keeps the layers apart (no warning at all)."""
    sc = load_scene("wheat-model-bin-thesis", UNDAMPED_2HZ + ['model.contact="linear"'])
    (w,) = steady(sc, frequency=2.0, amplitude=1e-3)["warnings"]
    assert "spacing" in w and "unilateral" not in w
    ch, _ = model("wheat-model-bin-thesis", UNDAMPED_2HZ)
    x, z = dense_response(ch, np.zeros(ch.n), 2 * math.pi * 2.0, 1e-4, top=False)
    cross, pull = exact_validity(ch, x, z)
    assert cross.max() < 1 and pull.max() < 1
    assert steady(load_scene("wheat-model-bin-thesis", UNDAMPED_2HZ), frequency=2.0, amplitude=1e-4)["warnings"] == []


@pytest.mark.parametrize("unilateral", [True, False])
def test_validity_measures(unilateral):
    """validity() against exact_validity on a response of the dense solve."""
    ch, _ = model("wheat-model-bin-thesis", UNDAMPED_2HZ)
    x, z = dense_response(ch, np.zeros(ch.n), 2 * math.pi * 3.0, 2e-4, top=False)
    cross, pull = exact_validity(ch, x, z)
    v = validity(ch, x, z, unilateral)
    assert v["crossing"] == pytest.approx(cross.max(), rel=1e-12) and v["crossing_at"] == int(np.argmax(cross))
    if unilateral:
        assert v["separation"] == pytest.approx(pull.max(), rel=1e-12)
        assert v["separated"] == int(np.sum(pull > 1))
    else:
        assert v["separation"] is None and v["separated"] == 0


def test_the_amplitude_of_maximum_settlement_says_which_cap_makes_it_a_maximum(capsys):
    """Table 4-2's amplitude is where the uncapped total reaches the column limit: with the column cap the
    settlement stops there, with the layer cap it grows on; the text output says so for every cap but the
    column's."""
    from sim.steady.api import steady

    scene = "wheat-model-bin"
    best = steady(scene, max_settlement_amplitude=True)["max_settlement_amplitude"][0]
    a = best["amplitude"]
    layer = steady(scene, amplitude=[a, 2 * a], cap="layer")["results"]
    column = steady(scene, amplitude=[a, 2 * a], cap="column")
    assert layer[1]["settlement"] > 1.05 * layer[0]["settlement"]
    assert [r["settlement"] for r in column["results"]] == pytest.approx([column["limit"]] * 2, rel=1e-5)
    code, _out, err = _cli(capsys, scene, "--max-settlement-amplitude")
    assert code == 0 and "note: the amplitude of maximum settlement is where the uncapped" in err
    code, _out, err = _cli(capsys, scene, "--max-settlement-amplitude", "--cap", "column")
    assert code == 0 and "note:" not in err


@pytest.mark.parametrize("reference", ["container", "absolute"])
def test_the_time_domain_settles_as_the_steady_solve_on_the_physical_bin(reference):
    """wheat-model-bin at 0.1 mm with the springs held (theta_relation fixed, the steady solve's own
    assumption): sim run's wedge-in settlement after 5 s within 2 % of the frequency-domain one (measured
    0.6 %). With dampers against the container the estimators run relative to the container and the law
    took those amplitudes: 1.24 against 0.83 mm before the floor's own estimate was added back."""
    import sim

    sets = {"excitation__amplitude": 1e-4, "model__theta_relation": "fixed", "model__damping_reference": reference}
    run = sim.run("wheat-model-bin", run__duration=5.0, **sets)
    steady = sim.steady(sim.load_scene("wheat-model-bin", **sets), amplitude=1e-4)["results"][0]["settlement"]
    assert run.values["settlement"][-1] == pytest.approx(steady, rel=0.02)
