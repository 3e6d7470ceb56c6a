"""Cycle-jumping (sim.cycles) against full stepping of the same scene, and its refusals."""

import numpy as np
import pytest

from sim.errors import SceneError
from sim.integrate import Simulation, simulate
from sim.model.chain import spring_forces
from sim.scene.load import load_scene
from tests.conftest import cli_runner

HOLD = ['excitation.type="sine"', "excitation.amplitude=0.44e-3", "excitation.frequency=30.0"]


def _pair(name, sets):
    """(jumped, full) runs of one scene: (Simulation, records) each."""
    on = simulate(load_scene(name, [*sets, 'run.cycle_jumping="on"']))
    off = simulate(load_scene(name, [*sets, 'run.cycle_jumping="off"']))
    return on, off


@pytest.mark.parametrize("name,sets", [
    ("wheat-protocol-30hz-compaction", [*HOLD, "run.duration=30.0"]),
    ("wheat-protocol-48hz-compaction", ['excitation.type="sine"', "excitation.amplitude=0.39e-3",
                                        "excitation.frequency=48.0", "run.duration=30.0"]),
])
def test_jumped_hold_settles_as_the_fully_stepped_one(name, sets):
    (jsim, jumped), (_, full) = _pair(name, sets)
    cycles = jsim.step * jsim.dt * jsim.excitation.frequency
    assert jsim.jumper.cycles > 0.5 * cycles, (jsim.jumper.cycles, cycles)
    assert jumped["settlement"][-1] == pytest.approx(full["settlement"][-1], rel=0.02)
    # every record of the jumped run is a stepped one: at its times the full run agrees
    assert np.all(np.diff(jumped["time"]) > 0)
    ref = np.interp(jumped["time"], full["time"], full["settlement"])
    assert np.max(np.abs(jumped["settlement"] - ref)) <= 0.03 * full["settlement"][-1]


def test_jumped_protocol_keeps_each_step_s_end():
    sets = ["excitation.amplitudes=[1e-4, 3e-4, 6e-4]", "excitation.hold=40.0", "run.duration=121.0",
            "run.record_interval=0.5"]
    (jsim, jumped), (fsim, full) = _pair("wheat-protocol-30hz-compaction", sets)
    assert jsim.jumper.jumps > 0
    ends = fsim.excitation.starts + fsim.excitation.ramp + fsim.excitation.holds
    for t in ends:
        i, k = np.argmin(abs(jumped["time"] - t)), np.argmin(abs(full["time"] - t))
        assert jumped["time"][i] == pytest.approx(full["time"][k]), t  # a stepped record at each end
        assert jumped["settlement"][i] == pytest.approx(full["settlement"][k], rel=0.02), t


def test_auto_leaves_a_short_run_untouched():
    sc = load_scene("wheat-protocol-30hz-compaction", [*HOLD, "run.duration=5.0"])
    sim, auto = simulate(sc)
    assert sim.jumper is None
    _, off = simulate(load_scene("wheat-protocol-30hz-compaction", [*HOLD, "run.duration=5.0",
                                                                    'run.cycle_jumping="off"']))
    assert np.array_equal(auto["settlement"], off["settlement"])


def test_auto_jumps_a_long_hold():
    sim = Simulation(load_scene("wheat-protocol-30hz-compaction", [*HOLD, "run.duration=120.0"]))
    assert sim.jumper is not None
    assert abs(1.0 / (30.0 * sim.dt) - round(1.0 / (30.0 * sim.dt))) < 1e-6  # a whole number of steps


@pytest.mark.parametrize("sets,match", [
    ([*HOLD, 'model.consolidation="none"', 'model.damping="viscous"', "model.damping_ratio=0.05",
      'model.damping_reference="absolute"'], "nothing accumulates"),
    (['excitation.type="sweep"', "excitation.f_start=20.0", "excitation.f_end=40.0", "excitation.amplitude=1e-4"],
     "constant amplitude and frequency"),
    ([*HOLD, 'model.consolidation="wedge-in"', 'model.damping="friction"', 'model.damping_reference="absolute"',
      'model.contact="unilateral"'], "does not accumulate"),
    ([*HOLD, "run.dt=0.00041"], "whole number of steps"),
])
def test_on_is_refused_with_the_reason(sets, match):
    with pytest.raises(SceneError, match=match) as err:
        Simulation(load_scene("wheat-protocol-30hz-compaction", [*sets, "run.duration=60.0",
                                                                  'run.cycle_jumping="on"']))
    assert err.value.key == "run.cycle_jumping"


def test_extrapolated_closures_keep_every_spring_force():
    sim = Simulation(load_scene("wheat-protocol-30hz-compaction", [*HOLD, "run.duration=60.0",
                                                                   'run.cycle_jumping="on"']))
    rng = np.random.default_rng(1)
    sim.state.x[:] = 1e-4 * rng.standard_normal(sim.chain.n)
    z = 2e-4
    before = spring_forces(sim.state.x, z, sim.const.preload, sim.state.stiff, sim.state.closure, False)
    delta = np.zeros_like(sim.jumper.slow())
    delta[:sim.chain.n] = 1e-5 * rng.random(sim.chain.n)
    sim.jumper._add(delta)
    after = spring_forces(sim.state.x, z, sim.const.preload, sim.state.stiff, sim.state.closure, False)
    assert np.allclose(after, before, rtol=0, atol=1e-12 * np.max(before))
    assert np.sum(sim.state.closure) == pytest.approx(np.sum(delta[:sim.chain.n]))


def test_history_says_what_was_jumped(tmp_path, capsys):
    out = tmp_path / "h.h5"
    code, _, err = cli_runner("run")(capsys, "wheat-protocol-30hz-compaction", "-o", str(out), "--set", 'excitation.type="sine"',
                       "--set", "excitation.amplitude=0.44e-3", "--set", "excitation.frequency=30.0",
                       "--set", "run.duration=60.0", "--set", 'run.cycle_jumping="on"')
    assert code == 0 and "cycle-jumping:" in err
    import h5py

    with h5py.File(out) as f:
        attrs = dict(f["run"].attrs)
    assert attrs["cycles_jumped"] > 0 and attrs["cycle_jumps"] > 0 and attrs["cycle_jumping_tol"] == 0.1


def test_auto_says_when_a_record_interval_keeps_long_holds_from_jumping():
    """0.511 s is no whole number of 1/q periods of 30 Hz (q <= 64): the step cannot divide the period, the
    900 s holds are stepped in full, and the run says so and why; the shipped interval jumps and says nothing."""
    shipped = Simulation(load_scene("wheat-protocol-30hz-compaction"))
    assert shipped.jumper is not None and not [w for w in shipped.warnings if "cycle_jumping" in w]
    odd = Simulation(load_scene("wheat-protocol-30hz-compaction", ["run.record_interval=0.511"]))
    assert odd.jumper is None
    [note] = [w for w in odd.warnings if "cycle_jumping" in w]
    assert "(27000 cycles each)" in note and "not a whole number of steps" in note and "record_interval" in note
    # asked off, or holds too short to be worth it: nothing to say
    for sets in (['run.cycle_jumping="off"'], ["excitation.hold=10.0", "run.duration=151.5"]):
        sim = Simulation(load_scene("wheat-protocol-30hz-compaction", ["run.record_interval=0.511", *sets]))
        assert not [w for w in sim.warnings if "cycle_jumping" in w]
