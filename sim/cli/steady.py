"""Steady-state (frequency-domain) settlement of a scene (Ch. 4, Appendix A).

``--json`` prints one object: ``scene``, ``method``, ``applied_at``, ``cap``,
``limit`` (m, the column's densest-packing settlement or null), ``warnings`` (list
of strings, also printed on stderr: a method that is not the scene's model, a floor
far above the prescribed top, solutions outside the model's validity: layers passing
through each other, unilateral springs that would pull) and ``results``, a list of {``frequency`` (Hz),
``amplitude`` (m, prescribed), ``settlement`` (m, capped),
``settlement_uncapped``, ``top_amplitude``, ``floor_amplitude`` (m),
``floor_phase`` (rad, relative to the top layer), ``iterations``, ``converged``,
``pairs`` (m, closure of each layer pair, top first)}. With
``--max-settlement-amplitude`` a key ``max_settlement_amplitude`` lists
{``frequency``, ``amplitude``, ``floor_amplitude``}: the smallest prescribed
amplitude at which the uncapped total settlement reaches ``limit`` (Table 4-2).
Frequencies and amplitudes default to the scene's ``excitation``; the method to the
scene's model (:mod:`sim.steady.api`, which computes and checks everything; this
module only formats). The JSON never holds NaN or Infinity.
"""

import sys

from sim.cli import add_set_option, json_line
from sim.scene import load_scene
from sim.steady.api import METHODS, steady
from sim.steady.settlement import CAPS


def add_args(parser):
    parser.add_argument("scene", metavar="SCENE", help="named scene or path to a .toml file")
    parser.add_argument("--frequency", type=float, action="append", help="Hz (repeatable; default: the scene's)")
    parser.add_argument("--amplitude", type=float, action="append",
                        help="m, 0 to 1 (repeatable; default: the scene's)")
    parser.add_argument("--method", choices=METHODS, default=None,
                        help="thesis: Appendix A recurrence (default for appendix-a friction with the top "
                             "prescribed); banded: tridiagonal solve, either boundary (default otherwise)")
    parser.add_argument("--cap", choices=CAPS, default=None,
                        help="densest-packing cap (default: the scene's model.closure_cap, layer)")
    parser.add_argument("--max-settlement-amplitude", action="store_true",
                        help="also find the amplitude of maximum settlement at each frequency (Table 4-2)")
    parser.add_argument("--tol", type=float, default=1e-9, help="banded: coefficient tolerance, > 0 (default 1e-9)")
    parser.add_argument("--max-iter", type=int, default=500, help="banded: solves allowed, >= 1 (default 500)")
    parser.add_argument("--relaxation", type=float, default=0.5,
                        help="banded: under-relaxation, in (0, 1] (default 0.5)")
    add_set_option(parser)
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def run(args):
    out = steady(load_scene(args.scene, args.overrides), args.frequency, args.amplitude, args.method, args.cap,
                 args.tol, args.max_iter, args.relaxation, args.max_settlement_amplitude)
    text = json_line(out) if args.json else None  # refuses a non-finite value before anything is printed
    for w in out["warnings"]:
        print(f"sim steady: warning: {w}", file=sys.stderr)
    if args.json:
        print(text)
        return 0
    limit = "none" if out["limit"] is None else f"{out['limit'] * 1e3:.4f} mm"
    print(f"{out['scene']}: method {out['method']}, {out['applied_at']} prescribed, cap {out['cap']}, "
          f"column limit {limit}", file=sys.stderr)
    print(f"{'f (Hz)':>8} {'amp (mm)':>10} {'settl (mm)':>11} {'top (mm)':>10} {'floor (mm)':>11}")
    for r in out["results"]:
        print(f"{r['frequency']:8.3f} {r['amplitude'] * 1e3:10.4f} {r['settlement'] * 1e3:11.4f} "
              f"{r['top_amplitude'] * 1e3:10.4f} {r['floor_amplitude'] * 1e3:11.4f}")
    for r in out.get("max_settlement_amplitude", []):
        print(f"amplitude of maximum settlement at {r['frequency']:g} Hz: {r['amplitude'] * 1e3:.4f} mm "
              f"(floor {r['floor_amplitude'] * 1e3:.4f} mm)")
    if out.get("max_settlement_amplitude") and out["cap"] != "column":
        # Table 4-2's reading: the amplitude where the uncapped total reaches the column's densest state;
        # only the column cap stops the settlement there, the layer cap lets the unfilled layers go on
        print(f"note: the amplitude of maximum settlement is where the uncapped settlement reaches the column "
              f"limit ({out['limit'] * 1e3:.4f} mm, Table 4-2's reading); with cap {out['cap']} the settlement "
              "still grows above it (cap column stops it there)", file=sys.stderr)
    return 0
