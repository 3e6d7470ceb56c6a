"""Compiled time-stepping kernel of the layered chain.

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
impacts) beats against phi and is averaged out. This is the amplitude a describing
function uses. It converges in a few windows and is defined for any drive: phi and w
are the instantaneous phase and frequency of sweeps and steps.
"""

import math

import numpy as np

from sim.core.friction import coefficient
from sim.core.jit import jit
from sim.core.layout import (
    A_CONS, A_DISS, A_FDFL, A_FFL, A_MAXE, A_STARTED, A_WORK, A_ZPREV, C_CAP, C_CLOSURE_MAX, C_MASS, C_PRELOAD, C_THICKNESS, C_VISC, C_WEIGHT,
    DAMP_COULOMB, DAMP_FRICTION, DAMP_MODAL, DAMP_NONE, DAMP_VISCOUS, EST_ABS, EST_REL,
    F_COLUMN_CAP, F_CONSOLIDATION, F_QUADRATURE,
    F_CONTACT, F_DAMPING, F_ESTIMATE, F_FORM, F_REC_CONS, F_REC_F, F_REC_THETA, F_REC_V, F_REC_X,
    F_REFERENCE, F_THETA, P_COLUMN_LIMIT, P_CONS_EVERY, P_DT, P_EST_EVERY, P_STEP0, P_RELAX, P_TABLE_STEP, P_WINDOW, R_DISSIPATED, R_ELASTIC, R_FLOOR,
    R_KINETIC, R_SETTLEMENT, R_TOP, R_WORK, S_CLOSURE, S_COEF, S_MEAN1,
    S_AMP, S_FD, S_IM, S_RAMP, S_RE, S_RIM, S_RMEAN1, S_RRE, S_STIFF, S_THETA, S_V, S_X,
)


@jit(inline="always")
def spring_energy(force, preload, stiff, unilateral):
    """Elastic energy of a spring relative to its static state (J/m^2)."""
    if unilateral and force <= 0.0:
        return -0.5 * preload * preload / stiff
    d = (force - preload) / stiff
    return d * (preload + 0.5 * stiff * d)


@jit()
def spring_forces(x, z, const, state, unilateral, out):
    """Compressive force of every spring at displacements ``x`` and floor ``z``."""
    n = x.size
    stiff = state[S_STIFF]
    closure = state[S_CLOSURE]
    preload = const[C_PRELOAD]
    for i in range(n):
        below = x[i + 1] if i + 1 < n else z
        f = preload[i] + stiff[i] * (below - x[i] - closure[i])
        if unilateral and f < 0.0:
            f = 0.0
        out[i] = f
    return out


@jit()
def mechanical_energy(x, v_minus, v_plus, fs, const, state, unilateral):
    """(kinetic, elastic + gravity) energy at step n relative to the static state.

    Kinetic energy in the leapfrog form 0.5 m v_{n-1/2} v_{n+1/2}: with it and the
    trapezoidal work sums the discrete energy balance is exact for linear springs.
    """
    ke = 0.0
    el = 0.0
    mass = const[C_MASS]
    weight = const[C_WEIGHT]
    preload = const[C_PRELOAD]
    stiff = state[S_STIFF]
    for i in range(x.size):
        ke += 0.5 * mass[i] * v_minus[i] * v_plus[i]
        el += spring_energy(fs[i], preload[i], stiff[i], unilateral) + weight[i] * x[i]
    return ke, el


@jit(inline="always")
def _estimate(u, du, omega, sph, cph, alpha, m1, re, im, amp, i):
    """Lock-in amplitude at the drive frequency (see module doc)."""
    # mean of the residual after the fitted sinusoid: no ripple at the drive frequency
    m1[i] += alpha * (u - re[i] * sph - im[i] * cph - m1[i])
    d = u - m1[i]
    q = du / omega
    re[i] += alpha * (d * sph + q * cph - re[i])
    im[i] += alpha * (d * cph - q * sph - im[i])
    amp[i] = math.sqrt(re[i] * re[i] + im[i] * im[i])


@jit(inline="always")
def damper_factors(h, coef, invm, fa, fb):
    """Implicit diagonal damper update v+ = fa v- + fb F: fa = (1-g)/(1+g), fb = h/(m(1+g)), g = h c/2m."""
    for i in range(coef.size):
        g = 0.5 * h * coef[i] * invm[i]
        fa[i] = (1.0 - g) / (1.0 + g)
        fb[i] = h * invm[i] / (1.0 + g)


