"""Work-precision of the time integrators against scipy's ``solve_ivp``: error against run time.

    python3 validation/work_precision.py           # writes validation/report/work_precision.md
    python3 validation/work_precision.py --quick   # fewer steps and tolerances (same shape)
    python3 validation/work_precision.py --json    # also prints {"targets": [...]} (problem a)

Three problems, each integrated by the package (the central difference at
dt = dt_crit x {0.9, 0.5, 0.25, ..., 1/256}; the compiled ``rk4`` and ``dop853`` of
``run.integrator`` at a range of steps per drive period) and by ``scipy.integrate.solve_ivp``
(RK45, DOP853, LSODA, Radau, BDF over a range of tolerances) on the same equations:

(a) the linear damped chain: :data:`LAYERS` layers of wheat, viscous damping ratio
    :data:`DAMPING_RATIO` (absolute dashpots), floor drive at :data:`FREQUENCY`, :data:`DURATION`
    simulated; reference: the exact steady state (dense complex solve of the frequency
    response), reached to 1e-10 by then (every mode decays at c/2m);
(b) the full model: the ``wheat-model-bin`` scene (unilateral contact, Eq. 4-3 friction
    with the lock-in amplitude estimate, wedge-in consolidation); reference: the same run at
    dt_crit / :data:`REFERENCE_DIVISOR`. Its friction coefficient and closures are updated
    step-wise from the amplitude estimate, so it has no ODE form that ``solve_ivp`` could
    take without changing the model: scipy is not run on it;
(c) a stiff case: problem (a) with the spring to the floor :data:`STIFF_FACTOR` times stiffer.

Error: largest deviation of the top displacement from the reference over the last
:data:`WINDOW_PERIODS` drive periods, relative to its largest value (and for (b) the
relative error of the final settlement; problem (a)'s settlement is identically zero).
Wall time: the stepping time (``Simulation.wall_time``: kernel and drive sampling) against
the ``solve_ivp`` call, each the best of :data:`REPEATS` runs after a compiling run;
neither includes setting up the model. scipy gets a vectorised right-hand side
(one sparse product) and, for the implicit methods, the constant sparse Jacobian (Radau,
BDF) or its band (LSODA, states interleaved x_0, v_0, x_1, ... so that it is banded).
"""

import argparse
import json
import math
import os
import sys
import time

import numpy as np
import scipy.sparse as sp
from scipy.integrate import solve_ivp

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

from report_template import (HEADER, HEADER_ITEMS, Pick, Seq, Templates, each, not_numbers,  # noqa: E402
                             provenance, report_path, summary_line, write_page)

from stability_report import dense_response  # noqa: E402

from sim.errors import SceneError  # noqa: E402
from sim.integrate import INTEGRATORS, simulate  # noqa: E402
from sim.model import build_chain  # noqa: E402
from sim.model.damping import build_damping  # noqa: E402
from sim.scene import load_scene  # noqa: E402
from sim.scene.load import dump_toml, scene_from_text  # noqa: E402

COMMAND = "python3 validation/work_precision.py"
PAGE = report_path("work_precision.md")
JSON_PATH = report_path("work_precision.json")
FIGURE = "work_precision.png"
SCENE = "wheat-model-bin"
FREQUENCY = 30.0                        # Hz, floor drive
AMPLITUDE = 1e-4                        # m, floor amplitude
LAYERS = 20
DAMPING_RATIO = 0.2
DURATION = 6.0                          # s simulated, problems (a) and (c)
FULL_DURATION = 2.0                     # s simulated, problem (b)
WINDOW_PERIODS = 10                     # drive periods at the end over which the error is taken
RECORDS_PER_PERIOD = 20
STIFF_FACTOR = 1e4                      # problem (c): floor spring / grain spring
STIFF_DURATION = 1.0                    # s simulated, problem (c)
STIFF_RK_FRACTION = 0.9                 # problem (c): the RK schemes' step, a fraction of their limit
STIFF_SMALLEST = 1 / 16                 # problem (c): smallest fraction of dt_crit (its steps are many)
REFERENCE_DIVISOR = 512                 # problem (b): reference dt = dt_crit / this
TARGETS = (1e-2, 1e-4, 1e-6)
REPEATS = 3
#: the acceptance: the package at least this many times faster than the best scipy method at 1e-4 and 1e-6
GOAL_RATIO = 30.0
GOAL_TARGETS = (1e-4, 1e-6)
EXIT_BAD_INPUT = SceneError.exit_code       # the CLI's exit code for a scene it refuses

