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
constants of the compiled code and drop out, so they cost nothing. Two step loops:

* absolute (diagonal) dampers, the common case (:func:`_build_diagonal`): a step is a few
  passes over the layers, each a loop the compiler vectorizes (no chain of dependent
  additions across the layers: each layer keeps its own dissipation sum, folded into the
  total at a record): the springs' forces with the law's per-spring phases, the velocity
  update and the damper's work (:func:`velocity_pass`), and only where they are due the
  record (:func:`record_pass`) and the estimate with the friction update
  (:func:`estimate_pass`), which read step n before the :func:`drift`. A step with neither
  (half of the default scene's) drifts in the velocity pass. The arrays are taken out of
  the bundles once per chunk: an inlined helper handed the bundles pays reference counting
  on each of their arrays at every call, measured at a third of the step, so the per-step
  passes take arrays and the bundles go only to the law's update when it is due;
* relative, Coulomb and modal dampers (:func:`_build_general`): the springs, the damper's
  velocity update (:func:`general_velocity`), then the bookkeeping and the drift
  (:func:`post_pass`).

The consolidation law (``sim.model.laws``: wedge-in, compaction, or one a user
registers) is handed to the factory and its jitted phases are inlined where they act
(:func:`_law_phases`): ``law.pre`` before the springs' forces (the step's closure
increments), ``law.post`` after them (it reads ``scratch.fs``), or their per-spring forms
``law.pre_at`` / ``law.post_at`` inside the springs' loop; ``law.update`` when it is due
(every ``law.params.every`` steps, or once per drive cycle), ``law.fold`` before a record.
This module imports no law. ``sim.core.reference`` mirrors the phases in numpy, calling the
law's numpy twins; the two agree to round-off.
"""

import math

from sim.core.friction import coefficient
from sim.core.jit import jit
from sim.core.record import record_layers, record_rows, record_scalars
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
def lock_in(u, du, omega, sph, cph, alpha, mean, re, im):
    """One lock-in sample (see module doc) of an element whose estimator holds ``mean``, ``re``,
    ``im``; returns them updated and the amplitude. Scalars only: an inlined helper handed
    arrays pays reference counting on each at every call, which in a loop over the layers costs
    more than the arithmetic."""
    # mean of the residual after the fitted sinusoid: no ripple at the drive frequency
    mean += alpha * (u - re * sph - im * cph - mean)
    d = u - mean
    q = du / omega
    re += alpha * (d * sph + q * cph - re)
    im += alpha * (d * cph - q * sph - im)
    return mean, re, im, math.sqrt(re * re + im * im)


@jit(inline="always")
def estimate(u, du, omega, sph, cph, alpha, mean, re, im, amp, i):
    """Lock-in amplitude at the drive frequency of element i, in its arrays (:func:`lock_in`)."""
    mean[i], re[i], im[i], amp[i] = lock_in(u, du, omega, sph, cph, alpha, mean[i], re[i], im[i])


@jit(inline="always")
def damper_factors(h, coef, invm):
    """Implicit diagonal damper update v+ = fa v- + fb F: fa = (1-g)/(1+g), fb = h/(m(1+g)), g = h c/2m."""
    g = 0.5 * h * coef * invm
    return (1.0 - g) / (1.0 + g), h * invm / (1.0 + g)


@jit(inline="always")
def est_alpha(params, h, w):
    """Weight of one estimator sample: the sampling interval over the window's time constant."""
    alpha = params.est_every * h * w / (2.0 * math.pi * params.window)
    return alpha if alpha < 1.0 else 1.0


# ---------------------------------------------------------------------------------------
# phases


@jit(inline="always")
def _net(fs, weight, fw, i, wall):
    """Net elastic and gravity force on layer i: the springs', and with ``wall`` its wall spring's ``fw``."""
    above = fs[i - 1] if i > 0 else 0.0
    if wall:
        return fs[i] - above - weight[i] + fw[i]
    return fs[i] - above - weight[i]


