"""validation/sweep_report.py: the sweep page (map, uncertainty band, cost estimate) from the analysis of
the quick page that tests/test_run_all.py checks (made once per session by ``quick_page``)."""

import os

import numpy as np
import pytest

from conftest import quick_page

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


pytestmark = pytest.mark.quick_page("sweep.md")


@pytest.fixture(scope="module")
def mod():
    return quick_page("sweep.md").module


@pytest.fixture(scope="module")
def res():
    return quick_page("sweep.md").result


def test_every_point_ran_and_the_band_is_ordered(mod, res):
    assert mod.verdict(res)
    assert len(res["map"]["points"]) == res["n_amps"] * res["n_freqs"]
    lo, med, hi = np.percentile(res["curves"], [5, 50, 95], axis=0)
    assert np.all(lo <= med) and np.all(med <= hi)
    # the protocol curve rises with the amplitude step and stops at the column limit (30 mm)
    assert np.all(np.diff(med) >= -1e-12) and med[-1] == pytest.approx(0.030, rel=1e-3)


def test_the_samples_are_the_sweeps_draws(mod, res):
    k = [p["parameters"]["material.unit_area_rigidity"] for p in res["band"]["points"]]
    assert len(set(k)) == res["samples"] and abs(np.mean(k) / res["k_a"] - 1) < 3 * mod.K_A_SD


def test_templates_and_numbers(mod, res):
    N = mod.numbers(res)
    assert mod.TEMPLATES.typed() == []
    assert mod.TEMPLATES.unused(N) == set()
    assert mod.TEMPLATES.untyped_digits(N) == []
    text = mod.TEMPLATES.render(N)
    assert "Regenerate with `python3 validation/sweep_report.py --quick`" in text
