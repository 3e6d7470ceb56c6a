"""The stability page's cases and their references: what each row runs and what it is checked against.

:func:`cases` lists the ``sim run`` cases (the dt boundary of two chains, stiffness contrast, a
stiff floor, friction at vanishing amplitude, base acceleration with unilateral contact, the
layer counts, above the cut-off, zero amplitude, the long static run), :func:`steady_cases` the
``sim steady`` ones. The references are independent of the time integrator: the exact highest
frequency (:func:`exact_omega_max`), the exact frequency response (:func:`dense_response`,
:func:`fitted_amplitudes`) and the energy balance (:func:`energy_residual`).
"""

import math

import numpy as np
from scipy.linalg import eigh, eigh_tridiagonal

from report_template import sci
from sim.api import ALL_KEYS, build_chain, gershgorin_omega_max, laplacian_dense, load_scene

COMMAND = "python3 validation/stability_report.py"
PAGE = "stability.md"
SCENE = "wheat-model-bin-thesis"
G = 9.81
#: a smooth wheat chain: linear contact, no consolidation (the exact references are linear)
LINEAR = ['model.contact="linear"', 'model.consolidation="none"']

# the dt boundary
FACTORS = (0.95, 0.99, 1.01, 1.05)      # x the exact limit 2 / w_max
BOUNDARY_STEPS = 4000                   # steps per boundary run (growth per step ~1 + 2 sqrt(factor - 1))
BISECT_STEPS = 20000
BISECT_ITER = {False: 12, True: 6}      # halvings of the bracket [0.99, 1.01] (full, quick)
LIMIT_TOL = 1e-3                        # the observed limit matches the predicted one within this (relative)
ROUND_OFF = 1e-9                        # energy residual of linear springs (round-off)
#: energy residual with unilateral contact: O(h^2) per contact change, h w = pi / contact_steps
CONTACT_TOL = 1.0 / ALL_KEYS["run.contact_steps"].default ** 2
RESPONSE_TOL = 1e-2                     # frequency response: the integrator's error at >= 100 steps per period
PAIRS_TOL = 1e-6                        # recurrence against banded
EXACT = 0.0                             # "exactly": nothing may move

CONTRASTS = {False: (1e0, 1e2, 1e4, 1e6, 1e8), True: (1e0, 1e4, 1e8)}
CONTRAST_LAYERS, CONTRAST_SPRING, CONTRAST_F = 10, 1e4, 1.0    # layers, N/m, Hz
FLOOR_RATIO = 1e4
FRICTION_AMPLITUDES = {False: (1e-6, 1e-9, 1e-12, 1e-15), True: (1e-9, 1e-15)}
TINY = 1e-30                            # m, below the force resolution of the static preload
GAMMAS = {False: (0.0, 0.5, 0.9, 1.1, 2.0, 5.0, 10.0), True: (0.0, 0.9, 1.1, 10.0)}
#: the DEM-calibrated model's options: unilateral contact (the model bin's), contact dashpots, compaction
COMPACTION = ['model.consolidation="compaction"', 'model.damping="viscous"', 'model.damping_reference="relative"',
              "model.restitution=0.5"]
#: a shallow bed on a slow table (its lowest mode about four times the drive): it flies as a block
SHALLOW = ["bin.height=0.025", "layers.count=5", "excitation.frequency=10.0"]
LAYER_COUNTS = {False: (1, 2, 10, 1000, 100000), True: (1, 2, 10, 1000, 10000)}
RECORD_LAYERS_UP_TO = 1000              # per-layer records (response check) up to this many layers
LAYER_ZETA = 0.5                        # damping ratio of each layer at the drive (steady within periods)
CUTOFF_F = 300.0                        # Hz, above the 60-layer model bin's cut-off
RECURRENCE_LAYERS = {False: (60, 1000, 10000, 100000), True: (60, 1000, 10000)}
ABOVE_CUTOFF = (1000, 1000.0)           # layers, Hz: the recurrence overflows
LONG_RUN = {False: 1e5, True: 1e3}      # s of the static state
LONG_LAYERS = 10


