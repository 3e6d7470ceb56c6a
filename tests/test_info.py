"""Tests of ``sim info`` (text report and --json) on histories written here."""

import json

import numpy as np
import pytest

from sim.cli.info import scene_name
from sim.cli.main import main
from test_history_reader import BAD_FILES, N_LAYERS, RUN_STATS, write_history, write_yade_history


def run_cli(capsys, *argv):
    code = main(["info", *map(str, argv)])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def history_path(tmp_path):
    return write_history(tmp_path / "run.h5")


def test_text_report(capsys, history_path):
    code, out, err = run_cli(capsys, history_path)
    assert code == 0 and err == ""
    lines = out.splitlines()
    assert f"file:      {history_path}" in lines
    assert "scene:     three-dof (source: three-dof)" in lines
    assert "creator:   sim 0.1.0, created 2026-01-02T03:04:05Z" in lines
    assert "status:    complete (complete)" in lines
    assert "time:      0 .. 1 s (1 s simulated)" in lines
    assert "records:   1001" in lines
    assert any(line.split() == ["displacement", f"(1001,{N_LAYERS})", "m"] for line in lines)
    assert any(line.split() == ["settlement", "(1001,)", "m"] for line in lines)
    assert any(line.split() == ["mass", f"({N_LAYERS},)", "kg/m^2"] for line in lines)
    assert "  layer_steps_per_s = 32000.0" in lines
    assert "groups:    checkpoint, model, observables, protocol, run, scene" in lines


def test_json_report(capsys, history_path):
    code, out, _ = run_cli(capsys, history_path, "--json")
    info = json.loads(out)
    assert code == 0
    assert info["scene"] == {"name": "three-dof", "source": "three-dof"}
    assert (info["creator"], info["status"], info["complete"], info["format_version"]) == \
        ("sim 0.1.0", "complete", True, 1)
    assert info["time"] == {"start": 0.0, "end": pytest.approx(1.0), "span": pytest.approx(1.0)}
    assert info["n_records"] == 1001
    assert info["observables"] == {"displacement": {"shape": [1001, N_LAYERS], "unit": "m"},
                                   "settlement": {"shape": [1001], "unit": "m"}}
    assert info["model"]["stiffness"] == {"shape": [N_LAYERS], "unit": "N/m/m^2"}
    assert info["run"] == RUN_STATS
    assert info["groups"] == ["checkpoint", "model", "observables", "protocol", "run", "scene"]


def test_yade_history_without_scene_model_or_run(capsys, tmp_path):
    code, out, _ = run_cli(capsys, write_yade_history(tmp_path / "yade.h5"))
    assert code == 0
    for line in ("scene:     - (source: -)", "creator:   yade 2023.02a, created 2026-01-02T03:04:05Z",
                 "model: none", "run: no statistics", "groups:    observables, yade"):
        assert line in out.splitlines()


def test_killed_run_before_the_first_record(capsys, tmp_path):
    t = np.zeros(0)
    path = write_history(tmp_path / "killed.h5", time=t, observables={"settlement": (t, "m")},
                         root={"status": "running", "complete": False})
    code, out, _ = run_cli(capsys, path)
    assert code == 0
    assert "status:    running (not complete)" in out and "time:      nothing recorded" in out
    info = json.loads(run_cli(capsys, path, "--json")[1])
    assert info["time"] == {"start": None, "end": None, "span": None} and info["n_records"] == 0


@pytest.mark.parametrize("text, name", [
    ('name = "hao-bin"\n[bin]\nheight = 1.0\n', "hao-bin"),
    ("[bin]\nheight = 1.0\n", None),
    ("name = \n", None),
    ("name = 3\n", None),
    (None, None),
])
def test_scene_name(text, name):
    assert scene_name(text) == name


@pytest.mark.parametrize("kind", ["missing", "text", "truncated", "future-version"])
def test_unreadable_file_exits_2(capsys, tmp_path, kind):
    make, message = BAD_FILES[kind]
    path = make(tmp_path)
    code, out, err = run_cli(capsys, path)
    assert code == 2 and out == "" and err.count("\n") == 1
    assert err.startswith(f"sim info: error: {path}: ")
