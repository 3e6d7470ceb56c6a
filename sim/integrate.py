"""Integration driver: time step choice, stepping in chunks, recording, blow-up checks.

Contract (after scipy's ``OdeSolver``): :meth:`Integrator.step` owns the status and
the step/time bookkeeping; the scheme-specific :meth:`_step_impl` advances the
named state (:mod:`sim.core.state`) and returns ``(ok, message)``. Schemes are
registered in :data:`INTEGRATORS`; backends (compiled kernel, numpy oracle) in
:data:`BACKENDS`, each a factory of the kernel of a scene's variant. The driver
drives: the model (chain, dampers, tables, the floor motion of a top prescription)
comes from :mod:`sim.model` through :func:`sim.assemble.assemble`.

Time step (``run.dt = "auto"``)::

    dt_limit = 2 / w_max                     central-difference stability limit
    dt       = min(dt_safety * dt_limit, T_min / steps_per_period)

with ``w_max`` the Gershgorin bound of the stiffest state the chain can reach
(consolidation raises theta toward 60 deg) and ``T_min`` the shortest drive
period; with unilateral contact also ``dt <= (pi / w_max) / contact_steps`` so that
each impact (lasting at least pi / w_max) is resolved by ``contact_steps`` steps.
Damping is integrated implicitly (time-centred), so it does not lower the
limit: no damping correction is needed (a test checks a heavily damped stiff
chain at 0.99 of the limit). ``dt`` is then shortened so that ``record_interval``
is a whole number of steps. A user ``dt`` above ``dt_limit`` is refused unless
``allow_unstable``.
"""

import math
import time

import numpy as np

from sim.assemble import assemble
from sim.core.observables import ENERGY_OBSERVABLES, LAYER_OBSERVABLES, N_SCALARS, SCALAR_OBSERVABLES
from sim.core.state import Bundles, Drive, Records
from sim.cycles import auto_off_note, dt_unit, make_jumper
from sim.errors import HistoryError, NumericalError, SceneError
from sim.excitation import build_excitation, protocol_span_warning
from sim.model.chain import build_chain, gershgorin_omega_max, net_forces, spring_forces
from sim.model.twin import twin_fill_notes
from sim.model.damping import build_damping
from sim.model.drive import floor_for_top


def _kernel_backend(variant, law):
    from sim.core.kernel import kernel_for

    return kernel_for(variant, law)


def _numpy_backend(variant, law):
    from sim.core.reference import reference_for

    return reference_for(variant, law)


#: backend name -> factory(variant, law) -> kernel(n_steps, step0, rec_count, bundles, drive)
BACKENDS = {"numba": _kernel_backend, "numpy": _numpy_backend}

#: floor acceleration (in g) above which a run is warned about: vibrating tables and bin
#: vibrators reach a few g, compaction studies rarely go beyond 10 g
GAMMA_WARN = 20.0
#: fraction of a drive period that the records may leave unsampled over a run before the run
#: is warned about: records on 4 or fewer phases of the drive (an interval of a near-whole
#: number of half or quarter periods) draw the floor motion as a flat or square line
PHASE_GAP_WARN = 0.2


def record_phase_gap(frequency, interval, count):
    """Largest part of a drive period (0..1) that no record falls in: ``count`` records ``interval`` s
    apart of a drive of ``frequency`` Hz (the first 1e5 records; phases taken modulo one period)."""
    k = np.arange(min(int(count), 100_000))
    phase = np.sort(np.mod(frequency * interval * k, 1.0))
    return float(np.max(np.diff(np.append(phase, phase[0] + 1.0))))


