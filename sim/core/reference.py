"""Plain-numpy reference of :func:`sim.core.kernel.run_chunk` (the test oracle).

Same method and same signature, written independently with whole-array
operations: springs as vector differences, the relative damper as a dense linear
solve instead of the Thomas sweep, the stiffness table through ``numpy.interp``.
It is slow (one Python iteration per step) and exists to check the kernel and to
give the benchmark its baseline.
"""

import numpy as np

from sim.core.layout import (
    A_CONS, A_DISS, A_FDFL, A_FFL, A_MAXE, A_STARTED, A_WORK, A_ZPREV, C_CAP, C_CLOSURE_MAX, C_MASS, C_PRELOAD, C_THICKNESS, C_VISC, C_WEIGHT,
    DAMP_COULOMB, DAMP_FRICTION, DAMP_MODAL, DAMP_NONE, EST_ABS, EST_REL, F_COLUMN_CAP,
    F_CONSOLIDATION, F_CONTACT, F_QUADRATURE,
    F_DAMPING, F_ESTIMATE, F_FORM, F_REC_CONS, F_REC_F, F_REC_THETA, F_REC_V, F_REC_X, F_REFERENCE, F_THETA,
    P_COLUMN_LIMIT, P_CONS_EVERY, P_DT, P_EST_EVERY, P_STEP0, P_RELAX, P_TABLE_STEP, P_WINDOW, R_DISSIPATED, R_ELASTIC, R_FLOOR, R_KINETIC, R_SETTLEMENT, R_TOP,
    R_WORK, S_CLOSURE, S_COEF, S_MEAN1, S_AMP, S_FD, S_IM, S_RAMP, S_RE, S_RIM, S_RMEAN1, S_RRE, S_STIFF, S_THETA,
    S_V, S_X,
)


def forces(x, z, preload, stiff, closure, unilateral):
    """Compressive spring forces, shape (n,)."""
    below = np.append(x[1:], z)
    f = preload + stiff * (below - x - closure)
    return np.maximum(f, 0.0) if unilateral else f


def net(fs, weight):
    return fs - np.concatenate(([0.0], fs[:-1])) - weight


def energies(x, v_minus, v_plus, fs, mass, weight, preload, stiff, unilateral):
    """Leapfrog kinetic energy and elastic + gravity energy relative to the static state."""
    d = (fs - preload) / stiff
    spring = np.where(unilateral & (fs <= 0.0), -0.5 * preload**2 / stiff, d * (preload + 0.5 * stiff * d))
    return 0.5 * np.sum(mass * v_minus * v_plus), np.sum(spring) + np.sum(weight * x)


def friction_coefficient(form, capacity, mass, cap, amp, omega):
    """Vectorised describing-function coefficient (see sim.model.damping)."""
    with np.errstate(divide="ignore"):
        if form == 1:
            c = np.where(amp * omega * omega * mass > capacity, capacity / (omega * amp), omega * mass)
        else:
            c = 4.0 * capacity / (np.pi * omega * amp)
    return np.minimum(np.nan_to_num(c, nan=np.inf, posinf=np.inf), cap)


def _relative_matrix(c, n):
    """Damping matrix of dashpots c_i in parallel with springs (floor spring on the diagonal)."""
    a = np.diag(c.copy())
    a[1:, 1:] += np.diag(c[:-1])
    idx = np.arange(n - 1)
    a[idx, idx + 1] -= c[:-1]
    a[idx + 1, idx] -= c[:-1]
    return a


def _coulomb_relative(vt, mass, lim, zd):
    """Projected Gauss-Seidel on the element impulses, as the kernel (reference loop)."""
    n = vt.size
    v = vt.copy()
    p = np.zeros(n)
    for _ in range(200):
        change = 0.0
        for i in range(n):
            va = v[i] - p[i] / mass[i]
            if i + 1 < n:
                vb = v[i + 1] + p[i] / mass[i + 1]
                inv = 1.0 / mass[i] + 1.0 / mass[i + 1]
            else:
                vb, inv = zd, 1.0 / mass[i]
            new = float(np.clip(-(va - vb) / inv, -lim[i], lim[i]))
            v[i] = va + new / mass[i]
            if i + 1 < n:
                v[i + 1] = vb - new / mass[i + 1]
            change = max(change, abs(new - p[i]))
            p[i] = new
        if change <= 1e-13 * lim.max():
            break
    return v, p


