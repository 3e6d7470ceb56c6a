"""Lateral wall pressure (Ch. 5, sim.loads): Janssen's limits, Eq. (5-6) and (5-9) by hand, `sim pressure`."""

import json
import math

import h5py
import numpy as np
import pytest

from conftest import one_error_line
from sim.cli.main import main
from sim.errors import InputError, SceneError
from sim.loads import contact_change, expansion, janssen, lateral_ratio, window_average
from sim.loads.api import pressure
from sim.loads.pressure import G

RHO, D, K, MU = 798.0, 1.0, 0.403, 0.43  # Table 5-1 / Appendix B
R = D / 4.0


def f_janssen_shallow(y):
    """Near the surface the wall friction has not yet carried any weight: rho g K y."""
    return RHO * G * K * y


def f_janssen_deep():
    """Deep in the bin the wall carries the whole weight of a new layer: rho g R / mu."""
    return RHO * G * R / MU


@pytest.mark.parametrize("y", [1e-6, 1e-4, 1e-3])
def test_janssen_shallow_limit(y):
    # relative error of the linear limit: K mu y / (2 R) to first order
    bound = K * MU * y / (2 * R)
    err = abs(janssen(np.array([y]), RHO, D, K, MU)[0] / f_janssen_shallow(y) - 1.0)
    assert err <= 1.01 * bound


@pytest.mark.parametrize("y_over_decay", [20.0, 50.0])
def test_janssen_deep_limit(y_over_decay):
    y = y_over_decay * R / (K * MU)
    err = abs(janssen(np.array([y]), RHO, D, K, MU)[0] / f_janssen_deep() - 1.0)
    assert err <= math.exp(-y_over_decay) + 1e-15


def test_janssen_frictionless_wall_is_hydrostatic_times_k():
    y = np.linspace(0.0, 10.0, 11)
    np.testing.assert_allclose(janssen(y, RHO, D, K, 0.0), f_janssen_shallow(y), rtol=1e-15)


def test_janssen_eq_5_1_at_the_bottom_of_hao_bin():
    # Eq. (5-1) by hand, y = 1.5 m: 798 * 0.25 * 9.81 / 0.43 * (1 - exp(-0.403 * 0.43 * 1.5 / 0.25))
    by_hand = 798 * 0.25 * 9.81 / 0.43 * (1 - math.exp(-0.403 * 0.43 * 1.5 / 0.25))
    assert janssen(np.array([1.5]), RHO, D, K, MU)[0] == pytest.approx(by_hand, rel=1e-14)


@pytest.mark.parametrize("method, phi, k", [
    ("rankine", 25.0, (1 - math.sin(math.radians(25.0))) / (1 + math.sin(math.radians(25.0)))),  # 0.4059
    ("rankine", 25.2, 0.4027),                                                                  # Appendix B's 0.403
    ("en1991-4", 25.0, 1.1 * (1 - math.sin(math.radians(25.0)))),                               # 0.6351
])
def test_lateral_ratio(method, phi, k):
    assert lateral_ratio(phi, method) == pytest.approx(k, abs=5e-5)


def test_contact_change_eq_5_6_by_hand():
    # p_h1 = dh p_h0 / (h - dh): 0.2 mm on a 5 mm layer under 2000 Pa -> 0.0002 * 2000 / 0.0048 = 83.333 Pa
    p1 = contact_change(np.array([2000.0]), np.array([0.005]), np.array([0.0002]))
    assert p1[0] == pytest.approx(83.33333333333333, rel=1e-14)
    # and p_h0 + p_h1 = h p_h0 / (h - dh), Eq. (5-5)
    assert 2000.0 + p1[0] == pytest.approx(0.005 * 2000.0 / 0.0048, rel=1e-14)


def test_expansion_eq_5_9_by_hand():
    # p_h2 = k_A S dh sin(theta) cos(theta) / S1, S = pi D^2 / 4, S1 = pi D h (Eq. 5-8)
    k_a, d, h, dh, theta = 6.63e5, 1.0, 0.005, 0.0002, 56.1
    s = math.pi * d ** 2 / 4          # 0.785398 m^2
    s1 = math.pi * d * h              # 0.015708 m^2
    sc = math.sin(math.radians(theta)) * math.cos(math.radians(theta))  # 0.830012 * 0.557745 = 0.462935
    by_hand = k_a * s * dh * sc / s1  # = 6.63e5 * 50 * 0.0002 * 0.462935 = 3069.26 Pa
    assert by_hand == pytest.approx(3069.26, rel=1e-5)
    p2 = expansion(np.array([dh]), np.array([h]), d, k_a, np.array([theta]))
    assert p2[0] == pytest.approx(by_hand, rel=1e-14)


