"""Python API of the steady-state solvers: ``sim.steady(scene, ...)``, what ``sim steady`` prints.

Settlement of a scene in steady state (Sec. 4.3, Appendix A) at each frequency and
prescribed amplitude, by the recurrence (Eq. 4-20, 4-22) or the banded solve. Every
option is checked here, so Python callers and the command line share one set of
errors (:class:`sim.errors.InputError`, exit 2).

Default method. ``thesis`` when the scene's damper is Appendix A's friction
(``model.damping = "friction"``, ``model.friction_form = "appendix-a"``, absolute
reference) AND the top amplitude is prescribed (``excitation.applied_at = "top"``):
that friction is a force ``min(C_i, w^2 m_i Re X_i)`` in FIXED quadrature with the
top motion, which only the recurrence models
(:func:`sim.model.recurrence.damping_terms`) and which ``sim run`` reproduces for such a
scene. Every other scene defaults to ``banded``.

``banded`` on an Appendix A scene (asked for explicitly, or forced by a floor drive,
which the recurrence cannot do): computed, with a warning. The banded solve replaces
the quadrature force by a describing function in phase with each layer's own
velocity, ``c_i = min(C_i / (w |X_i|), w m_i)`` (:mod:`sim.core.friction`): the
consistent reading of the same friction capacity (``THESIS_NOTES.md``), a different
model rather than a wrong computation. Comparing the two is how the thesis'
quadrature assumption is judged, so it is not refused; the warning says that the
answer is not the scene's model (wheat-protocol-30hz-thesis: amplitude of maximum
settlement 0.014 mm banded against 0.455 mm by the recurrence and 0.451 mm in the
time domain, validation/report/thesis_physics.md).

Bounds on a result: :mod:`sim.model.bounds` (a non-finite response, an absurd floor for a
prescribed top or a layer moving more than any scene may prescribe is a
:class:`sim.errors.NumericalError`, exit 3; the time domain's floor for a prescribed top is
held to the same bounds). Besides:

* a floor amplitude above :data:`WARN_RATIO` (100) times the top: a warning (in the
  result's ``warnings`` and, from the CLI, on stderr). The thesis' own recurrence
  asks for 4.4, 8.1 and 11.2 times the top at 48, 23 and 30 Hz (0.44 mm at the top
  needs 4.8 mm at the floor, Sec. 4.3): that is the known gap between the thesis'
  top-prescribed model and the floor-driven experiment, reported as such, not a
  failure; a bound of 10 would flag the thesis' reference case itself. 100 is an
  order of magnitude past it and catches a top that barely responds to the floor
  (a damper locking the column, a zero of the floor-to-top transfer): 2750 times
  for the banded solve of wheat-protocol-30hz-thesis.

Validity of a result (:func:`validity`), a warning per frequency, the result kept: the
steady solution is linear about the static state, so it is outside the model when

* the layers would pass through each other: the relative motion of two adjacent layers
  (or of the bottom layer and the floor) exceeds their spacing, the layer thickness
  (wheat-model-bin undamped at 2 Hz, 1 mm floor: 1.6 times the spacing, a top amplitude
  of 296 mm in a 292 mm column);
* with unilateral contact, a spring would pull: its dynamic force exceeds its static
  preload, so the layers separate and land again, which only ``sim run`` simulates
  (the same case: 4.8 times the preload of the top spring, in every spring).
"""

import math

import numpy as np

from sim.checks import check_choice, check_key
from sim.errors import InputError
from sim.model import banded
from sim.model.bounds import MAX_AMPLITUDE, check_response
from sim.model.bounds import ABSURD_RATIO, check_top_prescription  # noqa: F401  re-exported
from sim.model.chain import build_chain
from sim.model.damping import build_damping
from sim.model.recurrence import check_damping, is_appendix_a, recurrence
from sim.modes.checks import as_scene
from sim.scene.schema import SCHEMA
from sim.steady.settlement import CAPS, column_limit, settlement
from sim.steady.settlement import max_settlement_amplitude as amplitude_of_max_settlement

METHODS = ("banded", "thesis")

#: floor / top amplitude ratio that gets a warning (module doc)
WARN_RATIO = 100.0