@jit(inline="always")
def wall_rest(closure, wrest):
    """Each layer's wall-spring rest position below its start: the sum of the closures of the
    springs below it (spring i is under layer i, layer 0 on top), so that a settled layer rests on
    its wall as it did before it settled (sim.model.wall)."""
    below = 0.0
    for i in range(closure.size - 1, -1, -1):
        below += closure[i]
        wrest[i] = below


@jit(inline="always")
def wall_force(g, z, r, x):
    """One layer's wall spring force g (z - r - x): container at z, rest position r below the start,
    layer at x (sim.model.wall)."""
    return g * (z - r - x)


@jit(inline="always")
def wall_work(g, fw, zk, dz, r, x, hv):
    """The container's work on one layer through its wall spring over the step (trapezoidal): the
    force ``fw`` at step n and the force at step n-1 (container at zk - dz, layer at x - h v)."""
    return 0.5 * dz * (fw + wall_force(g, zk - dz, r, x - hv))


@jit(inline="always")
def wall_energy(g, x, r, zk):
    """One wall spring's elastic energy 0.5 g (x + r - z)^2."""
    return 0.5 * g * (x + r - zk) ** 2


@jit(inline="always")
def wall_slide(g, cap, z, r, x, slip, i):
    """A Jenkins wall's force on layer i: the spring's trial force g (z - r - p - x), returned to
    +-``cap`` by a slip of the slider (``slip[i]``, p, updated; return mapping) when it exceeds it.
    Returns (force, slip of this step) (sim.model.wall)."""
    f = g * (z - r - slip[i] - x)
    if f > cap:
        dp = (f - cap) / g
        slip[i] += dp
        return cap, dp
    if f < -cap:
        dp = (f + cap) / g
        slip[i] += dp
        return -cap, dp
    return f, 0.0


@jit(inline="always")
def slide_step(f, fprev, dp, dz):
    """A Jenkins wall's (loss, container's work) over one step, trapezoidal in its force: the slip
    at the step's mean force, 0.5 (f_n + f_n-1) dp, which closes the spring's energy exactly
    (E_n - E_n-1 = 0.5 (f_n + f_n-1) (dz - dx - dp)), and 0.5 (f_n + f_n-1) dz."""
    mean = 0.5 * (f + fprev)
    return mean * dp, mean * dz


@jit(inline="always")
def wall_at(r, slip, i, V):
    """Layer i's wall rest position below its start: its settlement ``r[i]``, and with a slider its slip."""
    return r[i] + slip[i] if V.slip else r[i]


@jit(inline="always")
def wall_forces(x, ground, wcap, zk, dz, wrest, wslip, wforce, fw, tracked, V):
    """Each layer's wall force at step n (:func:`wall_force`; with a slider :func:`wall_slide`);
    returns the slips' (loss, container's work) of the step when ``tracked`` (:func:`slide_step`)."""
    loss = 0.0
    work = 0.0
    for i in range(x.size):
        if V.slip:
            f, dp = wall_slide(ground[i], wcap[i], zk, wrest[i], x[i], wslip, i)
            if tracked:
                d, wk = slide_step(f, wforce[i], dp, dz)
                loss += d
                work += wk
            wforce[i] = f
            fw[i] = f
        else:
            fw[i] = wall_force(ground[i], zk, wrest[i], x[i])
    return loss, work


@jit(inline="always")
def coulomb_absolute(b, h, V):
    """Each layer's Coulomb element: the impulse never reverses the velocity it acts on."""
    c, v, vnew, fs = b.const, b.state.v, b.scratch.vnew, b.scratch.fs
    for i in range(v.size):
        vt = v[i] + h * _net(fs, c.weight, b.scratch.fw, i, V.wall) / c.mass[i]
        limit = h * c.capacity[i] / c.mass[i]
        if vt > limit:
            vnew[i] = vt - limit
        elif vt < -limit:
            vnew[i] = vt + limit
        else:
            vnew[i] = 0.0