CD_FRACTIONS = (0.9, 0.5, 0.25, 0.125, 1 / 16, 1 / 32, 1 / 64, 1 / 128, 1 / 256)
RK_STEPS = {"rk4": (10, 20, 40, 80, 160, 320), "dop853": (4, 6, 8, 12, 16, 24, 32)}
SCIPY_METHODS = ("RK45", "DOP853", "LSODA", "Radau", "BDF")
SCIPY_RTOL = (1e-3, 1e-5, 1e-7, 1e-9)
#: the implicit methods (order 5 at most) are slow at the tightest tolerance and never the fastest there
IMPLICIT_RTOL_MIN = 1e-7
#: problem (c): explicit scipy methods are held to the stability limit of the stiff floor spring
#: whatever the tolerance, so they are run at the loosest one only; so are LSODA and BDF, which
#: take far more evaluations than Radau on this problem at every tolerance
STIFF_EXPLICIT_RTOL = (1e-3,)
STIFF_ONE_RTOL = ("RK45", "DOP853", "LSODA", "BDF")
STIFF_RTOL = (1e-3, 1e-5, 1e-7)
QUICK = dict(cd_fractions=(0.9, 0.25, 1 / 16), rk_steps={"rk4": (20, 80), "dop853": (6, 16)},
             scipy_methods=("DOP853", "BDF"), scipy_rtol=(1e-4, 1e-7), stiff_rtol=(1e-3,), repeats=1, duration=1.0,
             stiff_duration=0.1, full_duration=0.5, reference_divisor=64)


# ----------------------------------------------------------------------------- problems
def linear_scene(duration, stiff=False, run=()):
    """Problem (a) (or (c) with ``stiff``) as a scene: a raw chain of the wheat layers."""
    base = load_scene(SCENE, [f"layers.count={LAYERS}", 'model.contact="linear"', 'model.damping="none"',
                              'model.consolidation="none"'])
    chain = build_chain(base)
    stiffness = chain.stiffness.copy()
    if stiff:
        stiffness[-1] *= STIFF_FACTOR
    raw = {"name": "work-precision-stiff" if stiff else "work-precision-linear",
           "chain": {"mass": [float(v) for v in chain.mass], "stiffness": [float(v) for v in stiffness]},
           "model": {"contact": "linear", "gravity": False, "damping": "viscous", "damping_ratio": DAMPING_RATIO},
           "excitation": {"type": "sine", "frequency": FREQUENCY, "amplitude": AMPLITUDE, "ramp_time": 0.0},
           "run": {"duration": duration, "record_interval": 1.0 / (FREQUENCY * RECORDS_PER_PERIOD)}}
    return scene_from_text(dump_toml(raw), "<work-precision>", list(run))


def steady_amplitudes(sc):
    """Complex steady amplitudes (m) of every layer of a linear scene (dense complex solve)."""
    chain = build_chain(sc)
    return dense_response(chain, build_damping(sc, chain).coefficient, 2 * math.pi * FREQUENCY, AMPLITUDE)


def exact_top(sc, t):
    """Exact top displacement (m) at times t: the steady state, which the run starts on."""
    return np.imag(steady_amplitudes(sc)[0] * np.exp(2j * math.pi * FREQUENCY * t))


def steady_start(sc):
    """(x0, v0) of the steady state at t = 0: the run has no transient, the reference is exact throughout."""
    big_x = steady_amplitudes(sc)
    return np.imag(big_x), np.real(big_x) * 2 * math.pi * FREQUENCY


def window(t, duration):
    return t >= duration - WINDOW_PERIODS / FREQUENCY - 1e-12


def relative_error(x, ref):
    return float(np.max(np.abs(x - ref)) / np.max(np.abs(ref)))


#: a run slower than this (s) is not repeated: its timing noise is small against it
REPEAT_BELOW = 1.0


def timed(fn, repeats):
    """(best wall time, result) of up to ``repeats`` calls; ``fn`` returns (wall, result)."""
    best, out = math.inf, None
    for _ in range(repeats):
        wall, out = fn()
        best = min(best, wall)
        if wall > REPEAT_BELOW:
            break
    return best, out