def test_window_average():
    np.testing.assert_allclose(window_average(np.arange(7.0), 3), [1.0, 4.0, 6.0])


def _json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_sim_pressure_hao_bin(capsys):
    out = _json(capsys, ["pressure", "hao-bin", "--json"])
    for key in ("height", "janssen", "contact_change", "expansion", "total"):
        assert len(out[key]) == 300
    assert set(out["average"]) == {"janssen", "total"}
    np.testing.assert_allclose(out["total"], np.add(out["janssen"], np.add(out["contact_change"], out["expansion"])),
                               rtol=1e-14)  # Eq. (5-10)
    assert sum(out["consolidation"]) == pytest.approx(0.050, rel=1e-12)  # calibrated to Hao's 50 mm
    assert out["height"][0] > out["height"][-1]  # top first
    # the layer mean of p_h2 depends on the total only: k_A D sin cos sum(dh) / (4 H)
    sc = math.sin(math.radians(56.1)) * math.cos(math.radians(56.1))
    assert np.mean(out["expansion"]) == pytest.approx(6.63e5 * 1.0 * sc * 0.050 / (4 * 1.5), rel=1e-9)
    assert out["average"]["janssen"] == pytest.approx(1924.3, rel=0.02)  # Sec. 5.3, the stated six heights


def test_sim_pressure_says_where_its_average_is_taken(capsys):
    """The average line names the measurement heights (hao-bin's six) or all layers."""
    assert main(["pressure", "hao-bin"]) == 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert last.startswith("average (at the 6 heights of loads.heights, 0.15, 0.35, 0.55, 0.75, 0.95, 1.15 m):")
    assert main(["pressure", "wheat-model-bin-thesis"]) == 0  # a scene without measurement heights
    assert capsys.readouterr().out.strip().splitlines()[-1].startswith("average (over all layers):")


def test_sim_pressure_en1991_raises_k(capsys):
    rankine = _json(capsys, ["pressure", "wheat-model-bin-thesis", "--json"])
    en = _json(capsys, ["pressure", "wheat-model-bin-thesis", "--json", "--set", 'loads.k_method="en1991-4"'])
    k_en = 1.1 * (1 - math.sin(math.radians(25.0)))
    assert en["k"] == pytest.approx(k_en, rel=1e-14)
    # the top layer (2.4 mm deep) is shallow: Janssen is rho g K y to within K mu y / (2 R) < 0.5 %
    assert en["janssen"][0] / rankine["janssen"][0] == pytest.approx(k_en / rankine["k"], rel=5e-3)
    given = _json(capsys, ["pressure", "wheat-model-bin-thesis", "--json", "--set", "loads.lateral_ratio=0.403"])
    assert (given["k"], given["k_method"]) == (0.403, "given")


@pytest.fixture(scope="module")
def consolidated(tmp_path_factory):
    """A short run of the model bin recording the per-layer consolidation (read-only here)."""
    path = tmp_path_factory.mktemp("consolidated") / "run.h5"
    assert main(["run", "wheat-model-bin-thesis", "-o", str(path), "--quiet", "--set", "run.duration=0.05",
                 "--set", 'run.record=["consolidation"]']) == 0
    path.chmod(0o444)
    return path


def md5(path):
    import hashlib

    return hashlib.md5(path.read_bytes()).hexdigest()


@pytest.mark.parametrize("argv", [[], ["--json"], ["--set", 'loads.k_method="en1991-4"', "--json"]])
def test_sim_pressure_never_writes_the_history(capsys, consolidated, h5_modes, argv):
    """The history is read-only (mode 0444, and opened only with mode "r"): its bytes do not change."""
    import os

    before = md5(consolidated)
    assert main(["pressure", str(consolidated), *argv]) == 0
    out, err = capsys.readouterr()
    assert md5(consolidated) == before
    assert set(h5_modes[os.path.realpath(consolidated)]) == {"r"}
    assert "/pressure" not in err and "cannot write" not in err
    with h5py.File(consolidated, "r") as f:
        assert "pressure" not in f
    if "--json" in argv:
        assert json.loads(out)["source"] == "history"


