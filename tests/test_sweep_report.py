"""validation/sweep_report.py: the sweep page (map, uncertainty band, cost estimate) from a quick analysis."""

import os

import numpy as np
import pytest

from conftest import validation_script

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture(scope="module")
def mod():
    return validation_script("sweep_report")


@pytest.fixture(scope="module")
def res(mod, tmp_path_factory, monkeypatch_module):
    folder = tmp_path_factory.mktemp("report")
    monkeypatch_module.setattr(mod, "report_path", lambda name: str(folder / name))
    return mod.analyse(quick=True)


@pytest.fixture(scope="module")
def monkeypatch_module():
    mp = pytest.MonkeyPatch()
    yield mp
    mp.undo()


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