def run_chunk_reference(n_steps, flags, params, const, state, acc, modal, table, qtable, z, zd, omega, phase,
                        rec_every, rec_offset, rec_scalar, rec_layer, rec_count, fs, vnew, work):
    """Numpy twin of the compiled kernel; same arguments, same effects."""
    n = const.shape[1]
    h = params[P_DT]
    unilateral = flags[F_CONTACT] == 1
    damping = flags[F_DAMPING]
    relative = flags[F_REFERENCE] == 1
    mass, weight, preload = const[C_MASS], const[C_WEIGHT], const[C_PRELOAD]
    visc, cap, cmax, thick0 = const[C_VISC], const[C_CAP], const[C_CLOSURE_MAX], const[C_THICKNESS]
    x, v, stiff, coef, closure, theta = (state[S_X], state[S_V], state[S_STIFF], state[S_COEF],
                                         state[S_CLOSURE], state[S_THETA])
    layer_kinds = [f for f in (F_REC_X, F_REC_V, F_REC_F, F_REC_CONS, F_REC_THETA) if flags[f]]
    for k in range(n_steps):
        recording = (k + rec_offset) % rec_every == 0
        if recording and rec_count >= rec_scalar.shape[0]:
            return k, rec_count
        f = forces(x, z[k], preload, stiff, closure, unilateral)
        w = omega[k]
        quadrature = flags[F_QUADRATURE] == 1
        force = net(f, weight)
        fdfl = 0.0
        invm = 1.0 / mass  # same operation order as the kernel: chaotic (impact) runs stay bit-close
        if quadrature:
            # Appendix A: force amplitude min(C_a, w^2 m Re X) in quadrature with the drive phase
            jq = int(phase[2, k])
            sph, cph = phase[0, k], phase[1, k]
            dq, xr, xi_ = (qtable[r, jq] + phase[3, k] * (qtable[r, jq + 1] - qtable[r, jq]) for r in range(3))
            fext = -dq * cph + coef * w * (xr * cph - xi_ * sph)
            if np.any(coef != 0.0):
                g = 0.5 * h * coef * invm
                vn = v * ((1.0 - g) / (1.0 + g)) + (force + fext) * (h * invm / (1.0 + g))
            else:
                vn = v + h * (force + fext) * invm
        elif damping == DAMP_NONE:
            vn = v + h * force * invm
        elif damping == DAMP_COULOMB and not relative:
            vt = v + h * force / mass
            lim = h * visc / mass
            vn = np.sign(vt) * np.maximum(np.abs(vt) - lim, 0.0)
        elif damping == DAMP_COULOMB:
            vn, p = _coulomb_relative(v + h * force / mass, mass, h * visc, zd[k])
            fdfl = p[-1] / h
        elif damping == DAMP_MODAL:
            # row sums left to right, in the kernel's order (the dense operator mixes all layers)
            vn = np.array([sum((modal[0][i] * v + modal[1][i] * force).tolist()) for i in range(n)])
        elif not relative:
            g = 0.5 * h * coef * invm
            vn = v * ((1.0 - g) / (1.0 + g)) + force * (h * invm / (1.0 + g))
        else:
            a = np.diag(2.0 * mass / h) + _relative_matrix(coef, n)
            rhs = 2.0 * mass * v / h + force
            rhs[-1] += coef[-1] * zd[k]
            vb = np.linalg.solve(a, rhs)
            fdfl = coef[-1] * (zd[k] - vb[-1])
            vn = 2.0 * vb - v
        # trapezoidal energy sums (see sim.core.kernel)
        fd = np.zeros(n) if damping == DAMP_NONE else mass * (vn - v) / h - force
        if acc[A_STARTED]:
            dz = z[k] - acc[A_ZPREV]
            acc[A_DISS] += -0.5 * h * np.sum(v * (state[S_FD] + fd)) + 0.5 * (acc[A_FDFL] + fdfl) * dz
            acc[A_WORK] += 0.5 * (acc[A_FFL] + f[-1]) * dz + 0.5 * (acc[A_FDFL] + fdfl) * dz
        state[S_FD] = fd
        acc[A_FFL], acc[A_FDFL], acc[A_ZPREV], acc[A_STARTED] = f[-1], fdfl, z[k], 1.0
        vbar = 0.5 * (v + vn)
        if recording:
            ke, el = energies(x, v, vn, f, mass, weight, preload, stiff, unilateral)
            row = rec_scalar[rec_count]
            row[R_SETTLEMENT], row[R_FLOOR], row[R_TOP] = sum(closure.tolist()), z[k], x[0]  # left to right
            row[R_KINETIC], row[R_ELASTIC] = ke, el
            row[R_DISSIPATED], row[R_WORK] = acc[A_DISS] + acc[A_CONS], acc[A_WORK]
            acc[A_MAXE] = max(acc[A_MAXE], ke + el)
            values = {F_REC_X: x, F_REC_V: vbar, F_REC_F: f, F_REC_CONS: closure, F_REC_THETA: theta}
            for j, kind in enumerate(layer_kinds):
                rec_layer[j, rec_count, :] = values[kind]
            rec_count += 1
        est = flags[F_ESTIMATE]
        every = int(params[P_EST_EVERY])
        if est and (int(params[P_STEP0]) + k) % every == 0:
            alpha = min(every * h * w / (2.0 * np.pi * params[P_WINDOW]), 1.0)
            sph, cph = phase[0, k], phase[1, k]
            for bit, rows, u, du in (
                (EST_ABS, (S_MEAN1, S_RE, S_IM, S_AMP), x, vbar),
                (EST_REL, (S_RMEAN1, S_RRE, S_RIM, S_RAMP), x - np.append(x[1:], z[k]),
                 vbar - np.append(vbar[1:], zd[k])),
            ):
                if est & bit:
                    r1, rr, ri, ra = rows
                    state[r1] += alpha * (u - state[rr] * sph - state[ri] * cph - state[r1])
                    d, q = u - state[r1], du / w
                    state[rr] += alpha * (d * sph + q * cph - state[rr])
                    state[ri] += alpha * (d * cph - q * sph - state[ri])
                    state[ra] = np.sqrt(state[rr] * state[rr] + state[ri] * state[ri])
            if damping == DAMP_FRICTION and not quadrature:
                amp = state[S_RAMP] if relative else state[S_AMP]
                coef[:] = friction_coefficient(flags[F_FORM], visc, mass, cap, amp, w)
        v[:] = vn
        x += h * vn
        if flags[F_CONSOLIDATION] and (int(params[P_STEP0]) + k + 1) % int(params[P_CONS_EVERY]) == 0:
            amp = state[S_AMP]
            target = np.abs(amp[:-1] - amp[1:])
            if not flags[F_COLUMN_CAP]:
                target = np.minimum(target, cmax[:-1])
            grow = target > closure[:-1]
            if grow.any():
                idx = np.nonzero(grow)[0]
                scale = params[P_RELAX]
                if flags[F_COLUMN_CAP]:
                    room = params[P_COLUMN_LIMIT] - sum(closure.tolist())
                    total = sum((params[P_RELAX] * (target[idx] - closure[idx])).tolist())
                    scale = 0.0 if room <= 0.0 else (params[P_RELAX] * room / total if total > room else scale)
                if scale > 0.0:
                    f0 = forces(x, z[k + 1], preload, stiff, closure, unilateral)
                    e0 = energies(x, vbar, vbar, f0, mass, weight, preload, stiff, unilateral)[1]
                    closure[idx] += scale * (target[idx] - closure[idx])
                    pos = closure[idx] / thick0[idx] / params[P_TABLE_STEP]
                    j = np.minimum(pos.astype(np.int64), table.shape[1] - 2)
                    t = np.minimum(pos - j, 1.0)
                    if flags[F_THETA] == 0:
                        stiff[idx] = table[0, j] + t * (table[0, j + 1] - table[0, j])
                    theta[idx] = table[1, j] + t * (table[1, j + 1] - table[1, j])
                    f1 = forces(x, z[k + 1], preload, stiff, closure, unilateral)
                    e1 = energies(x, vbar, vbar, f1, mass, weight, preload, stiff, unilateral)[1]
                    acc[A_CONS] += e0 - e1
    return n_steps, rec_count
