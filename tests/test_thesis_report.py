"""``validation/thesis_report.py``: the thesis' numbers beside ours (``thesis.md``).

The quick page that ``tests/test_run_all.py`` checks (the compaction protocol with short holds,
made once per session by ``quick_page``): its analysis serves every test. The
reproductions are checked against the thesis' values within the tolerances the rows
state; the page's templates are checked as ``tests/test_reports.py`` checks the other
reports (no number typed into the prose, every number used, every digit of the page
written by a field, the header), and the checks are shown to fail on broken copies.
"""

import math
import os
import re

import numpy as np
import pytest

from conftest import quick_page

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCRIPT = os.path.join(ROOT, "validation", "thesis_report.py")

pytestmark = pytest.mark.quick_page("thesis.md")


@pytest.fixture(scope="module")
def mod():
    return quick_page("thesis.md").module


@pytest.fixture(scope="module")
def res():
    return quick_page("thesis.md").result


@pytest.fixture(scope="module")
def N(mod, res):
    return mod.numbers(res)


# ----------------------------------------------------------------------------- reproductions
def test_table_4_1_theta(mod, res):
    assert res["closed"]["theta"] == pytest.approx(mod.THETA_TABLE_4_1, abs=mod.TOL_THETA)
    assert res["closed"]["theta_rounded"] == pytest.approx(56.098, abs=1e-3)  # THESIS_NOTES.md
    assert res["closed"]["ratio_578"] == pytest.approx(1.704, abs=1e-3)       # Sec. 6.5's 57.8 deg


def test_table_4_2_port_and_twins(mod, res):
    for f in mod.FREQS:
        assert res["port"][f] * 1e3 == pytest.approx(mod.T42_PREDICTED[f], rel=mod.TOL_TABLE_4_2)
        assert res["port"][f] * 1e3 == pytest.approx(mod.T42_NOTES_PORT[f], rel=5e-3)
        twin = res["protocols"][mod.TWIN.format(f=f)]
        assert twin["max_settlement_amplitude"] * 1e3 == pytest.approx(mod.T42_PREDICTED[f], rel=mod.TOL_TABLE_4_2)
        assert twin["protocol"][-1]["settlement"] * 1e3 == pytest.approx(mod.MAX_SETTLEMENT_MM,
                                                                         rel=mod.TOL_PROTOCOL_MAX)


def test_sec_6_4_and_table_6_1(mod, res):
    t = res["three_dof"]
    np.testing.assert_allclose(t["port"], mod.THREE_DOF_NUMERICAL, rtol=mod.TOL_3DOF)
    np.testing.assert_allclose(t["rounded"], mod.THREE_DOF_ANALYTICAL, atol=1e-4)
    np.testing.assert_allclose(t["port_vectors"], mod.TABLE_6_1_NUMERICAL, atol=mod.TOL_VECTOR)
    np.testing.assert_allclose(t["exact_vectors"], mod.TABLE_6_1_ANALYTICAL, atol=mod.TOL_VECTOR)


def test_sec_6_5_frequencies(mod, res):
    np.testing.assert_allclose(res["wheat"]["port"], mod.WHEAT_PREDICTED, atol=mod.TOL_WHEAT)
    np.testing.assert_allclose(res["wheat"]["lapack"], [2.0437, 6.1297, 10.2115], rtol=1e-4)


def test_table_6_2_transmissibility(mod, res):
    """The damping is Eq. 7-17 of the measured fundamental's peak ratio; viscous on the banded solve."""
    t = res["table_6_2"]
    assert t["damping"] == "viscous" and t["reference"] == "absolute"
    assert t["peak"] == 1.65 and t["xi"] == pytest.approx(0.5 / math.sqrt(1.65 ** 2 - 1), rel=1e-12)
    assert len(t["viscous"]) == len(mod.TABLE_6_2) and np.all(np.isfinite(t["viscous"]))
    assert np.all(t["viscous"] > 0.5) and np.all(t["viscous"] < 2.0)
    assert np.max(t["friction"]) < 1e-3  # the Ch. 4 friction holds the column still
    # the curve peaks near our natural frequencies, not the measured ones
    grid, curve = mod.T62_GRID, t["curve"]
    first = grid[np.argmax(np.where(grid < 4.0, curve, 0))]
    assert abs(first - res["wheat"]["lapack"][0]) < 0.3


def test_table_7_2(mod, res):
    got = [r["required_acceleration"] for r in res["arch"]["out"]["criteria"]]
    np.testing.assert_allclose(got, mod.TABLE_7_2_THEORY, rtol=mod.TOL_TABLE_7_2)
    for f, ours, printed in zip(mod.TABLE_7_2_F, res["arch"]["eq_7_32"], mod.TABLE_7_2_EXPERIMENTAL):
        if f not in mod.TABLE_7_2_MISPRINTED:
            assert ours == pytest.approx(printed, rel=mod.TOL_EQ_7_32)
    assert res["arch"]["xi"] == pytest.approx(mod.SEC_7_2_2[3], abs=mod.TOL_XI)