@jit(inline="always")
def coulomb_relative(b, h, zdk, V):
    """Relative Coulomb elements: projected Gauss-Seidel on the impulses p_i.

    Element i acts +p on layer i and -p on layer i+1 (the floor is kinematic). Returns
    the force of the floor element on the bottom layer.
    """
    c, v, vnew, fs, p = b.const, b.state.v, b.scratch.vnew, b.scratch.fs, b.scratch.impulse
    mass = c.mass
    n = v.size
    limmax = 0.0
    for i in range(n):
        vnew[i] = v[i] + h * _net(fs, c.weight, b.scratch.fw, i, V.wall) / mass[i]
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
def modal_update(b, V):
    """Modal damping: v+ = A v- + B F with the dense operators of sim.model.damping."""
    a, bb, v, vnew, fs, net = b.tables.modal_a, b.tables.modal_b, b.state.v, b.scratch.vnew, b.scratch.fs, b.scratch.net
    n = v.size
    for i in range(n):
        net[i] = _net(fs, b.const.weight, b.scratch.fw, i, V.wall)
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
        r = 2.0 * c.mass[i] * v[i] / h + _net(fs, c.weight, b.scratch.fw, i, V.wall)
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
        coulomb_absolute(b, h, V)
        return 0.0
    if V.damping == COULOMB:
        return coulomb_relative(b, h, zdk, V)
    if V.damping == MODAL:
        modal_update(b, V)
        return 0.0
    return relative_viscous(b, h, zdk, V)


@jit(inline="always")
def post_pass(b, k, zk, zdk, w, sph, cph, recording, row, estimating, started, V, closes):
    """Damper-force bookkeeping, record, estimators, friction update and drift after a general update.

    Returns (dissipation, kinetic, elastic, settlement, wall work) sums of the step: the wall
    work is the container's through the wall springs (``V.wall``, trapezoidal), else 0.
    """
    c, s, sc = b.const, b.state, b.scratch
    x, v, vnew, fs = s.x, s.v, sc.vnew, sc.fs
    n = x.size
    h = b.params.dt
    diss = 0.0
    ke = 0.0
    el = 0.0
    settle = 0.0
    wall = 0.0
    dz = zk - b.acc.zprev[0]
    for i in range(n):
        if V.wall and not V.slip and V.energy and started:
            wall += wall_work(c.ground[i], sc.fw[i], zk, dz, sc.wrest[i], x[i], h * v[i])
        if V.energy:
            fdi = c.mass[i] * (vnew[i] - v[i]) / h - _net(fs, c.weight, b.scratch.fw, i, V.wall)
            if started:
                diss -= 0.5 * h * v[i] * (s.fd[i] + fdi)
            s.fd[i] = fdi
        if recording:
            if V.energy:
                ke += 0.5 * c.mass[i] * v[i] * vnew[i]
                el += spring_energy(fs[i], c.preload[i], s.stiff[i], V.unilateral) + c.weight[i] * x[i]
                if V.wall:
                    el += wall_energy(c.ground[i], x[i], wall_at(sc.wrest, s.wslip, i, V), zk)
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
    return diss, ke, el, settle, wall


@jit(inline="always")
def floor_work(acc, zk, f_floor, fdfl, diss, started, energy):
    """Work of the floor on the chain over the step (trapezoidal), and the step's dissipation
    (without ``energy`` only that a step was taken)."""
    if energy:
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
def drift(x, v, vnew, h):
    """x_{n+1} = x_n + h v_{n+1/2}, after the passes that read step n."""
    for i in range(x.size):
        v[i] = vnew[i]
        x[i] += h * vnew[i]


@jit(inline="always")
def total(a):
    """Sum of the array ``a`` in four interleaved partial sums (no chain of dependent additions)."""
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    s3 = 0.0
    n4 = a.size - a.size % 4
    for i in range(0, n4, 4):
        s0 += a[i]
        s1 += a[i + 1]
        s2 += a[i + 2]
        s3 += a[i + 3]
    for i in range(n4, a.size):
        s0 += a[i]
    return (s0 + s1) + (s2 + s3)


