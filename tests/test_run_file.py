"""sim run to a file: layout, JSON, crash safety (SIGKILL, SIGINT), resume bit-identical."""

import json
import os
import signal

import h5py
import numpy as np
import pytest

from conftest import sim_process, wait_for_records
from sim.cli.main import main

# about 3e8 layer-steps: several seconds, long enough to be killed mid-run
LONG = ["--set", "run.duration=100", "--set", "layers.count=1000", "--set", "run.flush_interval=0.2"]


def _run(args):
    return sim_process(["run", *args])


def test_run_json_and_layout(tmp_path, capsys):
    out = tmp_path / "a.h5"
    assert main(["run", "-o", str(out), "--json", "--set", "run.duration=0.5"]) == 0
    summary = json.loads(capsys.readouterr().out)
    for key in ("output", "complete", "settlement", "duration", "steps", "dt", "wall_time", "layer_steps_per_s"):
        assert key in summary
    assert summary["complete"] is True
    with h5py.File(out) as f:
        assert f.attrs["format"] == "sim-history" and f.attrs["status"] == "complete"
        assert "toml" in f["scene"].attrs
        # records at 0, 1 ms, ..., 0.5 s: the last one is the final state the summary reports
        assert f["observables/settlement/value"].shape == (501,)
        assert f["observables/settlement/time"][-1] == pytest.approx(0.5, rel=1e-12)
        assert f["observables/settlement/value"][-1] == summary["settlement"]
        assert f["observables/work_input/value"].attrs["unit"] == "J/m^2"
        assert "displacement" not in f["observables"]  # not asked for: not written


ARGS = ["wheat-model-bin-thesis", *LONG, "--quiet"]


@pytest.fixture(scope="module")
def full_run(tmp_path_factory):
    """The uninterrupted reference run of the kill/resume tests (started once, waited for on use)."""
    full = tmp_path_factory.mktemp("full") / "full.h5"
    return _run([*ARGS, "-o", str(full)]), full


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGINT])
def test_kill_resume_bit_identical(tmp_path, sig, full_run):
    part = tmp_path / "part.h5"
    ref, full = full_run
    p = _run([*ARGS, "-o", str(part)])
    wait_for_records(part)
    os.kill(p.pid, sig)
    p.wait(timeout=900)
    if sig == signal.SIGINT:
        assert p.returncode == 130
    with h5py.File(part, "r") as f:
        n = f["observables/settlement/value"].shape[0]
        assert n > 0
        assert f.attrs["status"] == ("interrupted" if sig == signal.SIGINT else "running")
        assert not f.attrs["complete"]
    r = _run(["--resume", str(part), "--quiet"])
    assert r.wait(timeout=600) == 0, r.stderr.read()
    assert ref.wait(timeout=600) == 0, ref.stderr.read()
    assert main(["compare", str(part), str(full), "--rtol", "0", "--atol", "0"]) == 0
    with h5py.File(part) as a, h5py.File(full) as b:
        assert a.attrs["status"] == "complete"
        assert a["observables/settlement/value"].shape[0] > n
        assert np.array_equal(a["observables/top_displacement/value"][...], b["observables/top_displacement/value"][...])


def test_resume_against_changed_scene_is_refused(tmp_path, capsys):
    out = tmp_path / "a.h5"
    assert main(["run", "-o", str(out), "--quiet", "--set", "run.duration=0.2"]) == 0
    with h5py.File(out, "r+") as f:
        f.attrs["status"] = "interrupted"
    assert main(["run", "--resume", str(out), "--set", "excitation.frequency=31", "--quiet"]) == 2
    assert "scene differs" in capsys.readouterr().err


