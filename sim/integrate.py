"""Integration driver: time step choice, stepping in chunks, recording, blow-up checks.

Contract (after scipy's ``OdeSolver``): :meth:`Integrator.step` owns the status and
the step/time bookkeeping; the scheme-specific :meth:`_step_impl` advances the
packed state and returns ``(ok, message)``. Schemes are registered in
:data:`INTEGRATORS`; backends (compiled kernel, numpy oracle) in :data:`BACKENDS`.

Time step (``run.dt = "auto"``)::

    dt_limit = 2 / w_max                     central-difference stability limit
    dt       = min(dt_safety * dt_limit, T_min / steps_per_period)

with ``w_max`` the Gershgorin bound of the stiffest state the chain can reach
(consolidation raises theta toward 60 deg) and ``T_min`` the shortest drive
period; with unilateral contact also ``dt <= (pi / w_max) / contact_steps`` so that
each impact (lasting at least pi / w_max) is resolved by ``contact_steps`` steps. Damping is integrated implicitly (time-centred), so it does not lower the
limit: no damping correction is needed (a test checks a heavily damped stiff
chain at 0.99 of the limit). ``dt`` is then shortened so that ``record_interval``
is a whole number of steps. A user ``dt`` above ``dt_limit`` is refused unless
``allow_unstable``.
"""

import math
import time

import numpy as np

from sim.core import layout as L
from sim.errors import NumericalError, SceneError
from sim.excitation import build_excitation
from sim.model.chain import build_chain, gershgorin_omega_max
from sim.model.damping import build_damping
from sim.model.packing import RATIO_DENSEST, RATIO_LOOSEST, THETA_DENSEST, structure_angle_from_ratio

_DAMP_CODES = {"none": L.DAMP_NONE, "viscous": L.DAMP_VISCOUS, "friction": L.DAMP_FRICTION,
               "coulomb": L.DAMP_COULOMB, "modal": L.DAMP_MODAL}


def _kernel_backend():
    from sim.core.kernel import run_chunk

    return run_chunk


def _numpy_backend():
    from sim.core.reference import run_chunk_reference

    return run_chunk_reference


BACKENDS = {"numba": _kernel_backend, "numpy": _numpy_backend}


#: floor acceleration (in g) above which a run is warned about: vibrating tables and bin
#: vibrators reach a few g, compaction studies rarely go beyond 10 g
GAMMA_WARN = 20.0


def needed_dt(chain, excitation, run, unilateral=False):
    """The step ``dt = "auto"`` needs before it is fitted to ``record_interval`` (s)."""
    w_max = gershgorin_omega_max(chain.mass, chain.stiffness_max)
    dt = run["dt_safety"] * 2.0 / w_max
    if unilateral:
        # impacts must be resolved: a contact lasts at least pi / w_max; give it
        # run.contact_steps steps (at ~3 steps per contact a 1000-layer bed at 1.6 g
        # gains energy from impact to impact and blows up; at 8 it is stable)
        dt = min(dt, math.pi / w_max / run["contact_steps"])
    f_max = excitation.max_frequency
    if f_max > 0:
        dt = min(dt, 1.0 / (f_max * run["steps_per_period"]))
    return dt


def choose_dt(chain, excitation, run, unilateral=False):
    """Return (dt, dt_limit) in seconds for a scene's run section."""
    limit = 2.0 / gershgorin_omega_max(chain.mass, chain.stiffness_max)
    if run["dt"] == "auto":
        ri = run["record_interval"]
        dt = needed_dt(chain, excitation, run, unilateral)
        dt = ri / math.ceil(ri / dt - 1e-9)
    else:
        dt = float(run["dt"])
    return dt, limit