def validity(chain, x, z, unilateral):
    """How far a steady response is from the model's validity (module doc).

    Parameters
    ----------
    chain : Chain  the layers (``thickness`` None for a raw [chain]: no spacing to compare)
    x : ndarray, shape (n,)  complex layer amplitudes, top first; z : complex  floor amplitude
    unilateral : bool  the scene's contact cannot pull

    Returns
    -------
    dict  ``crossing`` (largest relative amplitude of adjacent layers over their spacing, or
    None), ``crossing_at`` (its spring: below layer i, top = 0), ``separation`` (largest
    dynamic spring force over its preload with unilateral contact, else None; inf without a
    preload), ``separation_at``, ``separated`` (springs whose ratio exceeds 1)
    """
    rel = np.abs(np.append(x[1:], z) - x)  # relative motion across each spring (below - above)
    out = {"crossing": None, "crossing_at": None, "separation": None, "separation_at": None, "separated": 0}
    if chain.thickness is not None:
        ratio = rel / chain.thickness
        out["crossing_at"] = int(np.argmax(ratio))
        out["crossing"] = float(ratio[out["crossing_at"]])
    if unilateral:
        force = chain.stiffness * rel
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(force > 0.0, force / chain.preload, 0.0)
        out["separation_at"] = int(np.argmax(ratio))
        out["separation"] = float(ratio[out["separation_at"]])
        out["separated"] = int(np.sum(ratio > 1.0))
    return out


def _validity_warnings(chain, checks):
    """Warnings per frequency of the results outside the model's validity (``checks``: f -> [(a, validity)])."""
    out = []
    height = float(np.sum(chain.thickness)) if chain.thickness is not None else None
    for f, rows in checks.items():
        cross = [(a, v) for a, v in rows if v["crossing"] is not None and v["crossing"] > 1.0]
        if cross:
            a, v = max(cross, key=lambda row: row[1]["crossing"])
            i = v["crossing_at"]
            below = "the floor" if i == chain.n - 1 else f"layer {i + 1}"
            out.append(f"{f:g} Hz: two adjacent layers move {v['crossing']:.3g} times their spacing against each "
                       f"other (layer {i}, top = 0, against {below}: {v['crossing'] * chain.thickness[i]:.3g} m "
                       f"against a spacing of {chain.thickness[i]:.3g} m, at amplitude {a:g} m; {len(cross)} of "
                       f"{len(rows)} solutions{_top_note(v, height)}): the layers would pass through each other, "
                       "outside the model's validity; the settlement of such a drive is not a prediction")
        sep = [(a, v) for a, v in rows if v["separation"] is not None and v["separation"] > 1.0]
        if sep:
            a, v = max(sep, key=lambda row: row[1]["separation"])
            out.append(f"{f:g} Hz: with unilateral contact the steady solution pulls on the springs: the dynamic "
                       f"force exceeds the static preload in {v['separated']} of {chain.n} springs, up to "
                       f"{v['separation']:.3g} times it (below layer {v['separation_at']}, top = 0; amplitude {a:g} "
                       f"m; {len(sep)} of {len(rows)} solutions): the layers separate and land again, which the "
                       "linear steady model does not describe; `sim run` simulates the contact")
    return out


def _top_note(v, height):
    top = v.get("top")
    if height is None or top is None or top <= height:
        return ""
    return f"; the top moves {top:.3g} m in a {height:.3g} m column"


def default_method(damping, applied_at):
    """``thesis`` for Appendix A friction with the top prescribed (the recurrence's model), else ``banded``."""
    return "thesis" if is_appendix_a(damping) and applied_at == "top" else "banded"


def _values(given, scene_value, name, key):
    """The list of frequencies or amplitudes asked for (``given``, else the scene's), each checked."""
    if given is None:
        given = scene_value
    values = [] if given is None else [given] if np.ndim(given) == 0 else list(given)
    if not values:
        raise InputError(f"no `--{name}` given and the scene has no `excitation.{name}`")
    return [check_key(f"--{name}", v, key) for v in values]


def _respond(chain, damping, method, omega, amplitude, applied_at, options):
    """(x, z, iterations, converged) of one frequency and amplitude; overflow is judged by check_response."""
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        if method == "thesis":
            r = recurrence(chain, damping, omega, amplitude)
            return r.x, r.z, 1, True
        r = banded.solve(chain, damping, omega, amplitude, applied_at, **options)
        return r.x, r.z, r.iterations, r.converged


