"""Stability and failure modes: where the integrator and the steady solvers hold, and how they fail.

    python3 validation/stability_report.py [--quick]   # writes validation/report/stability.md

One row per case, each a ``sim run`` or ``sim steady`` command line as a user would type
it, run through the console script's entry point (:func:`sim.cli.main.main`) in this
process: its exit code (0 done, 2 bad input, 3 numerical failure), its one-line message,
its ``--json`` summary and its history. A row is *stable* when the command completed,
every recorded value is finite and its error against the row's own reference is within
the row's tolerance; a case that cannot be computed must end in exit 2 or 3 with a
message. A *silent failure* is anything else: exit 0 with a non-finite value in the
output or an error beyond the tolerance, a traceback, another exit code, or a failure
without a message. The references are independent of the time integrator: the exact
frequency response (a dense complex solve, or the banded describing-function solve for
friction), the exact rest state (nothing may move), the energy balance of the recorded
energies (``work_input = kinetic + elastic + dissipated``, to round-off for linear
springs and to O(h^2) per contact change for unilateral ones, ``sim/core/kernel.py``).

Cases: the dt/dt_crit boundary (0.95, 0.99, 1.01, 1.05 x the limit 2 / w_max from the
exact w_max of M^-1 K, on a chain where the package's Gershgorin bound is 11 % low and
on one where it is nearly exact, plus a bisection for the observed limit); stiffness
contrast between layers 1e0 .. 1e8; a floor 1e4 x stiffer than the grain; friction at
vanishing amplitude; peak base acceleration 0 to 10 g with unilateral contact; 1, 2, 10,
1e3, 1e5 layers; a drive above the chain's cut-off; zero amplitude; the recurrence
against the banded solve at many layers; 1e5 s of the static state. ``--quick`` is the
same table with fewer cases and smaller sizes (1e4 layers, 1e3 s).

The report is computed, then written: :func:`analyse` runs the cases, :func:`numbers`
returns every number the page states and :data:`TEMPLATES` renders them.
"""

import argparse
import contextlib
import io
import json
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from scipy.linalg import eigh, eigh_tridiagonal

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

from report_template import (HEADER, HEADER_ITEMS, Templates, each, not_numbers, provenance,  # noqa: E402
                             report_path, summary_line, write_page)

import sim  # noqa: E402
from sim.cli.main import main as sim_main  # noqa: E402
from sim.errors import NumericalError, SimError  # noqa: E402
from sim.model import build_chain  # noqa: E402
from sim.model.chain import gershgorin_omega_max, laplacian_dense  # noqa: E402
from sim.model.damping import build_damping  # noqa: E402
from sim.scene import load_scene  # noqa: E402
from sim.scene.schema import ALL_KEYS  # noqa: E402
from sim.steady.banded import solve as banded_solve  # noqa: E402
from sim.steady.thesis import cutoff_frequency  # noqa: E402

COMMAND = "python3 validation/stability_report.py"
PAGE = "stability.md"
SCENE = "wheat-model-bin"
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


# ----------------------------------------------------------------------------- running a command
def run_cli(argv):
    """(exit code, stdout, stderr, wall s) of ``sim ARGV`` through the console script's entry point."""
    out, err = io.StringIO(), io.StringIO()
    t0 = time.perf_counter()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = sim_main(argv)
    except SystemExit as exc:  # argparse
        code = exc.code if isinstance(exc.code, int) else 2
    except Exception as exc:  # noqa: BLE001 - a traceback is a finding, not a crash of the report
        code, err = None, io.StringIO(f"Traceback: {type(exc).__name__}: {exc}")
    return code, out.getvalue(), err.getvalue(), time.perf_counter() - t0


def error_message(stderr):
    """The package's one-line message (after ``error:``) or the traceback line, else ''."""
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    for line in reversed(lines):
        if ": error: " in line:
            return line.split(": error: ", 1)[1]
        if line.startswith("Traceback"):
            return line
    return ""


def sets_argv(sets):
    return [a for s in sets for a in ("--set", s)]


def read_history(path):
    with sim.open_history(path) as h:
        return {name: (h.time(name), h.value(name)) for name in h.names}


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


# ----------------------------------------------------------------------------- checks: history -> error
def check_energy(case, v, js):
    return energy_residual(v), None