def record_phase_warning(excitation, interval, duration):
    """The warning of records in phase with a sine or steps drive (:data:`PHASE_GAP_WARN`), or None.

    A run shorter than one drive period is never warned (its records cannot cover the period).
    """
    if excitation.kind not in ("sine", "steps") or excitation.frequency * duration < 1.0:
        return None
    f = excitation.frequency
    count = int(duration / interval) + 1
    gap = record_phase_gap(f, interval, count)
    if gap <= PHASE_GAP_WARN:
        return None
    period = 1.0 / f
    return (f"`run.record_interval` = {interval:.6g} s is {f * interval:.6g} periods of the {f:g} Hz drive: "
            f"the records leave {100 * gap:.0f} % of the period unsampled (they fall on a few phases only), so "
            "floor_displacement and top_displacement show a stroboscopic view, not the vibration (a flat line "
            f"when every record has the same phase); to see it record at most every {period / 8:.3g} s, or take "
            "an interval that is not a near-whole number of half periods")


def stability_limit(chain, damping=None, scheme=None):
    """The largest stable step (s) of a scheme on a chain: ``scheme.radius / rate``.

    Central difference (implicit damping): 2 / w_max. An explicit Runge-Kutta tableau
    integrates the dampers explicitly too: every eigenvalue lambda of the damped chain
    has |lambda| <= w_max + g_max (g_max: Gershgorin bound of M^-1 C), and h lambda must
    lie in the tableau's region, which holds a left half-disk of radius ``scheme.radius``.
    """
    scheme = scheme or CentralDifference
    rate = gershgorin_omega_max(chain.mass, chain.stiffness_max, chain.ground)
    if scheme.explicit_damping and damping is not None and damping.coefficient is not None:
        c = damping.coefficient / chain.mass
        if damping.reference == "relative":
            c_above = np.concatenate(([0.0], damping.coefficient[:-1])) / chain.mass
            c = 2.0 * (c + c_above)
        rate += float(np.max(c))
    return scheme.radius / rate


def needed_dt(chain, excitation, run, unilateral=False, limit=None):
    """The step ``dt = "auto"`` needs before it is fitted to ``record_interval`` (s); ``limit``:
    the scheme's stability limit (:func:`stability_limit`, default the central difference's)."""
    w_max = gershgorin_omega_max(chain.mass, chain.stiffness_max, chain.ground)
    dt = run["dt_safety"] * (stability_limit(chain) if limit is None else limit)
    if unilateral:
        # impacts must be resolved: a contact lasts at least pi / w_max; give it
        # run.contact_steps steps (at ~3 steps per contact a 1000-layer bed at 1.6 g
        # gains energy from impact to impact and blows up; at 8 it is stable)
        dt = min(dt, math.pi / w_max / run["contact_steps"])
    f_max = excitation.max_frequency
    if f_max > 0:
        dt = min(dt, 1.0 / (f_max * run["steps_per_period"]))
    return dt


def choose_dt(chain, excitation, run, unilateral=False, limit=None, unit=None):
    """Return (dt, dt_limit) in seconds for a scene's run section (``limit``: the scheme's
    stability limit, see :func:`stability_limit`; default the central difference's). ``dt =
    "auto"`` is shortened to a whole fraction of ``unit`` (default the record interval; a unit of
    the record interval and the drive period, :func:`sim.cycles.dt_unit`)."""
    limit = stability_limit(chain) if limit is None else limit
    if run["dt"] == "auto":
        unit = run["record_interval"] if unit is None else unit
        dt = needed_dt(chain, excitation, run, unilateral, limit)
        dt = unit / math.ceil(unit / dt - 1e-9)
    else:
        dt = float(run["dt"])
    return dt, limit


def a_max(excitation):
    """Largest floor amplitude of a drive (m)."""
    return float(np.max(np.abs(excitation.levels))) if excitation.levels.size else 0.0


class Integrator:
    """Base class: owns status, step counter and time; subclasses implement _step_impl."""

    name = "base"

    def __init__(self, sim):
        self.sim = sim
        self.status = "running"
        self.message = ""

    def step(self, n_steps, recorder):
        if self.status != "running":
            raise RuntimeError("integrator is not running")
        ok, message = self._step_impl(n_steps, recorder)
        if not ok:
            self.status, self.message = "failed", message
        return ok

    def _step_impl(self, n_steps, recorder):  # pragma: no cover - abstract
        raise NotImplementedError