# ----------------------------------------------------------------------------- references
def exact_omega_max(chain):
    """Highest natural frequency (rad/s) of the stiffest state: scipy.linalg.eigh of M^-1 K
    (dense up to 2000 layers, the symmetric tridiagonal M^-1/2 K M^-1/2 beyond)."""
    s, m = chain.stiffness_max, chain.mass
    if chain.n <= 2000:
        return float(math.sqrt(eigh(laplacian_dense(s), np.diag(m), eigvals_only=True)[-1]))
    diag = (s + np.concatenate(([0.0], s[:-1]))) / m
    off = -s[:-1] / np.sqrt(m[:-1] * m[1:])
    top = eigh_tridiagonal(diag, off, eigvals_only=True, select="i", select_range=(chain.n - 1, chain.n - 1))
    return float(math.sqrt(top[0]))


def fitted_amplitudes(t, x, frequency, periods):
    """Least-squares complex amplitude (x = Im(X e^{i w t})) of every column over the last periods."""
    sel = t >= t[-1] - periods / frequency
    w = 2 * math.pi * frequency
    basis = np.column_stack([np.sin(w * t[sel]), np.cos(w * t[sel]), np.ones(sel.sum())])
    coef, *_ = np.linalg.lstsq(basis, x[sel], rcond=None)
    return coef[0] + 1j * coef[1]


def dense_response(chain, coefficient, omega, amplitude):
    """Complex layer amplitudes for a floor amplitude (dense solve of the layer equations, absolute dampers)."""
    a = laplacian_dense(chain.stiffness).astype(complex) - omega**2 * np.diag(chain.mass)
    a += 1j * omega * np.diag(coefficient)
    rhs = np.zeros(chain.n, complex)
    rhs[-1] = chain.stiffness[-1] * amplitude
    return np.linalg.solve(a, rhs)


def energy_residual(v):
    """max |work_input - (kinetic + elastic + dissipated)| over the run, relative to the largest of them."""
    w = v["work_input"][1]
    e = v["energy_kinetic"][1] + v["energy_elastic"][1] + v["energy_dissipated"][1]
    scale = max(float(np.max(np.abs(w))), float(np.max(np.abs(e))))
    return 0.0 if scale == 0.0 else float(np.max(np.abs(w - e)) / scale)


#: what each check compares with, as the table says it
CHECK_WORDS = {
    "energy": "energy balance",
    "flight": "energy balance",
    "response": "frequency response (dense solve)",
    "response-friction": "frequency response (banded, describing function)",
    "rest": "at rest: nothing moves",
    "stuck": "stuck column: nothing moves",
    "static": "static state: nothing moves",
    "top": "top amplitude = prescribed",
    "recurrence": "recurrence vs banded",
}


# ----------------------------------------------------------------------------- the cases
def _case(group, label, scene, sets, check, tol, words=None, expect="stable", flags=(), periods=None,
          record=True):
    return {"group": group, "label": label, "scene": scene, "sets": list(sets), "check": check, "tol": tol,
            "words": CHECK_WORDS[words or check], "expect": expect, "flags": list(flags), "periods": periods,
            "record": record}


def boundary_chains():
    """(name, scene, sets) of the two chains of the dt boundary: the Sec. 6.4 three masses (the
    Gershgorin bound 11 % below the exact w_max) and the 60-layer model bin (nearly exact)."""
    return [("three-dof (Sec. 6.4)", "three-dof",
             ['excitation.type="sine"', "excitation.frequency=1.0", "excitation.amplitude=1e-3"]),
            ("model bin, linear, undamped", SCENE, LINEAR + ['model.damping="none"'])]


def boundary(chain_name, scene, sets):
    """The exact and Gershgorin limits of a chain and its boundary cases (one per factor; a
    refused one is run again with --allow-unstable)."""
    ch = build_chain(load_scene(scene, sets))
    w_exact, w_gersh = exact_omega_max(ch), gershgorin_omega_max(ch.mass, ch.stiffness_max)
    cases = []
    for factor in FACTORS:
        dt = factor * 2.0 / w_exact
        timing = [f"run.dt={dt!r}", f"run.duration={BOUNDARY_STEPS * dt!r}", f"run.record_interval={10 * dt!r}"]
        blow = "blow-up" if factor > 1 else "stable"
        refused = dt >= 2.0 / w_gersh
        label = f"{chain_name}: {factor:g} x exact limit"
        if refused:
            cases.append(_case("dt boundary", label, scene, sets + timing, "energy", ROUND_OFF, expect="refused"))
            label += ", --allow-unstable"
        cases.append(_case("dt boundary", label, scene, sets + timing, "energy", ROUND_OFF, expect=blow,
                           flags=["--allow-unstable"] if refused else []))
    return {"name": chain_name, "scene": scene, "sets": sets, "w_exact": w_exact, "w_gersh": w_gersh}, cases


