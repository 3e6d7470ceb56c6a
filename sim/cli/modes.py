"""Natural frequencies, mass-normalised mode shapes and their peaks (Ch. 6, Appendix C, D).

``--json`` prints one object: ``method``, ``n_layers``, ``frequencies`` (Hz,
ascending), ``shapes`` (mass-normalised, phi^T M phi = 1, one list per mode, top
layer first, bottom layer positive), ``peaks`` (per mode: heights above the floor
of its amplitude peaks, lowest first; layer upper faces as Appendix D),
``peak_unit`` ("m"; a raw ``[chain]`` has no geometry and counts "layer
spacings") and, for ``inverse-superposition``, ``iterations`` and ``converged``
per mode. The inverse superposition defaults to Appendix C's stopping rule
(--tol 0.005, --max-iter 30), which produced the thesis' numbers; ``--tol 1e-8``
is Eq. (6-16)'s text. The numbers come from :func:`sim.modes.api.modes`; this
module only formats them.
"""

import sys

from sim.cli import add_set_option, json_line
from sim.modes.api import METHODS, modes
from sim.modes.inverse import THESIS_MAX_ITER, THESIS_TOL
from sim.scene import load_scene


def add_args(parser):
    parser.add_argument("scene", metavar="SCENE", help="named scene or path to a .toml file")
    parser.add_argument("--count", type=int, default=3, help="number of modes, 1 to the number of layers (default 3)")
    parser.add_argument("--method", choices=tuple(METHODS), default="lapack",
                        help="lapack (default) or inverse-superposition (Sec. 6.3)")
    parser.add_argument("--tol", type=float, default=THESIS_TOL,
                        help=f"inverse-superposition: relative eigenvalue change (default {THESIS_TOL}, Appendix C)")
    parser.add_argument("--max-iter", type=int, default=THESIS_MAX_ITER,
                        help=f"inverse-superposition: solves per mode (default {THESIS_MAX_ITER}, Appendix C)")
    add_set_option(parser)
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def run(args):
    out = modes(load_scene(args.scene, args.overrides), args.count, args.method, args.tol, args.max_iter)
    if args.json:
        print(json_line(out))
        return 0
    print(f"{out['scene']}: {out['n_layers']} layers, method {args.method}", file=sys.stderr)
    for j, (f, peaks) in enumerate(zip(out["frequencies"], out["peaks"]), 1):
        print(f"mode {j}: {f:.6g} Hz, peaks at {', '.join(f'{h:.4g}' for h in peaks)} {out['peak_unit']} "
              f"above the floor")
    return 0
