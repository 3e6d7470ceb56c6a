"""Wedge-in consolidation (Sec. 4.2, 4.3): each pair of adjacent layers closes irreversibly by their
relative vibration amplitude, up to the densest packing, and the spring follows its closure.

Every ``every`` steps (8 times a drive period) the closure of spring i relaxes toward
``|X_i - X_{i+1}|`` (the lock-in amplitudes of the two layers, ``state.amp``), by the factor
``relax = h_update / tau`` (``model.relaxation_time``; 1 at once), capped at the densest packing
of the layer (``model.closure_cap = "layer"``) or on the column total (``"column"``, the thesis'
reading); the spring and theta follow the closure through the table of
:func:`sim.model.consolidation.stiffness_table`. The energy the closure releases at fixed
positions goes to ``acc.cons``. The bottom spring (on the floor) never closes (Appendix A).
"""

import sys
from collections import namedtuple

import numpy as np

from sim.core.jit import jit
from sim.core.kernel import spring_energy, spring_force
from sim.core.vector import energies
from sim.core.vector import spring_forces as forces
from sim.model.consolidation import stiffness_table
from sim.model.laws.registry import Filled, law_from_module, updates_every

NAME = "wedge-in"
State = namedtuple("State", [])
Acc = namedtuple("Acc", [])
Const = namedtuple("Const", [
    "closure_max",  # m, densest-packing closure of each spring
    "thickness",    # m, initial layer thickness
])
Params = namedtuple("Params", [
    "relax",         # closure relaxation per update, h_update / tau (1 = instantaneous)
    "table_step",    # closure-fraction step of the stiffness table
    "column_limit",  # m, total closure allowed with the column cap
    "every",         # int, steps between closure updates
    "column_cap",    # bool, closure capped on the column total (else per layer)
    "stiffening",    # bool, stiffness follows the closure (theta_relation != fixed)
])
Tables = namedtuple("Tables", [
    "stiffness",  # (K,) N/m per m^2 against the closure fraction
    "theta",      # (K,) deg against the closure fraction
])


def fill(ctx):
    """The densest closures, the table and the update rate of a scene."""
    from sim.errors import SceneError

    chain, m = ctx.chain, ctx.scene.section("model")
    rho_max = chain.material.get("max_bulk_density")
    if rho_max is None:
        raise SceneError("consolidation needs `material.max_bulk_density` or `material.particle_density`",
                         key="material.max_bulk_density", source=ctx.scene.source)
    closure_max = chain.thickness * (1.0 - chain.material["bulk_density"] / rho_max)
    column_limit = float(np.sum(closure_max))
    # closures are on the n-1 pairs of layers (Appendix A): the bottom one never closes
    limit = column_limit if m["closure_cap"] == "column" else float(np.sum(closure_max[:-1]))
    stiff_t, theta_t, table_step = stiffness_table(chain, m["theta_relation"])
    every = updates_every(ctx.f_drive, ctx.dt, 8.0)
    tau = m["relaxation_time"]
    params = {"relax": 1.0 if tau <= 0 else min(1.0, every * ctx.dt / tau), "table_step": float(table_step),
              "column_limit": column_limit, "every": every, "column_cap": m["closure_cap"] == "column",
              "stiffening": m["theta_relation"] != "fixed"}
    return Filled(const={"closure_max": closure_max, "thickness": chain.thickness.copy()}, params=params,
                  tables={"stiffness": np.ascontiguousarray(stiff_t), "theta": np.ascontiguousarray(theta_t)},
                  settlement_limit=limit)


@jit(inline="always")
def _closure_scale(s, c, p, n):
    """Growth factor of this update: the relaxation rate, cut so the column total stays within its cap."""
    grow_total = 0.0
    total = 0.0
    for i in range(n - 1):
        total += s.closure[i]
        target = abs(s.amp[i] - s.amp[i + 1])
        if target > s.closure[i]:
            grow_total += p.relax * (target - s.closure[i])
    total += s.closure[n - 1]
    room = p.column_limit - total
    if room <= 0.0:
        return 0.0
    if grow_total > room:
        return p.relax * room / grow_total
    return p.relax


