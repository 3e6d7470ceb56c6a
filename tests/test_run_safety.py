"""sim run never destroys a file, refuses what cannot fit, and says what it silently changed.

Each test reproduces a defect of a new user's report (a second writer truncating a
running history, silent overwrites, a binary file read as a scene, runs that could
not fit in memory or on disk, silent changes of the record interval).
"""

import json
import math
import re
import os
import signal

import h5py
import numpy as np
import pytest

from conftest import sim_process, wait_for_records
from sim.cli.main import main
from sim.cli import finite_json
from sim.errors import SceneError
from sim.integrate import GAMMA_WARN, Simulation
from sim.runner import run_to_file
from sim.scene import load_scene

QUICK = ["--quiet", "--set", "run.duration=0.2"]


def _one_error_line(err):
    lines = [ln for ln in err.strip().splitlines() if ln]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def _long_run(path):
    args = ["run", "wheat-model-bin-thesis", "--set", "run.duration=100", "--set", "layers.count=1000",
            "--set", "run.flush_interval=0.2", "--quiet", "-o", str(path)]
    return sim_process(args)


def test_second_writer_leaves_a_running_history_alone(tmp_path, capsys):
    path = tmp_path / "s.h5"
    first = _long_run(path)
    try:
        wait_for_records(path)
        for extra in ([], ["--force"]):
            assert main(["run", "wheat-model-bin-thesis", "-o", str(path), *QUICK, *extra]) == 2
            assert "another run is writing" in _one_error_line(capsys.readouterr().err)
        assert main(["run", "--resume", str(path), "--quiet"]) == 2
        assert "another run is writing" in _one_error_line(capsys.readouterr().err)
        assert first.poll() is None  # still running, unharmed
    finally:
        first.send_signal(signal.SIGINT)
        first.wait(timeout=900)
    assert first.returncode == 130, first.stderr.read()
    assert main(["info", str(path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["status"] == "interrupted" and info["n_records"] > 0
    assert not [p for p in os.listdir(tmp_path) if p.endswith(".partial")]


@pytest.mark.parametrize("extra", [[], ["--force"]])
def test_the_scene_being_read_is_never_overwritten(tmp_path, capsys, extra):
    scene = tmp_path / "v.toml"
    scene.write_text((load_scene("wheat-model-bin-thesis").to_toml()))
    before = scene.read_bytes()
    assert main(["run", str(scene), "-o", str(scene), *QUICK, *extra]) == 2
    assert "scene being read" in _one_error_line(capsys.readouterr().err)
    assert scene.read_bytes() == before


def test_existing_file_needs_force(tmp_path, capsys):
    out = tmp_path / "mine.h5"
    out.write_text("a user's file")
    assert main(["run", "-o", str(out), *QUICK]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "exists" in line and "--force" in line
    assert out.read_text() == "a user's file"
    assert main(["run", "-o", str(out), *QUICK, "--force"]) == 0
    assert h5py.is_hdf5(out)


def test_resumable_history_is_not_overwritten_even_with_force(tmp_path, capsys):
    out = tmp_path / "k.h5"
    assert main(["run", "-o", str(out), *QUICK]) == 0
    with h5py.File(out, "r+") as f:
        f.attrs["status"] = "interrupted"
        f.attrs["complete"] = False
    before = out.read_bytes()
    assert main(["run", "-o", str(out), *QUICK, "--force"]) == 2
    assert "--resume" in _one_error_line(capsys.readouterr().err)
    assert out.read_bytes() == before


def test_empty_output_name_and_resume_with_output_are_refused(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "-o", "", *QUICK]) == 2
    assert "empty" in _one_error_line(capsys.readouterr().err)
    assert not os.path.exists("run.h5")
    assert main(["run", "-o", "k.h5", *QUICK]) == 0
    assert main(["run", "--resume", "k.h5", "-o", "other.h5"]) == 2
    assert "in place" in _one_error_line(capsys.readouterr().err)
    assert not os.path.exists("other.h5")


def test_default_output_takes_a_free_name(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "run.h5").write_text("earlier")
    assert main(["run", *QUICK[1:], "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["output"] == "run-1.h5"
    assert (tmp_path / "run.h5").read_text() == "earlier"
    assert h5py.is_hdf5(tmp_path / "run-1.h5")


def test_a_history_or_binary_file_as_scene_is_one_line(tmp_path, capsys):
    hist = tmp_path / "run.h5"
    assert main(["run", "-o", str(hist), *QUICK]) == 0
    assert main(["run", str(hist), "-o", str(tmp_path / "x.h5")]) == 2
    assert "HDF5 history, not a scene" in _one_error_line(capsys.readouterr().err)
    blob = tmp_path / "blob.toml"
    blob.write_bytes(b"name = \"x\"\n\xff\xfe\x00garbage")
    assert main(["run", str(blob), "-o", str(tmp_path / "y.h5")]) == 2
    assert "not UTF-8" in _one_error_line(capsys.readouterr().err)


@pytest.mark.parametrize("key,needle", [
    ("run.disk_limit=1e-4", "on disk"),
    ("run.memory_limit=1e-4", "of memory"),
])
def test_runs_beyond_a_limit_are_refused_before_writing(tmp_path, capsys, key, needle):
    out = tmp_path / "a.h5"
    code = main(["run", "-o", str(out), "--set", 'run.record=["displacement"]', "--set", key])
    assert code == 2
    line = _one_error_line(capsys.readouterr().err)
    assert needle in line and key.split("=")[0] in line  # which limit, and how to raise it
    assert not out.exists() and not os.listdir(tmp_path)


def test_ten_million_layers_recorded_every_ms_do_not_fit_on_disk(tmp_path, capsys):
    out = tmp_path / "a.h5"
    # a contact stiff enough for layers this thin (else the overburden check refuses the run first)
    code = main(["run", "-o", str(out), "--set", "layers.count=10000000", "--set", 'run.record=["displacement"]',
                 "--set", "material.unit_area_rigidity=1e11", "--set", f"run.disk_limit={100.0}"])
    assert code == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "GB on disk" in line and "run.disk_limit" in line
    assert not out.exists()


def test_long_runs_print_their_estimate(tmp_path, capsys, monkeypatch):
    import sim.runner

    monkeypatch.setattr(sim.runner, "NOMINAL_RATE", {"numba": 1e3, "numpy": 1e3})  # 1e3 layer-steps/s: "long"
    scene = load_scene("wheat-model-bin-thesis", ["run.duration=1.0"])
    summary = run_to_file(scene, tmp_path / "a.h5")
    err = capsys.readouterr().err
    assert summary["status"] == "complete"
    line = [ln for ln in err.splitlines() if "wall time" in ln]
    steps = summary["steps"]
    assert line and f"{steps:.4g} steps" in line[0] and "on disk" in line[0]
    assert f"{steps * 60 / 1e3 / 60:.3g} min" in line[0]  # steps x 60 layers at 1e3 layer-steps/s


def test_record_interval_below_the_step_is_said():
    sim = Simulation(load_scene("wheat-model-bin-thesis", ["run.record_interval=1e-9", "run.duration=1e-6"]))
    assert sim.dt == pytest.approx(1e-9)
    assert any("record_interval" in w and "shortened" in w for w in sim.warnings)
    assert not Simulation(load_scene("wheat-model-bin-thesis")).warnings


def test_user_dt_that_does_not_divide_the_record_interval_is_said(tmp_path, capsys):
    out = tmp_path / "a.h5"
    assert main(["run", "-o", str(out), "--json", "--quiet", "--set", "run.dt=1.5e-3", "--set", "run.duration=0.3",
                 "--set", 'model.contact="linear"']) == 0
    summary = json.loads(capsys.readouterr().out)
    assert any("every 0.0015 s" in w for w in summary["warnings"])
    with h5py.File(out) as f:
        t = f["observables/settlement/time"][:]
        assert f["run"].attrs["record_interval"] == pytest.approx(1.5e-3)
    assert t[1] - t[0] == pytest.approx(1.5e-3)


def test_absurd_floor_acceleration_is_warned():
    sim = Simulation(load_scene("wheat-model-bin-thesis", ["excitation.amplitude=1.0"]))
    gamma = 1.0 * (2 * 3.141592653589793 * 30.0) ** 2 / 9.81
    assert gamma > GAMMA_WARN
    assert any(f"{gamma:.3g} g" in w for w in sim.warnings)


def test_json_never_holds_nan():
    out = finite_json({"a": float("nan"), "b": [1.0, float("inf")], "c": {"d": -float("inf")}, "e": "x"})
    assert out == {"a": None, "b": [1.0, None], "c": {"d": None}, "e": "x"}
    json.dumps(out, allow_nan=False)


def _strict(text):
    def refuse(token):
        raise AssertionError(f"non-JSON token {token} on stdout")
    return json.loads(text, parse_constant=refuse)


def test_a_blown_up_history_prints_strict_json(tmp_path, capsys):
    """A failed run's last records may be non-finite; info and compare print null, never NaN."""
    out = tmp_path / "b.h5"
    code = main(["run", "three-dof", "-o", str(out), "--quiet", "--json", "--allow-unstable", "--set", "run.dt=0.05",
                 "--set", 'excitation.type="sine"', "--set", "excitation.frequency=1.0",
                 "--set", "excitation.amplitude=1e-3", "--set", "run.duration=200",
                 "--set", "run.record_interval=0.05", "--set", 'run.record=["displacement"]'])
    assert code == 3
    _strict(capsys.readouterr().out)
    with h5py.File(out, "r") as f:
        f["observables/displacement/value"][:]  # readable
    assert main(["info", str(out), "--json"]) == 0
    _strict(capsys.readouterr().out)
    assert main(["compare", str(out), str(out), "--json"]) in (0, 1)
    _strict(capsys.readouterr().out)


def test_a_run_beyond_the_wall_time_limit_is_refused(tmp_path, capsys):
    """k_A = 1e20 (the largest the key allows) needs a step of about 3e-11 s: refused with its estimate,
    nothing written (issue 19.6)."""
    out = tmp_path / "a.h5"
    # the uniform chain of the thesis' scene (the default scene's springs also grow with the stress)
    assert main(["run", "-o", str(out), "--set", 'material.stiffness_law="uniform"', "--set", "material.unit_area_rigidity=1e20"]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "`run.wall_time_limit`" in line and "= 86400 s (24 h)" in line and "days of wall time" in line
    sim = Simulation(load_scene("wheat-model-bin-thesis", ["material.unit_area_rigidity=1e20"]))
    days = sim.n_steps * sim.chain.n / 5e7 / 86400  # steps x layers at the nominal 5e7 layer-steps/s
    assert f"about {days:.3g} days" in line
    assert not os.listdir(tmp_path)


@pytest.mark.parametrize("command", ["run", "steady", "modes"])
def test_a_stiffness_beyond_any_solid_is_refused_before_the_eigensolvers(tmp_path, capsys, monkeypatch, command):
    """k_A = 1e300 made LAPACK's tridiagonal eigensolver fail with a traceback (the modes, the modal damping):
    now one line naming the key, its range and the value, exit 2, nothing written."""
    monkeypatch.chdir(tmp_path)
    assert main([command, "wheat-model-bin", "--set", "material.unit_area_rigidity=1e300"]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "`material.unit_area_rigidity` must be in (0, 1e+20]" in line and "got 1e+300" in line
    assert not os.listdir(tmp_path)


def test_the_wall_time_limit_is_a_scene_key(tmp_path, capsys, monkeypatch):
    import sim.runner

    monkeypatch.setattr(sim.runner, "NOMINAL_RATE", {"numba": 1e3, "numpy": 1e3})  # 1 s: 3000 x 60 / 1e3 = 180 s
    out = tmp_path / "a.h5"
    uniform = ["--set", 'material.stiffness_law="uniform"']  # the step of the thesis' uniform chain
    assert main(["run", "-o", str(out), "--quiet", *uniform, "--set", "run.duration=1", "--set",
                 "run.wall_time_limit=100"]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "about 3 min of wall time" in line and "above `run.wall_time_limit` = 100 s (0.0278 h)" in line
    assert main(["run", "-o", str(out), "--quiet", *uniform, "--set", "run.duration=1", "--set",
                 "run.wall_time_limit=200"]) == 0
    with pytest.raises(SceneError, match=r"`run.wall_time_limit` must be in \(0, inf\] s, got 0"):
        load_scene("wheat-model-bin-thesis", ["run.wall_time_limit=0"])


def _storage(group):
    """Bytes every dataset under an HDF5 group occupies in the file."""
    sizes = []
    group.visititems(lambda name, obj: sizes.append(obj.id.get_storage_size()) if isinstance(obj, h5py.Dataset)
                     else None)
    return sum(sizes)


def test_the_disk_estimate_holds_the_checkpoints(tmp_path, monkeypatch):
    """2e5 layers for 0.1 ms: the file is mostly checkpoint state; the estimate bounds it (issue 19.8)."""
    import sim.runner

    seen = {}
    check = sim.runner.check_resources
    monkeypatch.setattr(sim.runner, "check_resources", lambda s, est, path: (seen.update(est), check(s, est, path)))
    out = tmp_path / "big.h5"
    # k_A stiff enough for layers this thin (the overburden check), a short run for the stiffer chain's steps
    scene = load_scene("wheat-model-bin-thesis", ["layers.count=200000", "material.unit_area_rigidity=2.3e9", "run.duration=1e-4",
                                           "run.record_interval=2e-5",
                                           'run.record=["displacement"]'])
    assert run_to_file(scene, out, quiet=True)["complete"]
    with h5py.File(out, "r") as f:
        checkpoints = _storage(f["checkpoint"])
    assert checkpoints > 0.5 * os.path.getsize(out)
    assert seen["checkpoint"] >= checkpoints
    assert seen["file"] >= os.path.getsize(out)


@pytest.mark.parametrize("target", ["/proc/x.h5", "/proc/self/x.h5"])
def test_an_unwritable_folder_is_said(tmp_path, capsys, target):
    """Not raw h5py text, not "disk full": the folder cannot be written (issue 19.9)."""
    assert main(["run", "-o", target, *QUICK]) == 2
    line = _one_error_line(capsys.readouterr().err)
    folder = os.path.dirname(target)
    assert f"the folder {folder} cannot be written" in line and "disk" not in line and "o_flags" not in line


def test_a_read_only_file_system_is_said(tmp_path, capsys, monkeypatch):
    """EROFS (a read-only mount) when the folder is probed: one line naming the folder, nothing written."""
    import errno

    real_open = os.open

    def read_only(path, flags, *args):
        if flags & os.O_CREAT:
            raise OSError(errno.EROFS, os.strerror(errno.EROFS), path)
        return real_open(path, flags, *args)

    monkeypatch.setattr(os, "open", read_only)
    assert main(["run", "-o", str(tmp_path / "a.h5"), *QUICK]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert f"the folder {tmp_path} cannot be written" in line and "Read-only file system" in line
    assert not os.listdir(tmp_path)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into a folder without write permission")
def test_a_folder_without_write_permission_is_said(tmp_path, capsys):
    folder = tmp_path / "ro"
    folder.mkdir(mode=0o555)
    assert main(["run", "-o", str(folder / "a.h5"), *QUICK]) == 2
    assert f"the folder {folder} cannot be written" in _one_error_line(capsys.readouterr().err)


def exact_bottom_compression(k_a, rho=798.0, height=0.292, theta_deg=56.11, g=9.81):
    """Static compression (m) of the model bin's bottom spring: overburden rho g H over 2 k_A sin^2(theta)."""
    return rho * g * height / (2.0 * k_a * math.sin(math.radians(theta_deg)) ** 2)


def test_a_stiffness_outside_its_physical_range_is_blamed(tmp_path, capsys):
    """k_A = 1e-30 names `material.unit_area_rigidity`, not the amplitude (issue 19.7)."""
    assert main(["run", "-o", str(tmp_path / "a.h5"), "--set", 'material.stiffness_law="uniform"', "--set",
                 "material.unit_area_rigidity=1e-30"]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "`material.unit_area_rigidity` = 1e-30 N/m per m^2 is outside its physical range" in line
    assert "excitation.amplitude" not in line
    assert f"by {exact_bottom_compression(1e-30):.3g} m" in line
    assert not os.listdir(tmp_path)


def test_layers_thinner_than_any_grain_blame_the_layering(tmp_path, capsys):
    """1e7 layers in the 0.292 m bin (29 nm each) were blamed on `material.unit_area_rigidity`: the static
    strain goes as 1 / thickness, so the message names `layers.count` and the most layers that fit."""
    assert main(["run", "-o", str(tmp_path / "a.h5"), "--set", 'material.stiffness_law="uniform"', "--set",
                 "layers.count=10000000"]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "`layers.count` = 10000000 over the fill of `bin.height` = 0.292 m makes layers of 2.92e-08 m" in line
    fewest = int(re.search(r"use at most (\d+) layers", line)[1])
    # with that many layers the bottom spring's compression is within ten of its layers (the accepted bound)
    h = 0.292 / fewest
    k_a = load_scene("wheat-model-bin").get("material.unit_area_rigidity")
    assert 9.0 <= exact_bottom_compression(k_a) / h <= 10.0 * 1.01 and "unit_area_rigidity" not in line
    assert not os.listdir(tmp_path)


def test_the_stiffness_range_ends_at_ten_layer_thicknesses_of_compression():
    """The bound: a bottom spring compressed by 10 layer thicknesses (4.87 mm each) is the softest accepted."""
    layer = 0.292 / 60
    k_min = 6.63e5 * exact_bottom_compression(6.63e5) / (10 * layer)
    Simulation(load_scene("wheat-model-bin-thesis", [f"material.unit_area_rigidity={1.01 * k_min}"]))
    with pytest.raises(SceneError, match=r"`material.unit_area_rigidity` = .* at most 10 is meaningful; give at "
                                        + re.escape(f"least {k_min:.2g} N/m per m^2")):
        Simulation(load_scene("wheat-model-bin-thesis", [f"material.unit_area_rigidity={0.99 * k_min}"]))


@pytest.mark.parametrize("interval, gap", [(0.1, 1.0), (0.05, 0.5), (1 / 120, 0.25), (0.01, 0.1), (1e-3, 0.01)])
def test_record_phase_gap(interval, gap):
    """Records every 3, 1.5, 0.25, 0.3 and 0.03 periods of 30 Hz leave 1, 1/2, 1/4, 1/10 and 1/100 of the period."""
    from sim.integrate import record_phase_gap

    assert record_phase_gap(30.0, interval, 1000) == pytest.approx(gap, abs=1e-6)


def test_records_in_phase_with_the_drive_are_warned_and_plotted_with_a_note(tmp_path, capsys):
    """A record interval of 3 periods draws the floor motion flat: the run warns, the history keeps the
    warning and `sim plot` repeats it (issue 19.5); 0.3 periods sample the vibration, silently."""
    out = tmp_path / "a.h5"
    assert main(["run", "-o", str(out), "--set", "run.duration=2", "--set", "run.record_interval=0.1"]) == 0
    err = capsys.readouterr().err
    assert "warning: `run.record_interval` = 0.1 s is 3 periods of the 30 Hz drive" in err
    with h5py.File(out, "r") as f:
        t = f["observables/floor_displacement/time"][...]
        z = f["observables/floor_displacement/value"][...]
        note = f["run"].attrs["record_phase_warning"]
    assert abs(z[t > 0.1]).max() < 1e-9 * 0.44e-3  # sin(2 pi 30 t) = 0 at every record: the flat line
    assert main(["plot", str(out), "-o", str(tmp_path / "p.png"), "--json"]) == 0
    assert f"{out}: {note}" in json.loads(capsys.readouterr().out)["notes"]
    fine = tmp_path / "b.h5"
    assert main(["run", "-o", str(fine), "--set", "run.duration=2", "--set", "run.record_interval=0.01"]) == 0
    assert "record_interval" not in capsys.readouterr().err
    with h5py.File(fine, "r") as f:
        z = f["observables/floor_displacement/value"][...]
        assert "record_phase_warning" not in f["run"].attrs
    assert np.ptp(z) > 1.8 * 0.44e-3  # the records see the stroke


def test_a_run_shorter_than_a_period_is_not_warned():
    sim = Simulation(load_scene("wheat-model-bin-thesis", ["run.duration=0.02", "run.record_interval=0.01"]))
    assert sim.record_phase_warning is None and not sim.warnings