def test_a_damaged_checkpoint_is_refused_not_resumed(tmp_path, capsys):
    """A checkpoint whose bytes changed on disk (its state block) was resumed to nonsense (600 mm of settlement
    in a 292 mm bin, exit 0): its checksum now refuses it, exit 2, and the history is left as it was; the
    same file undamaged resumes."""
    out = tmp_path / "a.h5"
    assert main(["run", "-o", str(out), "--quiet", "--set", "run.duration=0.2"]) == 0
    with h5py.File(out, "r+") as f:
        f.attrs["status"], f.attrs["complete"] = "interrupted", False
    good = tmp_path / "good.h5"
    good.write_bytes(out.read_bytes())
    with h5py.File(out, "r+") as f:
        slot = f["checkpoint"][f"slot{int(f['checkpoint'].attrs['current'])}"]
        slot["state"][0, 0] += 0.3  # one displacement, 300 mm off
    capsys.readouterr()
    assert main(["info", str(out)]) == 0  # sim info says so before any resume is tried
    assert "interrupted (not resumable: its checkpoint is damaged" in capsys.readouterr().out
    assert main(["info", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["resumable"] is False
    assert main(["run", "--resume", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "the checkpoint is damaged (its checksum does not match" in err[0]
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "interrupted"
    assert main(["run", "--resume", str(good), "--quiet"]) == 0


def test_write_error_keeps_a_readable_file(tmp_path, monkeypatch, capsys):
    from sim.history import writer as w

    out = tmp_path / "a.h5"
    calls = {"n": 0}
    real = w.HistoryWriter.append

    def failing(self, *a, **k):
        calls["n"] += 1
        if calls["n"] > 1:
            raise OSError(28, "No space left on device")
        return real(self, *a, **k)

    monkeypatch.setattr(w.HistoryWriter, "append", failing)
    code = main(["run", "-o", str(out), "--quiet", "--set", "run.duration=30", "--set", "run.flush_interval=0.01",
                 "--set", "layers.count=400"])
    assert code == 2
    assert "No space left" in capsys.readouterr().err
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] in ("failed", "running")
        assert f["observables/settlement/value"].shape[0] > 0


def test_blow_up_exit_3_keeps_the_history(tmp_path, capsys):
    out = tmp_path / "b.h5"
    code = main(["run", "three-dof", "-o", str(out), "--quiet", "--allow-unstable", "--set", "run.dt=0.05",
                 "--set", 'excitation.type="sine"', "--set", "excitation.frequency=1.0",
                 "--set", "excitation.amplitude=1e-3", "--set", "run.duration=200",
                 "--set", "run.record_interval=0.05"])
    assert code == 3
    err = capsys.readouterr().err
    assert "unstable" in err and "history kept" in err
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "failed" and not f.attrs["complete"]
        assert f["observables/settlement/value"].shape[0] > 0
        assert "message" in f["run"].attrs


# a component set of its own (Coulomb friction against the layer above, no energy
# bookkeeping), run with an empty numba cache: its first run compiles
FIRST_COMPILE = ["wheat-model-bin-thesis", "--set", "run.energy=false", "--set", 'model.damping="coulomb"',
                 "--set", 'model.damping_reference="relative"', "--set", "run.duration=0.05"]


def _fresh_cache_run(args, cache):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    env.pop("NUMBA_DISABLE_JIT", None)
    return sim_process(["run", *args], env=env)


def test_first_compile_is_announced_and_an_interrupt_leaves_no_file(tmp_path):
    """The first run of a component set says on stderr that it compiles before it does; Ctrl-C
    then leaves no output file, and the same command (no --force) runs afterwards (issue 19.10, 19.11)."""
    cache, out = tmp_path / "numba-cache", tmp_path / "cc.h5"
    p = _fresh_cache_run([*FIRST_COMPILE, "-o", str(out)], cache)
    first = p.stderr.readline()
    assert "compiling the time-stepping kernel" in first, first
    assert not out.exists()  # nothing is created before the kernel is ready
    p.send_signal(signal.SIGINT)
    stdout, stderr = p.communicate(timeout=600)
    assert p.returncode == 130, stderr
    assert stdout == "" and "Traceback" not in stderr
    assert sorted(os.listdir(tmp_path)) == ["numba-cache"]  # no history, no partial file
    again = _fresh_cache_run([*FIRST_COMPILE, "-o", str(out)], cache)
    stdout, stderr = again.communicate(timeout=900)
    assert again.returncode == 0, stderr
    assert stderr.index("compiling the time-stepping kernel") < stderr.index("compiled the time-stepping kernel")
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "complete"
    cached = _fresh_cache_run([*FIRST_COMPILE, "-o", str(tmp_path / "cc2.h5"), "--json"], cache)
    stdout, stderr = cached.communicate(timeout=600)
    assert cached.returncode == 0, stderr
    # cached: nothing to announce
    assert json.loads(stdout)["complete"] is True and "the time-stepping kernel" not in stderr


def test_compile_notice_stays_off_quiet_and_json(tmp_path, capsys, monkeypatch):
    """--json (and so --quiet) prints no compile notice: stdout stays one JSON object."""
    from sim.integrate import Simulation

    monkeypatch.setattr(Simulation, "kernel_ready", lambda self: False)
    assert main(["run", "-o", str(tmp_path / "a.h5"), "--json", "--set", "run.duration=0.01"]) == 0
    out, err = capsys.readouterr()
    assert json.loads(out)["complete"] is True and "the time-stepping kernel" not in err
    assert main(["run", "-o", str(tmp_path / "q.h5"), "--quiet", "--set", "run.duration=0.01"]) == 0
    assert capsys.readouterr() == ("", "")
    assert main(["run", "-o", str(tmp_path / "b.h5"), "--set", "run.duration=0.01"]) == 0
    assert "compiling the time-stepping kernel" in capsys.readouterr().err


JUMPED_HOLD = ['excitation.type="sine"', "excitation.amplitude=0.44e-3", "excitation.frequency=30.0",
               "run.duration=20.0", "run.record_interval=0.02"]


@pytest.mark.parametrize("name,sets", [("wheat-model-bin-thesis", ["run.duration=0.6", "layers.count=40"]),
                                       ("wheat-model-bin", ["run.duration=0.6", "layers.count=40"]),
                                       ("wheat-protocol-30hz-compaction", JUMPED_HOLD)])
def test_records_do_not_depend_on_when_the_buffers_are_drained(name, sets):
    """A run drains its record buffers when it flushes, on the wall clock; the records (energies
    to the last bit among them) must be the same whenever that happens: here one run drains only when
    its buffers fill, the other after every few chunks at irregular steps, and the resumed run of
    test_kill_resume_bit_identical is the same case with a drain at the interruption."""
    from sim.integrate import Simulation
    from sim.scene import load_scene

    def records(drain_after):
        sim = Simulation(load_scene(name, sets))
        out = []
        rec = sim.make_recorder(64, sink=lambda steps, t, scal, lay: out.append(scal))
        calls = 0
        while sim.step < sim.n_steps:
            sim.advance(min(997 if sim.jumper is None else 99_991, sim.n_steps - sim.step), rec)
            calls += 1
            if calls in drain_after:
                rec.drain()
        rec.drain()
        assert sim.jumper is None or sim.jumper.jumps > 0
        return np.concatenate(out)

    a, b = records(()), records({1, 2, 5, 6, 7, 11, 13})
    assert a.shape == b.shape and a.shape[0] > 64 * 4
    assert np.array_equal(a, b)
