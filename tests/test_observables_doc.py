"""docs/observables.md: every observable with its unit, and energy_elastic's reference state checked."""

import re
from pathlib import Path

import numpy as np
import pytest

import sim
from sim.core.observables import LAYER_OBSERVABLES, SCALAR_OBSERVABLES

DOC = Path(__file__).resolve().parents[1] / "docs" / "observables.md"
ROW = re.compile(r"^\| `(?P<name>\w+)` \| (?P<unit>[^|]+) \|", re.M)


def f_potential(x, f, preload, stiffness):
    """The documented energy_elastic: spring energy from the static state plus weight times height.

    x, f : (T, n) displacement (m) and spring force (Pa); the weights are preload differences.
    """
    weight = np.diff(preload, prepend=0.0)
    d = (f - preload) / stiffness
    return (d * (preload + 0.5 * stiffness * d)).sum(axis=1) + (weight * x).sum(axis=1)


def test_every_observable_is_documented_with_its_unit():
    rows = {m["name"]: m["unit"].strip() for m in ROW.finditer(DOC.read_text())}
    assert rows == {**SCALAR_OBSERVABLES, **LAYER_OBSERVABLES}


def test_energy_elastic_reference_state_is_documented():
    text = DOC.read_text()
    assert "**relative to the initial static state**" in text and "goes negative" in text


def test_energy_elastic_is_the_documented_potential_from_the_initial_static_state():
    """Without consolidation: 0 at rest, the formula of the doc at every record, never below W z (floor at z)."""
    r = sim.run("wheat-model-bin-thesis", run__duration=0.3, model__consolidation="none",
                run__record=["displacement", "contact_force"])
    e = r.values["energy_elastic"]
    expected = f_potential(r.values["displacement"], r.values["contact_force"], r.model["preload"],
                           r.model["stiffness"])
    assert e[0] == 0.0
    np.testing.assert_allclose(e, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())
    least = r.model["preload"][-1] * r.values["floor_displacement"]  # the whole weight, shifted with the floor
    assert (e >= least - 1e-9 * np.abs(e).max()).all()
    assert e.min() < 0  # the floor does go below its rest position


def test_energy_elastic_goes_negative_as_the_bed_settles():
    """Wedge-in: the settled layers sit below their initial heights; the potential is that of the doc."""
    r = sim.run("wheat-model-bin-thesis", run__duration=1.0, run__record=["displacement", "contact_force"])
    e = r.values["energy_elastic"]
    expected = f_potential(r.values["displacement"], r.values["contact_force"], r.model["preload"],
                           r.model["stiffness"])
    assert r.settlement > 0 and e[-1] < 0
    # the stiffness grows with the structure angle as the bed consolidates: within 2 %
    assert e[-1] == pytest.approx(expected[-1], rel=2e-2)
