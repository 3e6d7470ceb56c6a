"""The DEM-calibrated compaction rate law (``model.consolidation = "compaction"``; the law and its
calibration: :mod:`sim.model.compaction`).

Kernel phases. Before the springs' forces, each closure grows by the step's share of the
closure rate the law set at its last update, ``crate`` (m per cycle), applied through a
first-order filter of one cycle (``cvel``: the closure's velocity never jumps, which would
shock a stiff spring); after them, each spring's largest and smallest force since the last
update (``fmax``, ``fmin``) and the elastic energy its increments release at fixed positions
(``freed``, folded into ``acc.cons`` at each record). Once per drive cycle the rate law
(:func:`update`) turns each spring's cyclic stress ratio X = (f_max - f_min) / (2 sigma_ref)
into the rate of the next cycle: tau = tau0 exp(X0 / X) (``knight-rate``: tau = tau0 and
the rate B exp(-X0 / X) of the logarithm), the reachable densest state q_max (1 - exp(-X /
X1)), B scaled by min(1, (eps / eps_ref)^n) of the layer's cyclic strain amplitude eps (with
``flight_ref``: eps of the contact-held cycle, and at least min(1, open / flight_ref) of the share
of the cycle the spring was open, counted in ``slack`` and ``nstep``); the
kinetics' closed form advances the closure by cycles / tau of reduced age (:func:`compacted`).
"""

import math
import sys
from collections import namedtuple

import numpy as np

from sim.core.jit import jit
from sim.errors import SceneError
from sim.model.compaction import CALIBRATION, KINETICS, drive_ratio_note, reference_stress
from sim.model.laws.registry import Filled, law_from_module

NAME = "compaction"
State = namedtuple("State", [
    "fmax",   # Pa, largest and smallest force of each spring since the last update
    "fmin",
    "crate",  # m per drive cycle, closure rate of each spring set by the last update
    "cvel",   # m per drive cycle, the applied closure rate: crate low-pass filtered over one cycle
    "freed",  # J/m^2, elastic energy each spring's increments released since the last fold into acc.cons
    "dq",     # m, each spring's closure increment of the present step
    "slack",  # steps since the last update at which the spring carried no compression (f <= 0)
    "nstep",  # steps since the last update
])
Acc = namedtuple("Acc", [])
Const = namedtuple("Const", [
    "closure_max",  # m, densest closure of each spring, q_max
    "thickness",    # m, initial layer thickness
    "sref",         # Pa, static stress the stress ratio is taken against
])
Params = namedtuple("Params", [
    "tau0",        # cycles, time scale at infinite stress ratio
    "x0",          # activation stress ratio X0
    "x1",          # saturation stress ratio X1 of the reachable densest state (0: none)
    "shape",       # B (knight) or beta (stretched)
    "kinetics",    # int: 0 knight (inverse logarithmic), 1 stretched exponential, 2 knight-rate
    "strain_ref",  # reference cyclic strain amplitude eps_ref (0: off)
    "strain_exponent",  # exponent n of the strain amplitude factor min(1, (eps / eps_ref)^n)
    "flight_ref",  # reference open fraction of the flight factor min(1, slack / flight_ref) (0: off)
])
Tables = namedtuple("Tables", [])
#: the rows of the packed state and constants, as the kernel phases index them
FMAX, FMIN, CRATE, CVEL, FREED, DQ, SLACK, NSTEP = range(len(State._fields))
QMAX, THICKNESS, SREF = range(len(Const._fields))
UPDATE_EVERY = "cycle"
#: the closure accumulates from cycle to cycle at a rate that changes slowly: long holds may be
#: cycle-jumped (sim.cycles)
CYCLE_JUMPING = True


def compaction_strain(scene):
    """Densest state of the compaction law as a layer strain q_max / h (see sim.model.compaction)."""
    comp = scene.section("compaction")
    if "max_strain" in comp:
        return comp["max_strain"]
    rho_max = scene.get("material.max_bulk_density")
    if rho_max is not None:
        return 1.0 - scene.get("material.bulk_density") / rho_max
    phi0 = scene.get("material.bulk_density") / scene.get("material.particle_density")
    strain = 1.0 - phi0 / comp["densest_fraction"]
    if strain <= 0.0:
        raise SceneError(f"`compaction.densest_fraction` must exceed the bed's initial solid fraction {phi0:.4g} "
                         f"(bulk_density / particle_density), got {comp['densest_fraction']:g}",
                         key="compaction.densest_fraction", source=scene.source)
    return strain


