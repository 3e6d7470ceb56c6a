"""sim fit: recovery of known parameters from synthetic histories and protocol tables, the
conditions read from a history's stored scene, the Jacobian statistics, and every bad input."""

import json
import math
import re
import shutil
import tomllib

import h5py
import numpy as np
import pytest

import sim
from conftest import cli_runner, make_history, one_error_line
from sim.errors import HistoryError, NumericalError
from sim.fit.solve import _statistics
from sim.fit.targets import conditions

run_cli = cli_runner("fit")

#: a cheap model: 10 layers, 0.5 s at 30 Hz, theta fixed (no per-run stiffness table): ~0.03 s a run
CHEAP = ["layers.count=10", "run.duration=0.5", "run.record_interval=0.005", 'model.theta_relation="fixed"']
TRUE = {"material.unit_area_rigidity": 6.63e5, "model.relaxation_time": 0.4}
#: start values 25 % off the true ones (k_A above, relaxation time below)
START = {"material.unit_area_rigidity": 8.2875e5, "model.relaxation_time": 0.3}
KEYS = ",".join(TRUE)
YADE = "validation/data/yade/campaign/r27_30hz_gamma1.h5"


def _sets(*exprs):
    return [arg for expr in exprs for arg in ("--set", expr)]


def _starts():
    return _sets(*(f"{k}={v!r}" for k, v in START.items()))


@pytest.fixture(scope="module")
def histories(tmp_path_factory):
    """Two synthetic histories of the true parameters: 30 Hz 0.44 mm (the scene's drive) and 25 Hz 0.30 mm."""
    d = tmp_path_factory.mktemp("fit")
    a = make_history(d / "a.h5", "wheat-model-bin-thesis", *CHEAP)
    b = make_history(d / "b.h5", "wheat-model-bin-thesis", *CHEAP, "excitation.frequency=25.0",
                     "excitation.amplitude=3e-4")
    return a, b


@pytest.fixture
def no_model_runs(monkeypatch):
    """Fail the test if sim fit starts a model run (bad input must be refused before any)."""

    def refuse(*args, **kwargs):
        raise AssertionError("a model run was started")

    monkeypatch.setattr(sim.api, "run", refuse)


def test_recovers_two_parameters_from_histories_of_their_own_conditions(histories, tmp_path, capsys):
    a, b = histories
    out = tmp_path / "fit.toml"
    code, stdout, err = run_cli(capsys, "wheat-model-bin-thesis", a, b, "--params", KEYS, *_sets(*CHEAP), *_starts(),
                                "--json", "-o", out)
    assert code == 0, err
    assert "Traceback" not in err
    r = json.loads(stdout)
    for key, true in TRUE.items():
        entry = r["parameters"][key]
        assert abs(entry["value"] / true - 1) < 0.01, (key, entry)
        assert entry["stderr"] is not None and 0 <= entry["stderr"] < 0.01 * true
        assert entry["start"] == START[key]
    assert r["success"] is True and 0 < r["runs"] <= 200
    assert r["residual"]["rms"] < 1e-4 and r["residual"]["points"] == 2 * 101
    corr = np.array(r["correlation"])
    assert corr.shape == (2, 2) and np.allclose(np.diag(corr), 1) and np.allclose(corr, corr.T)
    # the covariance in the keys' units: its root diagonal is the standard errors, normalised the correlation
    cov = np.array(r["covariance"])
    err = np.array([r["parameters"][k]["stderr"] for k in KEYS.split(",")])
    assert np.allclose(np.sqrt(np.diag(cov)), err, rtol=1e-12) and np.allclose(cov / np.outer(err, err), corr)
    # b's conditions came from its stored scene (the fit's scene drives at 30 Hz, 0.44 mm)
    cond = r["histories"][1]["conditions"]
    assert cond["excitation.frequency"] == 25.0 and cond["excitation.amplitude"] == 3e-4
    assert cond["run.duration"] == 0.5
    # the fragment: nested tables holding the JSON's values, readable by the scene loader
    frag = tomllib.loads(out.read_text())
    assert frag["material"]["unit_area_rigidity"] == r["parameters"]["material.unit_area_rigidity"]["value"]
    assert frag["model"]["relaxation_time"] == r["parameters"]["model.relaxation_time"]["value"]
    merged = {f"{table}.{k}": v for table, values in frag.items() for k, v in values.items()}
    scene = sim.load_scene("wheat-model-bin-thesis", overrides=merged)
    assert scene.get("model.relaxation_time") == frag["model"]["relaxation_time"]


