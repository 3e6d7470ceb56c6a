"""Modal analysis against exact formulas and the thesis (Sec. 6.4, 6.5, Table 6-1)."""

import json

import numpy as np
import pytest

from sim.cli.main import main
from sim.errors import InputError
from sim.model.chain import build_chain
from sim.modes import inverse_superposition, natural_modes, peak_heights, peak_indices, thesis_normalised
from sim.scene import load_scene


def exact_uniform_lambda(n):
    """lambda_j = 2 - 2 cos((2j-1) pi/(2n+1)), written as 4 sin^2 to keep its own relative accuracy."""
    j = np.arange(1, n + 1)
    return 4.0 * np.sin((2 * j - 1) * np.pi / (2 * (2 * n + 1))) ** 2


def exact_uniform_shapes(n, m):
    """Mass-normalised shapes of the uniform fixed-free chain, top first, bottom positive."""
    j = np.arange(1, n + 1)[:, None]
    depth = np.arange(n)[None, :]  # x_i = cos((2j-1) pi (i + 1/2) / (2n+1)) about the free top
    x = np.cos((2 * j - 1) * np.pi * (depth + 0.5) / (2 * n + 1))
    x /= np.sqrt(m * np.sum(x**2, axis=1, keepdims=True))
    return x * np.sign(x[:, -1:])


K3, M3 = 1e5, 100.0
THESIS_3DOF_F = [2.2400, 6.2783, 9.0611]  # Sec. 6.4, numerical
THESIS_TABLE_6_1 = [[2.258, 1.806, 1.0], [-0.813, 0.490, 1.0], [0.459, -1.147, 1.0]]


def three_dof():
    return build_chain(load_scene("three-dof"))


def test_three_dof_lapack_exact():
    ch = three_dof()
    modes = natural_modes(ch.mass, ch.stiffness, 3)
    exact_f = np.sqrt(exact_uniform_lambda(3) * K3 / M3) / (2 * np.pi)
    np.testing.assert_allclose(modes.frequencies, exact_f, rtol=1e-12)
    np.testing.assert_allclose(modes.frequencies, [2.23986, 6.27595, 9.06901], rtol=1e-6)
    np.testing.assert_allclose(modes.shapes, exact_uniform_shapes(3, M3), atol=1e-12)
    np.testing.assert_allclose(modes.shapes @ np.diag(ch.mass) @ modes.shapes.T, np.eye(3), atol=1e-12)


def test_sec_6_4_inverse_superposition_thesis_tolerance():
    """Appendix C's stop (0.005, 30) gives the printed vectors; frequencies within 6e-5 of the print.

    The port gives 2.23988, 6.27797, 9.06125 Hz against 2.2400, 6.2783, 9.0611: the
    stopping rule explains the departure from the exact values (2.23986, 6.27595,
    9.06901), the last 5e-5 is not reproduced (the program's pi = 3.14159 accounts
    for 8e-7 only).
    """
    ch = three_dof()
    modes = inverse_superposition(ch.mass, ch.stiffness, 3)
    np.testing.assert_allclose(modes.frequencies, THESIS_3DOF_F, rtol=6e-5)
    shapes = thesis_normalised(modes.shapes)
    np.testing.assert_allclose(shapes[0], THESIS_TABLE_6_1[0], atol=5e-4)
    np.testing.assert_allclose(shapes[2], THESIS_TABLE_6_1[2], atol=5e-4)
    np.testing.assert_allclose(shapes[1], THESIS_TABLE_6_1[1], atol=1.5e-3)  # -0.8138 printed -0.813
    assert modes.converged.all()


def test_inverse_superposition_tight_tolerance_is_exact():
    ch = three_dof()
    modes = inverse_superposition(ch.mass, ch.stiffness, 3, tol=1e-14, max_iter=1000)
    exact_f = np.sqrt(exact_uniform_lambda(3) * K3 / M3) / (2 * np.pi)
    np.testing.assert_allclose(modes.frequencies, exact_f, rtol=1e-8)
    np.testing.assert_allclose(modes.shapes, exact_uniform_shapes(3, M3), atol=1e-6)


def test_sec_6_5_wheat_column():
    ch = build_chain(load_scene("wheat-column"))
    modes = natural_modes(ch.mass, ch.stiffness, 3)
    np.testing.assert_allclose(modes.frequencies, [2.0437, 6.1297, 10.2115], rtol=1e-4)
    exact = np.sqrt(exact_uniform_lambda(60)[:3] * ch.stiffness[0] / ch.mass[0]) / (2 * np.pi)
    np.testing.assert_allclose(modes.frequencies, exact, rtol=1e-12)
    thesis = inverse_superposition(ch.mass, ch.stiffness, 3)  # the thesis' 2.044, 6.131, 10.210
    np.testing.assert_allclose(thesis.frequencies, [2.044, 6.131, 10.210], atol=6e-4)


