"""Compiled explicit Runge-Kutta stepping of the smooth chain (``run.integrator = "rk4" | "dop853"``).

For scenes whose forces are smooth functions of the state: linear two-sided springs,
viscous dampers (absolute, container or relative), gravity and a prescribed floor
motion. The state y = (x, v, W, D) — displacements, velocities (both at whole steps),
the floor's work W and the dampers' dissipation D — obeys

    x' = v
    m_i v_i' = g_i - g_{i-1} - weight_i - a_i          g_i = f_i + d_i  (force across spring i)
    W' = g_{n-1} zd + sum_i a_i^wall zd                 D' = sum of each damper's c u^2

with f_i = preload_i + s_i (x_below - x_i) the spring force, d_i = c_i (v_below - v_i) a
relative dashpot (0 otherwise), a_i = c_i v_i an absolute dashpot or c_i (v_i - zd) a
container one (whose wall does the work -a_i zd). One step of an explicit tableau
(A, b, c) of s stages::

    K_j = F(t_n + c_j h, y_n + h sum_{l<j} A_jl K_l),    y_{n+1} = y_n + h sum_j b_j K_j

Error: global O(h^p) for a tableau of order p (4 for the classical RK4, 8 for the
8th-order solution of Dormand and Prince's 8(5,3) pair, used here at a fixed step:
no embedded error estimate, the step is set like the central difference's by
``run.steps_per_period``). The energy integrals are integrated to the same order, so
the energy balance E - E_0 - W + D is a measure of the error. Stability: the
eigenvalues h lambda of the damped chain must lie in the tableau's region; the
driver bounds |lambda| and takes the radius of the largest half-disk in the region
(see :func:`sim.integrate.tableau_radius`).

Non-smooth forces (unilateral contact, friction, Coulomb stick-slip, friction caps,
wedge-in and compaction closure) have discontinuous derivatives: a high-order
tableau stepping across a kink is only first or second order, so the scene loader
refuses them with this integrator (the central difference handles them).

Observables are recorded at whole steps n divisible by ``params.rec_every``, before
the step: (settlement 0, floor z, top x_0, kinetic and elastic energy, dissipated,
work) and the per-layer rows ``params.record`` asks for.
"""

from sim.core.jit import jit
from sim.core.kernel import spring_energy
from sim.core.record import record_layers, record_scalars


@jit(inline="always")
def _rates(c, stiff, coef, x, v, z, zd, dx, dv, relative, container, damped):
    """Derivatives dx = v, dv = net force / m of the smooth chain; returns (work rate, dissipation rate)."""
    n = x.size
    above = 0.0
    work = 0.0
    diss = 0.0
    for i in range(n):
        if i + 1 < n:
            xb = x[i + 1]
            vb = v[i + 1]
        else:
            xb = z
            vb = zd
        g = c.preload[i] + stiff[i] * (xb - x[i])
        fa = 0.0
        if damped:
            if relative:
                d = coef[i] * (vb - v[i])
                g += d
                diss += d * (vb - v[i])
            elif container:
                fa = coef[i] * (v[i] - zd)
                diss += fa * (v[i] - zd)
                work -= fa * zd
            else:
                fa = coef[i] * v[i]
                diss += fa * v[i]
        dx[i] = v[i]
        dv[i] = (g - above - c.weight[i] - fa) * c.invm[i]
        above = g
    return work + above * zd, diss


def rk_kernel_for(relative, container, damped, n_stages):
    """The compiled stepper of one damper layout and stage count (built once per process)."""
    key = (bool(relative), bool(container), bool(damped), int(n_stages))
    if key not in _KERNELS:
        _KERNELS[key] = _build(*key)
    return _KERNELS[key]


_KERNELS = {}


@jit(inline="always")
def _rk_record(c, s, acc, p, records, row, z0):
    """Record ``row`` at a whole step: the per-layer values, the energies, the work and dissipation."""
    x, v = s.x, s.v
    n = x.size
    ke = 0.0
    el = 0.0
    for i in range(n):
        xb = x[i + 1] if i + 1 < n else z0
        f = c.preload[i] + s.stiff[i] * (xb - x[i])
        ke += 0.5 * c.mass[i] * v[i] * v[i]
        el += spring_energy(f, c.preload[i], s.stiff[i], False) + c.weight[i] * x[i]
        record_layers(p.record, records.layer, row, i, x[i], v[i], f, 0.0, s.theta[i])
    record_scalars(records.scalar[row], 0.0, z0, x[0], ke, el, acc.diss[0], acc.work[0])
    if ke + el > acc.maxe[0]:
        acc.maxe[0] = ke + el