def test_no_match_runs_the_scene_as_is(histories, capsys):
    # b was driven at 25 Hz, 0.30 mm; the fit's scene drives at 30 Hz, 0.44 mm
    args = ["wheat-model-bin-thesis", histories[1], "--params", "model.relaxation_time", *_sets(*CHEAP),
            "--set", "model.relaxation_time=0.3", "--json"]
    code, stdout, err = run_cli(capsys, *args)
    matched = json.loads(stdout)
    assert code == 0 and matched["residual"]["rms"] < 1e-6
    assert matched["parameters"]["model.relaxation_time"]["value"] == pytest.approx(0.4, rel=0.01)
    code, stdout, err = run_cli(capsys, *args, "--no-match")
    r = json.loads(stdout)
    assert r["histories"][0]["conditions"] == {}
    assert r["residual"]["rms"] > 1e-3
    assert r["parameters"]["model.relaxation_time"]["value"] != pytest.approx(0.4, rel=0.01)


def test_conditions_of_a_yade_history():
    with sim.open_history(YADE) as h:
        text = h.scene_toml
    c = conditions(text, YADE)
    assert c["excitation.type"] == "sine" and c["excitation.frequency"] == 30.0
    assert c["excitation.amplitude"] == pytest.approx(1.0 * 9.81 / (2 * math.pi * 30.0) ** 2, rel=1e-12)
    assert c["run.duration"] == 3.0
    assert "excitation.gamma" not in c and not any(k.startswith("dem.") for k in c)
    # a scalar gamma and the stored scene's own g
    c = conditions('[model]\ng = 9.0\n[excitation]\nfrequency = 20.0\ngamma = 2.0\n', "x.h5")
    assert c["excitation.amplitude"] == pytest.approx(2.0 * 9.0 / (2 * math.pi * 20.0) ** 2, rel=1e-12)
    with pytest.raises(HistoryError, match="`excitation.gamma` holds 2 values"):
        conditions("[excitation]\nfrequency = 20.0\ngamma = [1.0, 2.0]\n", "x.h5")


def test_standard_errors_and_correlation_of_a_linear_model():
    # y = a x + b: J is the design matrix; cov = inv(J^T J) |r|^2 / (m - p), exactly
    rng = np.random.default_rng(1)
    x = np.linspace(0, 1, 20)
    jac = np.column_stack([x, np.ones_like(x)])
    r = rng.normal(scale=0.1, size=x.size)
    scales = np.array([2.0, 5.0])  # the optimiser's units: p = scale * x
    stderr, corr, warnings = _statistics(jac, r, scales, ["a", "b"])
    cov = np.linalg.inv(jac.T @ jac) * (r @ r) / (x.size - 2)
    assert stderr == pytest.approx(np.sqrt(np.diag(cov)) * scales, rel=1e-12)
    assert corr[0, 1] == pytest.approx(cov[0, 1] / math.sqrt(cov[0, 0] * cov[1, 1]), rel=1e-12)
    assert warnings == []
    stderr, corr, warnings = _statistics(np.column_stack([x, 2 * x]), r, scales, ["a", "b"])
    assert stderr is None and corr is None and "singular" in warnings[0]


def test_recovers_a_parameter_from_a_protocol_table(tmp_path, capsys):
    steps = ["layers.count=10", "excitation.hold=0.2", 'model.theta_relation="fixed"']
    amps = [1e-4, 2e-4, 4e-4]
    scene = sim.load_scene("wheat-protocol-30hz", overrides={"layers.count": 10, "excitation.hold": 0.2,
                                                             "model.theta_relation": "fixed",
                                                             "excitation.amplitudes": amps, "run.duration": 0.901})
    table = sim.run(scene).protocol
    csv = tmp_path / "points.csv"
    csv.write_text("amplitude,settlement\n" + "".join(f"{a!r},{s!r}\n" for a, s in
                                                      zip(table["amplitude"].tolist(), table["settlement"].tolist())))
    # the scene's own 15 steps are replaced by the table's three amplitudes
    code, stdout, err = run_cli(capsys, "wheat-protocol-30hz", csv, "--params", "model.relaxation_time",
                                *_sets(*steps, "model.relaxation_time=0.3"), "--json")
    assert code == 0, err
    r = json.loads(stdout)
    assert r["parameters"]["model.relaxation_time"]["value"] == pytest.approx(0.4, rel=0.01)
    assert r["histories"][0]["conditions"]["excitation.amplitudes"] == amps
    assert r["residual"]["points"] == 3