def _records_in(step, n, every):
    """How many record steps (multiples of ``every``) lie in steps ``step`` .. ``step + n - 1``."""
    return (step + n - 1) // every - (step - 1) // every


class _Chunked(Integrator):
    """A scheme stepped by a compiled kernel in chunks of at most ``max_chunk`` steps.

    Subclasses give ``_kernel_call(n_steps, recorder, bundles) -> (taken, record count)``.
    """

    max_chunk = 16384  # steps per kernel call: bounds the drive sample arrays
    #: radius of the left half-disk of (h lambda) inside the scheme's stability region
    radius = 2.0
    #: the dampers enter the stability limit (explicit schemes)
    explicit_damping = False
    #: ``state.v`` holds the velocity half a step back (leapfrog) rather than at the step
    half_step_velocity = True

    def _call(self, n_steps, recorder, bundles):
        s = self.sim
        taken, count = self._kernel_call(n_steps, recorder, bundles._replace(records=recorder.records))
        new_records = count - recorder.count
        if new_records:
            every = bundles.params.rec_every
            first = s.step + (-s.step) % every
            recorder.steps[recorder.count:count] = first + every * np.arange(new_records)
        recorder.count = count
        return taken

    def _step_impl(self, n_steps, recorder):
        s = self.sim
        done_total = 0
        # Where a kernel call ends is where it folds its per-layer energy sums into the running
        # totals (sim.core.kernel._fold_sums), so the call ends decide the last bits of those
        # totals. They must follow from the step alone: a call that stopped because the record
        # buffers filled would end where the last drain left them, and drains follow the wall
        # clock of the flushes (sim.runner), so two runs of one scene, or a run and its resume,
        # would differ in the last bit. Each call holds at most a buffer of records, and the
        # buffers are drained before a call whose records would not fit.
        every, cap = s.bundles.params.rec_every, recorder.records.scalar.shape[0]
        while done_total < n_steps:
            n = min(n_steps - done_total, self.max_chunk, cap * every)
            if recorder.count + _records_in(s.step, n, every) > cap:
                recorder.drain()
            taken = self._call(n, recorder, s.bundles)
            s.step += taken
            done_total += taken
            if recorder.full:
                recorder.drain()
        return s.check()

    def record_current(self, recorder):
        """Record the state at the current step without advancing it.

        The kernel records step n inside the step n -> n+1 (the time-centred velocity
        needs v_{n+1/2}), so the last step of a run is never recorded by the stepping
        itself. This takes that one step on copies of the state, keeps its record and
        discards the copies: the history then ends on the final state, the one the
        summary reports.
        """
        s = self.sim
        if recorder.full:
            recorder.drain()
        b = s.bundles
        law_state, law_acc = (type(rows)(*block.copy()) for rows, block in zip(b.law[:2], s.law_blocks))
        copies = b._replace(state=type(b.state)(*s.state_block.copy()), acc=type(b.acc)(*s.acc_block.copy()),
                            params=b.params._replace(rec_every=1), law=b.law._replace(state=law_state, acc=law_acc),
                            scratch=type(b.scratch)(*(a.copy() for a in b.scratch)))
        self._call(1, recorder, copies)


class CentralDifference(_Chunked):
    """Central difference / leapfrog with implicit time-centred damping (see sim.core.kernel)."""

    name = "central-difference"
    order = 2

    def compiled(self):
        """The kernel this scheme calls (the backend's, loaded on first use)."""
        return self.sim.kernel

    def _kernel_call(self, n_steps, recorder, bundles):
        s = self.sim
        t = (s.step + np.arange(n_steps + 1)) * s.dt
        z, zd, omega, phase = s.excitation.sample(t)
        return s.kernel(n_steps, s.step, recorder.count, bundles, Drive(z, zd, omega, *phase))


