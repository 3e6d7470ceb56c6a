"""A consolidation law written outside ``sim/``: one module (this file) and one registry entry.

The law, "steady creep": each spring closes at a constant rate, ``model.creep_rate`` layer
thicknesses per drive cycle, whatever the vibration, up to the densest packing; it keeps the
drive cycles each spring has seen as its own per-layer state. It goes through the compiled
kernel and the numpy reference exactly as the built-in laws do, and its settlement has a
closed form: each closure is min(rate h N, q_max) after N cycles.
"""

import sys
import types
from collections import namedtuple

import numpy as np
import pytest

from sim.core.jit import jit
from sim.integrate import simulate
from sim.model.laws import LAWS, Filled, law_from_module, register, unregister
from sim.scene.schema import ALL_KEYS
from sim.scene import load_scene
from sim.scene.schema import Key

NAME = "steady-creep"
KEYS = {"model": {"creep_rate": Key("float", "1/cycle", "steady-creep: closure per drive cycle, in layer "
                                    "thicknesses", lo=0.0, hi=1.0)}}
State = namedtuple("State", ["cycles"])
Acc = namedtuple("Acc", [])
Const = namedtuple("Const", ["closure_max", "rate"])
Params = namedtuple("Params", [])
Tables = namedtuple("Tables", [])


def fill(ctx):
    chain = ctx.chain
    q_max = chain.thickness * (1.0 - chain.material["bulk_density"] / chain.material["max_bulk_density"])
    rate = chain.thickness * ctx.scene.get("model.creep_rate")
    return Filled(const={"closure_max": q_max, "rate": rate}, settlement_limit=float(np.sum(q_max)))


CYCLES, = range(len(State._fields))
QMAX, RATE_ROW = range(len(Const._fields))


@jit(inline="always")
def pre_at(rows, crows, lp, closure, dn, i):
    """Spring i's step (the per-spring form, which the absolute dampers' kernel calls inside its loop)."""
    rows[CYCLES, i] += dn
    closure[i] = min(crows[RATE_ROW, i] * rows[CYCLES, i], crows[QMAX, i])


@jit(inline="always")
def pre(rows, crows, lp, closure, dn):
    for i in range(closure.size):
        pre_at(rows, crows, lp, closure, dn, i)


def ref_pre(b, dn):
    ls, lc = b.law.state, b.law.const
    ls.cycles[:] += dn
    b.state.closure[:] = np.minimum(lc.rate * ls.cycles, lc.closure_max)


#: the law with its loop only (this module's ``pre_at`` is not handed over)
LAW = law_from_module(sys.modules[__name__], closes=True, amplitude=False)
LAW.pre_at = None


def _per_spring_module():
    """A second module holding the law with its per-spring phase as well (same keys, new name)."""
    mod = types.ModuleType("steady_creep_per_spring")
    mod.__dict__.update(NAME="steady-creep-at", KEYS={}, State=State, Acc=Acc, Const=Const, Params=Params,
                        Tables=Tables, fill=fill, pre=pre, pre_at=pre_at, ref_pre=ref_pre)
    return mod


LAW_AT = law_from_module(_per_spring_module(), closes=True, amplitude=False)

RATE = 2e-4  # layer thicknesses per cycle: a 0.6 s run at 30 Hz closes 0.36 % of each layer
SETS = ['model.consolidation="steady-creep"', f"model.creep_rate={RATE}", "run.duration=0.6",
        'run.record=["displacement", "consolidation"]']


@pytest.fixture(scope="module")
def registered():
    register(LAW)
    register(LAW_AT)
    assert "model.creep_rate" in ALL_KEYS
    yield LAW
    unregister(LAW_AT.name)
    unregister(NAME)
    assert NAME not in LAWS and LAW_AT.name not in LAWS and "model.creep_rate" not in ALL_KEYS


@pytest.mark.parametrize("reference", ["absolute", "relative"])
def test_a_per_spring_phase_does_what_its_loop_does(registered, reference):
    """``pre_at`` (called inside the springs' loop of the absolute dampers' kernel) and ``pre``
    (the loop the other kernel calls) give the same history, and the reference's."""
    sets = SETS + [f'model.damping_reference="{reference}"']
    _, rec_loop = simulate(load_scene("wheat-model-bin-thesis", sets))
    at = [x.replace('"steady-creep"', f'"{LAW_AT.name}"') for x in sets]
    sim_at, rec_at = simulate(load_scene("wheat-model-bin-thesis", at))
    _, rec_ref = simulate(load_scene("wheat-model-bin-thesis", at), backend="numpy")
    assert sim_at.law is LAW_AT
    for name in ("settlement", "top_displacement", "displacement", "consolidation"):
        scale = np.max(np.abs(rec_ref[name])) or 1.0
        assert np.max(np.abs(rec_at[name] - rec_loop[name])) <= 1e-12 * scale, name
        assert np.max(np.abs(rec_at[name] - rec_ref[name])) <= 1e-12 * scale, name


def test_a_per_spring_phase_needs_its_loop():
    mod = _per_spring_module()
    del mod.pre, mod.ref_pre
    with pytest.raises(ValueError, match="pre_at"):
        law_from_module(mod, closes=True, amplitude=False)


def test_an_outside_law_runs_in_the_compiled_kernel_and_the_reference(registered):
    scene = load_scene("wheat-model-bin-thesis", SETS)
    sim_c, rec_c = simulate(scene)
    sim_r, rec_r = simulate(scene, backend="numpy")
    assert sim_c.variant.law == NAME and sim_c.law is registered
    for name in ("settlement", "top_displacement", "energy_dissipated", "work_input", "displacement",
                 "consolidation"):
        a, b = rec_c[name], rec_r[name]
        scale = np.max(np.abs(b)) or 1.0
        assert np.max(np.abs(a - b)) <= 1e-12 * scale, name
    # the law's own state, advanced by both
    np.testing.assert_allclose(sim_c.bundles.law.state.cycles, sim_r.bundles.law.state.cycles, rtol=1e-12)


def test_an_outside_law_follows_its_closed_form(registered):
    sim, rec = simulate(load_scene("wheat-model-bin-thesis", SETS))
    cycles = sim.bundles.law.state.cycles
    # every spring has seen the drive's cycles (the ramp's frequency is the drive's)
    np.testing.assert_allclose(cycles, 30.0 * sim.step * sim.dt, rtol=1e-9)
    h = sim.chain.thickness
    expected = np.minimum(RATE * h * cycles, sim.bundles.law.const.closure_max)
    np.testing.assert_allclose(sim.state.closure, expected, rtol=1e-12)
    # a record at step n is taken inside step n -> n+1, after that step's closure increment
    t = rec["time"]
    seen = 30.0 * (t + sim.dt)
    closed = np.minimum(RATE * h[None, :] * seen[:, None], sim.bundles.law.const.closure_max[None, :])
    np.testing.assert_allclose(rec["settlement"], closed.sum(axis=1), rtol=1e-9)
    assert rec["settlement"][-1] > 0.0


def test_an_outside_law_declares_its_keys(registered):
    from sim.errors import SceneError

    with pytest.raises(SceneError, match="creep_rate"):
        load_scene("wheat-model-bin-thesis", ['model.consolidation="steady-creep"', "model.creep_rate=2.0"])
