"""The compaction report: the law against the stored DEM runs (held out from its fit), and a
page whose every number is computed (validation/compaction_report.py)."""

import json
import os

import numpy as np
import pytest

from conftest import validation_script

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture(scope="module")
def report():
    return validation_script("compaction_report")


@pytest.fixture(scope="module")
def rows(report):
    return report.case_rows(report.dem_runs())


def test_held_out_dem_runs_within_the_acceptance(rows):
    held = [abs(r["rel_error"]) for r in rows if r["held_out"]]
    fitted = [r for r in rows if not r["held_out"]]
    assert len(held) >= 8 and len(fitted) == 10
    assert np.mean(held) <= 0.20
    assert np.max(held) <= 0.35
    # the fitted subset is the r27 bin at 15 and 60 Hz only: 30 Hz and the other bins are predictions
    assert all(r["frequency"] in (15.0, 60.0) and r["name"].startswith("r27_") for r in fitted)


def test_the_law_beats_the_wedge_in_rule_on_the_same_twins(rows):
    comp = np.mean([abs(r["rel_error"]) for r in rows])
    wedge = np.mean([abs(r["wedge_settlement"] / r["dem_settlement"] - 1) for r in rows])
    assert comp < 0.5 * wedge


def test_templates_type_no_number(report):
    assert report.TEMPLATES.typed() == []


def test_page_numbers_all_come_from_the_analysis(report, rows):
    proto = report.protocol(quick=True, hold=2.0)
    numbers = report.numbers(rows, None, [], proto, quick=True)
    assert report.TEMPLATES.unused(numbers) == set()
    assert report.TEMPLATES.untyped_digits(numbers) == []
    text = report.TEMPLATES.render(numbers)
    assert "Regenerate with `python3 validation/compaction_report.py --quick`" in text
    assert all(np.isfinite(p["max_settlement"]) for p in proto)


def test_json_summary_keys(report, rows):
    s = json.loads(json.dumps(report.summary_json(rows)))
    assert set(s) == {"cases", "mean_abs_rel_error_held_out", "worst_abs_rel_error_held_out"}
    assert set(s["cases"][0]) == {"name", "held_out", "dem_settlement", "layered_settlement", "rel_error",
                                  "dem_t_half", "layered_t_half"}


def test_a_twin_outside_the_campaign_predicts_its_dem_run(tmp_path, capsys):
    # the check bin (R 22.5 mm, 4 mm spheres, 40 Hz) is in no fit: its scene file with only
    # consolidation = "compaction" added, run by `sim run --json`, against its stored DEM run
    import glob

    import h5py

    from sim.cli.main import main

    runs = sorted(glob.glob(os.path.join(ROOT, "validation", "data", "yade", "campaign", "r22d4_40hz_gamma*.h5")))
    assert runs
    text = open(os.path.join(ROOT, "yade_scripts", "scenes", "wheat-bin-r22-d4.toml")).read()
    for path in runs:
        with h5py.File(path, "r") as f:
            gamma = float(f["yade"].attrs["gammas"][0])
            dem = float(f["yade"].attrs["settlement"])
        scene = tmp_path / f"twin-{gamma:g}.toml"
        scene.write_text(text.replace("gamma = 1.2 ", f"gamma = {gamma!r} ") + '\n[model]\nconsolidation = "compaction"\n')
        capsys.readouterr()
        assert main(["run", str(scene), "-o", str(tmp_path / f"{gamma:g}.h5"), "--json"]) == 0
        layered = json.loads(capsys.readouterr().out)["settlement"]
        assert abs(layered / dem - 1.0) <= 0.25, (gamma, layered, dem)