@jit(inline="always")
def velocity_pass(x, v, vnew, fs, weight, fa, fb, invm, mass, coef, fd, dsum, wsum, t, jq, bq, w, sph, cph, zk, zdk,
                  dz, h, walls, started, observing, V):
    """The velocity update of a diagonal damper from the springs' forces ``fs`` (and with
    ``V.wall`` each layer's wall spring, ``walls`` = (ground, wrest, wcap, wslip, wforce): a force
    g (z - r - x) about its rest position r; with ``V.slip`` its slider of capacity ``wcap``, slip
    ``wslip`` and previous force ``wforce``, whose loss joins ``dsum``), and the damper's and the
    wall's work, each layer its own sum (``dsum``, ``wsum``: no chain of additions across the
    layers, so the pass vectorizes). With ``observing`` the new velocities go to ``vnew`` (the
    record and the estimate read step n), else the layers drift at once."""
    damped = V.damping != NONE and (not V.quadrature or V.dashpot)
    tracked = V.energy and (damped or V.quadrature)
    inv_h = 1.0 / h
    ground, wrest, wcap, wslip, wforce = walls
    for i in range(x.size):
        fnet = fs[i] - (fs[i - 1] if i > 0 else 0.0) - weight[i]
        vi = v[i]
        if V.wall:
            if V.slip:
                fw, dp = wall_slide(ground[i], wcap[i], zk, wrest[i], x[i], wslip, i)
                if V.energy and started:
                    d, wk = slide_step(fw, wforce[i], dp, dz)
                    dsum[i] += d
                    wsum[i] += wk
                wforce[i] = fw
            else:
                fw = wall_force(ground[i], zk, wrest[i], x[i])
                if V.energy and started:
                    wsum[i] += wall_work(ground[i], fw, zk, dz, wrest[i], x[i], h * vi)
            fnet += fw
        if V.quadrature:
            # Appendix A friction: force amplitude D_i(t) (blended between drive levels) in
            # quadrature with the top motion, -D_i cos(phi), plus the optional dashpot on the
            # velocity relative to the recurrence's steady motion Im(X e^{i phi})
            dq = t.quad_force[jq, i] + bq * (t.quad_force[jq + 1, i] - t.quad_force[jq, i])
            xr = t.quad_re[jq, i] + bq * (t.quad_re[jq + 1, i] - t.quad_re[jq, i])
            xq = t.quad_im[jq, i] + bq * (t.quad_im[jq + 1, i] - t.quad_im[jq, i])
            fnet_t = fnet + (-dq * cph + coef[i] * w * (xr * cph - xq * sph))
        else:
            fnet_t = fnet
        if damped and V.container:
            vn = vi * fa[i] + (fnet_t + coef[i] * zdk) * fb[i]
        elif damped:
            vn = vi * fa[i] + fnet_t * fb[i]
        else:
            vn = vi + h * fnet_t * invm[i]
        if tracked:
            fdi = mass[i] * (vn - vi) * inv_h - fnet
            if started:
                if V.container:
                    dsum[i] -= 0.5 * (h * vi - dz) * (fd[i] + fdi)
                    wsum[i] += 0.5 * dz * (fd[i] + fdi)
                else:
                    dsum[i] -= 0.5 * h * vi * (fd[i] + fdi)
            fd[i] = fdi
        if observing:
            vnew[i] = vn
        else:
            v[i] = vn
            x[i] += h * vn


@jit(inline="always")
def record_pass(x, v, vnew, fs, preload, stiff, weight, mass, closure, theta, vbar, ekin, epot, kinds, layer, row, V,
                closes, ground, wrest, wslip, zk):
    """The record of step n (before the drift; ``vnew``: v_{n+1/2}): the per-layer rows, and the
    kinetic and elastic energy (the wall springs' included) and the settlement, returned."""
    n = x.size
    for i in range(n):
        vbar[i] = 0.5 * (v[i] + vnew[i])
        if V.energy:
            ekin[i] = 0.5 * mass[i] * v[i] * vnew[i]
            epot[i] = spring_energy(fs[i], preload[i], stiff[i], V.unilateral) + weight[i] * x[i]
            if V.wall:
                epot[i] += wall_energy(ground[i], x[i], wall_at(wrest, wslip, i, V), zk)
    ke = total(ekin) if V.energy else 0.0
    el = total(epot) if V.energy else 0.0
    settle = 0.0
    if closes:  # in order over the springs, as the history has always summed the settlement
        for i in range(n):
            settle += closure[i]
    record_rows(kinds, layer, row, x, vbar, fs, closure, theta)
    return ke, el, settle