def fill(ctx):
    """Densest closures, reference stresses and the rate parameters of a scene's ``[compaction]``."""
    scene, chain = ctx.scene, ctx.chain
    comp = {**CALIBRATION, **scene.section("compaction")}
    params = {"tau0": float(comp["tau0"]), "x0": float(comp["x0"]), "x1": float(comp["x1"]),
              "shape": float(comp["shape"]), "kinetics": KINETICS[comp["kinetics"]],
              "strain_ref": float(comp["strain_ref"]), "strain_exponent": float(comp["strain_exponent"]),
              "flight_ref": float(comp["flight_ref"])}
    const = {"closure_max": chain.thickness * compaction_strain(scene), "thickness": chain.thickness.copy(),
             "sref": reference_stress(scene, chain)}
    n = ctx.n
    note = drive_ratio_note(chain, ctx.f_drive)
    return Filled(const=const, params=params, state={"fmax": np.full(n, -np.inf), "fmin": np.full(n, np.inf)},
                  notes=[note] if note else [])


@jit(inline="always")
def pre_at(rows, crows, lp, closure, dn, i):
    """Spring i's closure increment of the step, applied (and kept in row ``DQ`` for :func:`post_at`)."""
    cvel = rows[CVEL, i] + (rows[CRATE, i] - rows[CVEL, i]) * dn
    rows[CVEL, i] = cvel
    dq = cvel * dn
    rows[DQ, i] = dq
    closure[i] += dq


@jit(inline="always")
def pre(rows, crows, lp, closure, dn):
    """The step's closure increments, applied (:func:`pre_at` over the springs)."""
    for i in range(closure.size):
        pre_at(rows, crows, lp, closure, dn, i)


@jit(inline="always")
def released(dq, f, stiff):
    """Elastic energy a closure increment dq releases at fixed positions: dq (f_before + f_after) / 2.

    Exact for a spring compressed before and after; one open after it releases nothing
    (the neglected part, at most f_before^2 / 2s, is second order in dq). Written without
    a branch (the product with the comparison): a branch here mispredicts in flight.
    """
    return dq * (f + 0.5 * stiff * dq) * (f > 0.0)


@jit(inline="always")
def post_at(rows, crows, lp, f, stiffness, i):
    """Spring i's released energy, force extremes and open steps, with its new force ``f``."""
    rows[FREED, i] += released(rows[DQ, i], f, stiffness)
    if f > rows[FMAX, i]:
        rows[FMAX, i] = f
    if f < rows[FMIN, i]:
        rows[FMIN, i] = f
    if lp.flight_ref > 0.0:  # the open steps, for the flight factor (a constant branch: off costs nothing)
        rows[NSTEP, i] += 1.0
        rows[SLACK, i] += 1.0 * (f <= 0.0)


@jit(inline="always")
def post(rows, crows, lp, fs, stiff):
    """Each spring's released energy and force extremes, with its new force ``fs`` (:func:`post_at`)."""
    for i in range(fs.size):
        post_at(rows, crows, lp, fs[i], stiff[i], i)


@jit(inline="always")
def fold(rows, cons):
    """The springs' released energies into the running total ``cons[0]``, and restart them."""
    total = 0.0
    for i in range(rows.shape[1]):
        total += rows[FREED, i]
        rows[FREED, i] = 0.0
    cons[0] += total


@jit(inline="always")
def compacted(kinetics, shape, q, qmax, da):
    """Closure after ``da`` more units of reduced age, from closure q (m) below qmax (m).

    The closed form of the kinetics at constant drive is advanced exactly: knight
    (0), q = qmax (1 - 1 / (1 + B ln(1 + a))), whose reduced age a is recovered from q
    as L = ln(1 + a) = q / (B (qmax - q)) and advanced as L + ln(1 + da e^-L) (no
    overflow near qmax); stretched (1), q = qmax (1 - exp(-a^beta)). Never above qmax.
    """
    if kinetics == 0:
        el = q / (shape * (qmax - q))
        el += math.log1p(da * math.exp(-el))
        return qmax * (1.0 - 1.0 / (1.0 + shape * el))
    a = (-math.log1p(-q / qmax)) ** (1.0 / shape) + da
    return -qmax * math.expm1(-(a ** shape))


@jit(inline="always")
def _rate(p, span, sref, q, qmax, stiff, thickness, cycles, open_fraction):
    """Closure rate (m per cycle) of one spring for the next cycle (module doc); 0 when it cannot close.

    ``open_fraction``: the share of the last cycle's steps at which the spring carried no compression."""
    ratio = 0.5 * span / sref
    expo = p.x0 / ratio
    if p.x1 > 0.0:  # the densest state this drive can reach
        qmax *= -math.expm1(-ratio / p.x1)
    if expo > 700.0 or q >= qmax:
        return 0.0
    amp = 1.0
    if p.strain_ref > 0.0:  # the layer's cyclic strain amplitude against the reference (HCA's f_ampl)
        half = 0.5 * span
        if p.flight_ref > 0.0:  # the contact-held cycle's strain: a landing's overshoot is the flight's
            half = min(half, sref)
        amp = min(1.0, (half / (stiff * thickness * p.strain_ref)) ** p.strain_exponent)
        if p.flight_ref > 0.0:  # the flight's rearrangement, whatever the stiffness
            amp = max(amp, min(1.0, open_fraction / p.flight_ref))
    if p.kinetics == 2:  # knight-rate: knight's form, the activation on its rate B, tau = tau0
        new = compacted(0, amp * p.shape * math.exp(-expo), q, qmax, cycles / p.tau0)
    elif p.kinetics == 0:  # the activation on the time scale
        new = compacted(0, amp * p.shape, q, qmax, cycles / (p.tau0 * math.exp(expo)))
    else:  # stretched: the amplitude factor on the rate
        new = compacted(1, p.shape, q, qmax, amp * cycles / (p.tau0 * math.exp(expo)))
    return new - q if new > q else 0.0


