"""Python API of the steady and modal solvers: ``sim.steady(...)``, ``sim.modes(...)``."""

import json
import math

import numpy as np
import pytest

import sim.modes
import sim.steady
from sim.cli.main import main
from sim.errors import InputError, NumericalError
from sim.scene import load_scene

THESIS_30 = "wheat-protocol-30hz-thesis"


def exact_three_dof_frequencies(k=1e5, m=100.0):
    """Sec. 6.4: three 100 kg masses on 1e5 N/m springs, top free, bottom on the floor (Eq. 6-3)."""
    stiffness = k * np.array([[1.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 2.0]])
    lam = np.linalg.eigvals(np.linalg.inv(m * np.eye(3)) @ stiffness)
    return np.sort(np.sqrt(lam.real)) / (2 * np.pi)


def test_packages_are_callable_and_still_packages():
    from sim.steady import solve  # noqa: F401  (the submodule exports keep working)
    from sim.modes import natural_modes  # noqa: F401

    assert callable(sim.steady) and callable(sim.modes)
    assert sim.steady.banded.solve is sim.steady.solve
    assert sim.steady.api.steady is sim.steady.steady and sim.modes.api.modes is sim.modes.modes


def test_steady_matches_cli_json(capsys):
    res = sim.steady(THESIS_30, frequency=[30.0], amplitude=[4.4e-4])
    assert main(["steady", THESIS_30, "--frequency", "30", "--amplitude", "4.4e-4", "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    assert res["method"] == cli["method"] == "thesis"
    (r,), (c,) = res["results"], cli["results"]
    assert r["settlement"] == c["settlement"]
    assert r["settlement"] == pytest.approx(0.029040, rel=1e-4)
    assert isinstance(r["pairs"], np.ndarray) and r["pairs"].shape == (59,)
    np.testing.assert_array_equal(r["pairs"], c["pairs"])
    assert set(res) == set(cli) == {"scene", "method", "applied_at", "cap", "limit", "results", "warnings"}


def test_steady_takes_a_scene_and_scalars():
    scene = load_scene(THESIS_30)
    res = sim.steady(scene, frequency=30.0, amplitude=4.4e-4, max_settlement_amplitude=True)
    assert res["results"][0]["floor_amplitude"] == pytest.approx(4.78e-3, rel=1e-3)
    assert res["max_settlement_amplitude"][0]["amplitude"] == pytest.approx(0.455e-3, rel=2e-3)
    res = sim.steady(scene, frequency=np.array([23.0, 30.0]), amplitude=np.array([1e-4, 2e-4]))
    assert [(r["frequency"], r["amplitude"]) for r in res["results"]] == [(23.0, 1e-4), (23.0, 2e-4), (30.0, 1e-4),
                                                                         (30.0, 2e-4)]


@pytest.mark.parametrize("kwargs, match", [
    ({"tol": math.nan}, r"`--tol` must be a finite number > 0, got nan"),
    ({"max_iter": -1}, r"`--max-iter` must be an integer >= 1, got -1"),
    ({"max_iter": 2.5}, r"`--max-iter` must be an integer >= 1, got 2.5"),
    ({"relaxation": 0.0}, r"`--relaxation` must be a finite number in \(0, 1\], got 0"),
    ({"amplitude": [1e-3, 2.0]}, r"`--amplitude` must be a finite number in \[0, 1\] m, got 2"),
    ({"frequency": -30.0}, r"`--frequency` must be a finite number > 0 Hz, got -30"),
    ({"method": "dense"}, r"`--method` must be one of banded, thesis, got 'dense'"),
    ({"cap": "pair"}, r"`--cap` must be one of layer, column, none, got 'pair'"),
])
def test_steady_bad_input(kwargs, match):
    with pytest.raises(InputError, match=match):
        sim.steady(THESIS_30, **kwargs)


def test_steady_overflow_raises():
    with pytest.raises(NumericalError, match="cut-off frequency 157.4 Hz"):
        sim.steady(THESIS_30, frequency=1e6, amplitude=1e-4, method="thesis")


def test_modes_sec_6_4_three_dof():
    res = sim.modes("three-dof")
    np.testing.assert_allclose(res["frequencies"], exact_three_dof_frequencies(), rtol=1e-12)
    assert isinstance(res["shapes"], np.ndarray) and res["shapes"].shape == (3, 3)
    assert res["peak_unit"] == "layer spacings"
    assert [p.tolist() for p in res["peaks"]] == [[3.0], [1.0, 3.0], [2.0]]


def test_modes_inverse_superposition_thesis_stop():
    res = sim.modes("three-dof", method="inverse-superposition")
    np.testing.assert_allclose(res["frequencies"], [2.2400, 6.2783, 9.0611], rtol=6e-5)  # Sec. 6.4, printed
    assert res["converged"].all() and res["iterations"].dtype.kind == "i"


def test_modes_peaks_in_metres():
    res = sim.modes("wheat-column", count=2)
    assert res["peak_unit"] == "m"
    np.testing.assert_allclose(res["peaks"][1], [0.292 - 40 * 0.292 / 60, 0.292], rtol=1e-12)


@pytest.mark.parametrize("kwargs, match", [
    ({"tol": math.nan}, r"`--tol` must be a finite number > 0, got nan"),
    ({"max_iter": 0}, r"`--max-iter` must be an integer >= 1, got 0"),
    ({"count": 4}, r"`--count` must be an integer in \[1, 3\] \(the number of layers\), got 4"),
    ({"method": "qr"}, r"`--method` must be one of lapack, inverse-superposition, got 'qr'"),
])
def test_modes_bad_input(kwargs, match):
    with pytest.raises(InputError, match=match):
        sim.modes("three-dof", **kwargs)


def test_steady_tiny_top_absurd_ratio():
    """Just above the 157.4 Hz cut-off a 1 nm top needs 0.11 m at the floor: under 1 m, but 1e8 times the top."""
    with pytest.raises(NumericalError, match=r"floor amplitude 0.11 m \(1.1e\+08 times the top\) exceeds 1e\+06 "):
        sim.steady(THESIS_30, frequency=158.0, amplitude=1e-9)


@pytest.mark.parametrize("freq, warned", [(100.0, False), (150.0, True)])
def test_steady_ratio_warning(freq, warned):
    """The recurrence asks 64x the top at 100 Hz (no warning) and 455x at 150 Hz (warning, > 100x), for a 0.1 mm top."""
    res = sim.steady(THESIS_30, frequency=freq, amplitude=1e-4)
    assert res["method"] == "thesis"
    ratio = [w for w in res["warnings"] if "times the prescribed top" in w]  # besides the validity warnings
    assert bool(ratio) == warned
    if warned:
        (w,) = ratio
        assert w.startswith("150 Hz: the floor moves up to 455 times the prescribed top (1 of 1 solutions")


def test_steady_banded_above_cutoff_refused():
    with pytest.raises(NumericalError, match="floor amplitude .* exceeds 1 m .* cut-off frequency 157.4 Hz"):
        sim.steady(THESIS_30, frequency=170.0, amplitude=1e-4, method="banded")


@pytest.mark.parametrize("count, freq, match", [
    (3, 2.239859, r"layer 0 \(top = 0\) moves 825 m, more than 1 m"),   # near resonance: finite, absurd
    (1, math.sqrt(1e5 / 100.0) / (2 * math.pi), r"layer 0 \(top = 0\) not finite"),  # exact: singular
])
def test_steady_undamped_resonance_refused(count, freq, match):
    scene = load_scene("three-dof", [f"chain.count={count}", 'model.damping="none"', 'excitation.type="sine"',
                                     "excitation.frequency=2.0", "excitation.amplitude=1e-3"])
    with pytest.raises(NumericalError, match=match + ".*resonates"):
        sim.steady(scene, frequency=freq)


def test_max_settlement_amplitude_stops_at_the_largest_amplitude():
    from sim.steady.settlement import max_settlement_amplitude

    with pytest.raises(NumericalError, match="up to the largest amplitude, 1 m"):
        max_settlement_amplitude(lambda a: 0.0, 1.0, upper=1.0)
    assert max_settlement_amplitude(lambda a: a, 0.9, upper=1.0, rtol=1e-12) == pytest.approx(0.9, rel=1e-11)


def test_json_line_refuses_nan():
    from sim.cli.steady import json_line

    assert json_line({"a": np.arange(2.0), "b": np.bool_(True)}) == '{"a": [0.0, 1.0], "b": true}'
    with pytest.raises(NumericalError, match="not a finite number"):
        json_line({"pairs": np.array([1.0, math.nan])})
