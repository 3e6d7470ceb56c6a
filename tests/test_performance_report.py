"""The performance page (validation/performance_report.py): what it counts and reads, not how fast.

The quick page that ``tests/test_run_all.py`` checks (made once per session by ``quick_page``, after
the work-precision page whose ``work_precision.json`` it reads) serves the tests. Timings are not asserted (the machine
is shared and noisy); the counts, the fit, the stored DEM costs, the reading of
work_precision.json and the page's conventions (every number a field, every field used,
the header, the summary line) are. The template checks mirror ``tests/test_reports.py``.
"""

import json
import math
import os
import re

import numpy as np
import pytest

from conftest import quick_page

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
STORED_RUN = os.path.join(ROOT, "validation", "data", "yade", "campaign", "r27_30hz_gamma1.5.h5")


pytestmark = pytest.mark.quick_page("performance.md")


@pytest.fixture(scope="module")
def report():
    return quick_page("performance.md").module


@pytest.fixture(scope="module")
def res():
    return quick_page("performance.md").result


@pytest.fixture(scope="module")
def numbers(report, res):
    return report.numbers(res)


def _ivp_file(tmp_path, commit=None):
    """A work_precision.json of the shape work_precision.py writes (values made up; the last
    target reached by the package only)."""
    targets = [{"error": e, "package_method": m, "package_wall": w, "scipy_method": "DOP853", "scipy_wall": 40 * w,
                "ratio": 40.0} for e, m, w in ((1e-2, "central-difference", 0.01), (1e-4, "dop853", 0.08),
                                               (1e-6, "dop853", 0.8))]
    targets[-1].update(scipy_method=None, scipy_wall=None, ratio=None)
    data = {"targets": targets, "quick": False}
    if commit is not None:
        data["commit"] = commit
    path = tmp_path / "work_precision.json"
    path.write_text(json.dumps(data))
    return str(path)


# ----------------------------------------------------------------------------- what is counted and fitted
def test_layer_steps_are_layers_times_the_steps_the_driver_took(report, res):
    plan = report.PLANS["quick"]
    rows = res["layers"]["rows"]
    assert [r["layers"] for r in rows] == list(plan["layer_counts"])
    assert max(plan["layer_counts"]) < 100_000  # --quick runs no 1e5 layers
    for r in rows:
        assert r["steps"] == plan["layer_steps"]
        assert r["layer_steps"] == r["layers"] * r["steps"]
        # the layer thickness is held: the column grows with the layers and dt stays put
        assert r["height"] == pytest.approx(r["layers"] * res["layers"]["thickness"])
        assert r["dt"] == rows[0]["dt"]
        assert r["duration"] == pytest.approx(r["steps"] * r["dt"])
    # at the scene's own height thinner layers need a shorter step
    assert rows[-1]["dt_fixed_height"] < rows[-1]["dt"]
    for r in res["durations"] + [res["protocol"]] + [d["ours"] for d in res["dem"]]:
        assert r["layer_steps"] == r["layers"] * r["steps"]
        assert r["steps"] == round(r["duration"] / r["dt"])


def test_durations_are_the_ones_asked_for(report, res):
    assert [r["duration"] for r in res["durations"]] == pytest.approx(report.PLANS["quick"]["durations"])
    assert {r["layers"] for r in res["durations"]} == {60}


@pytest.mark.parametrize("p, c", [(1.0, 2e-9), (0.5, 3.0), (1.7, 1e-4), (-0.46, 0.02)])
def test_power_law_recovers_a_known_exponent(report, p, c):
    x = np.geomspace(10, 1e5, 9)
    assert report.power_law(x, c * x ** p) == pytest.approx((p, c), rel=1e-9)
    # and noise of a few per cent moves the exponent by little
    noisy = c * x ** p * (1 + 0.03 * np.sin(np.arange(x.size) * 2.1))
    assert report.power_law(x, noisy)[0] == pytest.approx(p, abs=0.02)


def test_the_verdict_is_the_exponent_range_and_finite_positive_measurements(report, res):
    ok, p = report.verdict(res)
    assert p == report.fits(res)["layers"]
    assert ok == ((res.get("quick", False) or report.EXPONENT_RANGE[0] <= p <= report.EXPONENT_RANGE[1])
                  and all(math.isfinite(v) and v > 0 for v in report.measurements(res)))
    broken = dict(res, protocol=dict(res["protocol"], whole=float("nan")))
    assert report.verdict(broken)[0] is False


# ----------------------------------------------------------------------------- what is read
def test_dem_cost_is_the_stored_attrs(report):
    import h5py

    cost = report.dem_cost(STORED_RUN)
    with h5py.File(STORED_RUN, "r") as f:
        a = f["yade"].attrs
        assert cost["stepping"] == a["wall_per_simulated_second"]
        assert cost["whole"] == a["wall_total_per_simulated_second"]
        assert cost["particles"] == a["particle_count"] and cost["steps"] == a["steps"]
        assert cost["threads"] == a["threads"] and cost["simulated"] == a["simulated_time"]
        # the stored figure is the stepping wall time over the simulated time
        assert cost["stepping"] == pytest.approx(a["wall_time_stepping"] / a["simulated_time"])


def test_dem_rows_are_the_stored_runs_beside_their_twins(report, res, numbers):
    assert [d["name"] for d in res["dem"]] == list(report.PLANS["quick"]["dem_runs"])
    for d, row in zip(res["dem"], numbers["dem_rows"].rows):
        assert d["dem"] == report.dem_cost(os.path.join(ROOT, d["path"]))
        assert row["ratio_whole"] == pytest.approx(d["dem"]["whole"] * d["ours"]["duration"] / d["ours"]["whole"])
        assert row["layers"] == d["ours"]["layers"] >= 2


