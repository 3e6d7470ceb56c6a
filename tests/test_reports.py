"""The validation reports are computed, then written (STYLE item 16).

For each of ``validation/protocol_report.py``, ``steady_report.py``, ``work_precision.py`` and
``wheat_report.py``: the templates' own words hold no number (every digit is a field
or a name such as Eq. 4-26 or Table 6-1), every number of the analysis is used by a
template, and a report rendered from a quick analysis (reduced inputs, same shape) has
no digit that a field did not write; the quick analyses are those of the quick pages that
``tests/test_run_all.py`` checks (made once per session by ``quick_page``, each test on the
worker of its page). The checks themselves are shown to fail on broken copies of the real
templates. The YADE report has its own test
(``tests/test_yade_crosscheck.py``).
"""

import os
import re

import pytest

from conftest import quick_page, validation_script

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
VALIDATION = os.path.join(ROOT, "validation")

#: script -> its page, whose quick analysis (reduced inputs, the same shape) the tests check
PAGES = {"work_precision": "work_precision.md", "steady_report": "steady_modes.md",
         "protocol_report": "thesis_physics.md", "wheat_report": "wheat_bin.md"}
#: the scripts, each test of one on the worker of its page
SCRIPTS = [pytest.param(name, marks=pytest.mark.quick_page(page)) for name, page in PAGES.items()]


class _Numbers(dict):
    """script -> the numbers of its quick page's analysis, made once."""

    def __missing__(self, name):
        page = quick_page(PAGES[name])
        self[name] = page.module.numbers(page.result)
        return self[name]


@pytest.fixture(scope="module")
def scripts():
    return {name: validation_script(name) for name in PAGES}


@pytest.fixture(scope="module")
def report_template(scripts):
    import report_template  # on the path once a script is loaded

    return report_template


@pytest.fixture(scope="module")
def quick_numbers():
    """{script: numbers of its quick page's analysis}, each made when a test first asks."""
    return _Numbers()


# ----------------------------------------------------------------------------- the three reports
@pytest.mark.parametrize("name", SCRIPTS)
def test_templates_type_no_number(scripts, name):
    """The templates' own words (literal text, row templates, word choices) hold no number."""
    assert scripts[name].TEMPLATES.typed() == []


@pytest.mark.parametrize("name", SCRIPTS)
def test_every_number_is_used(scripts, quick_numbers, name):
    """Every key of the numbers dict is a field of the templates (none computed in vain)."""
    assert scripts[name].TEMPLATES.unused(quick_numbers[name]) == set()


@pytest.mark.parametrize("name", SCRIPTS)
def test_every_digit_of_the_report_comes_from_a_field(scripts, quick_numbers, name):
    """Rendered, the report's digits all come from fields (names such as Table 4-2 aside)."""
    templates = scripts[name].TEMPLATES
    assert templates.untyped_digits(quick_numbers[name]) == []
    text = templates.render(quick_numbers[name])
    assert re.search(r"\d", text)
    assert not re.search(r"\b(?:nan|inf)\b", text, re.IGNORECASE)


@pytest.mark.parametrize("name", SCRIPTS)
def test_page_states_how_it_was_made(scripts, quick_numbers, name):
    """Command, package version, commit and machine, in the header of the page."""
    import sim

    N = quick_numbers[name]
    text = scripts[name].TEMPLATES.render(N)
    head = text.split("\n\n")[1]
    # the command, with --quick when the page was made by a quick analysis
    assert re.search(f"`{re.escape(scripts[name].COMMAND)}(?: --quick)?`", head)
    assert f"validation/{name}.py" in scripts[name].COMMAND
    assert f"`sim` {sim.__version__}" in head
    assert re.search(r"commit `(?:[0-9a-f]{12}|unknown)`", head)
    assert f"{N['cpu']}, {N['cores']} cores" in head and N["cores"] >= 1


def test_thesis_values_are_named_constants(scripts):
    """Table 4-2's values are data of the analysis, not digits of the prose."""
    for name in ("protocol_report", "steady_report"):
        mod = scripts[name]
        assert mod.PREDICTED == {23: 0.93, 30: 0.44, 48: 0.18}
        assert mod.MEASURED == {23: 0.78, 30: 0.44, 48: 0.39}
        assert "0.93" not in "".join(t for _w, t in mod.TEMPLATES.texts())


@pytest.mark.quick_page("thesis_physics.md")
def test_quick_protocol_report_has_the_thesis_rows(scripts, quick_numbers):
    text = scripts["protocol_report"].TEMPLATES.render(quick_numbers["protocol_report"])
    assert re.search(r"^\| 30 \| 0\.44 \| 0\.44 \| 0\.4\d\d \| 0\.4\d\d \|", text, re.M)