@jit(inline="always")
def _rk_stage_state(x, v, a, kx, kv, yx, yv, h, j):
    """The state of stage j: y = (x, v) + h sum_m a[j, m] k_m."""
    for i in range(x.size):
        sx = x[i]
        sv = v[i]
        for m in range(j):
            if a[j, m] != 0.0:
                sx += h * a[j, m] * kx[m, i]
                sv += h * a[j, m] * kv[m, i]
        yx[i] = sx
        yv[i] = sv


@jit(inline="always")
def _rk_combine(x, v, bw, kx, kv, kws, kds, acc, h):
    """The step: (x, v) += h sum_j bw[j] k_j, and the work and dissipation by the same weights."""
    S = bw.size
    for i in range(x.size):
        dx = 0.0
        dv = 0.0
        for j in range(S):
            dx += bw[j] * kx[j, i]
            dv += bw[j] * kv[j, i]
        x[i] += h * dx
        v[i] += h * dv
    dw = 0.0
    dd = 0.0
    for j in range(S):
        dw += bw[j] * kws[j]
        dd += bw[j] * kds[j]
    acc.work[0] += h * dw
    acc.diss[0] += h * dd


def _build(relative, container, damped, S):

    @jit()
    def rk_chunk(n_steps, step0, rec_count, b, a, bw, zs, zds, kx, kv, yx, yv):
        """Advance by up to ``n_steps`` steps from global step ``step0``.

        Parameters
        ----------
        b : Bundles  const, state (x, v at whole steps; advanced in place), acc (work, diss,
            maxe), params (dt, rec_every, record), records
        a : ndarray (S, S)  tableau matrix; bw : ndarray (S,)  weights
        zs, zds : ndarray (n_steps * S + 1,)  floor displacement and velocity at the stage
            times t_k + c_j h (row-major in k, j), the last entry at the chunk's end
        kx, kv : ndarray (S, n)  stage derivatives; yx, yv : ndarray (n,)  stage state

        Returns
        -------
        (steps_taken, rec_count) ; steps_taken < n_steps when the record buffer is full
        """
        c, s, acc, p = b.const, b.state, b.acc, b.params
        x, v, stiff, coef = s.x, s.v, s.stiff, s.coef
        h = p.dt
        n_rec_max = b.records.scalar.shape[0]
        next_rec = (-step0) % p.rec_every
        kws = kx[:, 0].copy()  # stage work and dissipation rates, one per stage
        kds = kx[:, 0].copy()
        k = 0
        while k < n_steps:
            if k == next_rec:
                if rec_count >= n_rec_max:
                    return k, rec_count
                next_rec += p.rec_every
                _rk_record(c, s, acc, p, b.records, rec_count, zs[k * S])
                rec_count += 1
            for j in range(S):
                _rk_stage_state(x, v, a, kx, kv, yx, yv, h, j)
                kws[j], kds[j] = _rates(c, stiff, coef, yx, yv, zs[k * S + j], zds[k * S + j], kx[j], kv[j],
                                        relative, container, damped)
            _rk_combine(x, v, bw, kx, kv, kws, kds, acc, h)
            k += 1
        return k, rec_count

    return rk_chunk


def stability_polynomial(a, bw):
    """Coefficients (lowest power first) of the stability function R(z) of an explicit tableau.

    R(z) = 1 + z b^T (I - z A)^-1 1 = sum_k z^k b^T A^(k-1) 1, a polynomial of degree s.
    """
    import numpy as np

    coef = [1.0]
    u = np.ones(len(bw))
    for _ in range(len(bw)):
        coef.append(float(bw @ u))
        u = a @ u
    return np.array(coef)


def stability_radius(a, bw, rays=181, r_max=20.0, samples=20001):
    """Radius of the largest left half-disk inside the tableau's stability region |R(z)| <= 1.

    |R| is scanned along rays from the imaginary to the negative real axis; on each ray
    the radius is where |R| first exceeds 1. RK4: 2.617 (imaginary axis 2.828, real
    2.785); the 8th-order Dormand-Prince solution: 5.96 (limited on the imaginary axis).
    """
    import numpy as np

    poly = stability_polynomial(a, bw)[::-1]
    r = np.linspace(0.0, r_max, samples)[1:]
    radius = r_max
    for th in np.linspace(0.5 * np.pi, np.pi, rays):
        out = np.abs(np.polyval(poly, r * np.exp(1j * th))) > 1.0 + 1e-12
        if out.any():
            radius = min(radius, float(r[np.argmax(out) - 1]) if np.argmax(out) > 0 else 0.0)
    return radius