class RungeKutta(_Chunked):
    """Explicit Runge-Kutta at a fixed step for smooth scenes (see :mod:`sim.core.rk`).

    Coefficients as class attributes (after scipy's ``RungeKutta``): ``A`` (s, s),
    ``B`` (s,), ``C`` (s,); ``radius`` is the half-disk radius of the stability
    region (:func:`sim.core.rk.stability_radius`, checked by a test).
    """

    explicit_damping = True
    half_step_velocity = False
    max_chunk = 4096
    A = B = C = None

    def __init__(self, sim):
        super().__init__(sim)
        from sim.core.rk import rk_kernel_for

        d = sim.damping
        damped = d.kind == "viscous"
        self.kernel = rk_kernel_for(damped and d.reference == "relative", damped and d.reference == "container",
                                    damped, len(self.B))
        n = sim.chain.n
        self.work = (np.zeros((len(self.B), n)), np.zeros((len(self.B), n)), np.zeros(n), np.zeros(n))

    def compiled(self):
        """The compiled stepper of this tableau and damper layout."""
        return self.kernel

    def _kernel_call(self, n_steps, recorder, bundles):
        s = self.sim
        t = ((s.step + np.arange(n_steps))[:, None] + self.C[None, :]).ravel() * s.dt
        z, zd, _omega, _phase = s.excitation.sample(np.append(t, (s.step + n_steps) * s.dt))
        return self.kernel(n_steps, s.step, recorder.count, bundles, self.A, self.B, z, zd, *self.work)


class RK4(RungeKutta):
    """The classical 4th-order Runge-Kutta scheme (4 stages)."""

    name = "rk4"
    order = 4
    A = np.array([[0.0, 0, 0, 0], [0.5, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, 1.0, 0]])
    B = np.array([1.0, 2.0, 2.0, 1.0]) / 6.0
    C = np.array([0.0, 0.5, 0.5, 1.0])
    radius = 2.617


def _dop853():
    """The 12-stage 8th-order solution of Dormand and Prince's 8(5,3) pair (scipy's coefficients)."""
    from scipy.integrate._ivp import dop853_coefficients as d

    s = d.N_STAGES
    return np.ascontiguousarray(d.A[:s, :s]), np.ascontiguousarray(d.B), np.ascontiguousarray(d.C[:s])


class DOP853(RungeKutta):
    """The 8th-order Dormand-Prince solution at a fixed step (12 stages, no error control)."""

    name = "dop853"
    order = 8
    A, B, C = _dop853()
    radius = 5.961


INTEGRATORS = {k.name: k for k in (CentralDifference, RK4, DOP853)}


class Recorder:
    """Fixed-size record buffers; ``drain`` hands full buffers to a sink."""

    def __init__(self, n_layers, n_layer_kinds, capacity, dt, sink=None):
        self.records = Records(np.zeros((capacity, N_SCALARS)), np.zeros((n_layer_kinds, capacity, n_layers)))
        self.steps = np.zeros(capacity, np.int64)
        self.count = 0
        self.dt = dt
        self.sink = sink

    @property
    def full(self):
        return self.count >= self.records.scalar.shape[0]

    def drain(self):
        if self.count and self.sink is not None:
            c = self.count
            self.sink(self.steps[:c].copy(), self.steps[:c] * self.dt, self.records.scalar[:c].copy(),
                      self.records.layer[:, :c].copy())
        self.count = 0