@jit(inline="always")
def _fused_absolute(n, h, zk, x, v, vnew, fs, fd, preload, stiff, closure, weight, mass, invm, fa, fb,
                    unilateral, damped, started, fext, forced):
    """Springs, absolute (diagonal) damper update and damper-force bookkeeping in one pass.

    The common path (no, viscous or friction damping on absolute velocities). Returns
    the dissipation sum -0.5 h v_{n-1/2} (f_d,n-1 + f_d,n) of the step.
    """
    diss = 0.0
    above = 0.0
    xi = x[0]
    inv_h = 1.0 / h
    for i in range(n):
        xb = x[i + 1] if i + 1 < n else zk
        f = preload[i] + stiff[i] * (xb - xi - closure[i])
        if unilateral and f < 0.0:
            f = 0.0
        fs[i] = f
        fnet = f - above - weight[i]
        vi = v[i]
        if forced:
            # an applied force (Appendix A friction) on top of the optional dashpot
            fnet_t = fnet + fext[i]
        else:
            fnet_t = fnet
        if damped:
            vn = vi * fa[i] + fnet_t * fb[i]
        else:
            vn = vi + h * fnet_t * invm[i]
        if damped or forced:
            fdi = mass[i] * (vn - vi) * inv_h - fnet
            if started:
                diss -= 0.5 * h * vi * (fd[i] + fdi)
            fd[i] = fdi
        vnew[i] = vn
        above = f
        xi = xb
    return diss


@jit()
def _general_update(n, h, zk, zdk, x, v, vnew, fs, fd, weight, mass, visc, coef, modal, work, damping,
                    relative, started):
    """Velocity update for relative, Coulomb and modal dampers (fs holds the spring forces).

    Returns (dissipation sum of the step, force of a relative floor element on the
    bottom layer).
    """
    fdfl = 0.0
    if damping == DAMP_NONE:
        for i in range(n):
            above = fs[i - 1] if i > 0 else 0.0
            vnew[i] = v[i] + h * (fs[i] - above - weight[i]) / mass[i]
    elif damping == DAMP_COULOMB and not relative:
        for i in range(n):
            above = fs[i - 1] if i > 0 else 0.0
            vt = v[i] + h * (fs[i] - above - weight[i]) / mass[i]
            limit = h * visc[i] / mass[i]
            if vt > limit:
                vnew[i] = vt - limit
            elif vt < -limit:
                vnew[i] = vt + limit
            else:
                vnew[i] = 0.0
    elif damping == DAMP_COULOMB:
        # relative Coulomb elements: projected Gauss-Seidel on the impulses p_i
        # (element i acts +p on layer i, -p on layer i+1; the floor is kinematic)
        zdh = zdk
        limmax = 0.0
        for i in range(n):
            above = fs[i - 1] if i > 0 else 0.0
            vnew[i] = v[i] + h * (fs[i] - above - weight[i]) / mass[i]
            coef[i] = 0.0
            if h * visc[i] > limmax:
                limmax = h * visc[i]
        for sweep in range(200):
            change = 0.0
            for i in range(n):
                p_old = coef[i]
                va = vnew[i] - p_old / mass[i]
                if i + 1 < n:
                    vb = vnew[i + 1] + p_old / mass[i + 1]
                    inv = 1.0 / mass[i] + 1.0 / mass[i + 1]
                else:
                    vb = zdh
                    inv = 1.0 / mass[i]
                # the impulse that stops the relative motion, clipped to the capacity:
                # it can slow the relative velocity down to zero, never reverse it
                p = -(va - vb) / inv
                lim = h * visc[i]
                if p > lim:
                    p = lim
                elif p < -lim:
                    p = -lim
                vnew[i] = va + p / mass[i]
                if i + 1 < n:
                    vnew[i + 1] = vb - p / mass[i + 1]
                coef[i] = p
                if abs(p - p_old) > change:
                    change = abs(p - p_old)
            if change <= 1e-13 * limmax:
                break
        fdfl = coef[n - 1] / h
    elif damping == DAMP_MODAL:
        for i in range(n):
            above = fs[i - 1] if i > 0 else 0.0
            work[i] = fs[i] - above - weight[i]
        for i in range(n):
            s = 0.0
            for j in range(n):
                s += modal[0, i, j] * v[j] + modal[1, i, j] * work[j]
            vnew[i] = s
    elif not relative:
        for i in range(n):
            above = fs[i - 1] if i > 0 else 0.0
            g = 0.5 * h * coef[i] / mass[i]
            vnew[i] = (v[i] * (1.0 - g) + h * (fs[i] - above - weight[i]) / mass[i]) / (1.0 + g)
    else:
        # tridiagonal: m_i dv + h/2 [c_{i-1}(vb_i - vb_{i-1}) + c_i (vb_i - vb_{i+1})] = h F_i
        # with vb the time-centred velocity; solved for vb (Thomas), then v_new = 2 vb - v
        zdh = zdk
        cprev = 0.0
        for i in range(n):
            above = fs[i - 1] if i > 0 else 0.0
            ci = coef[i]
            ca = coef[i - 1] if i > 0 else 0.0
            diag = 2.0 * mass[i] / h + ca + ci
            rhs = 2.0 * mass[i] * v[i] / h + (fs[i] - above - weight[i])
            if i + 1 == n:
                rhs += ci * zdh
            if i > 0:
                denom = diag - ca * cprev
                rhs = (rhs + ca * work[i - 1]) / denom
                cprev = ci / denom
            else:
                rhs = rhs / diag
                cprev = ci / diag
            work[i] = rhs
            vnew[i] = cprev  # holds the modified upper coefficient
        for i in range(n - 2, -1, -1):
            work[i] = work[i] + vnew[i] * work[i + 1]
        fdfl = coef[n - 1] * (zdh - work[n - 1])
        for i in range(n):
            vnew[i] = 2.0 * work[i] - v[i]
    diss = 0.0
    for i in range(n):
        if damping == DAMP_NONE:
            fdi = 0.0
        else:
            above = fs[i - 1] if i > 0 else 0.0
            fdi = mass[i] * (vnew[i] - v[i]) / h - (fs[i] - above - weight[i])
        if started:
            diss -= 0.5 * h * v[i] * (fd[i] + fdi)
        fd[i] = fdi
    return diss, fdfl


