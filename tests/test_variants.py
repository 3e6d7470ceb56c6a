"""Per-scene kernel variants: a component a scene does not use costs nothing and writes nothing.

The kernel is compiled per :class:`sim.core.state.Variant`; these tests check that the
variant follows the scene, that leaving a component out changes nothing else
(bit for bit), and that what is left out is neither allocated nor written.
"""

import h5py
import numpy as np
import pytest

from sim.core.kernel import kernel_for
from sim.core.state import DAMPERS, ENERGY_OBSERVABLES, LAYER_OBSERVABLES, State
from sim.integrate import Simulation, simulate
from sim.scene import load_scene
from sim.scene.schema import RECORDABLE


def _sim(*sets):
    return Simulation(load_scene("wheat-model-bin-thesis", list(sets)))


def test_variant_follows_the_scene():
    v = _sim().variant
    assert DAMPERS[v.damping] == "friction" and v.unilateral and v.law == "wedge-in" and v.est_abs
    assert not (v.relative or v.quadrature or v.est_rel)
    lin = _sim('model.contact="linear"', 'model.damping="none"', 'model.consolidation="none"').variant
    assert DAMPERS[lin.damping] == "none" and lin.law == "none" and not (lin.unilateral or lin.est_abs)
    rel = _sim('model.damping_reference="relative"').variant
    assert rel.relative and rel.est_rel


def test_one_kernel_per_variant():
    sa, sb = _sim(), _sim('model.contact="linear"')
    a, b = sa.variant, sb.variant
    assert kernel_for(a, sa.law) is kernel_for(a, sa.law) and kernel_for(a, sa.law) is not kernel_for(b, sb.law)
    # choices that steer only rare branches are run-time values: the same compiled kernel
    assert _sim('run.record=["displacement"]').variant == a
    assert _sim('model.closure_cap="column"').variant == a


def test_unused_components_allocate_nothing():
    bare = _sim('model.consolidation="none"').bundles
    t = bare.tables
    assert t.modal_a.size == t.quad_force.size == 0
    # no consolidation law: its bundle has no fields at all, and a checkpoint no law blocks
    assert all(len(part) == 0 for part in bare.law)
    assert set(_sim('model.consolidation="none"').checkpoint_arrays()) == {"state", "acc"}
    full = _sim().bundles
    assert full.law.tables.stiffness.size > 0 and full.tables.modal_a.size == 0 and full.tables.quad_force.size == 0


def test_energy_off_changes_nothing_else_and_writes_no_energy(tmp_path):
    on = load_scene("wheat-model-bin-thesis", ["run.duration=1.0", 'run.record=["displacement", "consolidation"]'])
    off = load_scene("wheat-model-bin-thesis", ["run.duration=1.0", 'run.record=["displacement", "consolidation"]',
                                         "run.energy=false"])
    s_on, a = simulate(on)
    s_off, b = simulate(off)
    assert not s_off.variant.energy
    for name in ("settlement", "top_displacement", "displacement", "consolidation"):
        assert np.array_equal(a[name], b[name]), name
    assert not set(ENERGY_OBSERVABLES) & set(b)
    from sim.cli.main import main

    out = tmp_path / "off.h5"
    assert main(["run", "wheat-model-bin-thesis", "-o", str(out), "--quiet", "--set", "run.duration=0.2",
                 "--set", "run.energy=false"]) == 0
    with h5py.File(out, "r") as f:
        assert not set(ENERGY_OBSERVABLES) & set(f["observables"])
        assert "settlement" in f["observables"]


def test_one_registry_of_observables():
    assert RECORDABLE == tuple(LAYER_OBSERVABLES)
    sim = _sim('run.record=["velocity", "structure_angle"]')
    assert sim.bundles.params.record == tuple(n in ("velocity", "structure_angle") for n in LAYER_OBSERVABLES)


def test_checkpoint_of_another_state_layout_is_refused():
    sim = _sim()
    arrays = sim.checkpoint_arrays()
    attrs = dict(sim.checkpoint_attrs(), state_fields=",".join(State._fields[:-1]))
    from sim.errors import HistoryError

    with pytest.raises(HistoryError, match="another version"):
        sim.restore(arrays, 0, attrs)