@jit(inline="always")
def estimate_pass(x, v, vnew, zk, zdk, w, sph, cph, alpha, mean, re, im, amp, coef, capacity, mass, cap, invm, fa, fb,
                  h, form, V, friction, acc):
    """Each layer's lock-in amplitude at step n (before the drift), and with ``friction`` its equivalent
    coefficient and damper factors. With ``V.container`` the estimators run on the motion relative to
    the container, which the friction's coefficient takes; ``amp`` (the laws') is then the absolute
    amplitude, the relative estimate plus the floor's own (``acc.zmean``, ``zre``, ``zim``; the lock-in
    is linear), as the steady solve and the thesis' wedge-in take it."""
    zr, zi = 0.0, 0.0
    if V.container:
        acc.zmean[0], acc.zre[0], acc.zim[0], _ = lock_in(zk, zdk, w, sph, cph, alpha, acc.zmean[0], acc.zre[0],
                                                          acc.zim[0])
        zr, zi = acc.zre[0], acc.zim[0]
    for i in range(x.size):
        u, du = x[i], 0.5 * (v[i] + vnew[i])
        if V.container:
            u, du = u - zk, du - zdk
        mean[i], re[i], im[i], a = lock_in(u, du, w, sph, cph, alpha, mean[i], re[i], im[i])
        amp[i] = math.sqrt((re[i] + zr) ** 2 + (im[i] + zi) ** 2) if V.container else a
        if friction:
            ci = coefficient(form, capacity[i], mass[i], cap[i], a, w)
            coef[i] = ci
            fa[i], fb[i] = damper_factors(h, ci, invm[i])


@jit(inline="always")
def _fold_sums(acc, dsum, wsum, V):
    """The layers' damper sums since the last fold into the running totals, and restart them."""
    if V.energy:
        acc.diss[0] += total(dsum)
        dsum[:] = 0.0
        if V.container or V.wall:
            acc.work[0] += total(wsum)
            wsum[:] = 0.0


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
    if not V.relative and V.damping in (NONE, VISCOUS, FRICTION):
        return _build_diagonal(V, law)
    return _build_general(V, law)


def _law_phases(law):
    """The law's phases as inlined closures (numba closes over its jitted phases one by one; one
    the law does not have is a constant False branch and drops out): ``forces`` (the springs'
    forces at step n with ``pre`` before and ``post`` after them, per spring where the law has
    ``pre_at`` / ``post_at``: the pass stays one loop); ``due`` (the update is due after step k;
    counts a once-per-cycle law's cycles); ``tick`` (the update, with the bundles, only when due:
    an inlined function handed the bundles pays reference counting on each of their arrays;
    returns the step of the next); ``fold`` (the released energy into ``acc.cons``) and
    ``record`` (the fold, then the scalar record ``row``; returns the next row).
    """
    law_pre, law_post, law_update, law_fold, law_pre_at, law_post_at = (
        law.pre, law.post, law.update, law.fold, law.pre_at, law.post_at)
    pre_at, post_at, has_fold = law_pre_at is not None, law_post_at is not None, law.fold is not None
    has_pre, has_post = law_pre is not None and not pre_at, law_post is not None and not post_at
    per_cycle, per_steps, closes = law.update_every == "cycle", law.update_every == "steps", law.closes

    @jit(inline="always")
    def forces(x, fs, preload, stiff, closure, zk, rows, crows, lp, dn, unilateral):
        if has_pre:
            law_pre(rows, crows, lp, closure, dn)
        n = x.size
        for i in range(n):
            if pre_at:
                law_pre_at(rows, crows, lp, closure, dn, i)
            xb = x[i + 1] if i + 1 < n else zk
            f = spring_force(preload[i], stiff[i], xb - x[i], closure[i] if closes else 0.0, unilateral)
            fs[i] = f
            if post_at:
                law_post_at(rows, crows, lp, f, stiff[i], i)
        if has_post:
            law_post(rows, crows, lp, fs, stiff)

    @jit(inline="always")
    def due(acc, k, next_update, dn):
        if per_cycle:
            acc.ncyc[0] += dn
            return acc.ncyc[0] >= 1.0
        return per_steps and k == next_update

    @jit(inline="always")
    def tick(b, acc, next_update, unilateral):
        law_update(b, 1.0 if per_steps else acc.ncyc[0], unilateral)
        acc.ncyc[0] = 0.0
        return next_update + (b.law.params.every if per_steps else 0)

    @jit(inline="always")
    def fold(rows, cons):
        if has_fold:
            law_fold(rows, cons)

    @jit(inline="always")
    def record(rows, acc, scalar, row, zk, top, ke, el, settle):
        fold(rows, acc.cons)
        scalar_record(scalar[row], acc, zk, top, ke, el, settle)
        return row + 1

    return forces, due, tick, fold, record


