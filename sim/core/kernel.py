"""Compiled time-stepping kernel of the layered chain, one variant per component set.

Method: central difference (leapfrog; identical to velocity Verlet for the
conservative forces) with displacements at whole steps and velocities at half
steps::

    F_n        = spring, gravity and floor forces at x_n, z_n
    v_{n+1/2}  from  M (v_{n+1/2} - v_{n-1/2}) / h = F_n - C (v_{n+1/2} + v_{n-1/2}) / 2
    x_{n+1}    = x_n + h v_{n+1/2}

The damping term is time-centred and implicit (Newmark gamma = 1/2): a diagonal
(absolute) damper is a scalar division, a relative one a tridiagonal (Thomas)
solve, modal damping a dense precomputed operator. Implicit damping removes the
damping correction of the explicit scheme: the stability limit is h < 2 / w_max
for any damping (w_max: highest natural frequency, bounded by Gershgorin), and
the update is monotone (no sign flip of a velocity) while h c / 2m < 1, which the
friction cap guarantees. A Coulomb element is an impulse chosen per step so that
it never reverses the velocity it acts on (stick when the trial impulse is within
the capacity). Error: second order in h, O((w h)^2) phase error per period.

Observables at step n use the time-centred velocity v_n = (v_{n-1/2} + v_{n+1/2})/2.
Energy bookkeeping: with E_n = 0.5 m v_{n-1/2} v_{n+1/2} + U(x_n, z_n) the scheme
satisfies exactly (for linear springs)
E_{n+1} - E_n = 0.5 (F_fl,n + F_fl,n+1)(z_{n+1} - z_n) + 0.5 (x_{n+1} - x_n).(f_d,n + f_d,n+1),
with F_fl the floor force and f_d = m (v_{n+1/2} - v_{n-1/2}) / h - F_el(x_n) the
damper/friction force of the step, so work input and dissipation are accumulated
as these trapezoidal sums and the balance closes to round-off (unilateral
contact: to O(h^2) at the steps where a contact opens or closes).

Amplitude estimate (friction, wedge-in): the amplitude AT THE DRIVE FREQUENCY, by a
lock-in on the drive phase phi. For each layer (absolute) and each spring (relative
motion across it) the mean m of u is removed (a running mean, time constant
tau = window / f, of the residual u - re sin phi - im cos phi, so that the fitted
sinusoid leaves no ripple in it) and, with d = u - m and q = u'/w,
``re = <d sin phi + q cos phi>``, ``im = <d cos phi - q sin phi>`` (running means,
same tau), ``X^2 = re^2 + im^2``. For u = a sin phi + b cos phi both brackets are the
constants a and b at every instant, so the estimate is exact in steady state with no
ripple; content at other frequencies (free vibration after a ramp, harmonics of
impacts) beats against phi and is averaged out. It is sampled every
``params.est_every`` steps (about 25 samples per period): the lock-in products are
exact at every instant, so sparse sampling loses nothing in steady state.

Structure. :func:`kernel_for` compiles one kernel per :class:`~sim.core.state.Variant`
and consolidation law (cached on disk by numba, keyed on the variant, the law and every
compiled source, :mod:`sim.core.jit`): the components a scene does not use are
constants of the compiled code and drop out, so they cost nothing. A step is a few
phases, each a small inlined function: the springs and the velocity update
(:func:`diagonal_pass` fuses the springs, the diagonal damper, the energy sums, the
record, the estimators and the drift into one pass over the layers for the common
absolute dampers; the relative, Coulomb and modal dampers go through
:func:`general_velocity` and :func:`post_pass`), the floor's work, the scalar record.
The consolidation law (``sim.model.laws``: wedge-in, compaction, or one a user
registers) is handed to the factory and its jitted phases are inlined where they act:
``law.pre`` before the springs' forces (the step's closure increments), ``law.post``
after them (it reads ``scratch.fs``), ``law.update`` when it is due (every
``law.params.every`` steps, or once per drive cycle), ``law.fold`` before a record; each
a loop over the springs of its own. The per-step phases take the law's packed rows and
the few arrays they act on, never the bundles: an inlined helper pays reference counting
on every array it is handed at every call (the bundles hold about sixty), which was
measured to cost 40 % of the default scene's step. This module imports no law. ``sim.core.reference``
mirrors the phases in numpy, calling the law's numpy twins.
"""

