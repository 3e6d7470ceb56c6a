"""The stability page (validation/stability_report.py) and the package fixes it led to.

The quick page that ``tests/test_run_all.py`` checks (made once per session, ``quick_page``):
its analysis is checked for what the page claims: the exact limit 2 / w_max separates the stable boundary runs from the ones that
blow up, every row that is not stable ends in exit 2 or 3 with a message, zero amplitude
leaves everything exactly at rest, no silent failure; and for the report conventions of
``tests/test_reports.py``. The fixes: a prescribed top above the chain's cut-off, and a
floor amplitude below the resolution of the spring forces, used to run to exit 0 with a
wrong answer; they are now refused with a message.
"""

import os
import re

import numpy as np
import pytest

from conftest import quick_page

import sim
from sim.cli.main import main as sim_main
from sim.errors import NumericalError, SceneError

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCRIPT = os.path.join(ROOT, "validation", "stability_report.py")

pytestmark = pytest.mark.quick_page("stability.md")


@pytest.fixture(scope="module")
def report():
    return quick_page("stability.md").module


@pytest.fixture(scope="module")
def res():
    return quick_page("stability.md").result


@pytest.fixture(scope="module")
def numbers(report, res):
    return report.numbers(res)


# ----------------------------------------------------------------------------- what the page shows
def test_exact_limit_separates_stable_from_unstable(res):
    rows = [r for r in res["rows"] if r["group"] == "dt boundary" and r["ratio"] is not None]
    assert rows
    for r in rows:
        if r["ratio"] < 1.0:
            assert r["verdict"] == "stable", r["label"]
        else:
            assert r["verdict"] == "failed" and r["exit"] == 3, r["label"]
    for chain in res["chains"]:
        assert chain["match"], chain["name"]
        lo, hi = chain["observed"]
        assert lo < hi and abs(lo - 1.0) <= 1e-3 and abs(hi - 1.0) <= 1e-3
        assert 0.99 in chain["stable_factors"] and 1.01 in chain["unstable_factors"]


def test_gershgorin_refusals_are_rows_with_exit_2(res):
    """A dt above the package's (conservative) limit is refused without --allow-unstable."""
    refused = [r for r in res["rows"] if r["group"] == "dt boundary" and r["expect"] == "refused"]
    assert refused and all(r["exit"] == 2 and "--allow-unstable" in r["message"] for r in refused)
    three = next(c for c in res["chains"] if c["scene"] == "three-dof")
    assert three["w_gersh"] > 1.1 * three["w_exact"]  # the bound refuses stable steps there


def test_every_unstable_row_ends_in_a_clear_message(res):
    for r in res["rows"]:
        if not r["stable"]:
            assert r["exit"] in (2, 3), r["label"]
            assert r["message"] and not r["message"].startswith("Traceback"), r["label"]
            assert not re.search(r"\bnan\b", r["message"], re.IGNORECASE)


def test_no_silent_failure_and_every_row_as_expected(report, res):
    assert [r["label"] for r in res["rows"] if r["verdict"] == "silent"] == []
    assert [r["label"] for r in res["rows"] if not r["as_expected"]] == []
    assert res["subprocess"]["same"] and res["subprocess"]["code"] == 3
    assert report.ok(res)


def test_zero_amplitude_settles_exactly_zero(res):
    rows = [r for r in res["rows"] if r["group"] in ("zero amplitude", "long run")]
    assert len(rows) >= 4
    for r in rows:
        assert r["stable"] and r["error"] == 0.0, r["label"]


def test_computed_rows_are_within_their_tolerance(res):
    for r in res["rows"]:
        if r["stable"]:
            assert np.isfinite(r["error"]) and r["error"] <= r["tol"], r["label"]


def test_the_table_has_one_row_per_case(report, res, numbers):
    text = report.TEMPLATES.render(numbers)
    table = [ln for ln in text.splitlines() if ln.startswith("| ") and not ln.startswith("| group")]
    assert len(table) == len(res["rows"])
    k, j, s = (sum(r["verdict"] in v for r in res["rows"]) for v in (("stable",), ("refused", "failed"), ("silent",)))
    assert f"**{len(res['rows'])} cases: {k} stable, {j} refused" in text and s == 0


def test_main_prints_the_page_and_the_summary_line_last(report, res, monkeypatch, tmp_path, capsys):
    import report_template

    monkeypatch.setattr(report, "analyse", lambda quick=False: res)
    monkeypatch.setattr(report_template, "REPORT_DIR", str(tmp_path))
    assert report.main(["--quick"]) == 0
    out = capsys.readouterr().out.rstrip("\n").splitlines()
    assert out[0] == "# Stability and failure modes"
    assert re.fullmatch(r"stability\.md: \d+ cases: \d+ stable, \d+ refused with a clear message \(exit 2/3\), "
                        r"0 silent failures \[ok\]", out[-1])
    assert (tmp_path / "stability.md").read_text().startswith("# Stability and failure modes")