@jit(inline="always")
def _due(k, next_rec, next_est, p):
    """Whether step k records and estimates, and the next step of each grid."""
    recording, estimating = k == next_rec, k == next_est
    return (recording, estimating, next_rec + (p.rec_every if recording else 0),
            next_est + (p.est_every if estimating else 0))


@jit(inline="always")
def _start(step0, p, lp, V, n_steps, per_steps):
    """The first record, estimate and law update of a chunk from global step ``step0``."""
    next_rec = _first(step0, p.rec_every)
    next_est = _first(step0, p.est_every) if (V.est_abs or V.est_rel) else n_steps
    next_update = _first(step0 + 1, lp.every) if per_steps else n_steps
    return next_rec, next_est, next_update


def _build_diagonal(V, law):
    """The kernel of an absolute (diagonal) damper, in passes over the layers that vectorize
    (module doc); the arrays are taken out of the bundles once per chunk."""
    forces, due, tick, fold, record = _law_phases(law)
    per_steps, closes = law.update_every == "steps", law.closes
    damped = V.damping != NONE and (not V.quadrature or V.dashpot)
    friction = V.damping == FRICTION and not V.quadrature

    @jit(cache=law.module.__name__.startswith("sim."))
    def run_chunk(n_steps, step0, rec_count, b, drive):
        """As :func:`_build_general`'s ``run_chunk``: the same arguments and returns."""
        p, s, acc, c, sc, lp = b.params, b.state, b.acc, b.const, b.scratch, b.law.params
        n, h, rows, crows = s.x.size, p.dt, b.law.rows, b.law.crows
        x, v, fd, coef, stiff, closure = s.x, s.v, s.fd, s.coef, s.stiff, s.closure
        preload, weight, invm, mass, ground = c.preload, c.weight, c.invm, c.mass, c.ground
        fs, fa, fb, vnew, dsum, wsum = sc.fs, sc.fa, sc.fb, sc.vnew, sc.dsum, sc.wsum
        walls = (ground, sc.wrest, c.wcap, s.wslip, s.wforce)
        if damped:
            for i in range(n):
                fa[i], fb[i] = damper_factors(h, coef[i], invm[i])
        next_rec, next_est, next_update = _start(step0, p, lp, V, n_steps, per_steps)
        k = 0
        while k < n_steps and not (k == next_rec and rec_count >= b.records.scalar.shape[0]):
            recording, estimating, next_rec, next_est = _due(k, next_rec, next_est, p)
            zk, zdk, w, sph, cph = drive.z[k], drive.zd[k], drive.omega[k], drive.sin[k], drive.cos[k]
            started, top = acc.started[0] > 0.0, x[0]
            dn = w * h / (2.0 * math.pi)  # drive cycles in this step
            forces(x, fs, preload, stiff, closure, zk, rows, crows, lp, dn, V.unilateral)
            if V.wall and closes:
                wall_rest(closure, sc.wrest)
            jq, bq = (int(drive.qrow[k]), drive.qblend[k]) if V.quadrature else (0, 0.0)
            velocity_pass(x, v, vnew, fs, weight, fa, fb, invm, mass, coef, fd, dsum, wsum, b.tables, jq, bq, w, sph,
                          cph, zk, zdk, zk - acc.zprev[0], h, walls, started, recording or estimating, V)
            ke, el, settle = 0.0, 0.0, 0.0
            if recording:  # the passes that read step n, then the drift
                ke, el, settle = record_pass(x, v, vnew, fs, preload, stiff, weight, mass, closure, s.theta, sc.vbar,
                                             sc.ekin, sc.epot, p.record, b.records.layer, rec_count, V, closes,
                                             ground, sc.wrest, s.wslip, zk)
            if estimating:
                estimate_pass(x, v, vnew, zk, zdk, w, sph, cph, est_alpha(p, h, w), s.mean, s.re, s.im, s.amp, coef,
                              c.capacity, mass, c.cap, invm, fa, fb, h, p.friction_form, V, friction, acc)
            if recording or estimating:
                drift(x, v, vnew, h)
            floor_work(acc, zk, fs[n - 1], 0.0, 0.0, started, V.energy)
            if recording:
                _fold_sums(acc, dsum, wsum, V)
                rec_count = record(rows, acc, b.records.scalar, rec_count, zk, top, ke, el, settle)
            if due(acc, k, next_update, dn):
                next_update = tick(b, acc, next_update, V.unilateral)
            k += 1
        _fold_sums(acc, dsum, wsum, V)
        fold(rows, acc.cons)
        return k, rec_count

    return run_chunk