def check_response(case, v, js):
    """Largest error of the steady amplitudes over the layers, relative to the largest amplitude."""
    sc = load_scene(case["scene"], case["sets"])
    chain = build_chain(sc)
    damping = build_damping(sc, chain)
    f, a = sc.get("excitation.frequency"), sc.get("excitation.amplitude")
    w = 2 * math.pi * f
    if damping.kind in ("friction", "coulomb"):
        ref = banded_solve(chain, damping, w, a).x
    else:
        ref = dense_response(chain, damping.equivalent(np.zeros(chain.n), w), w, a)
    t, x = v["displacement"]
    got = fitted_amplitudes(t, x, f, case["periods"])
    return float(np.max(np.abs(got - ref)) / np.max(np.abs(ref))), None


def check_rest(case, v, js):
    """Nothing may move: the largest |displacement| and |settlement| (m) over the run."""
    moved = max(float(np.max(np.abs(v["displacement"][1]))), float(np.max(np.abs(v["settlement"][1]))))
    return max(moved, abs(js["settlement"])), None


def check_top(case, v, js):
    """The top's steady amplitude against the prescribed one (relative)."""
    sc = load_scene(case["scene"], case["sets"])
    f, a = sc.get("excitation.frequency"), sc.get("excitation.amplitude")
    t, x = v["top_displacement"]
    return float(abs(abs(fitted_amplitudes(t, x[:, None], f, case["periods"])[0]) - a) / a), None


def check_flight(case, v, js):
    """Energy residual; the note says whether the bed left the floor and how many springs opened."""
    f = v["contact_force"][1]
    return energy_residual(v), {"opened": int(np.sum(np.min(f, axis=0) <= 0.0)), "springs": f.shape[1],
                                "flies": bool(np.min(f[:, -1]) <= 0.0)}


CHECKS = {"energy": check_energy, "response": check_response, "rest": check_rest, "top": check_top,
          "flight": check_flight}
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
def sci(x):
    """A power of ten as ``1e5`` / ``1e-9``, small counts as they are, anything else as ``%g``."""
    e = round(math.log10(abs(x))) if x else 0
    if x and x == 10.0 ** e and abs(e) > 2:
        return f"1e{e}"
    return f"{x:g}"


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


# ----------------------------------------------------------------------------- evaluating a case
def run_case(case):
    """Run one ``sim run`` case and judge it: the row's dict."""
    out = "run.h5"
    argv = ["run", case["scene"], *sets_argv(case["sets"]), "-o", out, "--force", "--json", *case["flags"]]
    code, stdout, stderr, wall = run_cli(argv)
    js = json.loads(stdout) if stdout.strip() else None
    row = {"group": case["group"], "label": case["label"], "words": case["words"], "tol": case["tol"],
           "expect": case["expect"], "exit": code, "message": error_message(stderr), "error": None,
           "dt": js["dt"] if js else None, "steps": js["steps"] if js else None, "note": None,
           "wall": wall - (js["compile_time"] if js else 0.0)}
    row["ratio"] = row["dt"] * exact_omega_max(build_chain(load_scene(case["scene"], case["sets"]))) / 2.0 if js else None
    finite = True
    if code == 0:
        v = read_history(out)
        finite = all(np.all(np.isfinite(val)) for _t, val in v.values())
        finite = finite and all(np.all(np.isfinite(x)) for x in (js["settlement"], js["dt"]))
        if finite:
            row["error"], row["note"] = CHECKS[case["check"]](case, v, js)
            if case["group"] == "dt boundary":
                row["note"] = {"peak": float(np.max(np.abs(v["top_displacement"][1]))
                                             / np.max(np.abs(v["floor_displacement"][1])))}
    return judge(row, finite)


def run_steady(case):
    """One or two ``sim steady --json`` calls; the recurrence against the banded solve when both ran."""
    results, wall, code, message = {}, 0.0, 0, ""
    for method in case["methods"]:
        c, stdout, stderr, w = run_cli(["steady", SCENE, "--method", method, "--frequency", repr(case["frequency"]),
                                        "--json", *sets_argv(case["sets"])])
        wall += w
        if c != 0:
            code, message = c, error_message(stderr)
            break
        results[method] = json.loads(stdout)["results"][0]
    row = {"group": case["group"], "label": case["label"], "words": CHECK_WORDS["recurrence"], "tol": PAIRS_TOL,
           "expect": case["expect"], "exit": code, "message": message, "error": None, "dt": None, "steps": None,
           "ratio": None, "wall": wall, "note": None}
    finite = True
    if code == 0 and len(results) == 2:
        a, b = results["thesis"], results["banded"]
        finite = all(math.isfinite(r[k]) for r in (a, b) for k in ("floor_amplitude", "floor_phase", "settlement"))
        if finite:
            za = a["floor_amplitude"] * np.exp(1j * a["floor_phase"])
            zb = b["floor_amplitude"] * np.exp(1j * b["floor_phase"])
            pa, pb = np.asarray(a["pairs"]), np.asarray(b["pairs"])
            row["error"] = max(abs(za - zb) / abs(zb), float(np.max(np.abs(pa - pb)) / np.max(np.abs(pb))))
    elif code == 0:
        row["error"] = math.inf  # a case expected to fail computed something: no reference for it
    return judge(row, finite)


