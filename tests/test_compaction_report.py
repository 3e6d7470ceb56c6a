"""The compaction report: the law against the stored DEM runs (held out from its fit), and a
page whose every number is computed (validation/compaction_report.py). The cross-validation, the
case rows and the protocol are those of the quick page that tests/test_run_all.py checks (made once
per session by ``quick_page``)."""

import json
import os

import numpy as np
import pytest

from conftest import quick_page

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


pytestmark = pytest.mark.quick_page("compaction.md")


@pytest.fixture(scope="module")
def report():
    return quick_page("compaction.md").module


@pytest.fixture(scope="module")
def runs(report):
    return report.dem_runs()


@pytest.fixture(scope="module")
def analysis():
    """(rows, cv, stiffness checks, protocol) of the quick page."""
    return quick_page("compaction.md").result


@pytest.fixture(scope="module")
def cv(analysis):
    return analysis[1]


@pytest.fixture(scope="module")
def rows(analysis):
    return analysis[0]


def test_cross_validated_dem_runs_within_the_pages_check(report, cv):
    """Every case predicted with its material, frequency band, bin (and long holds) left out of the fit."""
    preds = [abs(e["final_error"]) for f in cv["folds"] for e in f["cases"]]
    kinds = {f["kind"] for f in cv["folds"]}
    assert {"material", "frequency", "bin"} <= kinds and len(preds) >= 2 * 26
    # each case against its packings' mean (the law gives one value per case)
    cases = report.held_out_case_errors(cv)
    followed = [abs(e) for c, e in cases if c not in report.KNOWN_MISSES]
    assert len(followed) >= 0.75 * len(cases)
    assert np.mean(followed) <= report.HELD_OUT_MEAN_TOL and np.max(followed) <= report.HELD_OUT_WORST_TOL
    # a known miss is still missed (else it leaves the list)
    for name in report.KNOWN_MISSES:
        errs = [abs(e) for c, e in cases if c == name]
        assert errs and max(errs) > report.HELD_OUT_WORST_TOL, name


def test_a_case_is_predicted_against_its_packings_mean(report, cv):
    """The check's case error is the fold's mean prediction over the case's packings over the DEM's mean
    (rebuilt here from the fold's own per-packing predictions)."""
    fold = next(f for f in cv["folds"] if sum("_seed" in e["name"] for e in f["cases"]) >= 2)
    seeded = next(e["name"] for e in fold["cases"] if "_seed" in e["name"])
    case = seeded.rsplit("_seed", 1)[0]
    runs = [e for e in fold["cases"] if e["name"] == case or e["name"].startswith(case + "_seed")]
    assert len(runs) >= 2
    want = sum(e["model"] for e in runs) / sum(e["dem"] for e in runs) - 1.0
    got = [e for c, e in report.held_out_case_errors({"folds": [fold]}) if c == case]
    assert got == [pytest.approx(want, rel=1e-12)]


def test_a_known_miss_is_of_a_stated_kind(report, runs):
    """The known misses are cases (named as their first packing's run) of the kinds the page explains (a stiffer material near lift-off, the slowest
    drive, a bed braced by its walls), so that the list cannot grow to hide a failure of another kind."""
    for name in report.KNOWN_MISSES:
        assert name in runs, name
        assert any(kind(runs[name]) for kind in report.MISS_KINDS.values()), name


def test_a_fold_is_fitted_without_its_group_and_predicts_only_it(cv, runs):
    """Each fold's fit is the fit on exactly the cases outside its group (rebuilt here by name)."""
    import compaction_fit

    cases = compaction_fit._prepared(runs, compaction_fit.load_cache())
    for fold in cv["folds"]:
        held = {e["name"] for e in fold["cases"]}
        assert held == {n for n in cases.names if runs[n]["groups"].get(fold["kind"]) == fold["group"]}
        node, densest, _ = compaction_fit.fit(cases.subset(np.array([n not in held for n in cases.names])))
        assert compaction_fit.nodes()[node] == fold["node"] and densest == pytest.approx(fold["densest"], abs=1e-9)
    # and leaving a group out changes the fit somewhere (the folds are not the full fit again)
    assert any(f["densest"][0] != pytest.approx(cv["densest"]["fraction"], rel=1e-6) for f in cv["folds"])


def test_a_folds_prediction_is_the_cases_own_twin_run(report, cv, runs):
    """The held-out predictions are each case's own twin run at the fold's node and densest state, at
    its own room (not the grid's curve scaled from the reference room): rerun here from the scene keys."""
    from sim.model.compaction import densest_fraction

    import compaction_fit

    fold = next(f for f in cv["folds"] if f["kind"] == "bin" and f["group"] == "tall")
    assert fold["densest"][0] != pytest.approx(cv["densest"]["fraction"], rel=1e-6)  # a refit, not the full fit
    for e in fold["cases"]:
        run = runs[e["name"]]
        phi = densest_fraction(run["friction"], run["en"], dict(zip(compaction_fit.DENSEST_KEYS, fold["densest"])))
        node = fold["node"]
        sets = [f"compaction.{k}={float(node[k])!r}" for k in compaction_fit.NODE_KEYS]
        sets += [f'compaction.kinetics="{node["kinetics"]}"', "compaction.tau0=1.0",
                 f"compaction.densest_fraction={float(phi)!r}"]
        _, out = report.model_run(run, sets)
        assert e["model"] == pytest.approx(float(out["settlement"][-1]), rel=1e-9), e["name"]
        assert e["final_error"] == pytest.approx(out["settlement"][-1] / run["final"] - 1.0, rel=1e-9)