import math

from sim.core.friction import coefficient
from sim.core.jit import jit
from sim.core.record import record_layers, record_scalars
from sim.core.state import COULOMB, FRICTION, MODAL, NONE, VISCOUS

# ---------------------------------------------------------------------------------------
# scalar helpers (one definition each)


@jit(inline="always")
def spring_force(preload, stiff, gap, closure, unilateral):
    """Compressive force of one spring with relative displacement ``gap`` (below - above)."""
    f = preload + stiff * (gap - closure)
    if unilateral and f < 0.0:
        f = 0.0
    return f


@jit(inline="always")
def spring_energy(force, preload, stiff, unilateral):
    """Elastic energy of a spring relative to its static state (J/m^2)."""
    if unilateral and force <= 0.0:
        return -0.5 * preload * preload / stiff
    d = (force - preload) / stiff
    return d * (preload + 0.5 * stiff * d)


@jit(inline="always")
def estimate(u, du, omega, sph, cph, alpha, mean, re, im, amp, i):
    """Lock-in amplitude at the drive frequency of element i (see module doc)."""
    # mean of the residual after the fitted sinusoid: no ripple at the drive frequency
    mean[i] += alpha * (u - re[i] * sph - im[i] * cph - mean[i])
    d = u - mean[i]
    q = du / omega
    re[i] += alpha * (d * sph + q * cph - re[i])
    im[i] += alpha * (d * cph - q * sph - im[i])
    amp[i] = math.sqrt(re[i] * re[i] + im[i] * im[i])


@jit(inline="always")
def damper_factor(h, coef, invm, fa, fb, i):
    """Implicit diagonal damper update v+ = fa v- + fb F: fa = (1-g)/(1+g), fb = h/(m(1+g)), g = h c/2m."""
    g = 0.5 * h * coef[i] * invm[i]
    fa[i] = (1.0 - g) / (1.0 + g)
    fb[i] = h * invm[i] / (1.0 + g)


@jit(inline="always")
def est_alpha(params, h, w):
    """Weight of one estimator sample: the sampling interval over the window's time constant."""
    alpha = params.est_every * h * w / (2.0 * math.pi * params.window)
    return alpha if alpha < 1.0 else 1.0


# ---------------------------------------------------------------------------------------
# phases


@jit(inline="always")
def _net(fs, weight, i):
    above = fs[i - 1] if i > 0 else 0.0
    return fs[i] - above - weight[i]


@jit(inline="always")
def coulomb_absolute(b, h):
    """Each layer's Coulomb element: the impulse never reverses the velocity it acts on."""
    c, v, vnew, fs = b.const, b.state.v, b.scratch.vnew, b.scratch.fs
    for i in range(v.size):
        vt = v[i] + h * _net(fs, c.weight, i) / c.mass[i]
        limit = h * c.capacity[i] / c.mass[i]
        if vt > limit:
            vnew[i] = vt - limit
        elif vt < -limit:
            vnew[i] = vt + limit
        else:
            vnew[i] = 0.0


@jit(inline="always")
def coulomb_relative(b, h, zdk):
    """Relative Coulomb elements: projected Gauss-Seidel on the impulses p_i.

    Element i acts +p on layer i and -p on layer i+1 (the floor is kinematic). Returns
    the force of the floor element on the bottom layer.
    """
    c, v, vnew, fs, p = b.const, b.state.v, b.scratch.vnew, b.scratch.fs, b.scratch.impulse
    mass = c.mass
    n = v.size
    limmax = 0.0
    for i in range(n):
        vnew[i] = v[i] + h * _net(fs, c.weight, i) / mass[i]
        p[i] = 0.0
        if h * c.capacity[i] > limmax:
            limmax = h * c.capacity[i]
    for _sweep in range(200):
        change = 0.0
        for i in range(n):
            p_old = p[i]
            va = vnew[i] - p_old / mass[i]
            if i + 1 < n:
                vb = vnew[i + 1] + p_old / mass[i + 1]
                inv = 1.0 / mass[i] + 1.0 / mass[i + 1]
            else:
                vb = zdk
                inv = 1.0 / mass[i]
            # the impulse that stops the relative motion, clipped to the capacity:
            # it can slow the relative velocity down to zero, never reverse it
            pi = -(va - vb) / inv
            lim = h * c.capacity[i]
            if pi > lim:
                pi = lim
            elif pi < -lim:
                pi = -lim
            vnew[i] = va + pi / mass[i]
            if i + 1 < n:
                vnew[i + 1] = vb - pi / mass[i + 1]
            p[i] = pi
            if abs(pi - p_old) > change:
                change = abs(pi - p_old)
        if change <= 1e-13 * limmax:
            break
    return p[n - 1] / h