@jit()
def run_chunk(n_steps, flags, params, const, state, acc, modal, table, qtable, z, zd, omega, phase,
              rec_every, rec_offset, rec_scalar, rec_layer, rec_count, fs, vnew, work):
    """Advance the chain by up to ``n_steps`` steps, recording every ``rec_every``.

    Parameters
    ----------
    n_steps : int  steps to take (z, zd, omega hold n_steps + 1 samples: steps n..n+n_steps)
    flags : int64 (N_FLAGS,)   params : float64 (N_PARAMS,)
    const : float64 (N_CONST, n)   state : float64 (N_STATE, n), updated in place
    acc : float64 (N_ACC,)  work, dissipation, consolidation energy, max energy
    modal : float64 (2, n, n)  modal damping operators (unused otherwise; may be (2, 0, 0))
    table : float64 (2, K)  stiffness factor and theta (deg) against closure fraction
    z, zd, omega : float64 (n_steps + 1,)  floor displacement (m), velocity (m/s),
        drive angular frequency (rad/s) at each step of the chunk
    qtable : float64 (3, L + 1, n)  Appendix A friction: force amplitudes D and the
        steady amplitudes Re X, Im X of each layer; row 0 zeros, row k + 1 amplitude
        level k (from the thesis recurrence); else zeros (3, 2, n)
    phase : float64 (4, n_steps + 1)  sin and cos of the drive phase (the prescribed
        boundary moves as sin), the qtable row of the previous level and the blend
        0..1 toward the next row (Appendix A quadrature friction)
    rec_every : int  steps between records; a record is taken at local step k when
        (k + rec_offset) % rec_every == 0
    rec_scalar : float64 (R, N_REC)  rec_layer : float64 (L, R, n), L per-layer kinds
    rec_count : int  records already in the buffers
    fs, vnew, work : float64 (n,) scratch (fs holds the spring forces at exit)

    Returns
    -------
    (steps_taken, rec_count) ; steps_taken < n_steps when the record buffer is full
    """
    n = const.shape[1]
    h = params[P_DT]
    unilateral = flags[F_CONTACT] == 1
    damping = flags[F_DAMPING]
    relative = flags[F_REFERENCE] == 1
    form = flags[F_FORM]
    consolidate = flags[F_CONSOLIDATION] == 1
    table_theta = flags[F_THETA] == 0
    est = flags[F_ESTIMATE]
    window = params[P_WINDOW]
    relax = params[P_RELAX]
    tstep = params[P_TABLE_STEP]
    mass = const[C_MASS]
    weight = const[C_WEIGHT]
    visc = const[C_VISC]
    cap = const[C_CAP]
    cmax = const[C_CLOSURE_MAX]
    thick0 = const[C_THICKNESS]
    x = state[S_X]
    v = state[S_V]
    stiff = state[S_STIFF]
    coef = state[S_COEF]
    closure = state[S_CLOSURE]
    theta = state[S_THETA]
    m1 = state[S_MEAN1]
    r1 = state[S_RMEAN1]
    lre, lim, rre, rim = state[S_RE], state[S_IM], state[S_RRE], state[S_RIM]
    xamp, ramp = state[S_AMP], state[S_RAMP]
    n_rec_max = rec_scalar.shape[0]
    n_table = table.shape[1]

    invm = 1.0 / mass
    preload = const[C_PRELOAD]
    fd = state[S_FD]
    quadrature = flags[F_QUADRATURE] == 1
    transient_damped = False
    for i in range(n):
        if coef[i] != 0.0:
            transient_damped = True
    column_cap = flags[F_COLUMN_CAP] == 1
    column_limit = params[P_COLUMN_LIMIT]
    cons_every = int(params[P_CONS_EVERY])
    step0 = int(params[P_STEP0])
    est_every = int(params[P_EST_EVERY])
    fa = np.empty(n)
    fb = np.empty(n)
    damper_factors(h, coef, 1.0 / mass, fa, fb)
    fast = (not relative) and (damping == DAMP_NONE or damping == DAMP_VISCOUS or damping == DAMP_FRICTION)
    damped = damping != DAMP_NONE
    k = 0
    while k < n_steps:
        recording = (k + rec_offset) % rec_every == 0
        if recording and rec_count >= n_rec_max:
            return k, rec_count
        zk = z[k]
        w = omega[k]
        # ---- friction coefficients from the amplitude estimates (previous step) ----
        started = acc[A_STARTED] > 0.0
        fdfl = 0.0  # force of a relative floor element on the bottom layer
        if quadrature:
            # Appendix A friction: force amplitude D_i(t) (blended between amplitude levels
            # like the drive) in quadrature with the top motion: -D_i cos(phi)
            # plus, optionally, a dashpot on the velocity relative to the recurrence's steady
            # motion Im(X e^{i phi}): it damps free vibration and vanishes in steady state
            sph, cph = phase[0, k], phase[1, k]
            jq = int(phase[2, k])
            bq = phase[3, k]
            for i in range(n):
                dq = qtable[0, jq, i] + bq * (qtable[0, jq + 1, i] - qtable[0, jq, i])
                xr = qtable[1, jq, i] + bq * (qtable[1, jq + 1, i] - qtable[1, jq, i])
                xi_ = qtable[2, jq, i] + bq * (qtable[2, jq + 1, i] - qtable[2, jq, i])
                work[i] = -dq * cph + coef[i] * w * (xr * cph - xi_ * sph)
            diss = _fused_absolute(n, h, zk, x, v, vnew, fs, fd, preload, stiff, closure, weight, mass,
                                   invm, fa, fb, unilateral, transient_damped, started, work, True)
        elif fast:
            # literal flags at each call site let the compiler drop the branches of the inlined loop
            if unilateral and damped:
                diss = _fused_absolute(n, h, zk, x, v, vnew, fs, fd, preload, stiff, closure, weight, mass,
                                       invm, fa, fb, True, True, started, work, False)
            elif unilateral:
                diss = _fused_absolute(n, h, zk, x, v, vnew, fs, fd, preload, stiff, closure, weight, mass,
                                       invm, fa, fb, True, False, started, work, False)
            elif damped:
                diss = _fused_absolute(n, h, zk, x, v, vnew, fs, fd, preload, stiff, closure, weight, mass,
                                       invm, fa, fb, False, True, started, work, False)
            else:
                diss = _fused_absolute(n, h, zk, x, v, vnew, fs, fd, preload, stiff, closure, weight, mass,
                                       invm, fa, fb, False, False, started, work, False)
        else:
            spring_forces(x, zk, const, state, unilateral, fs)
            diss, fdfl = _general_update(n, h, zk, zd[k], x, v, vnew, fs, fd, weight, mass, visc, coef, modal,
                                         work, damping, relative, started)
        if started:
            dz = zk - acc[A_ZPREV]
            acc[A_WORK] += 0.5 * (acc[A_FFL] + fs[n - 1]) * dz + 0.5 * (acc[A_FDFL] + fdfl) * dz
            diss += 0.5 * (acc[A_FDFL] + fdfl) * dz
        acc[A_DISS] += diss
        acc[A_FFL] = fs[n - 1]
        acc[A_FDFL] = fdfl
        acc[A_ZPREV] = zk
        acc[A_STARTED] = 1.0
        # ---- record at step n (time-centred velocity) ----
        if recording:
            ke, el = mechanical_energy(x, v, vnew, fs, const, state, unilateral)
            for i in range(n):
                work[i] = 0.5 * (v[i] + vnew[i])
            settle = 0.0
            for i in range(n):
                settle += closure[i]
            r = rec_scalar[rec_count]
            r[R_SETTLEMENT] = settle
            r[R_FLOOR] = zk
            r[R_TOP] = x[0]
            r[R_KINETIC] = ke
            r[R_ELASTIC] = el
            r[R_DISSIPATED] = acc[A_DISS] + acc[A_CONS]
            r[R_WORK] = acc[A_WORK]
            e = ke + el
            if e > acc[A_MAXE]:
                acc[A_MAXE] = e
            j = 0
            if flags[F_REC_X]:
                rec_layer[j, rec_count, :] = x
                j += 1
            if flags[F_REC_V]:
                rec_layer[j, rec_count, :] = work
                j += 1
            if flags[F_REC_F]:
                rec_layer[j, rec_count, :] = fs
                j += 1
            if flags[F_REC_CONS]:
                rec_layer[j, rec_count, :] = closure
                j += 1
            if flags[F_REC_THETA]:
                rec_layer[j, rec_count, :] = theta
                j += 1
            rec_count += 1
        # ---- amplitude estimators at step n ----
        # sampled every est_every steps (about 25 samples per period): the lock-in products
        # are exact at every instant, so sparse sampling loses nothing in steady state
        if est != 0 and (step0 + k) % est_every == 0:
            alpha = est_every * h * w / (2.0 * math.pi * window)
            if alpha > 1.0:
                alpha = 1.0
            sph, cph = phase[0, k], phase[1, k]
            if est & EST_ABS:
                for i in range(n):
                    _estimate(x[i], 0.5 * (v[i] + vnew[i]), w, sph, cph, alpha, m1, lre, lim, xamp, i)
            if est & EST_REL:
                for i in range(n):
                    xb = x[i + 1] if i + 1 < n else zk
                    vb = 0.5 * (v[i + 1] + vnew[i + 1]) if i + 1 < n else zd[k]
                    _estimate(x[i] - xb, 0.5 * (v[i] + vnew[i]) - vb, w, sph, cph, alpha, r1, rre, rim,
                              ramp, i)
            # friction coefficients follow the new amplitude estimates (used from the next step)
            if damping == DAMP_FRICTION and not quadrature:
                for i in range(n):
                    a = ramp[i] if relative else xamp[i]
                    coef[i] = coefficient(form, visc[i], mass[i], cap[i], a, w)
                damper_factors(h, coef, invm, fa, fb)
        # ---- drift ----
        for i in range(n):
            v[i] = vnew[i]
            x[i] += h * vnew[i]
        # ---- wedge-in closure (pairs of adjacent layers), at the new positions ----
        # updated every cons_every steps (1/8 of a drive period): the closure relaxes over
        # many periods, and this keeps its cost off most steps
        if consolidate and (step0 + k + 1) % cons_every == 0:
            scale = relax
            if column_cap:
                grow_total = 0.0
                total = 0.0
                for i in range(n - 1):
                    total += closure[i]
                    target = abs(xamp[i] - xamp[i + 1])
                    if target > closure[i]:
                        grow_total += relax * (target - closure[i])
                total += closure[n - 1]
                room = column_limit - total
                if room <= 0.0:
                    scale = 0.0
                elif grow_total > room:
                    scale = relax * room / grow_total
            if scale > 0.0:
                de = 0.0
                for i in range(n - 1):
                    target = abs(xamp[i] - xamp[i + 1])
                    if not column_cap and target > cmax[i]:
                        target = cmax[i]
                    if target > closure[i]:
                        # energy released by this spring: e(before) - e(after), at fixed positions
                        gap = x[i + 1] - x[i]
                        f0 = preload[i] + stiff[i] * (gap - closure[i])
                        if unilateral and f0 < 0.0:
                            f0 = 0.0
                        de += spring_energy(f0, preload[i], stiff[i], unilateral)
                        closure[i] += scale * (target - closure[i])
                        pos = closure[i] / thick0[i] / tstep
                        jt = int(pos)
                        if jt >= n_table - 1:
                            jt = n_table - 2
                        t = pos - jt
                        if t > 1.0:
                            t = 1.0  # beyond the densest packing (column cap): hold the last value
                        if table_theta:
                            stiff[i] = table[0, jt] + t * (table[0, jt + 1] - table[0, jt])
                        theta[i] = table[1, jt] + t * (table[1, jt + 1] - table[1, jt])
                        f1 = preload[i] + stiff[i] * (gap - closure[i])
                        if unilateral and f1 < 0.0:
                            f1 = 0.0
                        de -= spring_energy(f1, preload[i], stiff[i], unilateral)
                acc[A_CONS] += de
        k += 1
    return k, rec_count