def stiffness_table(chain, scene, size=2049):
    """Stiffness and theta against closure fraction (wedge-in), shape (2, size).

    ``density`` (Ch. 4: denser packing -> theta closer to 60 deg): a layer thinned by a
    fraction q has density rho0 / (1 - q), ratio R = rho_p / rho and theta from Eq.
    (4-26). When the scene gives theta explicitly the Eq. (4-26) change is added to it
    (theta0 + theta(R) - theta(R0)); theta is capped at 60 deg. ``contact`` (Ch. 5):
    tan(theta) = (1 - q) tan(theta0), the contact angle falls. ``fixed``: theta0.
    Returns (table, step) with step the fraction spacing.
    """
    mat = chain.material
    rho0, rho_max = mat["bulk_density"], mat["max_bulk_density"]
    q_max = max(1.0 - rho0 / rho_max, 1e-12)
    q = np.linspace(0.0, q_max, size)
    theta0 = mat["theta0"]
    rho_p = mat.get("particle_density")
    relation = scene.get("model.theta_relation")
    if relation == "contact":
        # Ch. 5 (Figs. 5-1, 5-2): the layer spacing shrinks from h to h - dh while the
        # horizontal spacing AB stays, so tan(theta) = h / AB falls with the closure
        th = np.degrees(np.arctan((1.0 - q) * math.tan(math.radians(theta0))))
    elif relation == "density" and rho_p:
        ratio = np.clip(rho_p * (1.0 - q) / rho0, RATIO_DENSEST, RATIO_LOOSEST)
        th = np.array([structure_angle_from_ratio(r) for r in ratio])
        th = np.minimum(theta0 + th - th[0], THETA_DENSEST)
    else:
        th = np.full(size, theta0)
    k_a = mat["unit_area_rigidity"]
    stiff = 2.0 * k_a * np.sin(np.radians(th)) ** 2
    return np.vstack([stiff, th]), q_max / (size - 1)


def a_max(excitation):
    """Largest floor amplitude of a drive (m)."""
    return float(np.max(np.abs(excitation.levels))) if excitation.levels.size else 0.0


def _modal_operators(chain, ratio, dt):
    """Implicit update of modal damping: C = M Phi diag(2 zeta w_j) Phi^T M (Phi mass-normalised).

    Returns A, B with v_{n+1/2} = A v_{n-1/2} + B F_n, from (M/h + C/2) v+ = (M/h - C/2) v- + F.
    """
    from sim.modes import natural_modes

    modes = natural_modes(chain.mass, chain.stiffness)
    mphi = chain.mass[:, None] * modes.shapes.T
    c = mphi @ np.diag(2.0 * ratio * np.sqrt(np.maximum(modes.omega2, 0.0))) @ mphi.T
    m = np.diag(chain.mass)
    lhs = m / dt + 0.5 * c
    return np.stack([np.linalg.solve(lhs, m / dt - 0.5 * c), np.linalg.solve(lhs, np.eye(chain.n))])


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


class CentralDifference(Integrator):
    """Central difference / leapfrog with implicit time-centred damping (see sim.core.kernel)."""

    name = "central-difference"
    order = 2
    max_chunk = 16384  # steps per kernel call: bounds the excitation sample arrays

    def _step_impl(self, n_steps, recorder):
        s = self.sim
        done_total = 0
        while done_total < n_steps:
            step0 = s.step
            todo = min(n_steps - done_total, self.max_chunk)
            t = (step0 + np.arange(todo + 1)) * s.dt
            s.params[L.P_STEP0] = step0
            z, zd, om, ph = s.excitation.sample(t)
            taken, count = s.kernel(todo, s.flags, s.params, s.const, s.state, s.acc, s.modal,
                                    s.table, s.qtable, z, zd, om, ph, s.rec_every, step0 % s.rec_every, recorder.scalar,
                                    recorder.layer, recorder.count, s.fs, s.vnew, s.work)
            new_records = count - recorder.count
            if new_records:
                first = step0 + (-step0) % s.rec_every
                recorder.steps[recorder.count:count] = first + s.rec_every * np.arange(new_records)
            recorder.count = count
            s.step += taken
            done_total += taken
            if recorder.full:
                recorder.drain()
        x, v = s.state[L.S_X], s.state[L.S_V]
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(v)) and np.all(np.isfinite(s.acc))):
            return False, ("the state became non-finite: the integration is unstable "
                           f"(dt = {s.dt:.4g} s, stability limit {s.dt_limit:.4g} s); "
                           "likely cause: a time step above the limit or a stiffness/mass out of range")
        if np.max(np.abs(x)) > s.x_bound:
            return False, (f"a layer moved {np.max(np.abs(x)):.3g} m from its rest position (bound {s.x_bound:.3g} m): "
                           f"the integration is unstable (dt = {s.dt:.4g} s, limit {s.dt_limit:.4g} s) or the "
                           "drive is far outside the model's range")
        bound = 10.0 * (s.energy_ref + abs(s.acc[L.A_WORK])) + 1e-300
        if s.acc[L.A_MAXE] > bound:
            return False, ("runaway energy: the chain holds more than 10x the work put in "
                           f"({s.acc[L.A_MAXE]:.3g} vs {s.acc[L.A_WORK]:.3g} J/m^2); the integration is "
                           f"unstable (dt = {s.dt:.4g} s, limit {s.dt_limit:.4g} s)")
        return True, ""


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
        t = (s.step + np.arange(2)) * s.dt
        params = s.params.copy()
        params[L.P_STEP0] = s.step
        z, zd, om, ph = s.excitation.sample(t)
        _taken, count = s.kernel(1, s.flags, params, s.const, s.state.copy(), s.acc.copy(), s.modal, s.table,
                                 s.qtable, z, zd, om, ph, 1, 0, recorder.scalar, recorder.layer, recorder.count,
                                 s.fs.copy(), s.vnew.copy(), s.work.copy())
        if count > recorder.count:
            recorder.steps[recorder.count] = s.step
            recorder.count = count