def run_package(sc, repeats, start=None):
    """(stepping wall s, sim, records) of a scene, best of ``repeats``; ``start``: (x0, v0)."""
    x0, v0 = start if start is not None else (None, None)

    def once():
        sim, out = simulate(sc, x0=x0, v0=v0)
        return sim.wall_time, (sim, out)
    wall, (sim, out) = timed(once, repeats)
    return wall, sim, out


def aligned_dt(dt, record_interval):
    """The largest step at most ``dt`` that divides ``record_interval`` (records at the same times)."""
    return record_interval / math.ceil(record_interval / dt - 1e-9)


def package_ladder(duration, make_scene, reference, repeats, cd_fractions, rk_steps, start=None, align=False):
    """Rows of the package's runs: the central difference at fractions of its dt_crit (with ``align``
    each step shortened to divide the record interval, so that records fall at the reference's
    times), the RK schemes at steps per drive period."""
    from sim.integrate import Simulation

    rows = []
    ri = 1.0 / (FREQUENCY * RECORDS_PER_PERIOD)
    dt_crit = Simulation(make_scene(duration, ())).dt_limit
    settings = [("central-difference", f, aligned_dt(dt_crit * f, ri) if align else dt_crit * f)
                for f in cd_fractions]
    for name, steps in rk_steps.items():
        limit = Simulation(make_scene(duration, (f'run.integrator="{name}"',))).dt_limit
        settings += [(name, spp, 1.0 / (FREQUENCY * spp)) for spp in steps if 1.0 / (FREQUENCY * spp) < limit]
    warmed = set()
    for method, setting, dt in settings:
        run = (f'run.integrator="{method}"', f"run.dt={dt!r}")
        if method not in warmed:  # compile outside the timings
            simulate(make_scene(min(duration, 0.1), run))
            warmed.add(method)
        wall, sim, out = run_package(make_scene(duration, run), repeats, start)
        row = {"method": method, "setting": setting, "dt": sim.dt, "dt_ratio": sim.dt / dt_crit,
               "steps": sim.n_steps, "wall": wall, "layer_steps": sim.n_steps * sim.chain.n}
        row.update(reference(out))
        rows.append(row)
    return rows, dt_crit


class LinearODE:
    """The chain's equations for ``solve_ivp``: y' = L y + b(t), states interleaved (x_i, v_i)."""

    def __init__(self, sc):
        from sim.integrate import Simulation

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


def linear_reference(sc):
    def ref(out):
        return {"top_error": relative_error(out["top_displacement"], exact_top(sc, out["time"]))}
    return ref


# ----------------------------------------------------------------------------- analysis
def full_scene(duration, run=()):
    return load_scene(SCENE, [f"run.duration={duration}",
                              f"run.record_interval={1 / (FREQUENCY * RECORDS_PER_PERIOD)}", *run])


def best(rows, key, target):
    """The fastest row with error at most target (or None)."""
    ok = [r for r in rows if r[key] <= target]
    return min(ok, key=lambda r: r["wall"]) if ok else None


def targets(pkg, sci, key="top_error"):
    out = []
    for e in TARGETS:
        p, s = best(pkg, key, e), best(sci, key, e)
        out.append({"error": e, "package_method": p and p["method"], "package_setting": p and p["setting"],
                    "package_row": p,
                    "package_wall": p and p["wall"], "scipy_method": s and s["method"],
                    "scipy_setting": s and s["setting"], "scipy_wall": s and s["wall"],
                    "ratio": (s["wall"] / p["wall"]) if p and s else None})
    return out


def observed_order(rows, method, key):
    """Least-squares slope of log(error) against log(dt) of one method's runs (errors above 1e-12)."""
    r = [x for x in rows if x["method"] == method and 1e-11 < x[key] < 0.3]
    if len(r) < 2:
        return None
    return float(np.polyfit(np.log([x["dt"] for x in r]), np.log([x[key] for x in r]), 1)[0])