@jit(inline="always")
def update(b, cycles, unilateral):
    """The rate law over the last ``cycles`` drive cycles: each spring's rate for the next; the extremes restart."""
    s, ls, lc, p = b.state, b.law.state, b.law.const, b.law.params
    for i in range(s.x.size):
        span = ls.fmax[i] - ls.fmin[i]
        ls.fmax[i] = -math.inf
        ls.fmin[i] = math.inf
        ls.crate[i] = 0.0
        open_fraction = ls.slack[i] / max(ls.nstep[i], 1.0)
        ls.slack[i] = 0.0
        ls.nstep[i] = 0.0
        if span > 0.0:
            ls.crate[i] = _rate(p, span, lc.sref[i], s.closure[i], lc.closure_max[i], s.stiff[i],
                                lc.thickness[i], cycles, open_fraction)


# ---------------------------------------------------------------------------------------
# numpy twin


def ref_pre(b, dn):
    """Closure increments of the step (before the springs), applied and kept."""
    s = b.law.state
    s.cvel[:] += (s.crate - s.cvel) * dn
    s.dq[:] = s.cvel * dn
    b.state.closure[:] += s.dq


def ref_post(b, f):
    s, dq = b.law.state, b.law.state.dq
    s.freed[:] += dq * (f + 0.5 * b.state.stiff * dq) * (f > 0.0)
    np.maximum(s.fmax, f, out=s.fmax)
    np.minimum(s.fmin, f, out=s.fmin)
    if b.law.params.flight_ref > 0.0:
        s.nstep[:] += 1.0
        s.slack[:] += f <= 0.0


def ref_fold(b):
    """The springs' released energies into the running total, in layer order as the kernel."""
    b.acc.cons[0] += sum(b.law.state.freed.tolist())
    b.law.state.freed[:] = 0.0


def ref_update(b, cycles, unilateral, z_next):
    s, ls, lc, p = b.state, b.law.state, b.law.const, b.law.params
    span = ls.fmax - ls.fmin
    open_fraction = ls.slack / np.maximum(ls.nstep, 1.0)
    ls.fmax[:], ls.fmin[:], ls.crate[:], ls.slack[:], ls.nstep[:] = -np.inf, np.inf, 0.0, 0.0, 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        expo = p.x0 / (0.5 * span / lc.sref)
    qlim = lc.closure_max.copy()
    if p.x1 > 0.0:
        with np.errstate(divide="ignore", invalid="ignore"):
            qlim = qlim * -np.expm1(-(0.5 * span / lc.sref) / p.x1)
    live = np.nonzero((span > 0.0) & (expo <= 700.0) & (s.closure < qlim))[0]
    q, qmax = s.closure[live], qlim[live]
    amp = np.ones(live.size)
    if p.strain_ref > 0.0:  # cyclic strain amplitude against the reference, to the exponent, at most 1
        half = 0.5 * span[live]
        if p.flight_ref > 0.0:  # capped at the static stress; the flight factor beside it
            half = np.minimum(half, lc.sref[live])
        amp = np.minimum(1.0, (half / (s.stiff[live] * lc.thickness[live] * p.strain_ref)) ** p.strain_exponent)
        if p.flight_ref > 0.0:
            amp = np.maximum(amp, np.minimum(1.0, open_fraction[live] / p.flight_ref))
    if p.kinetics == 2:  # knight-rate: knight's form, the activation on its rate B, tau = tau0
        shape, da = amp * p.shape * np.exp(-expo[live]), cycles / p.tau0
    elif p.kinetics == 0:  # the activation on the time scale
        shape, da = amp * p.shape, cycles / (p.tau0 * np.exp(expo[live]))
    else:  # stretched: the amplitude factor on the rate
        shape, da = p.shape, amp * cycles / (p.tau0 * np.exp(expo[live]))
    if p.kinetics in (0, 2):
        el = q / (shape * (qmax - q))
        el = el + np.log1p(da * np.exp(-el))
        new = qmax * (1.0 - 1.0 / (1.0 + shape * el))
    else:
        a = (-np.log1p(-q / qmax)) ** (1.0 / p.shape) + da
        new = -qmax * np.expm1(-(a ** p.shape))
    ls.crate[live] = np.where(new > q, new - q, 0.0)


LAW = law_from_module(sys.modules[__name__], closes=True, amplitude=False)
