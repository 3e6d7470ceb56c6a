"""Arch destruction (Ch. 7) and optimal frequencies (Ch. 8) against the thesis' tables."""

import json
import math
import re

import numpy as np
import pytest

from sim.arch import (arch, corrective_factor, damping_from_amplitude_ratio, required_acceleration,
                      thrust)
from sim.cli.main import main
from sim.errors import SceneError
from sim.scene import load_scene

SCENE = "feed-hopper-bin"
#: Table 7-1 frequencies and Table 7-2's "theoretical criterion" column (m/s^2)
TABLE_7_2_F = [18.0, 33.0, 50.0, 70.0, 90.0]
TABLE_7_2_THEORY = [10.75, 8.5, 15.3, 12.70, 6.41]
#: Ch. 8: f1, the two optimal frequencies, the peaks of the 34.4 Hz mode (m above the outlet)
THESIS_F1 = 3.8
THESIS_OPTIMAL = [34.4, 94.8]
THESIS_PEAKS_34 = [0.023, 0.068, 0.113]
LAYER = 0.0025


def exact_h_circular(alpha_deg):
    """Jenike's H for circular outlets (s = 1 in Eq. 7-23): (130 + alpha) / 65."""
    return (130.0 + alpha_deg) / 65.0


def exact_xi(ratio):
    """Eq. (7-17) solved for xi."""
    return math.sqrt(1.0 / (4.0 * (ratio**2 - 1.0)))


def cli_json(capsys, *argv):
    assert main(["arch", SCENE, "--json", *argv]) == 0
    return json.loads(capsys.readouterr().out)


def test_corrective_factor_eq_7_23():
    assert corrective_factor(40.0, "circular") == pytest.approx(exact_h_circular(40.0), rel=1e-15)
    assert corrective_factor(40.0, "rectangular") == pytest.approx(240.0 / 200.0, rel=1e-15)
    assert corrective_factor(0.0, "circular") == pytest.approx(2.0)


def test_eq_7_17_damping_from_amplitudes():
    """Sec. 7.2.2: 0.21 mm over 0.048 mm at 33 Hz gives a damping ratio of 0.12."""
    xi = damping_from_amplitude_ratio(0.21 / 0.048)
    assert xi == pytest.approx(exact_xi(0.21 / 0.048), rel=1e-14)
    assert xi == pytest.approx(0.12, abs=0.005)
    assert math.sqrt((1 + 4 * xi**2) / (4 * xi**2)) == pytest.approx(0.21 / 0.048, rel=1e-14)


def test_eq_7_27_by_hand_and_thrust():
    a = required_acceleration(0.07, 0.94 * 0.11, 958.0, 0.01, 568.0, 0.195, 40.0, "circular", g=9.81)
    by_hand = 2 * 0.07 * (2 * exact_h_circular(40) * 958 / (0.01 * 568) - 9.81) / (0.94 * 0.11 * 568 * 0.195)
    assert a == pytest.approx(by_hand, rel=1e-14)
    area = math.pi * 0.178**2 / 4
    assert thrust(a, 568.0, 0.195, area) == pytest.approx(a * 568 * 0.195 * area, rel=1e-15)


def test_rectangular_eq_7_26_and_weak_arch():
    a = required_acceleration(0.1, 0.2, 958.0, 0.01, 568.0, 0.195, 40.0, "rectangular", g=9.81)
    assert a == pytest.approx(2 * 0.1 * (1.2 * 958 / (0.01 * 568) - 9.81) / (0.2 * 568 * 0.195), rel=1e-14)
    # an arch too weak to stand at rest needs no vibration
    assert required_acceleration(0.1, 0.2, 1.0, 0.01, 568.0, 0.195, 40.0, "circular") == 0.0