def judge(row, finite):
    """Verdict of a row: stable / refused (exit 2) / failed (exit 3) / silent, and whether as expected."""
    code = row["exit"]
    if code in (2, 3) and row["message"] and not row["message"].startswith("Traceback"):
        row["verdict"] = "refused" if code == 2 else "failed"
    elif code == 0 and finite and row["error"] is not None and row["error"] <= row["tol"]:
        row["verdict"] = "stable"
    else:
        row["verdict"] = "silent"
    row["stable"] = row["verdict"] == "stable"
    expected = {"stable": ("stable",), "refused": ("refused", "failed"), "blow-up": ("failed",)}[row["expect"]]
    row["as_expected"] = row["verdict"] in expected
    return row


def observed_limit(info, quick):
    """Bisection of the factor (x the exact limit) where runs start to blow up: (lo, hi, steps)."""
    lo, hi = 0.99, 1.01
    for _ in range(BISECT_ITER[quick]):
        mid = 0.5 * (lo + hi)
        dt = mid * 2.0 / info["w_exact"]
        scene = load_scene(info["scene"], info["sets"] + [f"run.dt={dt!r}", f"run.duration={BISECT_STEPS * dt!r}",
                                                          f"run.record_interval={100 * dt!r}"])
        try:
            sim.run(scene, allow_unstable=True)
            lo = mid
        except NumericalError:
            hi = mid
    return lo, hi


def subprocess_check(row, case):
    """The first exit-3 case again through the console script in a subprocess: (argv, code, message, same)."""
    out = "run.h5"
    script = os.path.join(os.path.dirname(sys.executable), "sim")
    head = [script] if os.path.exists(script) else [sys.executable, "-m", "sim.cli.main"]
    argv = ["sim", "run", case["scene"], *sets_argv(case["sets"]), "-o", out, "--force", "--json", *case["flags"]]
    p = subprocess.run(head + argv[1:], capture_output=True, text=True, timeout=300)
    message = error_message(p.stderr)
    same = p.returncode == row["exit"] and message == row["message"] and "Traceback" not in p.stderr
    return {"code": p.returncode, "message": message, "same": same,
            "command": " ".join(a if " " not in a and '"' not in a else f"'{a}'" for a in argv[:3])}


def analyse(quick=False):
    """Run every case -> results dict (``rows``, ``chains`` with the observed limits, ``subprocess``)."""
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as folder, contextlib.chdir(folder):  # histories and scenes: run.h5, *.toml
        chains, run_cases = cases(quick)
        rows = [run_case(c) for c in run_cases]
        rows += [run_steady(c) for c in steady_cases(quick)]
        for info in chains:
            info["observed"] = observed_limit(info, quick)
            mine = [r for r, c in zip(rows, run_cases) if c["group"] == "dt boundary" and c["scene"] == info["scene"]
                    and r["expect"] != "refused"]
            info["stable_factors"] = [f for f, r in zip(FACTORS, mine) if r["verdict"] == "stable"]
            info["unstable_factors"] = [f for f, r in zip(FACTORS, mine) if r["verdict"] == "failed"]
            info["refused_factors"] = [c["label"] for c in run_cases if c["scene"] == info["scene"]
                                       and c["group"] == "dt boundary" and c["expect"] == "refused"]
            lo, hi = info["observed"]
            info["match"] = (0.99 in info["stable_factors"] and bool({1.01, 1.05} & set(info["unstable_factors"]))
                             and lo >= 1.0 - LIMIT_TOL and hi <= 1.0 + LIMIT_TOL)
        first = next(i for i, r in enumerate(rows[:len(run_cases)]) if r["exit"] == 3)
        sub = subprocess_check(rows[first], run_cases[first])
    return {"rows": rows, "chains": chains, "subprocess": sub, "quick": quick, "wall": time.perf_counter() - t0,
            "cutoff": cutoff_frequency(build_chain(load_scene(SCENE, LINEAR)))}


# ----------------------------------------------------------------------------- numbers and page
def _opt(value, item):
    return each([{"v": value}], item) if value is not None else each([{}], "dash")


def _note(row):
    if row["verdict"] in ("refused", "failed") or (row["verdict"] == "silent" and row["message"]):
        return each([{"message": row["message"].replace("|", "\\|")}], "message")
    note = row["note"]
    if isinstance(note, dict) and "opened" in note:
        return each([note], "flies" if note["flies"] else "stays")
    if isinstance(note, dict) and "peak" in note:
        return each([note], "peak")
    return each([{}], "empty")