@jit(inline="always")
def modal_update(b):
    """Modal damping: v+ = A v- + B F with the dense operators of sim.model.damping."""
    a, bb, v, vnew, fs, net = b.tables.modal_a, b.tables.modal_b, b.state.v, b.scratch.vnew, b.scratch.fs, b.scratch.net
    n = v.size
    for i in range(n):
        net[i] = _net(fs, b.const.weight, i)
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += a[i, j] * v[j] + bb[i, j] * net[j]
        vnew[i] = acc


@jit(inline="always")
def _acting(coef, force, unilateral):
    """Coefficient of a relative dashpot at this step: 0 while its unilateral spring (force) is open."""
    if unilateral and force <= 0.0:
        return 0.0
    return coef


@jit(inline="always")
def relative_viscous(b, h, zdk, V):
    """Relative dashpots: the tridiagonal time-centred system, by a Thomas sweep.

    With unilateral contact a dashpot acts only while its spring is closed (force > 0
    at step n): two layers that have come apart, or a bed in flight above the floor,
    are not held by it (the contact dashpot of DEM).

    m_i dv + h/2 [c_{i-1}(vb_i - vb_{i-1}) + c_i (vb_i - vb_{i+1})] = h F_i with vb the
    time-centred velocity; solved for vb, then v+ = 2 vb - v-. Returns the force of
    the floor dashpot on the bottom layer.
    """
    c, coef, v, vnew, fs = b.const, b.state.coef, b.state.v, b.scratch.vnew, b.scratch.fs
    rhs, upper = b.scratch.rhs, b.scratch.upper
    n = v.size
    cprev = 0.0
    for i in range(n):
        ci = _acting(coef[i], fs[i], V.unilateral)
        ca = _acting(coef[i - 1], fs[i - 1], V.unilateral) if i > 0 else 0.0
        diag = 2.0 * c.mass[i] / h + ca + ci
        r = 2.0 * c.mass[i] * v[i] / h + _net(fs, c.weight, i)
        if i + 1 == n:
            r += ci * zdk
        if i > 0:
            denom = diag - ca * cprev
            r = (r + ca * rhs[i - 1]) / denom
            cprev = ci / denom
        else:
            r = r / diag
            cprev = ci / diag
        rhs[i] = r
        upper[i] = cprev
    for i in range(n - 2, -1, -1):
        rhs[i] = rhs[i] + upper[i] * rhs[i + 1]
    fdfl = _acting(coef[n - 1], fs[n - 1], V.unilateral) * (zdk - rhs[n - 1])
    for i in range(n):
        vnew[i] = 2.0 * rhs[i] - v[i]
    return fdfl


@jit(inline="always")
def general_velocity(b, h, zdk, V):
    """Velocity update of the relative, Coulomb and modal dampers; returns the floor damper force."""
    if V.damping == COULOMB and not V.relative:
        coulomb_absolute(b, h)
        return 0.0
    if V.damping == COULOMB:
        return coulomb_relative(b, h, zdk)
    if V.damping == MODAL:
        modal_update(b)
        return 0.0
    return relative_viscous(b, h, zdk, V)