def test_table_7_2(capsys):
    """`sim arch feed-hopper-bin --json` gives Table 7-2's theoretical column within 3 % (measured <= 1.7 %)."""
    out = cli_json(capsys)
    assert out["products"] == "table"
    rows = out["criteria"]
    assert [r["frequency"] for r in rows] == TABLE_7_2_F
    assert [r["damping_ratio"] for r in rows] == [0.07, 0.12, 0.18, 0.20, 0.24]
    got = np.array([r["required_acceleration"] for r in rows])
    np.testing.assert_allclose(got, TABLE_7_2_THEORY, rtol=0.03)
    assert np.max(np.abs(got / TABLE_7_2_THEORY - 1)) < 0.02
    assert out["material_height"] == pytest.approx(0.195)
    assert out["corrective_factor"] == pytest.approx(exact_h_circular(40.0))
    area = math.pi * 0.178**2 / 4
    for r in rows:
        assert r["thrust"] == pytest.approx(r["required_acceleration"] * 568 * 0.195 * area, rel=1e-12)
        assert r["thrust"] < 196.0  # the vibrator's limit (Sec. 8.2)
    assert out["criteria_table"] == rows


def test_own_modes_switch(capsys):
    """--modes takes U_ij U_1j from the chain's mass-normalised modes; both are reported either way."""
    table = cli_json(capsys)
    own = cli_json(capsys, "--modes")
    assert own["products"] == "modes"
    assert own["criteria"] == own["criteria_modes"] == table["criteria_modes"]
    assert own["criteria_table"] == table["criteria_table"]
    set_ = cli_json(capsys, "--set", "arch.use_modes=true")
    assert set_["criteria"] == own["criteria"]
    for r in own["criteria"]:
        assert abs(r["mode_frequency"] - r["frequency"]) < 4.0  # the nearest mode is resonant
        assert r["required_acceleration"] > 0


def test_own_modes_products_are_mass_normalised():
    """The product is the arch-layer times the bottom-layer component of the nearest mass-normalised mode."""
    import sim

    scene = load_scene(SCENE, ["arch.use_modes=true"])
    out = arch(scene)
    m = sim.modes(scene, count=80)
    shapes = m["shapes"]
    np.testing.assert_allclose(shapes @ np.diag(np.full(80, 568 * LAYER)) @ shapes.T, np.eye(80), atol=1e-10)
    i_arch = 70  # top first: the layer from 22.5 to 25 mm, whose upper face (the peak convention) is the arch
    assert out["arch_layer_height"] == pytest.approx(0.025)
    for r in out["criteria"]:
        j = int(np.argmin(np.abs(m["frequencies"] - r["frequency"])))
        assert r["mode_product"] == pytest.approx(shapes[j, i_arch] * shapes[j, -1], rel=1e-12)


def test_ch8_fundamental(capsys):
    assert main(["modes", SCENE, "--json", "--count", "1"]) == 0
    f1 = json.loads(capsys.readouterr().out)["frequencies"][0]
    assert f1 == pytest.approx(THESIS_F1, rel=0.01)


def test_ch8_optimal_frequencies(capsys):
    out = cli_json(capsys)
    opt = np.array(out["optimal_frequencies"])
    for f in THESIS_OPTIMAL:
        assert np.min(np.abs(opt / f - 1)) < 0.03, (f, opt)
    for peaks in out["optimal_peaks"]:
        assert min(abs(h - 0.025) for h in peaks) <= out["peak_tolerance"] + 1e-12
    assert out["peak_tolerance"] == 0.003
    assert max(opt) <= 200.0


def test_ch8_peaks_of_the_34_hz_mode():
    import sim

    m = sim.modes(SCENE, count=80)
    j = int(np.argmin(np.abs(m["frequencies"] - 34.4)))
    assert m["frequencies"][j] == pytest.approx(34.4, rel=0.01)
    np.testing.assert_allclose(m["peaks"][j][:3], THESIS_PEAKS_34, atol=LAYER)


def test_amplitude_ratios_replace_damping_ratios():
    scene = load_scene(SCENE, ["arch.amplitude_ratios=4.375"])
    with pytest.raises(SceneError, match="exactly one of `arch.damping_ratios` and `arch.amplitude_ratios`"):
        arch(scene)
    raw = load_scene(SCENE).data
    raw["arch"] = {k: v for k, v in raw["arch"].items() if k != "damping_ratios"}
    raw["arch"].update(amplitude_ratios=0.21 / 0.048, frequencies=33.0, mode_products=0.224)
    out = arch(raw)
    assert out["criteria"][0]["damping_ratio"] == pytest.approx(exact_xi(0.21 / 0.048), rel=1e-14)