UPDATE_EVERY = "steps"


@jit(inline="always")
def update(b, cycles, unilateral):
    """The closure update at the new positions, every ``every`` steps (module doc)."""
    s, c, lc, p, t = b.state, b.const, b.law.const, b.law.params, b.law.tables
    n = s.x.size
    scale = _closure_scale(s, lc, p, n) if p.column_cap else p.relax
    if scale <= 0.0:
        return
    n_table = t.theta.size
    de = 0.0
    for i in range(n - 1):
        target = abs(s.amp[i] - s.amp[i + 1])
        if not p.column_cap and target > lc.closure_max[i]:
            target = lc.closure_max[i]
        if target > s.closure[i]:
            # energy released by this spring: e(before) - e(after), at fixed positions
            gap = s.x[i + 1] - s.x[i]
            f0 = spring_force(c.preload[i], s.stiff[i], gap, s.closure[i], unilateral)
            de += spring_energy(f0, c.preload[i], s.stiff[i], unilateral)
            s.closure[i] += scale * (target - s.closure[i])
            pos = s.closure[i] / lc.thickness[i] / p.table_step
            jt = int(pos)
            if jt >= n_table - 1:
                jt = n_table - 2
            frac = pos - jt
            if frac > 1.0:
                frac = 1.0  # beyond the densest packing (column cap): hold the last value
            if p.stiffening:
                s.stiff[i] = t.stiffness[jt] + frac * (t.stiffness[jt + 1] - t.stiffness[jt])
            s.theta[i] = t.theta[jt] + frac * (t.theta[jt + 1] - t.theta[jt])
            f1 = spring_force(c.preload[i], s.stiff[i], gap, s.closure[i], unilateral)
            de -= spring_energy(f1, c.preload[i], s.stiff[i], unilateral)
    b.acc.cons[0] += de


# ---------------------------------------------------------------------------------------
# numpy twin


def ref_update(b, cycles, unilateral, z_next):
    """Wedge-in closure toward the amplitude differences, the table's stiffness, the released energy."""
    c, s, lc, p, t = b.const, b.state, b.law.const, b.law.params, b.law.tables
    target = np.abs(s.amp[:-1] - s.amp[1:])
    if not p.column_cap:
        target = np.minimum(target, lc.closure_max[:-1])
    idx = np.nonzero(target > s.closure[:-1])[0]
    if not idx.size:
        return
    scale = p.relax
    if p.column_cap:
        room = p.column_limit - sum(s.closure.tolist())
        total = sum((p.relax * (target[idx] - s.closure[idx])).tolist())
        scale = 0.0 if room <= 0.0 else (p.relax * room / total if total > room else scale)
    if scale <= 0.0:
        return
    vzero = np.zeros(s.x.size)
    f0 = forces(s.x, z_next, c.preload, s.stiff, s.closure, unilateral)
    e0 = energies(s.x, vzero, vzero, f0, c.mass, c.weight, c.preload, s.stiff, unilateral)[1]
    s.closure[idx] += scale * (target[idx] - s.closure[idx])
    pos = s.closure[idx] / lc.thickness[idx] / p.table_step
    j = np.minimum(pos.astype(np.int64), t.theta.size - 2)
    frac = np.minimum(pos - j, 1.0)
    if p.stiffening:
        s.stiff[idx] = t.stiffness[j] + frac * (t.stiffness[j + 1] - t.stiffness[j])
    s.theta[idx] = t.theta[j] + frac * (t.theta[j + 1] - t.theta[j])
    f1 = forces(s.x, z_next, c.preload, s.stiff, s.closure, unilateral)
    b.acc.cons[0] += e0 - energies(s.x, vzero, vzero, f1, c.mass, c.weight, c.preload, s.stiff, unilateral)[1]


LAW = law_from_module(sys.modules[__name__], closes=True, amplitude=True)
