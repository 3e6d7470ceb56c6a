"""The work-precision page's problems and the package's runs on them.

The settings of the three problems (:data:`FREQUENCY`, :data:`LAYERS`, ...), problem (a) / (c)
as a raw-chain scene (:func:`linear_scene`) with its exact steady state, problem (b)'s scene
(:func:`full_scene`), and the package's ladder of runs (:func:`package_ladder`: the central
difference at fractions of dt_crit, the RK schemes at steps per drive period).
"""

import math

import numpy as np

from report_template import report_path
from sim.api import SceneError, Simulation, build_chain, build_damping, dump_toml, load_scene, scene_from_text, simulate
from stability_cases import dense_response

COMMAND = "python3 validation/work_precision.py"
PAGE = report_path("work_precision.md")
JSON_PATH = report_path("work_precision.json")
FIGURE = "work_precision.png"
SCENE = "wheat-model-bin-thesis"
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


def linear_reference(sc):
    def ref(out):
        return {"top_error": relative_error(out["top_displacement"], exact_top(sc, out["time"]))}
    return ref


def full_scene(duration, run=()):
    return load_scene(SCENE, [f"run.duration={duration}",
                              f"run.record_interval={1 / (FREQUENCY * RECORDS_PER_PERIOD)}", *run])