@jit(inline="always")
def diagonal_pass(b, k, zk, w, sph, cph, drive, recording, row, estimating, started, V, closes):
    """One step of an absolute (diagonal) damper, every per-layer phase fused in one pass.

    Springs, velocity update, damper-force bookkeeping, kinetic and elastic energy,
    the per-layer record, the absolute estimator and the friction update are all
    taken at layer i before its drift ``x_i += h v_{i+1/2}``: nothing later in the
    pass reads x_i (the spring above was done), so one sweep serves them all.
    With ``V.container`` the dampers and the amplitude estimate take each layer's
    motion relative to the container (the floor, velocity ``drive.zd``): the damper
    force -c (v - zd) does the work f zd on the chain (returned as ``wall``) and
    dissipates -f (v - zd). ``closes``: the springs subtract the consolidation law's
    closure (its own phases run before and after this pass). Returns (dissipation,
    kinetic, elastic, settlement, wall work) sums of the step.
    """
    c, s, sc = b.const, b.state, b.scratch
    x, v, fs = s.x, s.v, sc.fs
    n = x.size
    h = b.params.dt
    inv_h = 1.0 / h
    closing = closes
    zdk = drive.zd[k]
    dz = zk - b.acc.zprev[0]
    wall = 0.0
    damped = V.damping != NONE and (not V.quadrature or V.dashpot)
    tracked = V.energy and (damped or V.quadrature)
    friction = V.damping == FRICTION and not V.quadrature
    alpha = est_alpha(b.params, h, w) if estimating else 0.0
    if V.quadrature:
        jq = int(drive.qrow[k])
        bq = drive.qblend[k]
    diss = 0.0
    ke = 0.0
    el = 0.0
    settle = 0.0
    above = 0.0
    xi = x[0]
    for i in range(n):
        xb = x[i + 1] if i + 1 < n else zk
        f = spring_force(c.preload[i], s.stiff[i], xb - xi, s.closure[i] if closing else 0.0, V.unilateral)
        fs[i] = f
        fnet = f - above - c.weight[i]
        vi = v[i]
        if V.quadrature:
            # Appendix A friction: force amplitude D_i(t) (blended between drive levels) in
            # quadrature with the top motion, -D_i cos(phi), plus the optional dashpot on the
            # velocity relative to the recurrence's steady motion Im(X e^{i phi})
            t = b.tables
            dq = t.quad_force[jq, i] + bq * (t.quad_force[jq + 1, i] - t.quad_force[jq, i])
            xr = t.quad_re[jq, i] + bq * (t.quad_re[jq + 1, i] - t.quad_re[jq, i])
            xq = t.quad_im[jq, i] + bq * (t.quad_im[jq + 1, i] - t.quad_im[jq, i])
            fnet_t = fnet + (-dq * cph + s.coef[i] * w * (xr * cph - xq * sph))
        else:
            fnet_t = fnet
        if damped and V.container:
            vn = vi * sc.fa[i] + (fnet_t + s.coef[i] * zdk) * sc.fb[i]
        elif damped:
            vn = vi * sc.fa[i] + fnet_t * sc.fb[i]
        else:
            vn = vi + h * fnet_t * c.invm[i]
        if tracked:
            fdi = c.mass[i] * (vn - vi) * inv_h - fnet
            if started:
                if V.container:
                    diss -= 0.5 * (h * vi - dz) * (s.fd[i] + fdi)
                    wall += 0.5 * dz * (s.fd[i] + fdi)
                else:
                    diss -= 0.5 * h * vi * (s.fd[i] + fdi)
            s.fd[i] = fdi
        if recording:
            if V.energy:
                ke += 0.5 * c.mass[i] * vi * vn
                el += spring_energy(f, c.preload[i], s.stiff[i], V.unilateral) + c.weight[i] * xi
            if closing:
                settle += s.closure[i]
            record_layers(b.params.record, b.records.layer, row, i, xi, 0.5 * (vi + vn), f, s.closure[i], s.theta[i])
        if V.est_abs and estimating:
            if V.container:
                estimate(xi - zk, 0.5 * (vi + vn) - zdk, w, sph, cph, alpha, s.mean, s.re, s.im, s.amp, i)
            else:
                estimate(xi, 0.5 * (vi + vn), w, sph, cph, alpha, s.mean, s.re, s.im, s.amp, i)
            if friction:
                s.coef[i] = coefficient(b.params.friction_form, c.capacity[i], c.mass[i], c.cap[i], s.amp[i], w)
                damper_factor(h, s.coef, c.invm, sc.fa, sc.fb, i)
        v[i] = vn
        x[i] = xi + h * vn
        above = f
        xi = xb
    return diss, ke, el, settle, wall