def _build_general(V, law):
    """The kernel of the relative, Coulomb and modal dampers: the springs, the damper's velocity
    update (:func:`general_velocity`), then the bookkeeping and the drift (:func:`post_pass`)."""
    forces, due, tick, fold, record = _law_phases(law)
    per_steps, closes = law.update_every == "steps", law.closes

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
        p, s, acc, c, lp = b.params, b.state, b.acc, b.const, b.law.params
        n, h, rows, crows, fs = s.x.size, p.dt, b.law.rows, b.law.crows, b.scratch.fs
        next_rec, next_est, next_update = _start(step0, p, lp, V, n_steps, per_steps)
        k = 0
        while k < n_steps and not (k == next_rec and rec_count >= b.records.scalar.shape[0]):
            recording, estimating, next_rec, next_est = _due(k, next_rec, next_est, p)
            zk, w = drive.z[k], drive.omega[k]
            started, top = acc.started[0] > 0.0, s.x[0]
            dn = w * h / (2.0 * math.pi)  # drive cycles in this step
            forces(s.x, fs, c.preload, s.stiff, s.closure, zk, rows, crows, lp, dn, V.unilateral)
            loss, slide_work = 0.0, 0.0
            if V.wall:
                if closes:
                    wall_rest(s.closure, b.scratch.wrest)
                tracked = V.energy and started
                loss, slide_work = wall_forces(s.x, c.ground, c.wcap, zk, zk - acc.zprev[0], b.scratch.wrest, s.wslip,
                                               s.wforce, b.scratch.fw, tracked, V)
            fdfl = general_velocity(b, h, drive.zd[k], V)
            diss, ke, el, settle, wall = post_pass(b, k, zk, drive.zd[k], w, drive.sin[k], drive.cos[k], recording,
                                                    rec_count, estimating, started, V, closes)
            diss += loss
            acc.work[0] += slide_work
            acc.work[0] += wall
            floor_work(acc, zk, fs[n - 1], fdfl, diss, started, V.energy)
            if recording:
                rec_count = record(rows, acc, b.records.scalar, rec_count, zk, top, ke, el, settle)
            if due(acc, k, next_update, dn):
                next_update = tick(b, acc, next_update, V.unilateral)
            k += 1
        fold(rows, acc.cons)
        return k, rec_count

    return run_chunk