def analyse(quick=False):
    """Run the three problems; ``quick``: fewer settings and shorter runs (same shape)."""
    from sim.integrate import Simulation

    q = QUICK if quick else {}
    cd = q.get("cd_fractions", CD_FRACTIONS)
    rk = q.get("rk_steps", RK_STEPS)
    methods = q.get("scipy_methods", SCIPY_METHODS)
    rtols = q.get("scipy_rtol", SCIPY_RTOL)
    repeats = q.get("repeats", REPEATS)
    duration = q.get("duration", DURATION)
    stiff_duration = q.get("stiff_duration", STIFF_DURATION)
    full_duration = q.get("full_duration", FULL_DURATION)
    divisor = q.get("reference_divisor", REFERENCE_DIVISOR)
    res = {"quick": quick, "duration": duration, "stiff_duration": stiff_duration, "full_duration": full_duration,
           "divisor": divisor}

    # (a) the linear damped chain, started on its steady state
    def make_a(d, run):
        return linear_scene(d, False, run)
    sc_a = make_a(duration, ())
    res["a_pkg"], res["a_dt_crit"] = package_ladder(duration, make_a, linear_reference(sc_a), repeats, cd, rk,
                                                    steady_start(sc_a))
    res["a_sci"] = scipy_ladder(sc_a, duration, methods, rtols, repeats)
    res["a_targets"] = targets(res["a_pkg"], res["a_sci"])

    # (c) the stiff floor: every explicit scheme is held to the floor spring's stability limit
    def make_c(d, run):
        return linear_scene(d, True, run)
    sc_c = make_c(stiff_duration, ())
    stiff_limit = {name: Simulation(make_c(stiff_duration, (f'run.integrator="{name}"',))).dt_limit for name in rk}
    stiff_rk = {name: [round(1.0 / (FREQUENCY * STIFF_RK_FRACTION * limit))] for name, limit in stiff_limit.items()}
    res["c_pkg"], res["c_dt_crit"] = package_ladder(stiff_duration, make_c, linear_reference(sc_c), 1,
                                                    tuple(f for f in cd if f >= STIFF_SMALLEST), stiff_rk,
                                                    steady_start(sc_c))
    res["c_sci"] = scipy_ladder(sc_c, stiff_duration, methods, q.get("stiff_rtol", STIFF_RTOL), 1, stiff=True)
    res["c_targets"] = targets(res["c_pkg"], res["c_sci"])

    # (b) the full model, against the same run at a much smaller step
    ri = 1.0 / (FREQUENCY * RECORDS_PER_PERIOD)
    ref_dt = aligned_dt(Simulation(full_scene(full_duration)).dt_limit / divisor, ri)
    ref_sim, ref_out = simulate(full_scene(full_duration, (f"run.dt={ref_dt!r}",)))
    ref_settle = float(ref_out["settlement"][-1])

    def full_ref(out):
        n = min(out["time"].size, ref_out["time"].size)
        return {"top_error": relative_error(out["top_displacement"][:n], ref_out["top_displacement"][:n]),
                "settlement_error": abs(float(out["settlement"][-1]) - ref_settle) / abs(ref_settle)}
    res["b_pkg"], res["b_dt_crit"] = package_ladder(full_duration, full_scene, full_ref, repeats,
                                                    tuple(f for f in cd if f >= 4.0 / divisor), {}, align=True)
    res["b_ref"] = {"dt": ref_sim.dt, "steps": ref_sim.n_steps, "settlement": ref_settle,
                    "dt_ratio": ref_sim.dt / res["b_dt_crit"]}
    res["orders"] = {
        "a_cd": observed_order(res["a_pkg"], "central-difference", "top_error"),
        "a_rk4": observed_order(res["a_pkg"], "rk4", "top_error"),
        "a_dop853": observed_order(res["a_pkg"], "dop853", "top_error"),
        "b_top": observed_order(res["b_pkg"], "central-difference", "top_error"),
        "b_settle": observed_order(res["b_pkg"], "central-difference", "settlement_error"),
    }
    return res


# ----------------------------------------------------------------------------- report
def _setting(r):
    """Row template and fields of a run's setting (the three kinds of knob)."""
    if r["method"] == "central-difference":
        return each([{"f": r["dt_ratio"]}], "set_cd")
    if r["method"] in INTEGRATORS:
        return each([{"spp": r["setting"]}], "set_rk")
    return each([{"rtol": r["setting"]}], "set_tol")


def _rows(rows, settle=False):
    out = []
    for r in rows:
        d = {"method": r["method"], "setting": _setting(r), "steps": r["steps"], "err": r["top_error"],
             "wall": r["wall"]}
        if settle:
            d["serr"] = r["settlement_error"]
        out.append(d)
    return out


