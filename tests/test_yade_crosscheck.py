"""Fast check of the YADE cross-check: data loading, one comparison, and a report whose
every number comes from the analysis (no number typed into the templates)."""

import math
import os
import re

import numpy as np
import pytest

from conftest import validation_script

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCRIPT = os.path.join(ROOT, "validation", "yade_crosscheck.py")
#: layered runs of the render test: short, the report's shape does not depend on it
SHORT = 0.05  # s
OPEN, CLOSE = "\x00", "\x01"


def _module():
    return validation_script("yade_crosscheck")


@pytest.fixture(scope="module")
def mod():
    return _module()


@pytest.fixture(scope="module")
def xc(mod):
    pytest.importorskip("h5py")
    bins = mod.load_runs()
    if not bins or not any(b["vib"] for b in bins.values()):
        pytest.skip("no stored YADE runs")
    return mod, bins


@pytest.fixture(scope="module")
def rendered(xc):
    """The analysis of the stored runs (short layered runs), its numbers and the report
    rendered plainly and with every field's text marked."""
    mod, bins = xc
    numbers = mod.numbers(mod.analyse(bins, duration=SHORT), elapsed=1.0)
    return (mod, numbers, mod.render(numbers),
            mod.render(numbers, mark=lambda text: OPEN + text + CLOSE))


def test_loading(xc):
    mod, bins = xc
    for name, entry in bins.items():
        assert entry["vib"], name
        for run in entry["vib"]:
            a = run["attrs"]
            assert a["settlement"] > 0
            assert a["bulk_density_after"] > a["bulk_density_before"]
            t, s = run["obs"]["settlement"]
            assert t.shape == s.shape and len(t) > 10
        assert mod.densest(entry) >= max(r["attrs"]["bulk_density_before"] for r in entry["vib"])


def test_one_comparison(xc):
    mod, bins = xc
    entry = next(iter(bins.values()))
    run = entry["vib"][0]
    res = mod.run_layered(run, mod.densest(entry), "base")
    assert math.isfinite(res["final"]) and res["final"] > 0
    assert math.isfinite(res["rel_error"])
    # the floor-driven chain settles about half the floor amplitude, far below the DEM
    assert res["final"] < run["attrs"]["amplitudes"][0] < run["attrs"]["settlement"]
    assert 50.0 < res["theta_start"] <= res["theta_end"] < 60.0
    P = mod.pressure_profiles(run, "before")
    for key in ("dem", "janssen_rankine", "janssen_dem", "janssen_mob"):
        assert np.all(np.isfinite(P[key])) and np.all(P[key] > 0)
    assert np.isclose(mod.janssen([0.05], 800.0, 0.05, 0.6, mu=0.0)[0], 0.6 * 800.0 * mod.G * 0.05)
    assert math.isfinite(mod.eq426(run["attrs"]["bulk_density_after"]))


def test_templates_type_no_number(mod):
    """The templates' own words (literal text and word choices) hold no number: every
    number of the report is a field filled from the analysis."""
    typed = [(where, text, mod.typed_numbers(text)) for where, text in mod.template_texts()]
    assert [t for t in typed if t[2]] == []


@pytest.mark.parametrize("text, expected", [
    ("the median fell in 5 of 6 runs", ["5", "6"]),
    ("20-40 times more", ["20", "40"]),
    ("x1.5-1.6 the base", ["1.5", "1.6"]),
    ("Eq. 4-26 at w^2, K = 1 - sin phi, R_h = D/4, zeta_1, Ch. 5, Table 4-1", []),
])
def test_typed_numbers_finds_numbers_not_names(mod, text, expected):
    assert mod.typed_numbers(text) == expected


def test_every_number_of_the_report_is_a_field(rendered):
    """Rendered from the stored runs, the report's numbers all come from fields: with the
    fields' text cut out, no number is left (names such as Eq. 4-26 aside)."""
    mod, _numbers, plain, marked = rendered
    assert marked.replace(OPEN, "").replace(CLOSE, "") == plain
    words = re.sub(f"{OPEN}[^{OPEN}{CLOSE}]*{CLOSE}", "", marked)
    assert OPEN not in words and CLOSE not in words
    left = [(m.start(), words[max(0, m.start() - 40):m.end() + 10]) for m in
            re.finditer(r"\d", mod.NOT_NUMBERS.sub(lambda n: "#" * len(n.group()), words))]
    assert left == []
    assert re.search(r"\d", plain)  # and the numbers are there


def test_numbers_are_what_the_report_uses(rendered):
    """Every number of the analysis dict appears in the report (none computed in vain)."""
    mod, numbers, _plain, _marked = rendered
    assert set(numbers) - mod.template_fields() == set()


def test_report_tables_have_one_row_per_run(rendered, xc):
    """Settlement, best case, structure angle, Ch. 5 wall pressure and cost: one row per stored run in each."""
    _mod, bins = xc
    plain = rendered[2]
    for name, entry in bins.items():
        rows = re.findall(rf"^\| {name} \| [\d.]+ \|", plain, re.M)
        assert len(rows) == 5 * len(entry["vib"]), name
        pressure = re.findall(rf"^\| {name} \| (?:at rest|after Gamma [\d.]+) \|", plain, re.M)
        assert len(pressure) == 1 + len(entry["vib"]), name


def test_report_numbers_finite():
    path = os.path.join(ROOT, "validation", "report", "yade.md")
    if not os.path.exists(path):
        pytest.skip("report not generated")
    with open(path) as fh:
        text = fh.read()
    assert not re.search(r"\b(nan|inf)\b", text, re.IGNORECASE)
    assert "| r27 |" in text or "| r20 |" in text