@jit(inline="always")
def spring_pass(b, zk, V, closes):
    """Spring forces at step n into ``scratch.fs`` (``closes``: less the consolidation law's closures)."""
    x, s, c, fs = b.state.x, b.state, b.const, b.scratch.fs
    n = x.size
    closing = closes
    for i in range(n):
        xb = x[i + 1] if i + 1 < n else zk
        f = spring_force(c.preload[i], s.stiff[i], xb - x[i], s.closure[i] if closing else 0.0, V.unilateral)
        fs[i] = f

@jit(inline="always")
def post_pass(b, k, zk, zdk, w, sph, cph, recording, row, estimating, started, V, closes):
    """Damper-force bookkeeping, record, estimators, friction update and drift after a general update.

    Returns (dissipation, kinetic, elastic, settlement, wall work = 0) sums of the step.
    """
    c, s, sc = b.const, b.state, b.scratch
    x, v, vnew, fs = s.x, s.v, sc.vnew, sc.fs
    n = x.size
    h = b.params.dt
    diss = 0.0
    ke = 0.0
    el = 0.0
    settle = 0.0
    for i in range(n):
        if V.energy:
            fdi = c.mass[i] * (vnew[i] - v[i]) / h - _net(fs, c.weight, i)
            if started:
                diss -= 0.5 * h * v[i] * (s.fd[i] + fdi)
            s.fd[i] = fdi
        if recording:
            if V.energy:
                ke += 0.5 * c.mass[i] * v[i] * vnew[i]
                el += spring_energy(fs[i], c.preload[i], s.stiff[i], V.unilateral) + c.weight[i] * x[i]
            if closes:
                settle += s.closure[i]
            record_layers(b.params.record, b.records.layer, row, i, x[i], 0.5 * (v[i] + vnew[i]), fs[i], s.closure[i],
                          s.theta[i])
    if estimating:
        alpha = est_alpha(b.params, h, w)
        for i in range(n):
            vbar = 0.5 * (v[i] + vnew[i])
            if V.est_abs:
                estimate(x[i], vbar, w, sph, cph, alpha, s.mean, s.re, s.im, s.amp, i)
            if V.est_rel:
                xb = x[i + 1] if i + 1 < n else zk
                vb = 0.5 * (v[i + 1] + vnew[i + 1]) if i + 1 < n else zdk
                estimate(x[i] - xb, vbar - vb, w, sph, cph, alpha, s.rmean, s.rre, s.rim, s.ramp, i)
        if V.damping == FRICTION:
            for i in range(n):
                a = s.ramp[i] if V.relative else s.amp[i]
                s.coef[i] = coefficient(b.params.friction_form, c.capacity[i], c.mass[i], c.cap[i], a, w)
    for i in range(n):
        v[i] = vnew[i]
        x[i] += h * vnew[i]
    return diss, ke, el, settle, 0.0


@jit(inline="always")
def floor_work(acc, zk, f_floor, fdfl, diss, started):
    """Work of the floor on the chain over the step (trapezoidal), and the step's dissipation."""
    if started:
        dz = zk - acc.zprev[0]
        acc.work[0] += 0.5 * (acc.ffl[0] + f_floor) * dz + 0.5 * (acc.fdfl[0] + fdfl) * dz
        diss += 0.5 * (acc.fdfl[0] + fdfl) * dz
    acc.diss[0] += diss
    acc.ffl[0] = f_floor
    acc.fdfl[0] = fdfl
    acc.zprev[0] = zk
    acc.started[0] = 1.0


@jit(inline="always")
def scalar_record(r, acc, zk, top, ke, el, settle):
    """One row of the scalar records (sim.core.observables); the largest energy for the runaway check."""
    record_scalars(r, settle, zk, top, ke, el, acc.diss[0] + acc.cons[0], acc.work[0])
    if ke + el > acc.maxe[0]:
        acc.maxe[0] = ke + el


@jit(inline="always")
def _first(offset, every):
    """Local index of the first step k >= 0 with (offset + k) % every == 0."""
    return (-offset) % every


_KERNELS = {}


def kernel_for(variant, law):
    """The compiled kernel of one component set and consolidation law (built once per process,
    cached on disk; ``law``: a :class:`sim.model.laws.Law`, whose phases it inlines)."""
    key = (variant, law.key)
    if key not in _KERNELS:
        _KERNELS[key] = _build(variant, law)
    return _KERNELS[key]


