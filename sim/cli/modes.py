"""Natural frequencies, mass-normalised mode shapes and their peaks (Ch. 6, Appendix C, D).

``--json`` prints one object: ``method``, ``frequencies`` (Hz, ascending),
``shapes`` (mass-normalised, phi^T M phi = 1, one list per mode, top layer first,
bottom layer positive), ``peaks`` (per mode: heights above the floor, m, of its
amplitude peaks, lowest first; layer upper faces as Appendix D; a raw chain
reports layer spacings) and, for ``inverse-superposition``, ``iterations`` and
``converged`` per mode. The inverse superposition defaults to Appendix C's
stopping rule (--tol 0.005, --max-iter 30), which produced the thesis' numbers;
``--tol 1e-8`` is Eq. (6-16)'s text.
"""

import json
import sys

from sim.model.chain import build_chain
from sim.modes import METHODS, peak_heights
from sim.modes.inverse import THESIS_MAX_ITER, THESIS_TOL
from sim.scene import load_scene


def add_args(parser):
    parser.add_argument("scene", metavar="SCENE", help="named scene or path to a .toml file")
    parser.add_argument("--count", type=int, default=3, help="number of modes (default 3)")
    parser.add_argument("--method", choices=tuple(METHODS), default="lapack",
                        help="lapack (default) or inverse-superposition (Sec. 6.3)")
    parser.add_argument("--tol", type=float, default=THESIS_TOL,
                        help=f"inverse-superposition: relative eigenvalue change (default {THESIS_TOL}, Appendix C)")
    parser.add_argument("--max-iter", type=int, default=THESIS_MAX_ITER,
                        help=f"inverse-superposition: solves per mode (default {THESIS_MAX_ITER}, Appendix C)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a scene key (TOML value)")
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def run(args):
    scene = load_scene(args.scene, args.overrides)
    chain = build_chain(scene)
    options = {"tol": args.tol, "max_iter": args.max_iter} if args.method == "inverse-superposition" else {}
    modes = METHODS[args.method](chain.mass, chain.stiffness, args.count, **options)
    out = {"scene": scene.name, "method": args.method, "frequencies": modes.frequencies.tolist(),
           "shapes": modes.shapes.tolist(), "peaks": peak_heights(chain, modes.shapes)}
    if modes.iterations is not None:
        out["iterations"] = modes.iterations.tolist()
        out["converged"] = modes.converged.tolist()
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"{scene.name}: {chain.n} layers, method {args.method}", file=sys.stderr)
    for j, (f, peaks) in enumerate(zip(out["frequencies"], out["peaks"]), 1):
        print(f"mode {j}: {f:.6g} Hz, peaks at {', '.join(f'{h:.4g}' for h in peaks)}")
    return 0
