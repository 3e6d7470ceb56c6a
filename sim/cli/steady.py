"""Steady-state (frequency-domain) settlement of a scene (Ch. 4, Appendix A).

``--json`` prints one object: ``method``, ``applied_at``, ``cap``, ``limit`` (m,
the column's densest-packing settlement or null) and ``results``, a list of
{``frequency`` (Hz), ``amplitude`` (m, prescribed), ``settlement`` (m, capped),
``settlement_uncapped``, ``top_amplitude``, ``floor_amplitude`` (m),
``floor_phase`` (rad, relative to the top layer), ``iterations``, ``converged``,
``pairs`` (m, closure of each layer pair, top first)}. With
``--max-settlement-amplitude`` a key ``max_settlement_amplitude`` lists
{``frequency``, ``amplitude``}: the smallest prescribed amplitude at which the
uncapped total settlement reaches ``limit`` (Table 4-2).
Frequencies and amplitudes default to the scene's ``excitation``.
"""

import json
import math
import sys

import numpy as np

from sim.errors import InputError
from sim.model.chain import build_chain
from sim.model.damping import build_damping
from sim.scene import load_scene
from sim.steady import METHODS, banded, column_limit, max_settlement_amplitude, recurrence, settlement
from sim.steady.settlement import CAPS


def add_args(parser):
    parser.add_argument("scene", metavar="SCENE", help="named scene or path to a .toml file")
    parser.add_argument("--frequency", type=float, action="append", help="Hz (repeatable; default: the scene's)")
    parser.add_argument("--amplitude", type=float, action="append", help="m (repeatable; default: the scene's)")
    parser.add_argument("--method", choices=METHODS, default="banded",
                        help="banded (default): tridiagonal solve, either boundary; thesis: Appendix A recurrence")
    parser.add_argument("--cap", choices=CAPS, default=None,
                        help="densest-packing cap (default: the scene's model.closure_cap, layer)")
    parser.add_argument("--max-settlement-amplitude", action="store_true",
                        help="also find the amplitude of maximum settlement at each frequency (Table 4-2)")
    parser.add_argument("--tol", type=float, default=1e-9, help="banded: coefficient tolerance (default 1e-9)")
    parser.add_argument("--max-iter", type=int, default=500, help="banded: solves allowed (default 500)")
    parser.add_argument("--relaxation", type=float, default=0.5, help="banded: under-relaxation (default 0.5)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a scene key (TOML value)")
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def _values(given, scene_value, name, unit, positive):
    if given:
        values = given
    elif isinstance(scene_value, list):
        values = scene_value
    else:
        values = [scene_value] if scene_value is not None else []
    if not values:
        raise InputError(f"no `--{name}` given and the scene has no `excitation.{name}`")
    for v in values:
        if not math.isfinite(v) or v < 0 or (positive and v == 0):
            bound = "> 0" if positive else ">= 0"
            raise InputError(f"`--{name}` must be a finite number {bound} {unit}, got {v:g}")
    return values


def response(chain, damping, method, omega, amplitude, applied_at, args):
    """(x, z, iterations, converged) of one frequency and amplitude."""
    if method == "thesis":
        r = recurrence(chain, damping, omega, amplitude)
        return r.x, r.z, 1, bool(np.all(np.isfinite(r.x)) and np.isfinite(r.z))
    r = banded.solve(chain, damping, omega, amplitude, applied_at, tol=args.tol, max_iter=args.max_iter,
                     relaxation=args.relaxation)
    return r.x, r.z, r.iterations, r.converged


def run(args):
    scene = load_scene(args.scene, args.overrides)
    ex = scene.section("excitation")
    freqs = _values(args.frequency, ex.get("frequency"), "frequency", "Hz", True)
    # a steps scene contributes its amplitude steps (the protocol), a sine its amplitude
    amps = _values(args.amplitude, ex.get("amplitudes", ex.get("amplitude")), "amplitude", "m", False)
    if args.cap is None:
        args.cap = scene.get("model.closure_cap", "layer")
    applied_at = ex.get("applied_at", "floor")
    if args.method == "thesis" and applied_at != "top":
        raise InputError('method `thesis` prescribes the top amplitude (Eq. 4-15): set '
                         '`excitation.applied_at = "top"` or use --method banded')
    chain = build_chain(scene)
    damping = build_damping(scene, chain)
    results = []
    for f in freqs:
        omega = 2.0 * math.pi * f
        for a in amps:
            x, z, its, ok = response(chain, damping, args.method, omega, a, applied_at, args)
            st = settlement(chain, x, args.cap)
            results.append({"frequency": f, "amplitude": a, "settlement": st.total,
                            "settlement_uncapped": st.uncapped, "top_amplitude": float(abs(x[0])),
                            "floor_amplitude": float(abs(z)),
                            "floor_phase": float(np.angle(z / x[0])) if x[0] != 0 else 0.0,
                            "iterations": its, "converged": ok, "pairs": st.pairs.tolist()})
    out = {"scene": scene.name, "method": args.method, "applied_at": applied_at, "cap": args.cap,
           "limit": column_limit(chain), "results": results}
    if args.max_settlement_amplitude:
        limit = out["limit"]
        if limit is None:
            raise InputError("--max-settlement-amplitude needs a densest packing: [material] with "
                             "`max_bulk_density` or `particle_density`")
        out["max_settlement_amplitude"] = [
            {"frequency": f, "amplitude": max_settlement_amplitude(
                lambda a, w=2.0 * math.pi * f: settlement(
                    chain, response(chain, damping, args.method, w, a, applied_at, args)[0], "none").uncapped,
                limit)}
            for f in freqs]
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"{scene.name}: method {args.method}, {applied_at} prescribed, cap {args.cap}", file=sys.stderr)
    print(f"{'f (Hz)':>8} {'amp (mm)':>10} {'settl (mm)':>11} {'top (mm)':>10} {'floor (mm)':>11}")
    for r in results:
        print(f"{r['frequency']:8.3f} {r['amplitude'] * 1e3:10.4f} {r['settlement'] * 1e3:11.4f} "
              f"{r['top_amplitude'] * 1e3:10.4f} {r['floor_amplitude'] * 1e3:11.4g}")
    for r in out.get("max_settlement_amplitude", []):
        print(f"amplitude of maximum settlement at {r['frequency']:g} Hz: {r['amplitude'] * 1e3:.4f} mm")
    return 0