class Simulation:
    """A scene assembled for the kernel, ready to step.

    Attributes: ``chain``, ``damping``, ``excitation``, ``dt``, ``dt_limit``,
    ``n_steps``, ``rec_every``, ``step`` (steps taken), ``variant`` (the components
    the kernel is compiled for), ``state`` / ``acc`` / ``const`` (named bundles,
    see :mod:`sim.core.state`), ``layer_names`` and ``scalar_names`` (what is recorded),
    ``settlement_limit`` (m or None), ``warnings``.
    """

    def __init__(self, scene, backend="numba", allow_unstable=False, integrator=None):
        self.scene = scene
        self.chain = chain = build_chain(scene)
        self.damping = build_damping(scene, chain)
        self.excitation = build_excitation(scene, floor_for_top(chain, self.damping))
        run = scene.section("run")
        self.unilateral = scene.get("model.contact") == "unilateral"
        scheme = INTEGRATORS[integrator or run.get("integrator", "central-difference")]
        if scheme is not CentralDifference and backend != "numba":
            raise SceneError(f'the {backend} reference implements the central difference only, not run.integrator = '
                             f'"{scheme.name}"', key="run.integrator", source=scene.source)
        self.dt, self.dt_limit = choose_dt(chain, self.excitation, run, self.unilateral,
                                           stability_limit(chain, self.damping, scheme), dt_unit(scene, self.excitation))
        if run["dt"] != "auto" and self.dt >= self.dt_limit and not allow_unstable:
            raise SceneError(f"`run.dt` must be below the stability limit {self.dt_limit:.6g} s of {scheme.name} "
                             f"(w_max = {gershgorin_omega_max(chain.mass, chain.stiffness_max, chain.ground):.6g} rad/s), got "
                             f"{self.dt:g}; use --allow-unstable to run anyway", key="run.dt", source=scene.source)
        self.rec_every = max(1, round(run["record_interval"] / self.dt))
        self.n_steps = int(round(run["duration"] / self.dt))
        #: things the user should know before the run starts (printed by the CLI)
        self.warnings = self._warnings(run)
        self.backend = backend
        self.layer_names = [k for k in LAYER_OBSERVABLES if k in run["record"]]
        a = assemble(scene, chain, self.damping, self.excitation, self.dt, self.rec_every)
        self.variant, self.settlement_limit = a.variant, a.settlement_limit
        self.warnings += a.notes
        self.const, self.state, self.acc = a.const, a.state, a.acc
        self.state_block, self.acc_block = a.state_block, a.acc_block
        self.law, self.law_blocks = a.law, a.law_blocks
        self.bundles = Bundles(a.const, a.state, a.acc, a.params, a.tables, None, a.scratch, a.law_bundle)
        self.scalar_names = [k for k in SCALAR_OBSERVABLES if self.variant.energy or k not in ENERGY_OBSERVABLES]
        self._kernel = None
        self.integrator = scheme(self)
        self._bounds()
        self.step = 0
        #: the cycle-jumping loop of long holds (sim.cycles), or None: every step is taken
        self.jumper = make_jumper(self)
        off = auto_off_note(self)
        if off:
            self.warnings.append(off)

    @property
    def kernel(self):
        """The central difference's compiled kernel of this variant, loaded (or compiled) on first
        use: a Simulation built only for its step and size (a sweep's batching) costs none, nor
        does another scheme, which compiles its own."""
        if self._kernel is None:
            self._kernel = BACKENDS[self.backend](self.variant, self.law)
        return self._kernel

    def _warnings(self, run):
        out = twin_fill_notes(self.scene.data)
        ri = run["record_interval"]
        if run["dt"] == "auto":
            needed = needed_dt(self.chain, self.excitation, run, self.unilateral, self.dt_limit)
            if self.dt >= ri * (1 - 1e-9) and self.dt < needed:
                out.append(f"`run.record_interval` = {ri:g} s is shorter than the time step the scene needs; "
                           f"the step is shortened to it ({self.dt:.4g} s) and every step is recorded")
        elif abs(self.rec_every * self.dt - ri) > 1e-9 * ri:
            out.append(f"`run.record_interval` = {ri:g} s is not a whole number of steps of `run.dt` = "
                       f"{self.dt:g} s: records are taken every {self.rec_every * self.dt:.6g} s")
        #: the record-phase warning alone (also in ``warnings``), stored apart in a history's /run
        self.record_phase_warning = record_phase_warning(self.excitation, self.rec_every * self.dt,
                                                         self.n_steps * self.dt)
        if self.record_phase_warning:
            out.append(self.record_phase_warning)
        span = protocol_span_warning(self.excitation, self.n_steps * self.dt, ri)
        if span:
            out.append(span)
        gamma = a_max(self.excitation) * (2 * math.pi * self.excitation.max_frequency) ** 2 / 9.81
        if gamma > GAMMA_WARN:
            out.append(f"the floor acceleration reaches {gamma:.3g} g (Gamma = A w^2 / g): far beyond shaker "
                       f"tables and vibrators (at most about {GAMMA_WARN:g} g) and outside the range the layered "
                       "model was checked in; check `excitation.amplitude` (m) and `frequency` (Hz)")
        return out

    def _bounds(self):
        """Scales of the blow-up checks: the run's energy and the largest sane displacement."""
        chain = self.chain
        # energy scale for the runaway check: static spring energy, or the drive's
        e_static = float(np.sum(0.5 * chain.preload**2 / chain.stiffness))
        a = a_max(self.excitation)
        # no layer of a bin moves kilometres: a displacement bound catches blow-ups that the
        # energy check misses because the work input grows with them
        height = float(np.sum(chain.thickness)) if chain.thickness is not None else 1.0
        self.x_bound = 1e3 * max(height, 1.0) + 1e3 * a
        self.energy_ref = e_static + 0.5 * float(np.sum(chain.stiffness)) * a * a + 1e-30

    def set_initial(self, x=None, v=None):
        """Start from displacement x (m, from equilibrium) and velocity v (m/s) at t = 0.

        For the central difference the half-step velocity v_{-1/2} = v_0 - (h/2) a_0 is
        set so that the scheme is second order from the first step.
        """
        n = self.chain.n
        x = np.zeros(n) if x is None else np.asarray(x, float)
        v = np.zeros(n) if v is None else np.asarray(v, float)
        z0 = self.excitation.sample(np.zeros(1))[0][0]
        f = spring_forces(x, z0, self.const.preload, self.state.stiff, self.state.closure, self.unilateral)
        a0 = net_forces(f, self.const.weight) / self.chain.mass
        self.state.x[:] = x
        # the central difference keeps v at half steps: v_{-1/2}; a Runge-Kutta state v_0
        self.state.v[:] = v - 0.5 * self.dt * a0 if self.integrator.half_step_velocity else v
        stretch = np.append(x[1:], 0.0) - x
        self.energy_ref += float(0.5 * np.sum(self.chain.mass * v**2) + 0.5 * np.sum(self.chain.stiffness * stretch**2))

    def kernel_ready(self):
        """True when the first step will not compile: a numpy backend, or a kernel compiled in this
        process or cached on disk for the present sources (:func:`sim.core.jit.is_ready`)."""
        if self.backend != "numba":
            return True
        from sim.core.jit import is_ready

        return is_ready(self.integrator.compiled())

    def warm_up(self):
        """Compile (or load from numba's cache) the kernel with a zero-step call; return seconds."""
        t0 = time.perf_counter()
        self.integrator._call(0, self.make_recorder(1), self.bundles)
        return time.perf_counter() - t0

    def make_recorder(self, capacity=1024, sink=None):
        return Recorder(self.chain.n, len(self.layer_names), capacity, self.dt, sink)

    def record_final(self, recorder):
        """Add a record of the current (final) state; see :meth:`CentralDifference.record_current`."""
        self.integrator.record_current(recorder)

    def advance(self, n_steps, recorder):
        """Advance by n_steps steps (with a cycle-jumper, jumping where it may: the simulated time
        advances by n_steps, fewer are computed); raise NumericalError on blow-up. Adds the
        stepping time to ``wall_time``."""
        t0 = time.perf_counter()
        try:
            if self.jumper is not None:
                self.jumper.advance(n_steps, recorder)  # raises NumericalError itself
                ok = True
            else:
                ok = self.integrator.step(n_steps, recorder)
        finally:
            self.wall_time += time.perf_counter() - t0
        if not ok:
            raise NumericalError(self.integrator.message)

    wall_time = 0.0  # s spent stepping (advance), kernel and drive sampling

    def check(self):
        """Blow-up checks after a stretch of steps: (ok, message)."""
        s, acc = self.state, self.acc
        if not (np.all(np.isfinite(s.x)) and np.all(np.isfinite(s.v)) and np.all(np.isfinite(self.acc_block))):
            return False, ("the state became non-finite: the integration is unstable "
                           f"(dt = {self.dt:.4g} s, stability limit {self.dt_limit:.4g} s); "
                           "likely cause: a time step above the limit or a stiffness/mass out of range")
        if np.max(np.abs(s.x)) > self.x_bound:
            return False, (f"a layer moved {np.max(np.abs(s.x)):.3g} m from its rest position (bound "
                           f"{self.x_bound:.3g} m): the integration is unstable (dt = {self.dt:.4g} s, limit "
                           f"{self.dt_limit:.4g} s) or the drive is far outside the model's range")
        bound = 10.0 * (self.energy_ref + abs(acc.work[0])) + 1e-300
        if acc.maxe[0] > bound:
            return False, ("runaway energy: the chain holds more than 10x the work put in "
                           f"({acc.maxe[0]:.3g} vs {acc.work[0]:.3g} J/m^2); the integration is "
                           f"unstable (dt = {self.dt:.4g} s, limit {self.dt_limit:.4g} s)")
        return True, ""

    def checkpoint_arrays(self):
        """The state to resume from: the packed ``state`` and ``acc`` blocks, and the consolidation
        law's (``law_state``, ``law_acc``) when it has any."""
        out = {"state": self.state_block, "acc": self.acc_block}
        for name, block in zip(("law_state", "law_acc"), self.law_blocks):
            if block.shape[0]:
                out[name] = block
        return out

    def checkpoint_attrs(self):
        """The row names of the checkpoint blocks (a resume checks that they are this version's)."""
        law_state, law_acc = self.bundles.law[:2]
        return {"state_fields": ",".join(type(self.state)._fields), "acc_fields": ",".join(type(self.acc)._fields),
                "law": self.law.name, "law_state_fields": ",".join(type(law_state)._fields),
                "law_acc_fields": ",".join(type(law_acc)._fields)}

    def restore(self, arrays, step, attrs=None):
        """Continue from a checkpoint written by :meth:`checkpoint_arrays` (and its attrs)."""
        expected = self.checkpoint_attrs()
        found = {k: (attrs or {}).get(k) for k in expected}
        if found != expected or arrays["state"].shape != self.state_block.shape:
            raise HistoryError("the checkpoint was written by another version of the kernel state "
                               "(different fields); it cannot be resumed by this sim")
        self.state_block[...] = arrays["state"]
        self.acc_block[...] = arrays["acc"]
        for name, block in zip(("law_state", "law_acc"), self.law_blocks):
            if block.shape[0]:
                block[...] = arrays[name]
        self.step = int(step)


def simulate(scene, n_steps=None, backend="numba", capacity=None, x0=None, v0=None):
    """Run a scene in memory (no file); return (Simulation, records dict).

    records: name -> (T,) or (T, n) arrays for every scalar and recorded per-layer
    observable, plus "step" and "time". Convenient for tests and validation scripts;
    ``sim.wall_time`` is the stepping time.
    """
    sim = Simulation(scene, backend=backend)
    sim.set_initial(x0, v0)
    n_steps = sim.n_steps if n_steps is None else n_steps
    chunks = []
    rec = sim.make_recorder(capacity or 4096, sink=lambda *a: chunks.append(a))
    sim.advance(n_steps, rec)
    rec.drain()
    out = {"step": np.concatenate([c[0] for c in chunks]) if chunks else np.zeros(0, np.int64)}
    out["time"] = out["step"] * sim.dt
    scal = np.concatenate([c[2] for c in chunks]) if chunks else np.zeros((0, N_SCALARS))
    for col, name in enumerate(SCALAR_OBSERVABLES):
        if name in sim.scalar_names:
            out[name] = scal[:, col]
    for j, name in enumerate(sim.layer_names):
        out[name] = np.concatenate([c[3][j] for c in chunks])
    return sim, out
