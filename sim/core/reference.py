"""Plain-numpy reference of the compiled kernel (the test oracle).

:func:`reference_for` returns, for a :class:`~sim.core.state.Variant`, a function
with the compiled kernel's signature and effects, written independently with
whole-array operations and the kernel's phases in the same order: springs as vector
differences (:func:`sim.core.vector.spring_forces`), the
velocity update per damper (the relative damper as a dense
linear solve instead of the Thomas sweep), the damper-force bookkeeping and the
floor's work, the record, the estimators and the friction update, the drift, and
the consolidation law's phases by the law's own numpy twins. It is slow
(one Python iteration per step) and exists to check the kernel and to give the
benchmark its baseline. Production code never imports it.
"""

import functools

import numpy as np

from sim.core.state import COULOMB, FRICTION, MODAL, NONE
from sim.core.vector import energies
from sim.core.vector import net_forces as net
from sim.core.vector import spring_forces as forces


def friction_coefficient(form, capacity, mass, cap, amp, omega):
    """Vectorised describing-function coefficient (see sim.model.damping)."""
    with np.errstate(divide="ignore"):
        if form == 1:
            c = np.where(amp * omega * omega * mass > capacity, capacity / (omega * amp), omega * mass)
        else:
            c = 4.0 * capacity / (np.pi * omega * amp)
    return np.minimum(np.nan_to_num(c, nan=np.inf, posinf=np.inf), cap)


def _relative_matrix(c, n):
    """Damping matrix of dashpots c_i in parallel with springs (floor dashpot on the diagonal)."""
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


def _elastic(V, b, f, zk):
    """Net elastic and gravity force on each layer: the springs, and with ``V.wall`` the wall's
    g (z - r - x), r the layer's settlement by the closures below it (its rest position)."""
    force = net(f, b.const.weight)
    return force + b.const.ground * (zk - _rest(V, b) - b.state.x) if V.wall else force


def _rest(V, b):
    """Each layer's wall rest position below its start: its settlement, and with a slider its slip."""
    return b.scratch.wrest + b.state.wslip if V.slip else b.scratch.wrest


def _slide(V, b, zk):
    """A Jenkins wall's slips at step n (return mapping to +-capacity); with the energy bookkeeping
    their loss and the container's work through the wall, at the step's mean force (trapezoidal)."""
    c, s, acc = b.const, b.state, b.acc
    trial = c.ground * (zk - b.scratch.wrest - s.wslip - s.x)
    kept = np.clip(trial, -c.wcap, c.wcap)
    dp = (trial - kept) / c.ground
    s.wslip[:] += dp
    if V.energy and acc.started[0]:
        mean = 0.5 * (kept + s.wforce)
        acc.diss[0] += float(np.sum(mean * dp))
        acc.work[0] += float(np.sum(mean * (zk - acc.zprev[0])))
    s.wforce[:] = kept