def _ratio_warnings(ratios):
    """One warning per frequency whose floor moves more than WARN_RATIO times the prescribed top."""
    out = []
    for f, rs in ratios.items():
        big = [r for r in rs if r > WARN_RATIO]
        if big:
            out.append(f"{f:g} Hz: the floor moves up to {max(big):.3g} times the prescribed top ({len(big)} of "
                       f"{len(rs)} solutions above {WARN_RATIO:g}x): the top barely responds to the floor in this "
                       f"model; the settlement of such a drive is not a physical prediction")
    return out


def steady(scene, frequency=None, amplitude=None, method=None, cap=None, tol=1e-9, max_iter=500, relaxation=0.5,
           max_settlement_amplitude=False):
    """Steady-state settlement of a scene at each frequency and prescribed amplitude.

    Parameters
    ----------
    scene : Scene, str or dict  a loaded :class:`sim.scene.load.Scene`, a named scene, a path to a
        .toml file or a scene dict
    frequency : float or sequence of float or None  Hz, > 0 (default: the scene's ``excitation.frequency``)
    amplitude : float or sequence of float or None  m, in [0, 1] as ``excitation.amplitude``, of the
        boundary the scene prescribes (``excitation.applied_at``); default the scene's amplitude, or its
        amplitude steps
    method : "banded" | "thesis" | None  None: the scene's (module doc)
    cap : "layer" | "column" | "none" | None  densest-packing cap; None: ``model.closure_cap`` (layer)
    tol : float > 0  banded: relative change of the damper coefficients that ends the fixed point
    max_iter : int >= 1  banded: linear solves allowed
    relaxation : float in (0, 1]  banded: under-relaxation of the fixed point
    max_settlement_amplitude : bool  also find, per frequency, the smallest amplitude at which the
        uncapped settlement reaches the column limit (Table 4-2)

    Returns
    -------
    dict
        ``scene`` (name), ``method``, ``applied_at``, ``cap``, ``limit`` (m, the column's
        densest-packing settlement, or None), ``warnings`` (list of str) and ``results``, one dict
        per (frequency, amplitude), frequency-major: ``frequency`` (Hz), ``amplitude`` (m,
        prescribed), ``settlement`` (m, capped), ``settlement_uncapped`` (m), ``top_amplitude``,
        ``floor_amplitude`` (m), ``floor_phase`` (rad, relative to the top layer), ``iterations``,
        ``converged``, ``pairs`` (ndarray, shape (n_layers - 1,)  m, closure of each layer pair, top
        first). With ``max_settlement_amplitude`` also ``max_settlement_amplitude``: list of
        {``frequency`` (Hz), ``amplitude`` (m, prescribed), ``floor_amplitude`` (m)}.

    Raises
    ------
    InputError  an option out of range or a method the scene's damper does not allow (exit 2);
    SceneError  an invalid scene; NumericalError  a response that overflows, is absurd (module doc)
        or does not converge (exit 3)
    """
    scene = as_scene(scene)
    if method is not None:
        check_choice("--method", method, METHODS)
    cap = check_choice("--cap", scene.get("model.closure_cap", "layer") if cap is None else cap, CAPS)
    solver, warnings = _scene_solver(scene, method, tol, max_iter, relaxation)
    chain, method, applied_at = solver.chain, solver.method, solver.applied_at
    freqs, amps = _grid(scene.section("excitation"), frequency, amplitude)
    results = [solver.result(f, a, cap) for f in freqs for a in amps]
    out = {"scene": scene.name, "method": method, "applied_at": applied_at, "cap": cap,
           "limit": column_limit(chain), "results": results, "warnings": warnings}
    if max_settlement_amplitude:
        if out["limit"] is None:
            raise InputError("--max-settlement-amplitude needs a densest packing: [material] with "
                             "`max_bulk_density` or `particle_density`")
        out["max_settlement_amplitude"] = [solver.max_settlement(f, out["limit"]) for f in freqs]
    if applied_at == "top":
        warnings.extend(_ratio_warnings(solver.ratios))
    warnings.extend(_validity_warnings(chain, solver.checks))
    return out