def test_sec_8_3_2(mod, res):
    ar = res["arch"]
    assert ar["frequencies"][0] == pytest.approx(mod.FEED_F1, rel=mod.TOL_FEED_F1)
    opt = np.array(ar["out"]["optimal_frequencies"])
    for f in mod.FEED_OPTIMAL:
        assert np.min(np.abs(opt / f - 1)) <= mod.TOL_OPTIMAL
    np.testing.assert_allclose(np.array(ar["peaks"][ar["j34"]][:3]) * 1e3, mod.FEED_PEAKS_MM,
                               atol=1e3 * ar["thickness"])


def test_every_reproduction_row_is_within_its_tolerance(mod, res):
    the_rows = mod.rows(res)
    ok, shown, out = mod.verdicts(the_rows)
    assert out == 0, [r["where"] for r in the_rows if r["verdict_key"] == "out"]
    assert ok >= 30 and shown >= 20 and ok + shown == len(the_rows)


def test_quick_is_said_on_the_page(mod, res, N):
    text = mod.TEMPLATES.render(N)
    assert "Quick run" in text and "--quick`" in text.split("\n\n")[1]
    assert res["compaction"][0]["hold"] == mod.QUICK_HOLD


def test_thesis_values_are_named_constants(mod):
    assert mod.T42_PREDICTED == {23: 0.93, 30: 0.44, 48: 0.18}
    assert mod.T42_MEASURED == {23: 0.78, 30: 0.44, 48: 0.39}
    words = "".join(t for _w, t in mod.TEMPLATES.texts())
    for printed in ("0.93", "2541.7", "10.75", "34.4", "56.1", "2.044"):
        assert printed not in words


# ----------------------------------------------------------------------------- the page's templates
def test_templates_type_no_number(mod):
    assert mod.TEMPLATES.typed() == []


def test_every_number_is_used(mod, N):
    assert mod.TEMPLATES.unused(N) == set()


def test_every_digit_of_the_page_comes_from_a_field(mod, N):
    assert mod.TEMPLATES.untyped_digits(N) == []
    text = mod.TEMPLATES.render(N)
    assert re.search(r"\d", text)
    assert not re.search(r"\b(?:nan|inf)\b", text, re.IGNORECASE)


def test_page_states_how_it_was_made(mod, N):
    import sim

    head = mod.TEMPLATES.render(N).split("\n\n")[1]
    assert "`python3 validation/thesis_report.py --quick`" in head
    assert f"`sim` {sim.__version__}" in head
    assert re.search(r"commit `(?:[0-9a-f]{12}|unknown)`", head)
    assert f"{N['cpu']}, {N['cores']} cores" in head


def _broken(templates, report=None, items=None):
    new_report = list(templates.report)
    for i, text in (report or {}).items():
        new_report[i] = text
    return type(templates)(new_report, dict(templates.items, **(items or {})), templates.not_numbers)


@pytest.mark.parametrize("typed", ["about 5 times", "in 3 of 4 runs", "x1.5", "1e-8 m", "{flag:5 runs|none}"])
def test_a_typed_number_is_found(mod, typed):
    t = mod.TEMPLATES
    last = len(t.report) - 1
    assert [w for w, _t, _n in _broken(t, report={last: t.report[last] + " " + typed}).typed()] == [
        f"REPORT[{last}]"]
    assert _broken(t, items={"w_theta": t.items["w_theta"] + typed}).typed() != []


def test_an_unused_number_is_found(mod, N):
    t = mod.TEMPLATES
    assert t.unused(dict(N, spare=1.0)) == {"spare"}
    assert _broken(t, report={len(t.report) - 1: "The end."}).unused(N) != set()


def test_a_digit_written_by_no_field_is_found(mod, N):
    broken = _broken(mod.TEMPLATES, items={"w_xi": mod.TEMPLATES.items["w_xi"] + " (7 runs)"})
    assert any("7 runs" in where for where in broken.untyped_digits(N))


def test_main_writes_the_page_and_the_summary_line(mod, res, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(mod, "analyse", lambda quick=False: res)
    monkeypatch.setattr(mod, "PAGE", str(tmp_path / "thesis.md"))
    monkeypatch.setattr(mod, "FIGURES", str(tmp_path / "figures"))
    assert mod.main(["--quick"]) == 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert re.fullmatch(r"thesis\.md: \d+ rows: \d+ reproduced within tolerance, \d+ shown with an "
                        r"explanation, 0 outside tolerance \[ok\]", last), last
    assert (tmp_path / "thesis.md").read_text().startswith("# ")
    assert sorted(os.listdir(tmp_path / "figures")) == sorted(mod.FIGURE_NAMES.values())