def raw_chain_toml(mass, stiffness, extra):
    """A raw [chain] scene (kg, N/m) as TOML text, with ``extra`` TOML tables."""
    def floats(a):
        return repr(float(a)) if np.ndim(a) == 0 else "[" + ", ".join(repr(float(x)) for x in a) + "]"

    return f'name = "stability"\n[chain]\nmass = {floats(mass)}\nstiffness = {floats(stiffness)}\n{extra}'


def contrast_toml(contrast, duration):
    s = [CONTRAST_SPRING * (contrast if i % 2 else 1.0) for i in range(CONTRAST_LAYERS)]
    return raw_chain_toml(1.0, s, f'[excitation]\ntype = "sine"\nfrequency = {CONTRAST_F!r}\namplitude = 1e-3\n'
                                  '[model]\ndamping = "viscous"\ndamping_ratio = 0.3\n'
                                  f'[run]\nduration = {duration!r}\nrecord_interval = 0.01\n'
                                  'record = ["displacement"]\n')


def floor_toml():
    """The model bin's chain (per m^2) with its floor spring FLOOR_RATIO x stiffer."""
    ch = build_chain(load_scene(SCENE, LINEAR))
    s = ch.stiffness.copy()
    s[-1] *= FLOOR_RATIO
    return raw_chain_toml(ch.mass, s, '[excitation]\ntype = "sine"\nfrequency = 30.0\namplitude = 1e-4\n'
                                      '[model]\ndamping = "viscous"\ndamping_ratio = 0.2\n'
                                      '[run]\nduration = 4.0\nrecord_interval = 1e-3\nrecord = ["displacement"]\n')