def test_ten_thousand_layers_all_frequencies():
    n = 10_000
    modes = natural_modes(np.ones(n), np.ones(n), vectors=False)  # its cost: validation/bench_modes.py
    err = np.max(np.abs(modes.omega2 - exact_uniform_lambda(n)) / exact_uniform_lambda(n))
    assert err < 1e-9


def test_peaks_of_uniform_chain():
    """Mode j of a fixed-free chain has j amplitude peaks, the free top always among them."""
    ch = build_chain(load_scene("wheat-column"))
    modes = natural_modes(ch.mass, ch.stiffness, 4)
    peaks = peak_heights(ch, modes.shapes)
    assert [len(p) for p in peaks] == [1, 2, 3, 4]
    for p in peaks:
        assert p == sorted(p) and p[-1] == pytest.approx(0.292)
    # exact antinodes of cos((2j-1) pi (i+1/2)/(2n+1)): depth (i+1/2) = k (2n+1)/(2j-1)
    assert peaks[1][0] == pytest.approx(0.292 - (round(121 / 3 - 0.5)) * 0.292 / 60, abs=1e-12)


@pytest.mark.parametrize("shape, expected", [
    ([1.0], [0]),
    ([3.0, 2.0, 1.0], [0]),
    ([1.0, 2.0, 1.0], [1]),
    ([2.0, -1.0, -3.0], [2, 0]),
])
def test_peak_indices(shape, expected):
    assert peak_indices(shape) == expected


@pytest.mark.parametrize("count", [0, -1, 4, 2.5])
def test_bad_count(count):
    ch = three_dof()
    with pytest.raises(InputError, match="--count"):
        natural_modes(ch.mass, ch.stiffness, count)


@pytest.mark.parametrize("kwargs, match", [({"tol": 0.0}, "--tol"), ({"tol": float("nan")}, "--tol"),
                                           ({"max_iter": 0}, "--max-iter")])
def test_bad_inverse_options(kwargs, match):
    ch = three_dof()
    with pytest.raises(InputError, match=match):
        inverse_superposition(ch.mass, ch.stiffness, 3, **kwargs)


def test_cli_json(capsys):
    assert main(["modes", "three-dof", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(out["frequencies"], [2.23986, 6.27595, 9.06901], rtol=1e-6)
    assert len(out["shapes"]) == 3 and len(out["shapes"][0]) == 3
    assert out["peaks"] == [[3.0], [1.0, 3.0], [2.0]]


@pytest.mark.parametrize("argv, match", [
    (["--count", "0"], "--count"),
    (["--count", "7"], "--count"),
    (["--method", "inverse-superposition", "--tol", "-1"], "--tol"),
])
def test_cli_errors(capsys, argv, match):
    assert main(["modes", "three-dof", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert match in err and len(err.splitlines()) == 1


# -- defects of `sim modes` found by running it (each test failed before its fix) --------------

@pytest.mark.parametrize("method", ["lapack", "inverse-superposition"])
@pytest.mark.parametrize("argv, expected", [
    (["--tol", "nan"], "`--tol` must be a finite number > 0, got nan"),
    (["--tol", "0"], "`--tol` must be a finite number > 0, got 0"),
    (["--max-iter", "0"], "`--max-iter` must be an integer >= 1, got 0"),
    (["--count", "0"], "`--count` must be an integer in [1, 3] (the number of layers), got 0"),
    (["--count", "4"], "`--count` must be an integer in [1, 3] (the number of layers), got 4"),
])
def test_cli_bad_options_exit_2(capsys, method, argv, expected):
    assert main(["modes", "three-dof", "--method", method, *argv]) == 2
    out = capsys.readouterr()
    assert out.out == "" and out.err.strip() == f"sim modes: error: {expected}"


def test_cli_text_units(capsys):
    assert main(["modes", "wheat-column", "--count", "2"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0] == "mode 1: 2.04368 Hz, peaks at 0.292 m above the floor"
    assert lines[1] == "mode 2: 6.12967 Hz, peaks at 0.09733, 0.292 m above the floor"


def test_cli_text_units_raw_chain(capsys):
    """A raw [chain] has no geometry: peak heights are counted in layer spacings, and say so."""
    assert main(["modes", "three-dof"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[1] == "mode 2: 6.27595 Hz, peaks at 1, 3 layer spacings above the floor"