def _target_rows(tg):
    out = []
    for t in tg:
        if t["package_method"] is None or t["scipy_method"] is None:
            out.append({"e": t["error"], "cells": each([{}], "unreached")})
            continue
        out.append({"e": t["error"], "cells": each([{
            "pm": t["package_method"], "ps": _setting(t["package_row"]), "pw": t["package_wall"],
            "sm": t["scipy_method"],
            "ss": t["scipy_setting"], "sw": t["scipy_wall"], "ratio": t["ratio"]}], "reached")})
    return out


def _b_targets(rows):
    """Per target error: the fastest run reaching it in settlement and in top displacement, or none."""
    out = []
    for e in TARGETS:
        cells = []
        for key in ("settlement_error", "top_error"):
            r = best(rows, key, e)
            cells.append(each([{"s": _setting(r), "w": r["wall"]}], "b_cell") if r else each([{}], "b_none"))
        out.append({"e": e, "s_cell": cells[0], "t_cell": cells[1]})
    return out


def verdict(res):
    """(ok, ratios at the goal targets): the goal ratio met at 1e-4 and 1e-6, the orders as designed."""
    ratios = [t["ratio"] for t in res["a_targets"] if t["error"] in GOAL_TARGETS]
    o = res["orders"]
    orders_ok = (o["a_cd"] is not None and abs(o["a_cd"] - 2) < 0.3 and o["a_rk4"] is not None
                 and abs(o["a_rk4"] - 4) < 0.5 and o["a_dop853"] is not None and o["a_dop853"] > 6)
    return all(r is not None and r >= GOAL_RATIO for r in ratios) and orders_ok, ratios


def numbers(res, figure=FIGURE):
    """Every number (and choice of words) the report states."""
    ok, _ = verdict(res)
    cd_a = [r for r in res["a_pkg"] if r["method"] == "central-difference" and r["top_error"] < 0.3]
    # the central difference's error coefficient on (a): err = C (w h)^2, fitted on its runs
    wh = np.array([2 * math.pi * FREQUENCY * r["dt"] for r in cd_a])
    coef = float(np.exp(np.mean(np.log([r["top_error"] for r in cd_a]) - 2 * np.log(wh))))
    default_spp = 100
    o = res["orders"]
    goal = [t for t in res["a_targets"] if t["error"] in GOAL_TARGETS]
    N = provenance(COMMAND + (" --quick" if res["quick"] else ""))
    N.update({
        "layers": LAYERS, "damping_ratio": DAMPING_RATIO, "frequency": FREQUENCY, "duration": res["duration"],
        "stiff_duration": res["stiff_duration"], "full_duration": res["full_duration"],
        "stiff_factor": STIFF_FACTOR, "repeats": REPEATS if not res["quick"] else 1,
        "records": RECORDS_PER_PERIOD, "a_dt_crit": res["a_dt_crit"], "c_dt_crit": res["c_dt_crit"],
        "b_dt_crit": res["b_dt_crit"], "divisor": res["divisor"], "b_ref_dt": res["b_ref"]["dt"],
        "b_ref_steps": res["b_ref"]["steps"], "b_ref_settle_mm": 1e3 * res["b_ref"]["settlement"],
        "a_pkg": each(_rows(res["a_pkg"]), "row"), "a_sci": each(_rows(res["a_sci"]), "row"),
        "c_pkg": each(_rows(res["c_pkg"]), "row"), "c_sci": each(_rows(res["c_sci"]), "row"),
        "b_pkg": each(_rows(res["b_pkg"], True), "row_b"),
        "b_targets": each(_b_targets(res["b_pkg"]), "b_target"),
        "a_targets": each(_target_rows(res["a_targets"]), "target"),
        "c_targets": each(_target_rows(res["c_targets"]), "target"),
        "order_cd": o["a_cd"], "order_rk4": o["a_rk4"], "order_dop853": o["a_dop853"],
        "order_b_top": o["b_top"], "order_b_settle": o["b_settle"],
        "cd_coef": coef, "default_spp": default_spp, "default_err": coef * (2 * math.pi / default_spp) ** 2,
        "goal_ratio": GOAL_RATIO, "goal_errors": each([{"e": t["error"]} for t in goal], "goal_e", " and "),
        "goal": Pick(ok),
        "goal_ratios": each([{"r": t["ratio"] or 0.0} for t in goal], "goal_r", " and "),
        "figure": figure, "rk4_order": INTEGRATORS["rk4"].order, "dop853_order": INTEGRATORS["dop853"].order,
        "exit_bad_input": EXIT_BAD_INPUT, "repeat_below": REPEAT_BELOW, "implicit_min": IMPLICIT_RTOL_MIN,
        "rtols": Seq(sorted({r["setting"] for r in res["a_sci"]}, reverse=True), sep=", "),
        "stiff_rk_fraction": STIFF_RK_FRACTION,
    })
    return N