def _scene_solver(scene, method, tol, max_iter, relaxation):
    """(:class:`_Solver`, warnings) of a scene: its chain and damper, the method and options checked."""
    applied_at = scene.section("excitation").get("applied_at", "floor")
    chain = build_chain(scene)
    damping = build_damping(scene, chain)
    banded.check_damping(damping)
    method = default_method(damping, applied_at) if method is None else method
    warnings = _method_warnings(damping, method, applied_at)
    tol, max_iter, relaxation = banded.check_options(tol, max_iter, relaxation)
    solver = _Solver(chain, damping, method, applied_at, {"tol": tol, "max_iter": max_iter, "relaxation": relaxation},
                     scene.get("model.contact") == "unilateral")
    return solver, warnings


def _grid(ex, frequency, amplitude):
    """(frequencies, amplitudes) asked for, each defaulting to the scene's ``[excitation]`` ``ex``."""
    freqs = _values(frequency, ex.get("frequency"), "frequency", SCHEMA["excitation"]["frequency"])
    # a steps scene contributes its amplitude steps (the protocol), a sine its amplitude
    # (by the type: a steps scene overridden to a sine keeps its list, which no longer applies)
    scene_amps = ex.get("amplitudes") if ex.get("type") == "steps" else ex.get("amplitude")
    amps = _values(amplitude, scene_amps, "amplitude", SCHEMA["excitation"]["amplitude"])
    return freqs, amps


def _method_warnings(damping, method, applied_at):
    """Refuse the thesis method without a prescribed top; warn when banded is not the scene's own model."""
    if method == "thesis":
        if applied_at != "top":
            raise InputError('method `thesis` prescribes the top amplitude (Eq. 4-15): set '
                             '`excitation.applied_at = "top"` or use --method banded')
        check_damping(damping)
        return []
    if is_appendix_a(damping):
        return ['method banded linearises `model.friction_form = "appendix-a"` as a describing function '
                "in phase with each layer's velocity, c_i = min(C_i / (w |X_i|), w m_i), not the "
                "thesis' force in fixed quadrature with the top (Appendix A): a different model from "
                "the scene's; its own is --method thesis" + ("" if applied_at == "top" else
                                                              ', with excitation.applied_at = "top"')]
    return []


class _Solver:
    """One scene's steady responses: each result checked, floor/top ratios kept for the warnings."""

    def __init__(self, chain, damping, method, applied_at, options, unilateral=False):
        self.chain, self.damping, self.method = chain, damping, method
        self.applied_at, self.options, self.unilateral = applied_at, options, unilateral
        self.ratios = {}
        #: frequency -> [(amplitude, :func:`validity`)] of every result
        self.checks = {}

    def respond(self, f, a, bounds=True):
        x, z, its, ok = _respond(self.chain, self.damping, self.method, 2.0 * math.pi * f, a, self.applied_at,
                                 self.options)
        ratio = check_response(self.chain, self.method, f, a, self.applied_at, x, z, bounds=bounds)
        if bounds:
            self.ratios.setdefault(f, []).append(ratio)
        return x, z, its, ok

    def result(self, f, a, cap):
        x, z, its, ok = self.respond(f, a)
        check = validity(self.chain, x, z, self.unilateral)
        check["top"] = float(abs(x[0]))
        self.checks.setdefault(f, []).append((a, check))
        st = settlement(self.chain, x, cap)
        return {"frequency": f, "amplitude": a, "settlement": st.total, "settlement_uncapped": st.uncapped,
                "top_amplitude": float(abs(x[0])), "floor_amplitude": float(abs(z)),
                "floor_phase": float(np.angle(z / x[0])) if x[0] != 0 else 0.0,
                "iterations": int(its), "converged": bool(ok), "pairs": st.pairs}

    def max_settlement(self, f, limit):
        """The smallest prescribed amplitude whose uncapped settlement reaches ``limit`` (Table 4-2)."""
        # the bisection overshoots: only the answer's floor is held to the bounds
        a = amplitude_of_max_settlement(
            lambda amp: settlement(self.chain, self.respond(f, amp, bounds=False)[0], "none").uncapped,
            limit, upper=MAX_AMPLITUDE)
        return {"frequency": f, "amplitude": a, "floor_amplitude": float(abs(self.respond(f, a)[1]))}