def _summary(rows):
    k = sum(r["verdict"] == "stable" for r in rows)
    j = sum(r["verdict"] in ("refused", "failed") for r in rows)
    s = sum(r["verdict"] == "silent" for r in rows)
    return k, j, s


def ok(res):
    """No silent failure, every row as expected, the predicted limit observed on every chain."""
    return (all(r["as_expected"] for r in res["rows"]) and _summary(res["rows"])[2] == 0
            and all(c["match"] for c in res["chains"]) and res["subprocess"]["same"])


def summary_text(res):
    k, j, s = _summary(res["rows"])
    return f"{len(res['rows'])} cases: {k} stable, {j} refused with a clear message (exit 2/3), {s} silent failures"


def numbers(res):
    """Every number (and choice of words) the page states."""
    rows = res["rows"]
    k, j, s = _summary(rows)
    unexpected = [r for r in rows if not r["as_expected"]]
    N = provenance(COMMAND + (" --quick" if res["quick"] else ""))
    N.update({
        "n_cases": len(rows), "n_stable": k, "n_refused": j, "n_silent": s,
        "verdict": each([{"n": len(unexpected), "labels": "; ".join(r["label"] for r in unexpected)}],
                        "all_expected" if not unexpected and s == 0 else "not_expected"),
        "chains": each(({"name": c["name"], "w_exact": c["w_exact"], "dt_exact": 2 / c["w_exact"],
                         "w_gersh": c["w_gersh"], "dt_gersh": 2 / c["w_gersh"],
                         "gersh_ratio": c["w_exact"] / c["w_gersh"],
                         "stable": ", ".join(f"{f:g}" for f in c["stable_factors"]) or "none",
                         "unstable": ", ".join(f"{f:g}" for f in c["unstable_factors"]) or "none",
                         "refused": each([{"n": len(c["refused_factors"])}], "refused_some" if c["refused_factors"]
                                         else "refused_none"),
                         "lo": c["observed"][0], "hi": c["observed"][1],
                         "match": each([{}], "match" if c["match"] else "no_match")} for c in res["chains"]), "chain"),
        "bisect_steps": BISECT_STEPS, "boundary_steps": BOUNDARY_STEPS,
        "rows": each(({"group": r["group"], "label": r["label"], "stable": "yes" if r["stable"] else "no",
                       "exit": _opt(r["exit"], "int"), "words": r["words"], "error": _opt(r["error"], "error"),
                       "tol": each([{"v": r["tol"]}], "tol"), "dt": _opt(r["dt"], "dt"),
                       "ratio": _opt(r["ratio"], "ratio"), "steps": _opt(r["steps"], "int"), "wall": r["wall"],
                       "note": _note(r), "verdict": r["verdict"]} for r in rows), "row"),
        "cutoff": res["cutoff"], "cutoff_drive": CUTOFF_F,
        "round_off": ROUND_OFF, "contact_tol": CONTACT_TOL, "response_tol": RESPONSE_TOL, "pairs_tol": PAIRS_TOL,
        "sub_command": res["subprocess"]["command"], "sub_code": res["subprocess"]["code"],
        "sub_message": res["subprocess"]["message"],
        "sub_same": each([{}], "same" if res["subprocess"]["same"] else "different"),
        "wall_total": res["wall"], "limit_tol": LIMIT_TOL,
        "exit_done": 0, "exit_input": SimError.exit_code, "exit_numerical": NumericalError.exit_code,
    })
    return N