@pytest.mark.parametrize("override, match", [
    ("arch.height=0.3", r"`arch.height` must be below the fill surface"),
    ("arch.fill_height=0.02", r"`arch.height` must be below the fill surface"),
    ("arch.unconfined_strength=-1.0", r"`arch.unconfined_strength` must be in \[0, inf\] Pa, got -1"),
    ("arch.outlet_size=0.2", r"`arch.outlet_size` must be at most `bin.diameter` \(0.178 m\), got 0.2"),
    ("arch.hopper_angle=0.0", r"`arch.hopper_angle` must be in \(0, 90\) deg, got 0"),
    ("arch.hopper_angle=90.0", r"`arch.hopper_angle` must be in \(0, 90\) deg, got 90"),
    ("arch.hopper_angle=-5.0", r"`arch.hopper_angle` must be in \(0, 90\) deg, got -5"),
    ("arch.damping_ratios=[0.1, 0.2]", r"`arch.damping_ratios` must hold one value or one per frequency \(5\), got 2"),
    ("arch.mode_products=[0.1, 0.2]", r"`arch.mode_products` must hold one value or one per frequency \(5\), got 2"),
    ("arch.outlet_shape=\"oval\"", r"`arch.outlet_shape` must be one of circular, rectangular"),
])
def test_cli_bad_input_exit_2(capsys, override, match):
    assert main(["arch", SCENE, "--json", "--set", override]) == 2
    cap = capsys.readouterr()
    assert cap.out == ""
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sim arch: error: ")
    assert re.search(match, lines[0]), lines[0]


def test_scene_without_arch_table(capsys):
    assert main(["arch", "wheat-column"]) == 2
    assert "has no [arch] table" in capsys.readouterr().err


def test_text_output(capsys):
    assert main(["arch", SCENE]) == 0
    cap = capsys.readouterr()
    assert "optimal frequencies" in cap.out and "34.19 Hz" in cap.out
    assert "h = 0.195 m" in cap.err


def test_time_domain_check(capsys):
    """Modal-damped runs at the candidate frequencies agree with the exact steady state (measured 0.25 %)."""
    out = cli_json(capsys, "--time-domain", "--set", "arch.frequencies=[33.0, 90.0]",
                   "--set", "arch.damping_ratios=[0.12, 0.24]", "--set", "arch.mode_products=[0.224, 0.5936]")
    rows = out["time_domain_check"]
    assert [r["frequency"] for r in rows] == [33.0, 90.0]
    for r in rows:
        assert r["peak_acceleration_ratio"] == pytest.approx(r["frequency_domain"], rel=0.01)
        assert r["modal_prediction_table"] == pytest.approx(
            r["damping_ratio"] ** -1 * 0.5 * (0.224 if r["frequency"] == 33 else 0.5936) * 568 * 0.195, rel=1e-12)
    assert "time_domain_check" not in cli_json(capsys)


def test_the_two_sources_of_the_mode_products_are_set_side_by_side(capsys):
    """Eq. 7-27's acceleration goes as 1 / |U_ij U_1j|: the ratio of the two sources' accelerations is the
    inverse ratio of their products; the text output says when they disagree (feed-hopper-bin: Table 7-1's
    products against the feed column's own modes, some 75 times apart) and is silent when they agree."""
    out = cli_json(capsys)
    for ratio, tab, own in zip(out["source_ratio"], out["criteria_table"], out["criteria_modes"]):
        assert ratio == pytest.approx(abs(tab["mode_product"]) / abs(own["mode_product"]), rel=1e-12)
    assert min(out["source_ratio"]) > 2.0
    assert main(["arch", SCENE]) == 0
    note = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("note: the two sources")]
    lo, hi = min(out["source_ratio"]), max(out["source_ratio"])
    assert len(note) == 1 and f"{lo:.3g}-{hi:.3g} times" in note[0]
    # the scene's products set to the chain's own: the sources agree and nothing is said
    own = ", ".join(repr(abs(r["mode_product"])) for r in out["criteria_modes"])
    assert main(["arch", SCENE, "--set", f"arch.mode_products=[{own}]"]) == 0
    assert "note: the two sources" not in capsys.readouterr().err