def cases(quick):
    """(boundary chains, list of cases) of the page; the raw-chain scenes are written to the current folder."""
    chains, out = [], []
    for name, scene, sets in boundary_chains():
        info, rows = boundary(name, scene, sets)
        chains.append(info)
        out += rows
    duration = 6.0 if quick else 10.0
    for c in CONTRASTS[quick]:
        path = f"contrast-{sci(c)}.toml"
        with open(path, "w") as fh:
            fh.write(contrast_toml(c, duration))
        out.append(_case("stiffness contrast", f"{CONTRAST_LAYERS} layers, springs alternating x {sci(c)}", path,
                         [], "response", RESPONSE_TOL, periods=3))
    path = "floor.toml"
    with open(path, "w") as fh:
        fh.write(floor_toml())
    out.append(_case("stiff floor", f"floor spring {sci(FLOOR_RATIO)} x the grain's", path, [], "response",
                     RESPONSE_TOL, periods=10))
    friction = LINEAR + ['model.damping="friction"', "run.duration=1.0", 'run.record=["displacement"]']
    for a in FRICTION_AMPLITUDES[quick] + (TINY,):
        out.append(_case("friction, vanishing amplitude", f"friction (Eq. 4-3), floor amplitude {sci(a)} m", SCENE,
                         friction + [f"excitation.amplitude={a!r}"], "response", RESPONSE_TOL,
                         words="response-friction", periods=10, expect="refused" if a == TINY else "stable"))
    out.append(_case("friction, vanishing amplitude", f"coulomb, floor amplitude {sci(FRICTION_AMPLITUDES[quick][0])} m",
                     SCENE, LINEAR + ['model.damping="coulomb"', "run.duration=1.0", 'run.record=["displacement"]',
                                      f"excitation.amplitude={FRICTION_AMPLITUDES[quick][0]!r}"],
                     "rest", EXACT, words="stuck"))
    w = 2 * math.pi * 10.0
    for gamma in GAMMAS[quick]:
        out.append(_case("base acceleration, unilateral", f"Gamma {gamma:g}, 25 mm bed at 10 Hz", SCENE,
                         COMPACTION + SHALLOW + [f"excitation.amplitude={gamma * G / w**2!r}",
                                                 f"run.duration={1.0 if quick else 2.0}",
                                                 'run.record=["contact_force"]'], "flight", CONTACT_TOL))
    w = 2 * math.pi * 30.0
    for n in LAYER_COUNTS[quick]:
        shipped = load_scene(SCENE)
        c = 2 * LAYER_ZETA * w * shipped.get("material.bulk_density") * shipped.get("bin.height") / n
        small = n <= RECORD_LAYERS_UP_TO
        # k_A is per contact of one layer (docs/keys.md): thinner layers need a stiffer contact for the
        # same column, else the overburden compresses the bottom springs by many layer thicknesses,
        # which sim run refuses; scaled with the count, each spring's static strain stays the shipped one
        k_a = shipped.get("material.unit_area_rigidity") * max(1.0, n / shipped.get("layers.count"))
        out.append(_case("layers", f"{sci(n)} layer{'s' if n > 1 else ''}", SCENE,
                         LINEAR + ['model.damping="viscous"', f"model.damping_coefficient={c!r}", f"layers.count={n}",
                                   f"material.unit_area_rigidity={k_a!r}", "excitation.amplitude=1e-4",
                                   "run.duration=0.4"]
                         + (['run.record=["displacement"]'] if small else []),
                         "response" if small else "energy", RESPONSE_TOL if small else ROUND_OFF, periods=4))
    viscous = LINEAR + ['model.damping="viscous"', "model.damping_ratio=0.2", f"excitation.frequency={CUTOFF_F!r}",
                        "run.duration=0.2"]
    out.append(_case("above the cut-off", f"floor drive at {CUTOFF_F:g} Hz", SCENE,
                     viscous + ['run.record=["displacement"]'], "response", RESPONSE_TOL, periods=10))
    out.append(_case("above the cut-off", f"top prescribed at {CUTOFF_F:g} Hz", SCENE,
                     viscous + ['excitation.applied_at="top"'], "top", RESPONSE_TOL, periods=10, expect="refused"))
    zero = ["excitation.amplitude=0.0", 'run.record=["displacement"]', "run.duration=2.0"]
    out.append(_case("zero amplitude", "model bin as shipped (unilateral, friction, wedge-in)", SCENE, zero, "rest",
                     EXACT))
    out.append(_case("zero amplitude", "compaction model (contact dashpots)", SCENE, zero + COMPACTION, "rest",
                     EXACT))
    out.append(_case("zero amplitude", "thesis protocol (Appendix A friction, top prescribed)",
                     "wheat-protocol-30hz-thesis", ["excitation.amplitudes=[0.0]", "excitation.hold=1.0",
                                                    "run.duration=1.1", 'run.record=["displacement"]'], "rest", EXACT))
    T = LONG_RUN[quick]
    out.append(_case("long run", f"static state, {sci(T)} s, {LONG_LAYERS} layers (unilateral, friction)", SCENE,
                     ['excitation.type="none"', 'model.consolidation="none"', f"layers.count={LONG_LAYERS}",
                      f"run.duration={T!r}", f"run.record_interval={T / 100!r}", 'run.record=["displacement"]'],
                     "rest", EXACT, words="static"))
    return chains, out


def steady_cases(quick):
    """``sim steady`` with the top prescribed, thesis recurrence against the banded solve."""
    base = LINEAR[:1] + ['model.damping="viscous"', "model.damping_ratio=0.05", 'excitation.applied_at="top"']
    rows = [{"group": "recurrence vs banded", "label": f"{sci(n)} layers, 30 Hz", "sets": base + [f"layers.count={n}"],
             "frequency": 30.0, "methods": ("thesis", "banded"), "expect": "stable"} for n in RECURRENCE_LAYERS[quick]]
    n, f = ABOVE_CUTOFF
    for method in ("thesis", "banded"):
        rows.append({"group": "recurrence vs banded", "label": f"{method}, {sci(n)} layers, {f:g} Hz (above the cut-off)",
                     "sets": base + [f"layers.count={n}"], "frequency": f, "methods": (method,),
                     "expect": "refused"})
    return rows