REPORT = [
    "# Stability and failure modes",
    HEADER,
    "Each row is a `sim run` (or `sim steady`) command line run through the console script's entry point "
    "(`sim.cli.main.main`) in this process: its exit code ({exit_done:d} done, {exit_input:d} bad input, "
    "{exit_numerical:d} numerical failure), its one-line message, its `--json` summary and its history. Stable: the "
    "command completed, every recorded value is finite and the error against the row's reference is within the "
    "row's tolerance. A case that cannot be computed must end in exit {exit_input:d} or {exit_numerical:d} with a "
    "message (the last column). Silent failure: exit {exit_done:d} with a non-finite value in the output or an "
    "error beyond the tolerance, a traceback, another exit code, or a failure without a message. "
    "Tolerances: energy balance {round_off:.0e} of the largest energy for linear springs (round-off) and "
    "{contact_tol:.2g} with unilateral contact (O(h^2) at each contact change, `sim/core/kernel.py`); frequency "
    "response {response_tol:.0e} of the largest amplitude (the integrator's error at the default steps per period, "
    "`work_precision.md`); recurrence against banded {pairs_tol:.0e}; nothing may move where nothing drives "
    "(exactly zero). Wall time: of the command, kernel compilation aside.",
    "**{n_cases:d} cases: {n_stable:d} stable, {n_refused:d} refused with a clear message (exit {exit_input:d} or "
    "{exit_numerical:d}), "
    "{n_silent:d} silent failures.** {verdict}",
    "## The dt/dt_crit boundary",
    "Runs of {boundary_steps:d} steps with `run.dt` at each factor of the predicted limit 2 / w_max, w_max from "
    "`scipy.linalg.eigh` of the chain's M^-1 K; a factor the package refuses (its `dt_limit` is 2 / the "
    "Gershgorin bound of w_max, conservative) is a row with exit {exit_input:d}, then run again with "
    "`--allow-unstable`. The observed limit is bracketed by bisection (runs of {bisect_steps:d} steps, "
    "`sim.run(..., allow_unstable=True)`); it matches the predicted one when the bracket lies within "
    "{limit_tol:.0e} of it, the runs at the factor just below the limit are stable and one above it blows up.",
    "{chains}",
    "## The table",
    "| group | case | stable | exit | check | error | tolerance | dt (s) | dt / exact limit | steps | wall (s) | "
    "message or note |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n{rows}",
    "Above the cut-off ({cutoff:.1f} Hz for the model bin) the layer equations' solutions grow or decay "
    "geometrically with depth: a floor drive at {cutoff_drive:g} Hz is an evanescent response the integrator "
    "follows; a prescribed top needs the growing solution, and its floor amplitude is refused as `sim steady` "
    "refuses it. A floor amplitude below the resolution of the spring forces (the static preload carried to "
    "float64 precision) is refused too: such a drive would leave every layer exactly at rest.",
    "The console script in a subprocess gives the same for the first row that ends in exit {exit_numerical:d}: "
    "`{sub_command} ...` exits "
    "{sub_code:d} with \"{sub_message}\", no traceback ({sub_same}). All cases: {wall_total:.0f} s of wall time.",
]

ITEMS = dict(HEADER_ITEMS, **{
    "chain": "* {name}: exact w_max {w_exact:.6g} rad/s, predicted limit {dt_exact:.6g} s; the Gershgorin bound "
             "{w_gersh:.6g} rad/s gives {dt_gersh:.6g} s ({gersh_ratio:.4f} of the exact limit){refused}. Observed: "
             "stable at {stable} x, blown up (exit {exit_numerical:d}) at {unstable} x the exact limit; bisection: "
             "stable at "
             "{lo:.6f} x, blown up at {hi:.6f} x. {match}",
    "refused_some": ", so without `--allow-unstable` the package refuses {n:d} of the factors",
    "refused_none": "",
    "match": "The observed limit is the predicted one.",
    "no_match": "The observed limit is NOT the predicted one.",
    "all_expected": "Every row ends as expected: stable, or a clear message where the case cannot be computed.",
    "not_expected": "{n:d} rows NOT as expected: {labels}.",
    "row": "| {group} | {label} | {stable} | {exit} | {words} | {error} | {tol} | {dt} | {ratio} | {steps} | "
           "{wall:.2f} | {note} |",
    "int": "{v:d}",
    "error": "{v:.1e}",
    "tol": "{v:.2g}",
    "dt": "{v:.3g}",
    "ratio": "{v:.4f}",
    "dash": "-",
    "empty": "",
    "message": "{message}",
    "peak": "bounded: the top moves at most {peak:.3g} x the floor amplitude",
    "flies": "the bed leaves the floor; springs that lost contact: {opened:d} of {springs:d}",
    "stays": "the bed stays on the floor; springs that lost contact: {opened:d} of {springs:d}",
    "same": "same exit code and message as in this process",
    "different": "NOT the same exit code and message as in this process",
})

#: the page's formulas and names that hold digits
NOT_NUMBERS = not_numbers(r"\b2 / (?:the Gershgorin bound of )?w_max", r"\^-1", r"float64")

TEMPLATES = Templates(REPORT, ITEMS, NOT_NUMBERS)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer cases and smaller sizes (about 20 s)")
    args = parser.parse_args(argv)
    res = analyse(quick=args.quick)
    text = TEMPLATES.render(numbers(res))
    write_page(report_path(PAGE), text)
    print(text)
    good = ok(res)
    print(summary_line(PAGE, summary_text(res), good))
    return 0 if good else 1


if __name__ == "__main__":
    sys.exit(main())
