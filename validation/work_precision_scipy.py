"""The work-precision page's ``solve_ivp`` side: the chain's equations as an ODE, and scipy's ladder of runs."""

import math
import time

import numpy as np
import scipy.sparse as sp
from scipy.integrate import solve_ivp

from sim.api import Simulation
from work_precision_problems import (AMPLITUDE, FREQUENCY, IMPLICIT_RTOL_MIN, RECORDS_PER_PERIOD, STIFF_EXPLICIT_RTOL,
                                     STIFF_ONE_RTOL, exact_top, relative_error, steady_start, timed)


class LinearODE:
    """The chain's equations for ``solve_ivp``: y' = L y + b(t), states interleaved (x_i, v_i)."""

    def __init__(self, sc):
        self.sim = Simulation(sc)
        chain, c = self.sim.chain, self.sim.damping.coefficient
        n = chain.n
        m, s = chain.mass, chain.stiffness
        lmat = sp.lil_matrix((2 * n, 2 * n))
        for i in range(n):
            lmat[2 * i, 2 * i + 1] = 1.0
            above = s[i - 1] if i > 0 else 0.0
            lmat[2 * i + 1, 2 * i] = -(s[i] + above) / m[i]
            if i + 1 < n:
                lmat[2 * i + 1, 2 * i + 2] = s[i] / m[i]
            if i > 0:
                lmat[2 * i + 1, 2 * i - 2] = s[i - 1] / m[i]
            lmat[2 * i + 1, 2 * i + 1] = -c[i] / m[i]
        self.L = lmat.tocsr()
        self.jac = lmat.tocsc()
        self.floor_gain = s[-1] / m[-1]
        self.n = n
        self.lband, self.uband = 2, 2
        dense = lmat.toarray()
        packed = np.zeros((self.lband + self.uband + 1, 2 * n))
        for i in range(2 * n):
            for j in range(max(0, i - self.lband), min(2 * n, i + self.uband + 1)):
                packed[self.uband + i - j, j] = dense[i, j]
        self.packed = packed

    def rhs(self, t, y):
        z = self.sim.excitation.sample(np.atleast_1d(t))[0]
        out = self.L @ y
        if y.ndim == 1:
            out[-1] += self.floor_gain * z[0]
        else:
            out[-1, :] += self.floor_gain * z[0]
        return out

    def solve(self, method, rtol, t_eval, duration):
        w = 2 * math.pi * FREQUENCY
        atol = np.tile([rtol * AMPLITUDE, rtol * AMPLITUDE * w], self.n)
        kw = {"vectorized": True}
        if method in ("Radau", "BDF"):
            kw["jac"] = self.jac
        elif method == "LSODA":
            kw.update(lband=self.lband, uband=self.uband, jac=lambda t, y: self.packed)
        t0 = time.perf_counter()
        y0 = np.zeros(2 * self.n)
        y0[0::2], y0[1::2] = steady_start(self.sim.scene)
        sol = solve_ivp(self.rhs, (0.0, duration), y0, method=method, t_eval=t_eval,
                        rtol=rtol, atol=atol, **kw)
        wall = time.perf_counter() - t0
        if not sol.success:
            raise RuntimeError(f"solve_ivp {method} failed: {sol.message}")
        return wall, sol


def scipy_ladder(sc, duration, methods, rtols, repeats, stiff=False):
    ode = LinearODE(sc)
    period = 1.0 / FREQUENCY
    t_eval = np.arange(0.0, duration + 1e-12, period / RECORDS_PER_PERIOD)
    ref = exact_top(sc, t_eval)
    rows = []
    for method in methods:
        if stiff and method in STIFF_ONE_RTOL:
            tols = STIFF_EXPLICIT_RTOL
        elif method in ("Radau", "BDF"):
            tols = tuple(r for r in rtols if r >= IMPLICIT_RTOL_MIN)
        else:
            tols = rtols
        for rtol in tols:
            wall, sol = timed(lambda: ode.solve(method, rtol, t_eval, duration), 1 if stiff else repeats)
            rows.append({"method": method, "setting": rtol, "wall": wall, "steps": int(sol.nfev),
                         "top_error": relative_error(sol.y[0], ref)})
    return rows