def test_sim_pressure_stores_its_result_only_with_o(tmp_path, capsys, consolidated):
    before = md5(consolidated)
    target = tmp_path / "pressure.h5"
    out = _json(capsys, ["pressure", str(consolidated), "--json", "-o", str(target)])
    assert md5(consolidated) == before
    with h5py.File(target, "r") as f:
        assert f.attrs["format"] == "sim-pressure" and f.attrs["source"] == "history"
        np.testing.assert_array_equal(f["pressure/total"][()], out["total"])
        assert f["pressure/janssen"].attrs["unit"] == "Pa"
        assert f["pressure"].attrs["average_total"] == out["average"]["total"]
    # a second call with other values does not replace it silently
    assert main(["pressure", str(consolidated), "--set", 'loads.k_method="en1991-4"', "-o", str(target)]) == 2
    assert one_error_line(capsys.readouterr().err) == f"sim pressure: error: {target}: exists; use --force to " \
                                                       "overwrite it, or choose another -o"
    assert main(["pressure", str(consolidated), "--set", 'loads.k_method="en1991-4"', "-o", str(target),
                 "--force", "--json"]) == 0
    with h5py.File(target, "r") as f:
        assert f["pressure"].attrs["k_method"] == "en1991-4"


def test_sim_pressure_refuses_to_write_its_input(capsys, consolidated):
    before = md5(consolidated)
    assert main(["pressure", str(consolidated), "-o", str(consolidated), "--force"]) == 2
    assert one_error_line(capsys.readouterr().err) == (f"sim pressure: error: {consolidated}: is the input being "
                                                       "read; write the pressure to another file")
    assert md5(consolidated) == before


@pytest.mark.parametrize("setting, match", [
    ("material.wall_friction=-0.1", "wall_friction"),
    ('loads.k_method="coulomb"', "k_method"),
    ("loads.window=0", "loads.window"),
    ("loads.consolidation_total=0.0", "consolidation_total"),
    ("loads.lateral_ratio=-1.0", "lateral_ratio"),
    ("loads.heights=[-0.5]", "loads.heights"),
    # above the 1.5 m fill: no grain against the wall there (it read the top window's pressure)
    ("loads.heights=[0.5, 5.0]", "`loads.heights` must lie in the fill, [0, 1.5] m above the floor, got 5 m"),
])
def test_sim_pressure_bad_scene_value_exit_2(setting, match, capsys):
    assert main(["pressure", "hao-bin", "--json", "--set", setting]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    err = captured.err.strip()
    assert "\n" not in err and match in err


@pytest.mark.parametrize("setting, error, match", [
    ("material.wall_friction=-0.1", SceneError, "wall_friction"),
    ("loads.consolidation_total=10.0", InputError, "Eq. \\(5-6\\) needs dh < h"),
])
def test_pressure_api_errors(setting, error, match):
    with pytest.raises(error, match=match):
        pressure("hao-bin", [setting])


def test_sim_pressure_raw_chain_exit_2(capsys):
    assert main(["pressure", "three-dof"]) == 2
    assert "raw [chain]" in capsys.readouterr().err


def test_sim_pressure_history_without_consolidation_exit_2(tmp_path, capsys):
    path = tmp_path / "run.h5"
    assert main(["run", "wheat-model-bin-thesis", "-o", str(path), "--quiet", "--set", "run.duration=0.02"]) == 0
    capsys.readouterr()
    assert main(["pressure", str(path)]) == 2
    assert "consolidation" in capsys.readouterr().err


def test_sim_pressure_missing_history_exit_2(tmp_path, capsys):
    assert main(["pressure", str(tmp_path / "none.h5")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "none.h5" in err


def test_pressure_report_types_no_number():
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "validation"))
    import pressure_report as report

    numbers = report.analyse()
    assert report.TEMPLATES.typed() == []
    assert report.TEMPLATES.unused(numbers) == set()
    assert report.TEMPLATES.untyped_digits(numbers) == []
    assert abs(numbers["janssen_dev"]) <= report.JANSSEN_TOL  # Sec. 5.3 under the stated six heights
