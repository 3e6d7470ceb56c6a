"""Time-domain check of the arch criterion: the candidate frequencies run with modal damping.

Each candidate frequency f (damping ratio xi) is run in the time domain
(:func:`sim.run`, ``model.damping = "modal"`` with ``model.damping_ratio = xi``,
linear contact, a floor sine of unit acceleration amplitude ``1 / (2 pi f)^2``) for
``6 / (xi w_1)`` plus 20 periods, long enough for the slowest mode's start-up
transient to decay. The arch layer's steady acceleration amplitude is its
displacement's component at f (projection on sin and cos over the last 10 periods)
times ``(2 pi f)^2``: per unit base acceleration, it is what Eq. (7-25)'s resonant
factor ``U_ij U_1j rho h / (2 xi)`` predicts (``modal_prediction_table`` with the
scene's products, ``modal_prediction_modes`` with the chain's own modes). The two
differ in kind: Eq. (7-25) loads the bottom layer with the whole column's inertia
``a_v rho h``, the run moves the floor. ``frequency_domain`` is the exact steady state
of the run's own equations, ``(K - w^2 M + i w C) X = s_n Z e_n`` with the modal
damping matrix ``C = M Phi diag(2 xi w_j) Phi^T M`` on absolute velocities: it checks
the run (0.25 % on feed-hopper-bin).
"""

import math

import numpy as np

LAST_PERIODS = 10
SETTLE_TIME_CONSTANTS = 6.0
EXTRA_PERIODS = 20
SAMPLES_PER_PERIOD = 50


def arch_layer_response(scene, frequency, xi, f1, i_arch, backend="numba"):
    """Steady acceleration amplitude of layer ``i_arch`` (top first) per unit floor acceleration."""
    import sim

    w = 2.0 * math.pi * frequency
    duration = SETTLE_TIME_CONSTANTS / (xi * 2.0 * math.pi * f1) + EXTRA_PERIODS / frequency
    r = sim.run(scene, backend=backend, excitation__type="sine", excitation__frequency=frequency,
                excitation__amplitude=1.0 / w**2, excitation__applied_at="floor", model__damping="modal",
                model__damping_ratio=xi, model__contact="linear", model__consolidation="none",
                run__duration=duration, run__record_interval=1.0 / (SAMPLES_PER_PERIOD * frequency),
                run__record=["displacement"], run__energy=False)
    t = r.time
    sel = t > t[-1] - LAST_PERIODS / frequency
    x = r.values["displacement"][sel, i_arch]
    c, s = np.cos(w * t[sel]), np.sin(w * t[sel])
    return float(np.hypot(2.0 * np.mean(x * c), 2.0 * np.mean(x * s)) * w**2), duration


def harmonic_ratio(chain, frequency, xi, i_arch):
    """Exact steady acceleration amplitude of layer ``i_arch`` per unit floor acceleration, modal damping."""
    from sim.modes import natural_modes

    w = 2.0 * math.pi * frequency
    found = natural_modes(chain.mass, chain.stiffness, ground=chain.ground)
    mphi = chain.mass[:, None] * found.shapes.T
    c = mphi @ np.diag(2.0 * xi * np.sqrt(np.maximum(found.omega2, 0.0))) @ mphi.T
    rhs = np.zeros(chain.n, complex)
    rhs[-1] = chain.stiffness[-1] / w**2
    x = np.linalg.solve(chain.stiffness_matrix() - w**2 * np.diag(chain.mass) + 1j * w * c, rhs)
    return float(abs(x[i_arch]) * w**2)


def time_domain_check(scene, out, params, i_arch, backend="numba"):
    """Rows of ``time_domain_check`` for the frequencies of ``out['criteria']``."""
    from sim.model.chain import build_chain

    chain = build_chain(scene)
    f1 = float(out["natural_frequencies"][0])
    rows = []
    for k, (f, xi) in enumerate(zip(params["frequencies"], params["damping_ratios"])):
        ratio, duration = arch_layer_response(scene, float(f), float(xi), f1, i_arch, backend)
        row = {"frequency": float(f), "damping_ratio": float(xi), "duration": duration,
               "peak_acceleration_ratio": ratio, "frequency_domain": harmonic_ratio(chain, float(f), float(xi), i_arch)}
        for name in ("table", "modes"):
            key = f"criteria_{name}"
            if key in out:
                u = out[key][k]["mode_product"]
                row[f"modal_prediction_{name}"] = float(abs(u)) * params["rho"] * params["material_height"] / (2.0 * xi)
        rows.append(row)
    return rows