INTEGRATORS = {"central-difference": CentralDifference}


class Recorder:
    """Fixed-size record buffers; ``drain`` hands full buffers to a sink."""

    def __init__(self, n_layers, n_layer_kinds, capacity, dt, sink=None):
        self.scalar = np.zeros((capacity, L.N_REC))
        self.layer = np.zeros((n_layer_kinds, capacity, n_layers))
        self.steps = np.zeros(capacity, np.int64)
        self.count = 0
        self.dt = dt
        self.sink = sink

    @property
    def full(self):
        return self.count >= self.scalar.shape[0]

    def drain(self):
        if self.count and self.sink is not None:
            c = self.count
            self.sink(self.steps[:c].copy(), self.steps[:c] * self.dt, self.scalar[:c].copy(),
                      self.layer[:, :c].copy())
        self.count = 0


class Simulation:
    """A scene assembled into packed arrays, ready to step.

    Attributes: ``chain``, ``damping``, ``excitation``, ``dt``, ``dt_limit``,
    ``step`` (steps taken), packed ``flags``/``params``/``const``/``state``/``acc``.
    """

    def __init__(self, scene, backend="numba", allow_unstable=False, integrator="central-difference"):
        self.scene = scene
        self.chain = chain = build_chain(scene)
        self.damping = build_damping(scene, chain)
        self._quadrature = (self.damping.kind == "friction" and self.damping.form == "appendix-a"
                            and not self.damping.relative)
        self.excitation = build_excitation(scene, self._floor_for_top)
        run = scene.section("run")
        self.unilateral = scene.get("model.contact") == "unilateral"
        self.dt, self.dt_limit = choose_dt(chain, self.excitation, run, self.unilateral)
        if run["dt"] != "auto" and self.dt >= self.dt_limit and not allow_unstable:
            raise SceneError(f"`run.dt` must be below the stability limit {self.dt_limit:.6g} s "
                             f"(2 / w_max, w_max = {2 / self.dt_limit:.6g} rad/s), got {self.dt:g}; "
                             "use --allow-unstable to run anyway", key="run.dt", source=scene.source)
        self.rec_every = max(1, round(run["record_interval"] / self.dt))
        self.n_steps = int(round(run["duration"] / self.dt))
        #: things the user should know before the run starts (printed by the CLI)
        self.warnings = self._warnings(run)
        self.backend = backend
        self.kernel = BACKENDS[backend]()
        self.integrator = INTEGRATORS[integrator](self)
        self.layer_names = [k for k in L.LAYER_OBSERVABLES if k in run["record"]]
        self._pack()
        self.step = 0

    def _warnings(self, run):
        out = []
        ri = run["record_interval"]
        if run["dt"] == "auto":
            if self.dt >= ri * (1 - 1e-9) and self.dt < needed_dt(self.chain, self.excitation, run, self.unilateral):
                out.append(f"`run.record_interval` = {ri:g} s is shorter than the time step the scene needs; "
                           f"the step is shortened to it ({self.dt:.4g} s) and every step is recorded")
        elif abs(self.rec_every * self.dt - ri) > 1e-9 * ri:
            out.append(f"`run.record_interval` = {ri:g} s is not a whole number of steps of `run.dt` = "
                       f"{self.dt:g} s: records are taken every {self.rec_every * self.dt:.6g} s")
        gamma = a_max(self.excitation) * (2 * math.pi * self.excitation.max_frequency) ** 2 / 9.81
        if gamma > GAMMA_WARN:
            out.append(f"the floor acceleration reaches {gamma:.3g} g (Gamma = A w^2 / g): far beyond shaker "
                       f"tables and vibrators (at most about {GAMMA_WARN:g} g) and outside the range the layered "
                       "model was checked in; check `excitation.amplitude` (m) and `frequency` (Hz)")
        return out

    # -- assembly ----------------------------------------------------------------
    def _floor_for_top(self, amplitude, frequency):
        """Floor phasor giving the top amplitude in steady state, in the scene's own model.

        Appendix A friction (quadrature force) is the thesis recurrence itself (Eq. 4-20,
        4-22, continued one layer to the floor); every other damper uses the banded,
        self-consistent describing-function solve.
        """
        omega = 2.0 * math.pi * frequency
        if self._quadrature:
            from sim.steady.thesis import recurrence

            return complex(recurrence(self.chain, self.damping, omega, amplitude).z)
        from sim.steady.banded import floor_for_top

        return floor_for_top(self.chain, self.damping, omega, amplitude)

    def _quadrature_table(self):
        """Appendix A friction force amplitudes per drive level, from the thesis recurrence.

        The code's damping force ``min(C_a, w^2 m Re X_i)`` in quadrature with the top is
        a frequency-domain construct: made a feedback on a running estimate of Re X_i in
        the time domain it is unstable (the loop gain through the chain's resonances
        exceeds 1; tried, it grows 1e12-fold per second). It is therefore applied open
        loop, with the amplitudes of the recurrence's steady state at each level of the
        drive, blended through the same ramps: the time-domain steady state is then the
        recurrence solution exactly (the chain is linear in the floor motion and these
        forces), and the settlement follows each layer's amplitude as in the thesis.
        The thesis model has no other damping, so free vibration started by the ramps
        would never decay; ``model.transient_damping`` (a damping ratio at the drive
        frequency) adds a dashpot on the velocity relative to the recurrence's steady
        motion Im(X_i e^{i phi}) (open loop too): it damps free vibration and vanishes
        in steady state. A dashpot on the velocity minus a lock-in estimate of its
        drive-frequency part was tried first and did not converge (feedback again).
        """
        from sim.steady.thesis import recurrence

        ex = self.excitation
        zero = np.zeros(self.chain.n)
        rows = [(zero, zero, zero)]
        if ex.applied_at != "top" or ex.kind not in ("sine", "steps"):
            raise SceneError('friction_form = "appendix-a" (the code\'s quadrature force) is defined for a sine '
                             'or amplitude steps with the top amplitude prescribed; use excitation.applied_at = '
                             '"top" with type "sine" or "steps", or friction_form = "eq-4-3"',
                             key="model.friction_form", source=self.scene.source)
        for amp in ex.prescribed:
            res = recurrence(self.chain, self.damping, 2.0 * math.pi * ex.frequency, amp)
            rows.append((res.force.imag.copy(), res.x.real.copy(), res.x.imag.copy()))
        return np.ascontiguousarray(np.array(rows).transpose(1, 0, 2))

    def _pack(self):
        chain, damping, m = self.chain, self.damping, self.scene.section("model")
        n = chain.n
        flags = np.zeros(L.N_FLAGS, np.int64)
        flags[L.F_CONTACT] = 1 if m["contact"] == "unilateral" else 0
        flags[L.F_DAMPING] = _DAMP_CODES[damping.kind]
        flags[L.F_REFERENCE] = 1 if damping.relative else 0
        flags[L.F_FORM] = 1 if damping.form == "appendix-a" else 0
        consolidate = m["consolidation"] == "wedge-in"
        flags[L.F_CONSOLIDATION] = int(consolidate)
        flags[L.F_THETA] = 0 if m["theta_relation"] != "fixed" else 1
        est = 0
        if consolidate or (damping.kind == "friction" and not damping.relative):
            est |= L.EST_ABS
        if damping.kind == "friction" and damping.relative:
            est |= L.EST_REL
        self.qtable = np.zeros((3, 2, n))
        if self._quadrature:
            flags[L.F_QUADRATURE] = 1
            self.qtable = self._quadrature_table()
            est |= L.EST_ABS
        flags[L.F_ESTIMATE] = est
        flags[L.F_COLUMN_CAP] = 1 if m["closure_cap"] == "column" else 0
        for name in self.layer_names:
            flags[L.LAYER_OBSERVABLES[name][0]] = 1
        params = np.zeros(L.N_PARAMS)
        params[L.P_DT] = self.dt
        params[L.P_WINDOW] = m["amplitude_window"]
        f_drive = self.excitation.max_frequency
        every = max(1, int(1.0 / (8.0 * f_drive * self.dt))) if f_drive > 0 else 1
        params[L.P_CONS_EVERY] = every
        params[L.P_EST_EVERY] = max(1, int(1.0 / (25.0 * f_drive * self.dt))) if f_drive > 0 else 1
        tau = m["relaxation_time"]
        params[L.P_RELAX] = 1.0 if tau <= 0 else min(1.0, every * self.dt / tau)
        const = np.zeros((L.N_CONST, n))
        const[L.C_MASS] = chain.mass
        const[L.C_WEIGHT] = chain.weight
        const[L.C_PRELOAD] = chain.preload
        if damping.kind in ("friction", "coulomb"):
            const[L.C_VISC] = damping.capacity
            const[L.C_CAP] = damping.cap
        state = np.zeros((L.N_STATE, n))
        state[L.S_STIFF] = chain.stiffness
        if damping.kind == "friction" and not self._quadrature:
            # at rest (zero amplitude) until the first estimate: the capped coefficient
            w0 = 2.0 * math.pi * max(self.excitation.max_frequency, 1e-9)
            state[L.S_COEF] = damping.equivalent(np.zeros(n), w0)
        if damping.kind == "viscous":
            state[L.S_COEF] = damping.coefficient
        if self._quadrature and self.excitation.kind != "none":
            # free-vibration damper of the quadrature model (see _quadrature_table)
            state[L.S_COEF] = 2.0 * m["transient_damping"] * 2.0 * math.pi * self.excitation.frequency * chain.mass
        if chain.theta is not None:
            state[L.S_THETA] = chain.theta
        if consolidate:
            if chain.material.get("max_bulk_density") is None:
                raise SceneError("consolidation needs `material.max_bulk_density` or `material.particle_density`",
                                 key="material.max_bulk_density", source=self.scene.source)
            rho0 = chain.material["bulk_density"]
            const[L.C_CLOSURE_MAX] = chain.thickness * (1.0 - rho0 / chain.material["max_bulk_density"])
            const[L.C_THICKNESS] = chain.thickness
            params[L.P_COLUMN_LIMIT] = float(np.sum(const[L.C_CLOSURE_MAX]))
            # closures are on the n-1 pairs of layers (Appendix A): the bottom one never closes
            self.settlement_limit = (params[L.P_COLUMN_LIMIT] if m["closure_cap"] == "column"
                                     else float(np.sum(const[L.C_CLOSURE_MAX][:-1])))
            self.table, params[L.P_TABLE_STEP] = stiffness_table(chain, self.scene)
        else:
            self.table = np.zeros((2, 2))
            params[L.P_TABLE_STEP] = 1.0
            self.settlement_limit = None
        self.modal = (_modal_operators(chain, damping.ratio, self.dt) if damping.kind == "modal"
                      else np.zeros((2, 0, 0)))
        self.flags, self.params, self.const, self.state = flags, params, const, state
        self.acc = np.zeros(L.N_ACC)
        self.fs = np.zeros(n)
        self.vnew = np.zeros(n)
        self.work = np.zeros(n)
        # energy scale for the runaway check: static spring energy, or the drive's
        e_static = float(np.sum(0.5 * chain.preload**2 / chain.stiffness))
        a = a_max(self.excitation)
        # no layer of a bin moves kilometres: a displacement bound catches blow-ups that the
        # energy check misses because the work input grows with them
        height = float(np.sum(chain.thickness)) if chain.thickness is not None else 1.0
        self.x_bound = 1e3 * max(height, 1.0) + 1e3 * a_max(self.excitation)
        self.energy_ref = e_static + 0.5 * float(np.sum(chain.stiffness)) * a * a + 1e-30

    def set_initial(self, x=None, v=None):
        """Start from displacement x (m, from equilibrium) and velocity v (m/s) at t = 0.

        The half-step velocity v_{-1/2} = v_0 - (h/2) a_0 is set so that the scheme is
        second order from the first step.
        """
        n = self.chain.n
        x = np.zeros(n) if x is None else np.asarray(x, float)
        v = np.zeros(n) if v is None else np.asarray(v, float)
        from sim.core.reference import forces, net

        z0 = self.excitation.sample(np.zeros(1))[0][0]
        f = forces(x, z0, self.const[L.C_PRELOAD], self.state[L.S_STIFF], self.state[L.S_CLOSURE],
                   self.flags[L.F_CONTACT] == 1)
        a0 = net(f, self.const[L.C_WEIGHT]) / self.chain.mass
        self.state[L.S_X] = x
        self.state[L.S_V] = v - 0.5 * self.dt * a0
        stretch = np.append(x[1:], 0.0) - x
        self.energy_ref += float(0.5 * np.sum(self.chain.mass * v**2) + 0.5 * np.sum(self.chain.stiffness * stretch**2))

    def warm_up(self):
        """Compile (or load from numba's cache) the kernel with a zero-step call; return seconds."""
        t0 = time.perf_counter()
        one = np.zeros(1)
        rec = self.make_recorder(1)
        self.kernel(0, self.flags, self.params, self.const, self.state, self.acc, self.modal, self.table,
                    self.qtable, one, one, one + 1.0, np.zeros((4, 1)), self.rec_every, 0, rec.scalar, rec.layer, 0,
                    self.fs, self.vnew, self.work)
        return time.perf_counter() - t0

    def make_recorder(self, capacity=1024, sink=None):
        return Recorder(self.chain.n, len(self.layer_names), capacity, self.dt, sink)

    def record_final(self, recorder):
        """Add a record of the current (final) state; see :meth:`CentralDifference.record_current`."""
        self.integrator.record_current(recorder)

    def advance(self, n_steps, recorder):
        """Take n_steps steps; raise NumericalError on blow-up."""
        if not self.integrator.step(n_steps, recorder):
            raise NumericalError(self.integrator.message)

    def checkpoint_arrays(self):
        return {"state": self.state, "acc": self.acc}

    def restore(self, arrays, step):
        self.state[...] = arrays["state"]
        self.acc[...] = arrays["acc"]
        self.step = int(step)


def simulate(scene, n_steps=None, backend="numba", capacity=None, x0=None, v0=None):
    """Run a scene in memory (no file); return (Simulation, steps, records dict).

    records: name -> (T,) or (T, n) arrays for every scalar and recorded per-layer
    observable, plus "time". Convenient for tests and validation scripts.
    """
    sim = Simulation(scene, backend=backend)
    sim.set_initial(x0, v0)
    n_steps = sim.n_steps if n_steps is None else n_steps
    chunks = []
    rec = sim.make_recorder(capacity or 4096, sink=lambda *a: chunks.append(a))
    t0 = time.perf_counter()
    sim.advance(n_steps, rec)
    rec.drain()
    sim.wall_time = time.perf_counter() - t0
    out = {"step": np.concatenate([c[0] for c in chunks]) if chunks else np.zeros(0, np.int64)}
    out["time"] = out["step"] * sim.dt
    scal = np.concatenate([c[2] for c in chunks]) if chunks else np.zeros((0, L.N_REC))
    for name, (col, _unit) in L.SCALAR_OBSERVABLES.items():
        out[name] = scal[:, col]
    for j, name in enumerate(sim.layer_names):
        out[name] = np.concatenate([c[3][j] for c in chunks])
    return sim, out
