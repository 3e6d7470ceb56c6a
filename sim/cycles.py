"""Cycle-jumping for long holds (``run.cycle_jumping``): step a few cycles, extrapolate the slow ones.

A hold of the thesis' protocol is 900 s of a steady sine (27,000 cycles at 30 Hz). Within
a hold the chain settles into its periodic steady state within a few cycles, and what
still changes from cycle to cycle is slow: the closures of the consolidation law, the
structure angle and stiffness, the law's own state, the settlement and the energy sums.
High-cycle accumulation models treat such a process in the cycle count N instead of time
(Niemunis, Wichtmann & Triantafyllidis 2005): the cycles are resolved only where needed
and the slow state is integrated in N between them. Here:

1. at the same drive phase once per cycle (a *cycle boundary*) the slow state is sampled:
   each spring's closure, structure angle and stiffness, and the work, dissipation and
   consolidation energy sums (:meth:`CycleJumper.slow`). The fast state (displacements,
   velocities, damper forces, estimators, the law's per-cycle extremes) is periodic at
   a fixed phase and is not extrapolated; it is shifted by the settlement the
   extrapolated closures give each layer, so every spring keeps its force;
2. its change over :data:`MEASURE_CYCLES` fully stepped cycles, per cycle, is the rate
   r_a (several cycles: the settlement of a bed whose layers lift off and land grows by
   uneven steps from one cycle to the next; a hold whose rate stays noisier than the
   tolerance doubles its window, up to :data:`MAX_MEASURE_CYCLES`);
3. a jump of N cycles adds N r_a to the slow state and advances the step counter by N
   periods (the drive is a function of the step, so it continues at the same phase);
4. :data:`MEASURE_CYCLES` cycles are then stepped in full: their rate r_b gives the
   error estimate of the jump, ``e = N |r_b - r_a| / 2`` (explicit Euler against the
   trapezoidal rule, on the settlement). ``e <= rtol N |r_a| + ATOL`` (``rtol`` =
   ``run.cycle_jumping_tol``, relative to what the jump added) accepts it and applies
   the trapezoidal correction ``N (r_b - r_a) / 2``; otherwise the state before the jump
   is restored and N shrinks (a rejected jump of the fewest cycles, :data:`MIN_CYCLES`,
   is followed by :data:`HOLD_OFF_CYCLES` boundaries stepped in full: the fast start of
   a hold is stepped, not jumped). N changes by ``0.9 sqrt(tol / e)`` within [0.2, 2]
   per jump, at most :data:`MAX_CYCLES` (longer jumps let the error estimate miss the
   slow change of the fast state).

Where it is valid: a drive of constant amplitude and frequency (a sine after its ramp, a
step of a ``steps`` protocol after its ramp), a consolidation law whose closure accumulates
over cycles (its module sets ``CYCLE_JUMPING = True``: the compaction law; the wedge-in
closure relaxes to its amplitude's target within ``model.relaxation_time`` and has
nothing left to extrapolate in a long hold), the central difference, and a period that
is a whole number of steps (``dt = "auto"`` is fitted to it, :func:`dt_unit`),
so that a jump lands on the same phase. Each hold keeps fully
stepped cycles at its start (:data:`SETTLE_CYCLES`, the ramp's transient) and at its end
(one record interval and a cycle), so that the record at the end of each step of a
protocol is a stepped one. No record is written for the jumped cycles: a jumped history
has gaps in time, and its /run attrs say how many cycles were jumped.

Error: the jump is first order in N, second order with the correction of step 4; the
control bounds the local error estimate of each jump relative to what it adds, so the
accumulated error stays a small fraction of the settlement (measured against full
stepping by ``validation/bench_cycles.py``: 0.2 % on a 120 s hold, 0.01 % on a
13,500 s protocol at the default tolerance).
"""

import math

import numpy as np

from sim.errors import NumericalError, SceneError

#: fully stepped cycles at the start of each hold before the first measured cycle
SETTLE_CYCLES = 5
#: fully stepped cycles over which a rate is measured (before a jump, and after it to verify it):
#: the settlement of a bed whose layers lift off and land grows by uneven steps from cycle to cycle
MEASURE_CYCLES = 4
#: the most cycles a rate is measured over (a hold whose rate stays noisy doubles its window up to this)
MAX_MEASURE_CYCLES = 64
#: the fewest cycles a jump may take (below this stepping is cheaper than the control)
MIN_CYCLES = 2
#: m, the error estimate of a jump accepted whatever its relative size (a hold that hardly settles)
ATOL = 1e-12
#: the most cycles one jump may take
MAX_CYCLES = 400
#: cycles stepped in full after the smallest jump was rejected, before trying again
HOLD_OFF_CYCLES = 10
#: cycles of the first jump of a hold
FIRST_CYCLES = 4
#: ``"auto"`` jumps only in holds of at least this many cycles (a short run keeps every record
#: and gains nothing); ``"on"`` in any hold long enough for one jump
AUTO_MIN_CYCLES = 1000
#: rows of Acc that are extrapolated (running sums); the others are the previous step's
ACC_SLOW = ("work", "diss", "cons")