def _build(V, law):
    diagonal = not V.relative and V.damping in (NONE, VISCOUS, FRICTION)
    # numba closes over the law's jitted phases one by one (not over the Law object); a phase
    # the law does not have is a constant False branch and drops out of the compiled code
    law_pre, law_post, law_fold, law_update = law.pre, law.post, law.fold, law.update
    has_pre, has_post, has_fold = law_pre is not None, law_post is not None, law_fold is not None
    per_cycle, per_steps = law.update_every == "cycle", law.update_every == "steps"
    closes = law.closes

    # cached on disk only for the package's own laws: a cache index names the types of every
    # kernel it holds, and one whose law lives in a module other processes cannot import
    # (a test's, a user's script) would make the whole index unreadable for them
    @jit(cache=law.module.__name__.startswith("sim."))
    def run_chunk(n_steps, step0, rec_count, b, drive):
        """Advance the chain by up to ``n_steps`` steps from global step ``step0``.

        Parameters
        ----------
        n_steps : int  steps to take; ``drive`` holds n_steps + 1 samples (steps n..n+n_steps)
        step0 : int  global index of the first step (records at indices divisible by
            ``params.rec_every``, estimates and the law's updates on their own grids)
        rec_count : int  records already in ``b.records``
        b : Bundles  const, state (advanced in place), acc, params, tables, records, scratch, law
        drive : Drive  floor motion, drive frequency and phase at each step of the chunk

        Returns
        -------
        (steps_taken, rec_count) ; steps_taken < n_steps when the record buffer is full
        """
        p, s, acc = b.params, b.state, b.acc
        n = s.x.size
        h = p.dt
        # the law's phases take its packed rows, not the bundles (module doc)
        rows, crows, lp = b.law.rows, b.law.crows, b.law.params
        closure, fs, stiff = s.closure, b.scratch.fs, s.stiff
        if diagonal and V.damping != NONE:
            for i in range(n):
                damper_factor(h, s.coef, b.const.invm, b.scratch.fa, b.scratch.fb, i)
        n_rec_max = b.records.scalar.shape[0]
        next_rec = _first(step0, p.rec_every)
        next_est = _first(step0, p.est_every) if (V.est_abs or V.est_rel) else n_steps
        next_update = _first(step0 + 1, lp.every) if per_steps else n_steps
        k = 0
        while k < n_steps:
            recording = k == next_rec
            if recording:
                if rec_count >= n_rec_max:
                    if has_fold:
                        law_fold(rows, acc.cons)
                    return k, rec_count
                next_rec += p.rec_every
            estimating = k == next_est
            if estimating:
                next_est += p.est_every
            zk = drive.z[k]
            w = drive.omega[k]
            sph, cph = drive.sin[k], drive.cos[k]
            started = acc.started[0] > 0.0
            top = s.x[0]
            dn = w * h / (2.0 * math.pi)  # drive cycles in this step
            if has_pre:
                law_pre(rows, crows, lp, closure, dn)
            if diagonal:
                diss, ke, el, settle, wall = diagonal_pass(b, k, zk, w, sph, cph, drive, recording, rec_count,
                                                           estimating, started, V, closes)
                fdfl = 0.0
            else:
                spring_pass(b, zk, V, closes)
                fdfl = general_velocity(b, h, drive.zd[k], V)
                diss, ke, el, settle, wall = post_pass(b, k, zk, drive.zd[k], w, sph, cph, recording, rec_count,
                                                       estimating, started, V, closes)
            if has_post:
                law_post(rows, crows, lp, fs, stiff)
            if V.energy:
                if V.container:
                    acc.work[0] += wall
                floor_work(acc, zk, fs[n - 1], fdfl, diss, started)
            else:
                acc.started[0] = 1.0
            if recording:
                if has_fold:
                    law_fold(rows, acc.cons)
                scalar_record(b.records.scalar[rec_count], acc, zk, top, ke, el, settle)
                rec_count += 1
            if per_steps and k == next_update:
                next_update += lp.every
                law_update(b, 1.0, V.unilateral)
            if per_cycle:
                acc.ncyc[0] += dn
                if acc.ncyc[0] >= 1.0:
                    law_update(b, acc.ncyc[0], V.unilateral)
                    acc.ncyc[0] = 0.0
            k += 1
        if has_fold:
            law_fold(rows, acc.cons)
        return k, rec_count

    return run_chunk
