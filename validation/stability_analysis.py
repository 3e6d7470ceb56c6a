"""The stability page's analysis: each case run through the console script's entry point, and judged.

:func:`run_case` runs one ``sim run`` case in this process (:func:`run_cli`) and checks its
history against the case's reference (:data:`CHECKS`), :func:`run_steady` one ``sim steady``
case, :func:`judge` gives the verdict (stable, refused, failed, silent); :func:`analyse` runs
them all, bisects each boundary chain's observed limit (:func:`observed_limit`) and runs the
first exit-3 case again in a subprocess (:func:`subprocess_check`).
"""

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

from sim.api import (NumericalError, banded_solve, build_chain, build_damping, cli_main, cutoff_frequency,
                     load_scene, open_history, run)
from stability_cases import (BISECT_ITER, BISECT_STEPS, CHECK_WORDS, FACTORS, LIMIT_TOL, LINEAR, PAIRS_TOL, SCENE,
                             cases, dense_response, energy_residual, exact_omega_max, fitted_amplitudes,
                             steady_cases)


# ----------------------------------------------------------------------------- running a command
def run_cli(argv):
    """(exit code, stdout, stderr, wall s) of ``sim ARGV`` through the console script's entry point."""
    out, err = io.StringIO(), io.StringIO()
    t0 = time.perf_counter()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = cli_main(argv)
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
    with open_history(path) as h:
        return {name: (h.time(name), h.value(name)) for name in h.names}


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
            run(scene, allow_unstable=True)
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

