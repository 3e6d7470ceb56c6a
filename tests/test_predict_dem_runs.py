"""validation/predict_dem_runs.py: a DEM run's twin from its deposit alone is the twin the compaction
page builds from the stored run, and a stored prediction is kept as it was made."""

import json
import os

import numpy as np
import pytest

from conftest import validation_script

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RUN = "r36d6_50hz_gamma1.5"


@pytest.fixture(scope="module")
def predict():
    return validation_script("predict_dem_runs")


def test_the_deposit_gives_the_bed_and_the_twin_the_stored_run_gives(predict):
    from compaction_analysis import dem_runs, model_run

    stored = dem_runs()[RUN]
    planned = predict.planned_run(RUN)
    assert planned["count"] == stored["count"]
    assert planned["fill"] == pytest.approx(stored["fill"], abs=1e-6)
    assert planned["frequency"] == stored["frequency"]
    assert planned["duration"] == pytest.approx(stored["duration"], rel=1e-5)  # the DEM: whole steps
    a = model_run(planned)[1]["settlement"][-1]
    b = model_run(stored)[1]["settlement"][-1]
    # the stored run shook 4 us less (whole DEM steps) and its fill is read to 0.1 um: a bouncing bed
    # (Gamma 1.5) moves by a few 1e-3 for such a difference (the page's twin sensitivity)
    assert a == pytest.approx(b, rel=5e-3)


def test_stored_predictions_are_of_their_runs_beds(predict):
    from compaction_analysis import dem_runs

    runs = dem_runs()
    stored = predict.load()
    assert RUN in stored
    for name, p in stored.items():
        assert len(p["settlement"]) == len(p["fractions"]) and np.all(np.diff(p["settlement"]) >= 0), name
        assert len(p["commit"]) == 12, name
        if name in runs:
            assert p["count"] == runs[name]["count"], name


def test_a_stored_run_is_not_predicted_after_the_fact(predict, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(predict, "PREDICTIONS", str(tmp_path / "p.json"))
    assert predict.main([RUN]) == 0
    assert "already stored" in capsys.readouterr().err and not (tmp_path / "p.json").exists()
    assert predict.main(["no-such-run"]) == 2


def test_a_prediction_is_written_whole(predict, tmp_path, monkeypatch):
    path = tmp_path / "p.json"
    monkeypatch.setattr(predict, "PREDICTIONS", str(path))
    monkeypatch.setattr(predict, "predict", lambda name: {"count": 1, "fill": 0.1, "fractions": [1.0],
                                                          "settlement": [1e-3]})
    monkeypatch.setattr(predict, "stored_run", lambda name: False)
    assert predict.main(["r36d6_25hz_gamma0.7_hold20s"]) == 0
    data = json.loads(path.read_text())
    assert set(data) == {"r36d6_25hz_gamma0.7_hold20s"} and not (tmp_path / "p.json.part").exists()
