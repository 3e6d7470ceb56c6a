"""The page of soft DEM beds driven above their fundamental (validation/above_report.py).

Its analysis runs each stored DEM run's twin with the shipped law and the three wheat protocols
(cycle-jumped; about 20 s in all), so the page is checked as made by ``run_all.py`` from the stored runs: the templates type no number, every
number is used, every digit of the page comes from a field and none is NaN; and the
stored runs are what the page says: each was predicted before it ran with the same bed
(sphere count and fill) as the DEM had, and each still control is a bed at Gamma 0.
"""

import re

import pytest

from conftest import quick_page

pytestmark = pytest.mark.quick_page("above.md")


@pytest.fixture(scope="module")
def page():
    made = quick_page("above.md")
    assert made.code == 0
    return made.module, made.result, made.numbers


def test_the_templates_type_no_number(page):
    assert page[0].TEMPLATES.typed() == []


def test_every_number_is_used_and_every_digit_comes_from_a_field(page):
    mod, _, numbers = page
    assert mod.TEMPLATES.unused(numbers) == set()
    assert mod.TEMPLATES.untyped_digits(numbers) == []
    assert not re.search(r"\b(?:nan|inf)\b", mod.TEMPLATES.render(numbers), re.IGNORECASE)


def test_each_soft_run_was_predicted_on_the_bed_it_had(page):
    _, res, _ = page
    assert res["rows"]
    for r in res["rows"]:
        p, run = r["prediction"], r["run"]
        assert p is not None, run["name"]
        # the run measures the deposit's surface again when it starts: 1-32 um from the deposit's last record
        assert p["count"] == run["count"] and p["fill"] == pytest.approx(run["fill"], abs=1e-4)


def test_the_soft_beds_are_driven_above_their_fundamental_and_held_still_at_rest(page):
    _, res, _ = page
    assert all(r["run"]["frequency"] > r["twin"]["f1"] for r in res["rows"] if r["run"]["young"] < 5e4)
    assert res["stills"] and all(s["gamma"] == 0.0 for s in res["stills"])