def test_work_precision_json_missing_stale_or_read(report, tmp_path):
    assert report.solve_ivp_comparison(str(tmp_path / "none.json"), "abcdef123456")["status"] == "missing"
    stale = report.solve_ivp_comparison(_ivp_file(tmp_path, commit="0123456789ab"), "abcdef123456")
    assert stale["status"] == "stale" and stale["rows"] == [] and stale["commit"] == "0123456789ab"
    for commit in ("abcdef123456", "abcdef1234567890abcdef1234567890abcdef12", "abcdef1", None):
        got = report.solve_ivp_comparison(_ivp_file(tmp_path, commit=commit), "abcdef123456")
        assert got["status"] == "ok" and [r["error"] for r in got["rows"]] == [1e-2, 1e-4, 1e-6]
        assert got["rows"][1]["scipy_wall"] == pytest.approx(3.2) and got["rows"][2]["ratio"] is None


@pytest.mark.parametrize("measured", [True, False])
def test_equal_accuracy_rows_render(report, res, tmp_path, measured):
    ivp = report.solve_ivp_comparison(_ivp_file(tmp_path), "unknown")
    # the package's rate per method on work_precision's chain, as analyse measures it (values made up)
    ivp["measured"] = {"dop853": {"layers": 20, "steps": 1800, "layer_steps": 36000, "stepping": 0.004}} \
        if measured else {}
    N = report.numbers(dict(res, ivp=ivp))
    text = report.TEMPLATES.render(N)
    assert "| 1e-02 | central-difference | 0.01 | DOP853 | 0.4 | 40 | - |" in text
    assert "| 1e-06 | dop853 | 0.8 | none reaches it | - | - | - |" in text
    # solve_ivp's equivalent rate: the package method's rate x package wall / solve_ivp wall
    assert ("| 1e-04 | dop853 | 0.08 | DOP853 | 3.2 | 40 | 2.25e+05 |" in text) is measured
    assert report.TEMPLATES.untyped_digits(N) == []
    assert not re.search(r"\b(?:nan|inf|None)\b", text)


def test_missing_work_precision_json_is_said_not_failed(report, res, tmp_path):
    N = report.numbers(dict(res, ivp=report.solve_ivp_comparison(str(tmp_path / "none.json"), "x")))
    text = report.TEMPLATES.render(N)
    assert "work_precision.md" in text and "is not in the report folder" in text


# ----------------------------------------------------------------------------- the page's conventions
def test_templates_type_no_number(report):
    assert report.TEMPLATES.typed() == []


def test_every_number_is_used(report, numbers):
    assert report.TEMPLATES.unused(numbers) == set()


def test_every_digit_of_the_page_comes_from_a_field(report, numbers):
    assert report.TEMPLATES.untyped_digits(numbers) == []
    text = report.TEMPLATES.render(numbers)
    assert re.search(r"\d", text)
    assert not re.search(r"\b(?:nan|inf)\b", text, re.IGNORECASE)


def test_page_states_how_it_was_made(report, numbers):
    import sim

    text = report.TEMPLATES.render(numbers)
    assert text.startswith("# Performance\n\nRegenerate with ")
    head = text.split("\n\n")[1]
    assert f"`{report.COMMAND} --quick`" in head and "validation/performance_report.py" in report.COMMAND
    assert f"`sim` {sim.__version__}" in head
    assert re.search(r"commit `(?:[0-9a-f]{12}|unknown)`", head)
    assert f"{numbers['cpu']}, {numbers['cores']} cores" in head


def _broken(templates, report=None, items=None):
    new_report = list(templates.report)
    for i, text in (report or {}).items():
        new_report[i] = text
    return type(templates)(new_report, dict(templates.items, **(items or {})), templates.not_numbers)


@pytest.mark.parametrize("typed", ["about 5 times", "x1.5", "1e5 layers", "{flag:5 runs|none}"])
def test_a_typed_number_is_found(report, typed):
    t = report.TEMPLATES
    last = len(t.report) - 1
    assert [w for w, _t, _n in _broken(t, report={last: t.report[last] + " " + typed}).typed()] == [f"REPORT[{last}]"]
    assert _broken(t, items={"layer_row": t.items["layer_row"] + typed}).typed() != []


def test_an_unused_number_or_a_digit_of_no_field_is_found(report, numbers):
    t = report.TEMPLATES
    assert t.unused(dict(numbers, spare=1.0)) == {"spare"}
    assert _broken(t, report={len(t.report) - 1: "The end."}).unused(numbers) != set()
    broken = _broken(t, items={"layer_row": t.items["layer_row"] + " (7 runs)"})
    assert any("7 runs" in where for where in broken.untyped_digits(numbers))


def test_main_writes_the_page_and_figures_and_ends_with_the_summary(report, res, tmp_path, monkeypatch, capsys):
    import report_template

    monkeypatch.setattr(report_template, "REPORT_DIR", str(tmp_path))
    monkeypatch.setattr(report, "analyse", lambda quick=False: res)
    code = report.main(["--quick"])
    out = capsys.readouterr().out.rstrip("\n").splitlines()
    ok, p = report.verdict(res)
    assert code == (0 if ok else 1)
    assert out[-1].startswith("performance.md: kernel ") and f"exponent in layers {p:.2f}" in out[-1]
    assert out[-1].endswith("[ok]" if ok else "[OUT OF TOLERANCE]")
    assert (tmp_path / "performance.md").read_text().startswith("# Performance")
    for name in report.FIGURES.values():
        assert (tmp_path / name).stat().st_size > 1000