def dt_unit(scene, excitation):
    """The time that ``dt = "auto"`` is made a whole fraction of (:func:`sim.integrate.choose_dt`):
    the record interval, or, wherever cycle-jumping could run (whatever ``run.cycle_jumping``
    says, so that a run with and one without it step the same chain: a sine or steps drive and a
    consolidation law), a unit T / q that both the drive period T and the record interval are
    whole multiples of (0.5 s at 23 Hz is 11.5 periods: q = 2; q <= 64), so that a jump lands on
    the same phase. Without such a unit, the record interval."""
    ri = scene.get("run.record_interval")
    f = excitation.frequency
    if excitation.kind not in ("sine", "steps") or scene.get("model.consolidation") == "none" or f <= 0.0:
        return ri
    periods = ri * f
    for q in range(1, 65):
        if abs(periods * q - round(periods * q)) <= 1e-9 * max(periods * q, 1.0):
            return 1.0 / (f * q)
    return ri


def period_steps(sim):
    """Steps per drive period when it is a whole number (to 1e-6 of a step), else None."""
    f = sim.excitation.frequency
    if f <= 0.0:
        return None
    p = 1.0 / (f * sim.dt)
    k = round(p)
    return k if k >= 1 and abs(p - k) <= 1e-6 * p else None


def windows(sim, p, min_cycles=0):
    """The step ranges [start, end) of constant drive of at least ``min_cycles`` cycles, each with
    its settle and end reserves taken off."""
    exc = sim.excitation
    out = []
    tail = max(sim.rec_every, p) + p
    for start, hold in zip(exc.starts, exc.holds):
        t0 = start + exc.ramp
        t1 = min(start + exc.ramp + hold, sim.n_steps * sim.dt)
        s0 = math.ceil(t0 / sim.dt - 1e-9) + SETTLE_CYCLES * p
        s1 = math.floor(t1 / sim.dt + 1e-9) - tail
        if s1 - s0 >= max(MIN_CYCLES + 2, min_cycles) * p:
            out.append((int(s0), int(s1)))
    return out


def why_not(sim, whole_period=True):
    """The reason cycle-jumping cannot run on this Simulation, or None when it can (``whole_period``
    False: every condition but a drive period of a whole number of steps)."""
    kind = sim.excitation.kind
    if kind not in ("sine", "steps"):
        return f'it needs a drive of constant amplitude and frequency (a sine or steps), got excitation.type = "{kind}"'
    if sim.law.name == "none":
        return "without a consolidation law nothing accumulates from cycle to cycle (model.consolidation = \"none\")"
    if not getattr(sim.law.module, "CYCLE_JUMPING", False):
        return (f'the consolidation law "{sim.law.name}" does not accumulate over cycles (its module does not declare '
                "CYCLE_JUMPING): the wedge-in closure relaxes to the target its amplitude sets within "
                "model.relaxation_time, so a long hold adds nothing to extrapolate")
    if sim.integrator.name != "central-difference":
        return f'it steps with the central difference, not run.integrator = "{sim.integrator.name}"'
    if whole_period and period_steps(sim) is None:
        return (f"the drive period is not a whole number of steps (dt = {sim.dt:.6g} s at "
                f"{sim.excitation.frequency:g} Hz): set run.steps_per_period so that a jump lands on the same phase")
    return None


def auto_off_note(sim):
    """A warning when ``run.cycle_jumping = "auto"`` steps long holds in full only because the drive period
    is not a whole number of steps (a record interval that no unit T / q, q <= 64, divides, or a ``run.dt``
    of the user's): the run is then many times slower than it could be, which nothing else would say.
    None otherwise (jumping runs, is off by request, or cannot apply to this scene)."""
    if sim.scene.get("run.cycle_jumping", "auto") != "auto" or sim.jumper is not None:
        return None
    reason = why_not(sim)
    if reason is None or why_not(sim, whole_period=False) is not None:
        return None
    exc = sim.excitation
    cycles = max(exc.holds, default=0.0) * exc.frequency
    if cycles < AUTO_MIN_CYCLES:
        return None
    return (f'`run.cycle_jumping` = "auto" steps every cycle of the holds ({cycles:.0f} cycles each): {reason}, or '
            "take a `run.record_interval` that holds a whole number of drive periods (or of their halves, ... "
            "64ths) with `run.dt` = \"auto\"")