# ----------------------------------------------------------------------------- report conventions
def test_templates_type_no_number(report):
    assert report.TEMPLATES.typed() == []


def test_every_number_is_used(report, numbers):
    assert report.TEMPLATES.unused(numbers) == set()


def test_every_digit_of_the_page_comes_from_a_field(report, numbers):
    templates = report.TEMPLATES
    assert templates.untyped_digits(numbers) == []
    text = templates.render(numbers)
    assert re.search(r"\d", text)
    assert not re.search(r"\b(?:nan|inf)\b", text, re.IGNORECASE)


def test_page_states_how_it_was_made(report, numbers):
    text = report.TEMPLATES.render(numbers)
    head = text.split("\n\n")[1]
    assert f"`{report.COMMAND} --quick`" in head
    assert f"`sim` {sim.__version__}" in head
    assert re.search(r"commit `(?:[0-9a-f]{12}|unknown)`", head)
    assert f"{numbers['cpu']}, {numbers['cores']} cores" in head


@pytest.mark.parametrize("typed", ["about 5 times", "x1.5", "1e-8 m", "{verdict:5 runs|none}"])
def test_a_typed_number_is_found(report, typed):
    t = report.TEMPLATES
    broken = type(t)(t.report[:-1] + [t.report[-1] + " " + typed], t.items, t.not_numbers)
    assert [w for w, _t, _n in broken.typed()] == [f"REPORT[{len(t.report) - 1}]"]


# ----------------------------------------------------------------------------- the package fixes
def _cli(capsys, *argv):
    code = sim_main(list(argv))
    return code, capsys.readouterr().err


TOP_ABOVE_CUTOFF = ["--set", 'model.contact="linear"', "--set", 'model.consolidation="none"', "--set",
                    'model.damping="viscous"', "--set", "model.damping_ratio=0.2", "--set",
                    'excitation.applied_at="top"', "--set", "excitation.frequency=300.0", "--set", "run.duration=0.05"]


def test_top_prescribed_above_the_cutoff_is_refused(capsys, tmp_path):
    """It used to run to exit 0 with a floor of 3.7e63 m and a top nowhere near the prescribed one."""
    code, err = _cli(capsys, "run", "wheat-model-bin-thesis", *TOP_ABOVE_CUTOFF, "-o", str(tmp_path / "a.h5"), "--json")
    assert code == 3
    assert re.search(r"error: `excitation.applied_at` = \"top\": .*above the chain's cut-off frequency 154.4 Hz", err)
    assert "Traceback" not in err and not (tmp_path / "a.h5").exists()


def test_top_prescribed_above_the_cutoff_from_python(tmp_path):
    scene = sim.load_scene("wheat-model-bin-thesis", model__contact="linear", model__consolidation="none",
                           model__damping="viscous", model__damping_ratio=0.2, excitation__applied_at="top",
                           excitation__frequency=300.0, run__duration=0.05)
    with pytest.raises(NumericalError, match="cut-off") as info:
        sim.run(scene)
    assert info.value.result is None  # nothing was run, nothing recorded


def test_top_prescribed_below_the_cutoff_still_runs(capsys, tmp_path):
    argv = [a.replace("300.0", "100.0") for a in TOP_ABOVE_CUTOFF]
    code, _err = _cli(capsys, "run", "wheat-model-bin-thesis", *argv, "-o", str(tmp_path / "b.h5"), "--json")
    assert code == 0


@pytest.mark.parametrize("amplitude, gravity, code", [(1e-30, "true", 2), (1e-30, "false", 0), (0.0, "true", 0),
                                                      (1e-15, "true", 0)])
def test_an_amplitude_below_the_force_resolution_is_refused(capsys, tmp_path, amplitude, gravity, code):
    """1e-30 m used to give exactly zero motion (exit 0); the static preload's round-off is 5.6e-19 m."""
    got, err = _cli(capsys, "run", "wheat-model-bin-thesis", "--set", f"excitation.amplitude={amplitude!r}", "--set",
                    f"model.gravity={gravity}", "--set", "run.duration=0.05", "-o", str(tmp_path / "c.h5"), "--json")
    assert got == code
    if code == 2:
        assert re.search(r"error: .*`excitation.amplitude` gives a floor amplitude of 1e-30 m, below what the "
                         r"spring forces resolve.*at least 5.6e-17 m", err)


def test_resolution_check_names_the_steps_key():
    scene = sim.load_scene("wheat-protocol-30hz", overrides={"excitation.amplitudes": [1e-3, 1e-31]})
    with pytest.raises(SceneError, match="`excitation.amplitudes` gives a floor amplitude of 1e-31 m"):
        sim.run(scene)