# ----------------------------------------------------------------------------- the checks can fail
def _broken(templates, report=None, items=None):
    """A copy of ``templates`` with some blocks or row templates replaced."""
    new_report = list(templates.report)
    for i, text in (report or {}).items():
        new_report[i] = text
    return type(templates)(new_report, dict(templates.items, **(items or {})), templates.not_numbers)


@pytest.mark.parametrize("name", SCRIPTS)
@pytest.mark.parametrize("typed", ["about 5 times", "in 3 of 4 runs", "x1.5", "1e-8 m", "{flag:5 runs|none}"])
def test_a_typed_number_is_found(scripts, name, typed):
    templates = scripts[name].TEMPLATES
    last = len(templates.report) - 1
    broken = _broken(templates, report={last: templates.report[last] + " " + typed})
    assert [w for w, _t, _n in broken.typed()] == [f"REPORT[{last}]"]
    item = next(iter(templates.items))
    assert _broken(templates, items={item: templates.items[item] + typed}).typed() != []


@pytest.mark.parametrize("name", SCRIPTS)
def test_an_unused_number_is_found(scripts, quick_numbers, name):
    assert scripts[name].TEMPLATES.unused(dict(quick_numbers[name], spare=1.0)) == {"spare"}
    # and a block dropped from the report leaves its numbers unused
    templates = scripts[name].TEMPLATES
    dropped = _broken(templates, report={len(templates.report) - 1: "The end."})
    assert dropped.unused(quick_numbers[name]) != set()


@pytest.mark.parametrize("name", SCRIPTS)
def test_a_digit_written_by_no_field_is_found(scripts, quick_numbers, name):
    """A number typed into a row template shows in the rendered report."""
    templates = scripts[name].TEMPLATES
    row = next(k for k, v in templates.items.items() if "{" in v and k not in ("tree_clean", "tree_modified"))
    broken = _broken(templates, items={row: templates.items[row] + " (7 runs)"})
    assert any("7 runs" in where for where in broken.untyped_digits(quick_numbers[name]))


@pytest.mark.parametrize("text, expected", [
    ("the median fell in 5 of 6 runs", ["5", "6"]),
    ("20-40 times more", ["20", "40"]),
    ("x1.5-1.6 the base, 1e-8", ["1.5", "1.6", "1", "8"]),
    ("Eq. 4-26, Eq. (6-16)'s text, Figs. 4-5..4-7, Sec. 4.4, Table 6-1, Ch. 5, w^2, kg/m^3, python3", []),
])
def test_names_are_not_numbers(report_template, text, expected):
    assert report_template.Templates([]).typed_numbers(text) == expected


def test_formatting_values(report_template):
    rt = report_template
    assert f"{rt.Span(0.45, 0.59):.2f}" == "0.45-0.59"
    assert f"{rt.Span(-1.0, 2.0):+.0f}" == "-1 to +2"
    assert f"{rt.Span(30.0, 30.0):.0f}" == "30"
    assert f"{rt.Seq([3.5, 4.8], sep=' / '):.1f}" == "3.5 / 4.8" and f"{rt.Seq([]):g}" == "none"
    assert f"{rt.Named('r20', 893.2, ' kg/m^3'):.0f}" == "r20 893 kg/m^3"
    assert f"{rt.Pick(True):yes|no}" == "yes" and f"{rt.Pick(False):yes|no}" == "no"
    t = rt.Templates(["{rows}"], {"row": "| {a:d} |"})
    assert t.render({"rows": rt.each([{"a": 1}, {"a": 2}], "row")}) == "| 1 |\n| 2 |\n"


@pytest.mark.quick_page("work_precision.md")
def test_a_quick_run_states_the_speed_goal_but_does_not_judge_it(scripts):
    """The goal ratio is a ratio of wall times: a quick run (CI, a shared machine) says whether it was met
    and still passes; a full run fails on it (the orders of the methods are judged in both)."""
    mod = scripts["work_precision"]
    res = quick_page("work_precision.md").result
    slow = dict(res, a_targets=[dict(t, ratio=0.5 * mod.GOAL_RATIO) for t in res["a_targets"]])
    assert mod.verdict(dict(slow, quick=True))[0] is mod.verdict(dict(res, quick=True))[0] is True
    assert mod.verdict(dict(slow, quick=False))[0] is False
    text = mod.TEMPLATES.render(mod.numbers(slow))
    assert "short of the" in text