def make_jumper(sim):
    """The :class:`CycleJumper` of a Simulation per ``run.cycle_jumping``, or None.

    ``"off"``: None. ``"auto"`` (default): a jumper where it is valid and a hold lasts at least
    :data:`AUTO_MIN_CYCLES` cycles, else None. ``"on"``: a jumper, or SceneError with the reason.
    """
    mode = sim.scene.get("run.cycle_jumping", "auto")
    if mode == "off":
        return None
    reason = why_not(sim)
    if reason is None:
        p = period_steps(sim)
        spans = windows(sim, p, AUTO_MIN_CYCLES if mode == "auto" else 0)
        if spans:
            return CycleJumper(sim, spans, p, sim.scene.get("run.cycle_jumping_tol", 0.1))
        reason = "no hold is long enough (each keeps its first and last cycles stepped)"
        if mode == "auto":
            return None
    if mode == "on":
        raise SceneError(f'run.cycle_jumping = "on" is refused: {reason}', key="run.cycle_jumping",
                         source=sim.scene.source)
    return None


class CycleJumper:
    """The jump loop of one Simulation (module doc); :meth:`advance` replaces plain stepping."""

    def __init__(self, sim, spans, p, rtol):
        self.sim, self.spans, self.p, self.rtol = sim, spans, p, float(rtol)
        self.acc_rows = [type(sim.acc)._fields.index(name) for name in ACC_SLOW]
        # the ranges an extrapolation may not leave: the law's densest closure (where it has
        # one), the structure angle and stiffness between their start and their densest values
        const = sim.bundles.law.const
        self.closure_max = const.closure_max.copy() if "closure_max" in type(const)._fields else np.inf
        st = sim.state
        self.theta_lo, self.theta_hi = np.minimum(st.theta, 60.0), np.maximum(st.theta, 60.0)
        self.stiff_lo = np.minimum(st.stiff, sim.chain.stiffness_max)
        self.jumps = 0
        self.rejected = 0
        self.cycles = 0  # cycles jumped
        self._reset()

    def _reset(self):
        self.base = None   # slow state at the last boundary, and its step
        self.base_step = -1
        self.rate = None   # per-cycle rate of the slow state
        self.n = FIRST_CYCLES
        self.hold_off = 0    # cycles to step in full before the next jump (after a rejected smallest jump)
        self.measure = MEASURE_CYCLES  # cycles a rate is measured over in this hold
        self.stalls = 0      # smallest jumps rejected in this hold

    # -- the slow state ------------------------------------------------------------------
    # What is extrapolated: the consolidation's own variables (each spring's closure, structure
    # angle and stiffness) and the running energy sums. The fast state (displacements,
    # velocities, damper forces, the law's per-cycle extremes and rates) is periodic at a fixed
    # phase, up to the drift the closures cause, and is NOT extrapolated: the displacements and
    # the estimators' running means are shifted by the settlement the extrapolated closures give
    # each layer (:meth:`_add`), so every spring keeps its force and the chain its periodic state.

    def slow(self):
        """The slow state as one flat vector (a copy): closure, theta, stiff rows and the Acc sums."""
        st = self.sim.state
        return np.concatenate([st.closure, st.theta, st.stiff, self.sim.acc_block[self.acc_rows].ravel()])

    def _add(self, delta):
        """Add ``delta`` (the layout of :meth:`slow`) to the state in place, with the kinematic shift."""
        st, n = self.sim.state, self.sim.chain.n
        before = st.closure.copy()
        st.closure[:] = np.clip(before + delta[:n], 0.0, self.closure_max)
        dq = st.closure - before
        st.theta[:] = np.clip(st.theta + delta[n:2 * n], self.theta_lo, self.theta_hi)
        # never stiffer than the stable step was chosen for
        st.stiff[:] = np.clip(st.stiff + delta[2 * n:3 * n], self.stiff_lo, self.sim.chain.stiffness_max)
        rows = self.sim.acc_block[self.acc_rows]
        self.sim.acc_block[self.acc_rows] = rows + delta[3 * n:].reshape(rows.shape)
        drop = np.cumsum(dq[::-1])[::-1]  # layer i sinks by the closures of the springs below it
        st.x[:] -= drop
        st.mean[:] -= drop
        st.rmean[:] -= dq

    def _settlement(self, vector):
        return float(np.sum(vector[:self.sim.chain.n]))

    def _blocks(self):
        s = self.sim
        return [s.state_block, *(b for b in s.law_blocks if b.size)]

    def _snapshot(self):
        s = self.sim
        return ([b.copy() for b in self._blocks()], s.acc_block.copy(), s.step)

    def _restore(self, snap):
        blocks, acc, step = snap
        for b, saved in zip(self._blocks(), blocks):
            b[...] = saved
        self.sim.acc_block[...] = acc
        self.sim.step = step

    # -- stepping ------------------------------------------------------------------------

    def _step(self, n_steps, recorder):
        if n_steps <= 0:
            return
        if not self.sim.integrator.step(n_steps, recorder):
            raise NumericalError(self.sim.integrator.message)

    def _span(self, step):
        """The window containing ``step``, or the next one after it (or None)."""
        for s0, s1 in self.spans:
            if step < s1:
                return s0, s1
        return None

    def advance(self, n_steps, recorder):
        """Advance the run by ``n_steps`` steps of simulated time, jumping where it may."""
        s = self.sim
        target = s.step + n_steps
        while s.step < target:
            span = self._span(s.step)
            if span is None or s.step < span[0]:
                self._reset()
                self._step(min(target, span[0] if span else target) - s.step, recorder)
                continue
            s0, s1 = span
            offset = (s.step - s0) % self.p
            if offset:
                self._step(min(target - s.step, self.p - offset), recorder)
                continue
            self._boundary(min(target, s1), recorder)

    def _boundary(self, end, recorder):
        """At a cycle boundary: measure, or jump and verify the jump at once; never past ``end``."""
        s, p = self.sim, self.p
        y = self.slow()
        if self.base is not None and self.base_step == s.step - self.measure * p:
            self.rate = _change(y, self.base) / self.measure
        self.base, self.base_step = y, s.step
        room = (end - s.step) // p - self.measure  # a jump leaves the cycles that verify it
        if self.hold_off > 0:
            self.hold_off -= 1
            self.rate = None
        if self.rate is None or room < MIN_CYCLES:
            self._step(min(self.measure * p, end - s.step), recorder)
            return
        n = int(min(self.n, room, MAX_CYCLES))
        snap = self._snapshot()
        self._add(n * self.rate)
        s.step += n * p
        self.base, self.base_step = self.slow(), s.step
        self.jumps += 1
        self.cycles += n
        # the verifying cycles' records are kept only if the jump is accepted
        probe = s.make_recorder(capacity=self.measure * p // s.rec_every + 2)
        self._step(self.measure * p, probe)
        self._verify(snap, self.rate, n, probe, recorder)

    def _verify(self, snap, r_a, n, probe, recorder):
        """Accept the jump just made (with its correction, keeping the verifying cycles' records) or
        reject it (back to ``snap``); True when it was accepted."""
        r_b = _change(self.slow(), self.base) / self.measure
        e = 0.5 * n * abs(self._settlement(r_b) - self._settlement(r_a))
        tol = self.rtol * n * abs(self._settlement(r_a)) + ATOL
        factor = 0.9 * math.sqrt(tol / e) if e > 0.0 else 2.0
        if e > tol:
            # rejected: back to the state before the jump; a smaller jump, or (already the
            # smallest) cycles stepped in full until the rate is smooth enough to jump on
            self._restore(snap)
            self.jumps -= 1
            self.cycles -= n
            self.rejected += 1
            self.base, self.base_step = None, -1
            if n <= MIN_CYCLES:
                # step a while; a second such rejection in the hold means that the rate is noisier
                # than the tolerance (a bed whose layers bounce unevenly): from then on each rate
                # is measured over twice as many cycles
                self.rate, self.n, self.hold_off = None, MIN_CYCLES, HOLD_OFF_CYCLES
                self.stalls += 1
                if self.stalls >= 2:
                    self.measure = min(2 * self.measure, MAX_MEASURE_CYCLES)
            else:
                self.rate, self.n = r_a, max(MIN_CYCLES, int(n * max(0.2, min(factor, 0.9))))
            return False
        self._add(0.5 * n * (r_b - r_a))
        _transfer(probe, recorder)
        self.base, self.base_step = self.slow(), self.sim.step
        self.rate = r_b
        self.n = max(MIN_CYCLES, int(n * max(0.5, min(factor, 2.0))))
        return True


def _change(y, base):
    """Per-cycle change of the slow state; 0 where a value is not finite (a law's running extreme
    that starts at -inf or inf has no rate until it is set)."""
    with np.errstate(invalid="ignore"):
        d = y - base
    d[~np.isfinite(d)] = 0.0
    return d


def _transfer(probe, recorder):
    """The records of a probe recorder appended to ``recorder`` (drained when full)."""
    for i in range(probe.count):
        if recorder.full:
            recorder.drain()
        k = recorder.count
        recorder.records.scalar[k] = probe.records.scalar[i]
        recorder.records.layer[:, k] = probe.records.layer[:, i]
        recorder.steps[k] = probe.steps[i]
        recorder.count += 1