REPORT = [
    "# Work-precision: the package's integrators against scipy's `solve_ivp`",
    HEADER,
    "Error against wall time on three problems. Package: the central difference (the default, any scene) at "
    "fractions of its stability limit dt_crit, and the compiled Runge-Kutta schemes of `run.integrator` for "
    "smooth scenes (`rk4`, classical, order {rk4_order:d}; `dop853`, the order-{dop853_order:d} solution of "
    "Dormand and Prince's pair at a fixed step) at steps per drive period. scipy: `solve_ivp` over rtol "
    "{rtols:.0e} (Radau and BDF down to {implicit_min:.0e}; atol the same fraction of the drive's displacement "
    "and velocity), with a vectorised "
    "right-hand side (one sparse product) and the constant sparse Jacobian (Radau, BDF) or its band (LSODA). "
    "Error: largest deviation of the top displacement from the reference over the run, relative to its "
    "largest value. Wall time: the package's stepping time against the `solve_ivp` call, best of "
    "{repeats:d} (a run over {repeat_below:g} s once) after a compiling run; neither includes building the "
    "model.",
    "## (a) Linear damped chain",
    "{layers:d} layers of wheat, viscous damping ratio {damping_ratio:g} (absolute dashpots), floor drive "
    "{frequency:g} Hz, {duration:g} s simulated, started on the exact steady state (dense complex solve of the "
    "frequency response) so that the reference is exact throughout; dt_crit = {a_dt_crit:.4g} s; records "
    "{records:d} per period. Settlement is identically zero in a linear chain, so the top displacement "
    "is the measure.",
    "| method | setting | steps (scipy: evaluations) | top error | wall (s) |\n|---|---|---|---|---|\n{a_pkg}\n"
    "{a_sci}",
    "Fastest way to each error, measured in this run:",
    "| error | package | wall (s) | best scipy | wall (s) | scipy / package |\n|---|---|---|---|---|---|\n"
    "{a_targets}",
    "Observed orders (slope of log error against log dt): central difference {order_cd:.2f}, rk4 "
    "{order_rk4:.2f}, dop853 {order_dop853:.2f}. The central difference's error here is about "
    "{cd_coef:.2f} (w h)^2, {default_err:.1e} at the default `run.steps_per_period = {default_spp:d}`: "
    "enough where the model's own uncertainty is a few per cent, which is its use, but a second-order scheme "
    "cannot reach high accuracy cheaply. At {goal_errors} the package is {goal_ratios} times faster than "
    "the best scipy method{goal:, at least the| , short of the} {goal_ratio:g} times asked for.",
    "![work-precision](figures/{figure})",
    "## (c) Stiff floor",
    "Problem (a) with the spring to the floor {stiff_factor:.0e} times stiffer, {stiff_duration:g} s simulated; "
    "dt_crit = {c_dt_crit:.3g} s. Every explicit scheme is held to the floor spring's stability limit "
    "whatever the accuracy asked (the Runge-Kutta schemes at {stiff_rk_fraction:g} of theirs; scipy's explicit "
    "methods at one tolerance only, for the same reason, and so LSODA and BDF, which take far more evaluations "
    "than Radau here): this is where the implicit methods with their banded Jacobian can pay.",
    "| method | setting | steps (scipy: evaluations) | top error | wall (s) |\n|---|---|---|---|---|\n{c_pkg}\n"
    "{c_sci}",
    "| error | package | wall (s) | best scipy | wall (s) | scipy / package |\n|---|---|---|---|---|---|\n"
    "{c_targets}",
    "## (b) Full model: unilateral contact, friction, wedge-in",
    "The `wheat-model-bin` scene for {full_duration:g} s; reference: the same run at dt = {b_ref_dt:.3g} s "
    "(dt_crit / {divisor:d}, {b_ref_steps:d} steps; settlement {b_ref_settle_mm:.4f} mm); dt_crit = "
    "{b_dt_crit:.4g} s.",
    "| method | setting | steps | top error | settlement error | wall (s) |\n|---|---|---|---|---|---|\n{b_pkg}",
    "Fastest way to each error on this problem (the central difference; the Runge-Kutta schemes refuse it):",
    "| error | settlement | wall (s) | top displacement | wall (s) |\n|---|---|---|---|---|\n{b_targets}",
    "Observed orders: top displacement {order_b_top:.2f}, settlement {order_b_settle:.2f}. Non-smooth physics "
    "limits the order: a layer landing (unilateral contact), the friction coefficient and the closures updated "
    "step-wise from the amplitude estimate, and the friction cap all have kinks that a step straddles, so the "
    "error is first or second order whatever the scheme. The package therefore refuses `rk4` and `dop853` on "
    "such scenes (exit {exit_bad_input:d}, naming the component) and steps them with the central difference, "
    "which resolves each landing with `run.contact_steps` steps. scipy is not run on this problem: its friction and "
    "closure updates are discrete, not an ODE that `solve_ivp` could take without changing the model.",
]