def _velocity(V, b, f, k, drive):
    """New velocities v_{n+1/2} and the force of a relative floor element (phase 1)."""
    c, s, h = b.const, b.state, b.params.dt
    mass, invm, v, coef = c.mass, c.invm, s.v, s.coef
    force = _elastic(V, b, f, drive.z[k])
    w = drive.omega[k]
    if V.quadrature:
        # Appendix A: force amplitude in quadrature with the drive phase, and the dashpot
        t, jq, bq = b.tables, int(drive.qrow[k]), drive.qblend[k]
        dq, xr, xq = (tab[jq] + bq * (tab[jq + 1] - tab[jq]) for tab in (t.quad_force, t.quad_re, t.quad_im))
        fext = -dq * drive.cos[k] + coef * w * (xr * drive.cos[k] - xq * drive.sin[k])
        if V.dashpot:
            g = 0.5 * h * coef * invm
            return v * ((1.0 - g) / (1.0 + g)) + (force + fext) * (h * invm / (1.0 + g)), 0.0
        return v + h * (force + fext) * invm, 0.0
    if V.damping == NONE:
        return v + h * force * invm, 0.0
    if V.damping == COULOMB and not V.relative:
        vt = v + h * force / mass
        return np.sign(vt) * np.maximum(np.abs(vt) - h * c.capacity / mass, 0.0), 0.0
    if V.damping == COULOMB:
        vn, p = _coulomb_relative(v + h * force / mass, mass, h * c.capacity, drive.zd[k])
        return vn, p[-1] / h
    if V.damping == MODAL:
        # row sums left to right, in the kernel's order (the dense operator mixes all layers)
        a, bb = b.tables.modal_a, b.tables.modal_b
        return np.array([sum((a[i] * v + bb[i] * force).tolist()) for i in range(v.size)]), 0.0
    if not V.relative:
        g = 0.5 * h * coef * invm
        if V.container:  # the dashpot resists the velocity relative to the floor
            return v * ((1.0 - g) / (1.0 + g)) + (force + coef * drive.zd[k]) * (h * invm / (1.0 + g)), 0.0
        return v * ((1.0 - g) / (1.0 + g)) + force * (h * invm / (1.0 + g)), 0.0
    n = v.size
    if V.unilateral:  # a dashpot beside an open spring does not act
        coef = np.where(f > 0.0, coef, 0.0)
    lhs = np.diag(2.0 * mass / h) + _relative_matrix(coef, n)
    rhs = 2.0 * mass * v / h + force
    rhs[-1] += coef[-1] * drive.zd[k]
    vb = np.linalg.solve(lhs, rhs)
    return 2.0 * vb - v, coef[-1] * (drive.zd[k] - vb[-1])


def _energy_sums(V, b, f, vn, fdfl, zk):
    """Damper-force bookkeeping and the floor's work over the step (trapezoidal sums)."""
    c, s, acc, h = b.const, b.state, b.acc, b.params.dt
    fd = c.mass * (vn - s.v) / h - _elastic(V, b, f, zk) if V.damping != NONE else np.zeros(s.v.size)
    if acc.started[0]:
        dz = zk - acc.zprev[0]
        if V.wall and not V.slip:  # the container's work through the wall springs (trapezoidal)
            x_prev = s.x - h * s.v
            r = b.scratch.wrest
            acc.work[0] += 0.5 * dz * np.sum(c.ground * (zk - r - s.x) + c.ground * (acc.zprev[0] - r - x_prev))
        moved = h * s.v - dz if V.container else h * s.v
        acc.diss[0] += -0.5 * np.sum(moved * (s.fd + fd)) + 0.5 * (acc.fdfl[0] + fdfl) * dz
        wall = 0.5 * dz * np.sum(s.fd + fd) if V.container else 0.0
        acc.work[0] += wall + 0.5 * (acc.ffl[0] + f[-1]) * dz + 0.5 * (acc.fdfl[0] + fdfl) * dz
    s.fd[:] = fd
    acc.ffl[0], acc.fdfl[0], acc.zprev[0] = f[-1], fdfl, zk


def _record(V, b, f, vn, zk, row, closes):
    c, s, acc = b.const, b.state, b.acc
    ke, el = energies(s.x, s.v, vn, f, c.mass, c.weight, c.preload, s.stiff, V.unilateral) if V.energy else (0, 0)
    if V.energy and V.wall:
        el += np.sum(0.5 * c.ground * (s.x + _rest(V, b) - zk) ** 2)
    r = b.records.scalar[row]
    r[:] = (sum(s.closure.tolist()) if closes else 0.0, zk, s.x[0], ke, el, acc.diss[0] + acc.cons[0], acc.work[0])  # left to right
    acc.maxe[0] = max(acc.maxe[0], ke + el)
    values = (s.x, 0.5 * (s.v + vn), f, s.closure, s.theta)
    for j, value in enumerate(v for v, on in zip(values, b.params.record) if on):
        b.records.layer[j, row, :] = value


