"""Fast check of the YADE cross-check: data loading, one comparison, report numbers finite."""

import importlib.util
import math
import os
import re

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCRIPT = os.path.join(ROOT, "validation", "yade_crosscheck.py")


def _module():
    spec = importlib.util.spec_from_file_location("yade_crosscheck", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def xc():
    pytest.importorskip("h5py")
    mod = _module()
    bins = mod.load_runs()
    if not bins or not any(b["vib"] for b in bins.values()):
        pytest.skip("no stored YADE runs")
    return mod, bins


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


def test_report_numbers_finite():
    path = os.path.join(ROOT, "validation", "report", "yade.md")
    if not os.path.exists(path):
        pytest.skip("report not generated")
    with open(path) as fh:
        text = fh.read()
    assert not re.search(r"\b(nan|inf)\b", text, re.IGNORECASE)
    assert "| r27 |" in text or "| r20 |" in text