@pytest.fixture(scope="module")
def odd_files(histories, tmp_path_factory):
    """Files each wrong in one way: no settlement, no stored scene, not HDF5, a bad table."""
    d = tmp_path_factory.mktemp("odd")
    files = {}
    for name, group in (("no_settlement", "observables/settlement"), ("no_scene", "scene")):
        shutil.copy(histories[0], d / f"{name}.h5")
        with h5py.File(d / f"{name}.h5", "r+") as f:
            del f[group]
        files[name] = d / f"{name}.h5"
    files["text"] = d / "text.h5"
    files["text"].write_text("not a history\n")
    files["bad_header"] = d / "bad.csv"
    files["bad_header"].write_text("amp,settle\n1e-4,1e-5\n")
    files["table"] = d / "table.csv"
    files["table"].write_text("amplitude [m],settlement [m]\n1e-4,1e-5\n")
    files["exists"] = d / "exists.toml"
    files["exists"].write_text("# mine\n")
    return files


BAD = {
    "unknown key": (["--params", "material.unit_area_rigidty"],
                    r"unknown key `material.unit_area_rigidty`; did you mean `material.unit_area_rigidity`\?"),
    "string key": (["--params", "model.damping"], r"`model.damping` is a string key; only keys holding one real"),
    "integer key": (["--params", "layers.count"], r"`layers.count` is an integer key"),
    "key not set": (["--params", "material.structure_angle"], r"`material.structure_angle` is not set in the scene"),
    "bounds exclude start": (["--params", KEYS, "--bounds", "material.unit_area_rigidity=1e6:2e6"],
                             r"excludes the start value 663000"),
    "bounds beyond schema": (["--params", "material.friction_angle", "--bounds", "material.friction_angle=0:100"],
                             r"HI must be within the schema's range \[0, 90\) deg, got 100"),
    "bounds of another key": (["--params", "model.relaxation_time", "--bounds", "material.friction_angle=1:2"],
                              r"`material.friction_angle`, which is not among --params"),
    "bounds syntax": (["--params", "model.relaxation_time", "--bounds", "model.relaxation_time=0.1"],
                      r"--bounds expects KEY=LO:HI"),
    "no params": ([], r"--params is required"),
    "fitted key is a condition": (["--params", "excitation.amplitude"],
                                  r"`excitation.amplitude` is set from this file's conditions"),
    "max runs": (["--params", "model.relaxation_time", "--max-runs", "0"], r"--max-runs must be a whole number"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_option_is_one_line_exit_2(case, histories, no_model_runs, capsys):
    args, message = BAD[case]
    code, out, err = run_cli(capsys, "wheat-model-bin-thesis", histories[0], *args, *_sets(*CHEAP))
    assert code == 2
    assert out == ""
    assert re.search(message, one_error_line(err))


BAD_FILES = {
    "missing file": (lambda f, d: d / "nope.h5", r"nope.h5: no such file"),
    "not HDF5": (lambda f, d: f["text"], r"text.h5: not an HDF5 file"),
    "no settlement": (lambda f, d: f["no_settlement"], r"has no `settlement` observable \(available: "),
    "no stored scene": (lambda f, d: f["no_scene"], r"stores no scene .*--no-match"),
    "bad table header": (lambda f, d: f["bad_header"], r"the header must name the columns `amplitude,settlement`"),
    "table needs steps": (lambda f, d: f["table"], r'needs a steps scene \(excitation.type = "steps"\).*"sine"'),
    "missing table": (lambda f, d: d / "nope.csv", r"nope.csv: no such file"),
}


@pytest.mark.parametrize("case", list(BAD_FILES))
def test_bad_data_file_is_one_line_exit_2(case, odd_files, tmp_path, no_model_runs, capsys):
    make, message = BAD_FILES[case]
    code, out, err = run_cli(capsys, "wheat-model-bin-thesis", make(odd_files, tmp_path), "--params",
                             "model.relaxation_time", *_sets(*CHEAP))
    assert code == 2 and out == ""
    assert re.search(message, one_error_line(err))


def test_a_mode_the_chain_does_not_have_is_one_line_exit_2(tmp_path, no_model_runs, capsys):
    """Mode 99 of a 60-layer chain was a failed model run (exit 3): now refused naming the file and line."""
    table = tmp_path / "modes.csv"
    table.write_text("mode,frequency [Hz]\n1,3.5\n99,7.0\n")
    code, out, err = run_cli(capsys, "wheat-model-bin-thesis", table, "--params", "material.unit_area_rigidity")
    assert code == 2 and out == ""
    assert re.search(r"modes.csv: line 3: `mode` must be in \[1, 60\] .*got 99", one_error_line(err))


def test_no_data_is_one_line_exit_2(no_model_runs, capsys):
    code, out, err = run_cli(capsys, "wheat-model-bin-thesis", "--params", "model.relaxation_time")
    assert code == 2 and "no data: give at least one HISTORY.h5" in one_error_line(err)


@pytest.mark.parametrize("extra, message", [
    ([], r"exists\.toml: exists; use --force"),
    (["--force", "-o", "HISTORY"], r"is a file being read"),
])
def test_output_is_refused_before_any_run(extra, message, histories, odd_files, no_model_runs, capsys):
    extra = [str(histories[0]) if x == "HISTORY" else x for x in extra]
    code, out, err = run_cli(capsys, "wheat-model-bin-thesis", histories[0], "--params", "model.relaxation_time",
                             "-o", odd_files["exists"], *extra, *_sets(*CHEAP))
    assert code == 2
    assert re.search(message, one_error_line(err))
    assert odd_files["exists"].read_text() == "# mine\n"


def test_run_budget_exhausted_is_exit_3_with_the_best_point(histories, tmp_path, capsys):
    out = tmp_path / "fit.toml"
    args = ["wheat-model-bin-thesis", histories[0], "--params", KEYS, *_sets(*CHEAP), *_starts(), "--max-runs", "3",
            "-o", out]
    code, stdout, err = run_cli(capsys, *args)
    assert code == 3 and stdout == ""
    assert "no convergence within 3 model runs (best cost" in one_error_line(err)
    code, stdout, err = run_cli(capsys, *args, "--json")
    assert code == 3
    one_error_line(err)
    r = json.loads(stdout)
    assert r["success"] is False and r["runs"] == 3
    assert all(e["value"] is not None and e["stderr"] is None for e in r["parameters"].values())
    assert not out.exists()


def test_model_blow_up_is_exit_3(histories, monkeypatch, capsys):
    def blow_up(*args, **kwargs):
        raise NumericalError("non-finite state at t = 0.1 s")

    monkeypatch.setattr(sim.api, "run", blow_up)
    code, stdout, err = run_cli(capsys, "wheat-model-bin-thesis", histories[0], "--params", "model.relaxation_time",
                                *_sets(*CHEAP), "--json")
    assert code == 3 and stdout == ""  # no run completed: no best point to print
    assert "model run 1 for" in one_error_line(err) and "failed: non-finite state" in err


@pytest.mark.parametrize("executor", ["local", "dask"])
def test_parallel_jacobian_gives_the_serial_fit(histories, capsys, executor):
    """--executor runs each Jacobian's model runs side by side, with the steps of scipy's 2-point
    differences: the same fit (these synthetic data are fitted to round-off, where the last
    iterations of the two wander differently, so the values agree to 1e-8 and both standard
    errors are round-off)."""
    a, b = histories
    args = ["wheat-model-bin-thesis", a, b, "--params", KEYS, *_sets(*CHEAP), *_starts(), "--json"]
    code, stdout, err = run_cli(capsys, *args)
    assert code == 0, err
    serial = json.loads(stdout)
    code, stdout, err = run_cli(capsys, *args, "--executor", executor, "--workers", "2")
    assert code == 0, err
    par = json.loads(stdout)
    for key, true in TRUE.items():
        assert par["parameters"][key]["value"] == pytest.approx(serial["parameters"][key]["value"], rel=1e-8)
        assert par["parameters"][key]["stderr"] < 1e-6 * true
    assert par["success"] and abs(par["runs"] - serial["runs"]) <= 0.2 * serial["runs"]