def _estimators(V, b, vn, k, drive):
    """Lock-in amplitudes (absolute and relative) and the friction coefficients they set."""
    s, p, h = b.state, b.params, b.params.dt
    w, sph, cph = drive.omega[k], drive.sin[k], drive.cos[k]
    alpha = min(p.est_every * h * w / (2.0 * np.pi * p.window), 1.0)
    vbar = 0.5 * (s.v + vn)
    pairs = []
    if V.est_abs:
        ref, dref = (drive.z[k], drive.zd[k]) if V.container else (0.0, 0.0)
        pairs.append(((s.mean, s.re, s.im, s.amp), s.x - ref, vbar - dref))
    if V.est_rel:
        pairs.append(((s.rmean, s.rre, s.rim, s.ramp), s.x - np.append(s.x[1:], drive.z[k]),
                      vbar - np.append(vbar[1:], drive.zd[k])))
    if V.est_abs and V.container:  # the floor's own estimator (the kernel's estimate_pass)
        pairs.append(((b.acc.zmean, b.acc.zre, b.acc.zim, np.zeros(1)), drive.z[k], drive.zd[k]))
    for (mean, re, im, amp), u, du in pairs:
        mean += alpha * (u - re * sph - im * cph - mean)
        d, q = u - mean, du / w
        re += alpha * (d * sph + q * cph - re)
        im += alpha * (d * cph - q * sph - im)
        amp[:] = np.sqrt(re * re + im * im)
    if V.damping == FRICTION and not V.quadrature:
        amp = s.ramp if V.relative else s.amp
        s.coef[:] = friction_coefficient(b.params.friction_form, b.const.capacity, b.const.mass, b.const.cap, amp, w)
    if V.est_abs and V.container:  # the laws take the absolute amplitude: relative plus the floor's
        s.amp[:] = np.sqrt((s.re + b.acc.zre[0]) ** 2 + (s.im + b.acc.zim[0]) ** 2)


def run_chunk_reference(V, law, n_steps, step0, rec_count, b, drive):
    """Numpy twin of the compiled kernel of variant ``V`` and consolidation law ``law``; same
    arguments, same effects (the law's phases by its numpy twins)."""
    s, p = b.state, b.params
    for k in range(n_steps):
        step = step0 + k
        recording = step % p.rec_every == 0
        if recording and rec_count >= b.records.scalar.shape[0]:
            _phase(law.ref_fold, b)
            return k, rec_count
        dn = drive.omega[k] * p.dt / (2.0 * np.pi)
        _phase(law.ref_pre, b, dn)
        closure = s.closure if law.closes else np.zeros(s.x.size)
        f = forces(s.x, drive.z[k], b.const.preload, s.stiff, closure, V.unilateral)
        if V.wall:  # each layer's wall-spring rest position: the closures below it, summed from the floor
            b.scratch.wrest[:] = np.cumsum(closure[::-1])[::-1]
        if V.wall and V.slip:
            _slide(V, b, drive.z[k])
        _phase(law.ref_post, b, f)
        vn, fdfl = _velocity(V, b, f, k, drive)
        if V.energy:
            _energy_sums(V, b, f, vn, fdfl, drive.z[k])
        b.acc.started[0] = 1.0
        if recording:
            _phase(law.ref_fold, b)
            _record(V, b, f, vn, drive.z[k], rec_count, law.closes)
            rec_count += 1
        if (V.est_abs or V.est_rel) and step % p.est_every == 0:
            _estimators(V, b, vn, k, drive)
        s.v[:] = vn
        s.x[:] += p.dt * vn
        if law.update_every == "steps" and (step + 1) % b.law.params.every == 0:
            law.ref_update(b, 1.0, V.unilateral, drive.z[k + 1])
        if law.update_every == "cycle":
            b.acc.ncyc[0] += dn
            if b.acc.ncyc[0] >= 1.0:
                law.ref_update(b, b.acc.ncyc[0], V.unilateral, drive.z[k + 1])
                b.acc.ncyc[0] = 0.0
    _phase(law.ref_fold, b)
    return n_steps, rec_count


def _phase(twin, *args):
    """A law's numpy twin of one phase, when the law has that phase."""
    if twin is not None:
        twin(*args)


def reference_for(variant, law):
    """The reference kernel of one component set and law (the compiled kernel's signature)."""
    return functools.partial(run_chunk_reference, variant, law)