ITEMS = dict(HEADER_ITEMS, **{
    "row": "| {method} | {setting} | {steps:d} | {err:.2e} | {wall:.4f} |",
    "row_b": "| {method} | {setting} | {steps:d} | {err:.2e} | {serr:.2e} | {wall:.4f} |",
    "set_cd": "dt = {f:.3g} dt_crit",
    "set_rk": "{spp:d} steps per period",
    "set_tol": "rtol {rtol:.0e}",
    "target": "| {e:.0e} | {cells}",
    "reached": "{pm}, {ps} | {pw:.4f} | {sm}, rtol {ss:.0e} | {sw:.4f} | {ratio:.0f} |",
    "unreached": "not reached by one of the two in this run | | | | |",
    "goal_e": "{e:.0e}",
    "b_target": "| {e:.0e} | {s_cell} | {t_cell} |",
    "b_cell": "{s} | {w:.4f}",
    "b_none": "not reached down to the smallest step run |",
    "goal_r": "{r:.0f}",
})

#: digits that are names: the schemes (rk4, dop853, RK45) and the page's figure
TEMPLATES = Templates(REPORT, ITEMS, not_numbers(r"\b(?:rk4|dop853|DOP853|RK45)\b", r"figures/\w+\.png"))


def figures(res, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, key, title in ((axes[0], "a", "(a) linear damped chain"), (axes[1], "c", "(c) stiff floor")):
        rows = res[f"{key}_pkg"] + res[f"{key}_sci"]
        for method in dict.fromkeys(r["method"] for r in rows):
            r = sorted((x for x in rows if x["method"] == method), key=lambda x: x["wall"])
            pkg = method in INTEGRATORS
            ax.loglog([x["wall"] for x in r], [max(x["top_error"], 1e-16) for x in r], "o-" if pkg else "s--",
                      label=method + ("" if pkg else " (scipy)"))
        for e in TARGETS:
            ax.axhline(e, color="0.8", lw=0.8)
        ax.set_xlabel("wall time (s)")
        ax.set_ylabel("relative error of the top displacement")
        ax.set_title(title)
        ax.legend(fontsize=7)
    fig.tight_layout()
    os.makedirs(os.path.dirname(path), exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def json_targets(res):
    return {"targets": [{k: t[k] for k in ("error", "package_method", "package_wall", "scipy_method",
                                           "scipy_wall", "ratio")} for t in res["a_targets"]],
            "commit": provenance(COMMAND)["commit"], "quick": res["quick"]}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer settings, shorter runs")
    ap.add_argument("--json", action="store_true", help='print {"targets": [...]} of problem (a)')
    args = ap.parse_args(argv)
    res = analyse(quick=args.quick)
    figures(res, report_path("figures/" + FIGURE))
    text = TEMPLATES.render(numbers(res))
    write_page(PAGE, text)
    with open(JSON_PATH, "w") as fh:
        json.dump(json_targets(res), fh, indent=1)
    ok, ratios = verdict(res)
    if args.json:
        print(json.dumps(json_targets(res)))
    else:
        print(text)
    shown = ", ".join(f"{t['error']:.0e}: {t['ratio']:.0f}x" if t["ratio"] else f"{t['error']:.0e}: n/a"
                      for t in res["a_targets"])
    print(summary_line("work_precision.md", f"package against the best solve_ivp on (a), {shown} (goal "
                       f"{GOAL_RATIO:g}x at 1e-4 and 1e-6)", ok))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
