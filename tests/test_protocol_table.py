"""The /protocol table of a steps run (sim.runner.protocol_table): every step, amplitudes or why not."""

import json
import math

import numpy as np
import pytest

from conftest import make_history
from sim.cli.main import main
from sim.excitation import build_excitation
from sim.runner import amplitude_note, protocol_table
from sim.scene import load_scene

FREQUENCY = 30.0  # Hz, the protocol scenes' drive


def f_floor(t, amplitude):
    """A floor held at one amplitude: amplitude sin(2 pi f t), m."""
    return amplitude * np.sin(2 * np.pi * FREQUENCY * t)


def _protocol(record_interval):
    """The 30 Hz compaction protocol's drive and its record times 0, dt, ..., the duration."""
    scene = load_scene("wheat-protocol-30hz-compaction")
    exc = build_excitation(scene)
    duration = scene.get("run.duration")
    times = np.arange(round(duration / record_interval) + 1) * record_interval
    return exc, times


def test_every_step_of_the_30hz_compaction_protocol_has_a_row():
    """The last step ends at 13501.500000000004 s (a sum of ramps and holds), the last record at 13501.5 s."""
    exc, times = _protocol(0.5)
    t_end = exc.starts + exc.ramp + exc.holds
    assert t_end[-1] != times[-1] and t_end[-1] == pytest.approx(times[-1], rel=1e-15)  # the rounding is there
    settlement = 1e-6 * times  # any increasing record: each row takes the last record of its step
    rows = protocol_table(exc, times, np.zeros_like(times), np.zeros_like(times), settlement)
    assert rows["amplitude"] == list(exc.prescribed) and len(rows["amplitude"]) == 15
    assert rows["t_end"] == list(t_end)
    last_record = 0.5 * np.floor(t_end / 0.5 + 1e-9)  # 900.0 s for a step ending at 900.1 s
    assert last_record[-1] == times[-1]
    np.testing.assert_allclose(rows["settlement"], 1e-6 * last_record, rtol=1e-12)


def test_a_step_the_records_do_not_reach_has_no_row():
    exc, times = _protocol(0.5)
    cut = times[times <= exc.starts[-1] + exc.ramp + exc.holds[-1] - 1.0]  # stopped 1 s before the end
    rows = protocol_table(exc, cut, np.zeros_like(cut), np.zeros_like(cut), np.zeros_like(cut))
    assert len(rows["amplitude"]) == 14


def test_records_that_resolve_the_period_measure_the_amplitudes():
    """20 records per period of a sine: half the peak-to-peak is within 1 - cos(pi/20) of the amplitude."""
    exc, times = _protocol(1.0 / (20 * FREQUENCY))
    # the level of the step each record is in (a record at a step's very end belongs to it)
    amplitude = exc.prescribed[np.clip(np.searchsorted(exc.starts, times, side="left") - 1, 0, None)]
    floor = f_floor(times, amplitude)
    rows = protocol_table(exc, times, 2 * floor, floor, np.zeros_like(times))
    np.testing.assert_allclose(rows["floor_amplitude"], exc.prescribed, rtol=1 - math.cos(math.pi / 20))
    np.testing.assert_allclose(rows["top_amplitude"], 2 * exc.prescribed, rtol=1 - math.cos(math.pi / 20))
    assert amplitude_note(rows, 1.0 / (20 * FREQUENCY), FREQUENCY) is None


def test_records_longer_than_half_a_period_say_why_the_amplitudes_are_empty():
    exc, times = _protocol(0.5)
    rows = protocol_table(exc, times, np.zeros_like(times), np.zeros_like(times), np.zeros_like(times))
    assert all(math.isnan(v) for v in rows["floor_amplitude"] + rows["top_amplitude"])
    assert amplitude_note(rows, 0.5, FREQUENCY) == (
        "floor_amplitude, top_amplitude not measured for every step: fewer than 2 records (every 0.5 s) fall in "
        "the last drive period (0.0333333 s) of a step; run.record_interval <= 0.0166667 s measures them")


def test_sim_info_of_a_compaction_protocol_shows_every_step_and_why_amplitudes_are_empty(capsys, tmp_path):
    path = make_history(tmp_path / "c.h5", "wheat-protocol-30hz-compaction", "excitation.hold=0.5",
                        "run.duration=9.0", "run.record_interval=0.25")
    capsys.readouterr()
    assert main(["info", str(path), "--json"]) == 0
    out = capsys.readouterr().out
    assert "NaN" not in out
    info = json.loads(out)
    assert len(info["protocol"]) == 15
    assert all(row["floor_amplitude"] is None and row["top_amplitude"] is None for row in info["protocol"])
    why = info["protocol_notes"]["floor_amplitude"]
    assert why.startswith("floor_amplitude, top_amplitude not measured for every step: fewer than 2 records "
                          "(every 0.25 s)")
    assert main(["info", str(path)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "protocol (applied at floor, 30 Hz): 15 steps" in lines
    assert not [line for line in lines if "nan" in line.split()]
    assert "  floor_amplitude, top_amplitude: not measured for every step: fewer than 2 records (every 0.25 s) " \
           "fall in the last drive period (0.0333333 s) of a step; run.record_interval <= 0.0166667 s measures " \
           "them" in lines


PROTOCOLS = [f"wheat-protocol-{f}hz{kind}" for f in (23, 30, 48) for kind in ("", "-thesis", "-compaction")]


@pytest.mark.parametrize("name", PROTOCOLS)
def test_every_shipped_protocol_spans_its_steps(name):
    """Each protocol scene runs to its last step's end (or one record past it): no span warning."""
    from sim.integrate import Simulation

    assert not [w for w in Simulation(load_scene(name)).warnings if "`run.duration`" in w]


def test_a_run_that_stops_within_the_protocol_says_which_steps_its_table_holds(tmp_path, capsys):
    """run.duration within step 4 of 15: the warning names the 3 steps finished, which are the table's rows."""
    out = tmp_path / "short.h5"
    assert main(["run", "wheat-protocol-30hz", "--set", "run.duration=10", "-o", str(out)]) == 0
    warning = [ln for ln in capsys.readouterr().err.splitlines() if "ends before the protocol does" in ln]
    import h5py

    with h5py.File(out, "r") as f:
        rows = len(f["protocol/amplitude"])
    assert len(warning) == 1 and f"{rows} of its 15 steps are finished" in warning[0] and rows == 3


def test_a_run_that_goes_on_after_the_protocol_says_how_long_it_held_the_last_amplitude(capsys):
    """Holds of 0.3 s end the 15 steps at 6 s, and the scene's run.duration goes on to 46.5 s."""
    from sim.integrate import Simulation

    sim = Simulation(load_scene("wheat-protocol-30hz", ["excitation.hold=0.3"]))
    total = float((sim.excitation.starts + sim.excitation.ramp + sim.excitation.holds)[-1])
    assert total == pytest.approx(15 * (3 / FREQUENCY + 0.3))
    warning = [w for w in sim.warnings if "goes on after the protocol" in w]
    assert len(warning) == 1 and f"held {sim.n_steps * sim.dt - total:.6g} s longer" in warning[0]