def test_the_shipped_calibration_is_the_fit_on_every_case(report, cv):
    assert not cv["missing"], "cases missing from validation/data/compaction_grid.npz: run compaction_fit.py --grid"
    assert report.shipped_matches(cv)


def test_the_calibrated_drive_ratio_is_the_dem_runs_largest(report, runs):
    """sim.model.compaction.CALIBRATED_DRIVE_RATIO: the largest drive frequency over its twin's fundamental among
    the stored DEM runs (to its two digits, rounded up), and no DEM run's twin is warned about its drive."""
    from sim.api import modes
    from sim.integrate import Simulation
    from sim.model.compaction import CALIBRATED_DRIVE_RATIO

    ratios = {}
    for name, run in runs.items():
        sc = report.twin_scene(run)
        ratios[name] = run["frequency"] / modes(sc, count=1)["frequencies"][0]
        assert not any("fundamental" in w for w in Simulation(sc).warnings), name
    assert max(ratios.values()) <= CALIBRATED_DRIVE_RATIO < max(ratios.values()) + 0.01


def test_the_room_scales_a_twin_run_in_proportion(report, runs):
    """The separation compaction_fit relies on: the settlement in proportion to the room, from its
    reference room to the cases' own range (0.12-0.22), to compaction_fit.SEPARABILITY_TOL (the
    approximation its scaled predictions carry, measured and stated there)."""
    import compaction_fit

    ref = compaction_fit.REF_STRAIN
    for name in ("r27_30hz_gamma1", "tall_30hz_gamma2"):
        s = {m: report.model_run(runs[name], [f"compaction.max_strain={m!r}"])[1]["settlement"][-1]
             for m in (0.12, ref, 0.22)}
        for m in (0.12, 0.22):
            assert s[m] / s[ref] == pytest.approx(m / ref, rel=compaction_fit.SEPARABILITY_TOL)


def test_the_law_beats_the_wedge_in_rule_on_the_same_twins(rows):
    comp = np.mean([abs(r["rel_error"]) for r in rows])
    wedge = np.mean([abs(r["wedge_settlement"] / r["dem_settlement"] - 1) for r in rows])
    assert comp < 0.5 * wedge


def test_templates_type_no_number(report):
    assert report.TEMPLATES.typed() == []


def test_page_numbers_all_come_from_the_analysis(report, analysis):
    """The numbers of the quick page: ``numbers(rows, cv, stiff, proto, quick=True)`` of its analysis."""
    proto = analysis[3]
    numbers = quick_page("compaction.md").numbers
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


def test_a_twin_from_its_scene_file_alone_predicts_its_dem_run(tmp_path, capsys):
    # what a user runs: the check bin's scene file (R 22.5 mm, 4 mm spheres, 40 Hz) with only
    # consolidation = "compaction" added (the packing rule's fill, not the DEM's measured one),
    # by `sim run --json`, against its stored DEM run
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


def test_the_stiffness_verdict_weighs_the_packings_scatter():
    from conftest import validation_script

    validation_script("compaction_report")  # puts validation/ on the path
    import compaction_numbers as numbers
    falling = numbers._stiffness_verdict({1e7: [6.0, 6.2], 5e7: [3.0, 3.1], 1e8: [1.0, 1.1]})
    rising = numbers._stiffness_verdict({1e7: [6.0, 6.2], 5e7: [1.0, 1.1, 1.05], 1e8: [3.0, 3.1, 3.05]})
    within = numbers._stiffness_verdict({1e7: [6.0, 6.2], 5e7: [1.4, 1.5, 3.0], 1e8: [4.0, 2.7, 1.4]})
    assert [v.item for v in (falling, rising, within)] == ["mono_falling", "mono_rising", "mono_scatter"]
    fields = within.rows[0]
    assert fields["spread_hi"] == pytest.approx(4.0 / 1.4) and 0 < fields["ratio_lo"] < fields["ratio_hi"] < 1


def test_the_other_target_is_fitted_and_judged_on_its_own_settlement(cv, runs):
    """The shipped fit's target against the other (compaction_fit.TARGET): the drive's-part fit is judged on
    the drive's parts (each held-out DEM value is that run's drive's part, never the stored settlement of a
    collapsing packing), and leaves out only the runs whose drive's part is not resolved."""
    other = cv["other_target"]
    drive = other["runs"]
    assert set(drive) == set(runs)
    preds = [e for f in other["cv"]["folds"] for e in f["cases"]]
    held = {e["name"] for e in preds}
    assert held == {n for n, r in drive.items() if r["resolved"]}
    for e in preds:
        assert e["dem"] == pytest.approx(drive[e["name"]]["final"], rel=1e-12)
    taken = [n for n, r in drive.items() if r["target"] != "stored" and r["resolved"]]
    assert taken and all(drive[n]["final"] < runs[n]["final"] for n in taken if drive[n]["target"] == "less still")
