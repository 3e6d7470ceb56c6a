"""Measure kernel throughput (layer-steps/s) of the compiled kernel and the numpy reference."""

import json
import sys

from sim.cli import add_set_option
from sim.scene.load import load_scene


def add_args(p):
    p.add_argument("scene", nargs="?", default=None, help="scene to step (default: wheat-model-bin)")
    add_set_option(p)
    p.add_argument("--steps", type=int, default=200_000, help="kernel steps per timing (default 200000)")
    p.add_argument("--against", action="append", default=[], metavar="KEY=VALUE",
                   help="also time the same scene with these keys changed (e.g. 'model.consolidation=\"wedge-in\"'), "
                        "alternating with it in the same run; reports the cost of the difference")
    p.add_argument("--json", action="store_true")


def run(args):
    from sim.bench import bench
    from sim.errors import InputError

    if args.steps < 100:
        raise InputError(f"--steps must be >= 100, got {args.steps}")
    scene = load_scene(args.scene, args.overrides)
    other = None
    if args.against:
        from sim.scene.load import scene_from_text

        # the resolved scene (the options a choice implies written out), then the changes
        other = scene_from_text(scene.to_toml(), scene.source, args.against)
    out = bench(scene, kernel_steps=args.steps)
    if other is not None:
        from sim.bench import compare

        rate, against = compare(scene, other, args.steps)
        out.update({"against": list(args.against), "scene_layer_steps_per_s": rate,
                    "against_layer_steps_per_s": against, "cost": 1.0 - rate / against})
    if args.json:
        print(json.dumps(out))
    else:
        print(f"scene {out['scene']} ({out['n_layers']} layers)\n"
              f"  compiled kernel  {out['kernel_layer_steps_per_s']:.3e} layer-steps/s\n"
              f"  numpy reference  {out['reference_layer_steps_per_s']:.3e} layer-steps/s\n"
              f"  ratio            {out['ratio']:.1f}x\n"
              f"  stepping (kernel + drive sampling) {out['stepping_layer_steps_per_s']:.3e} layer-steps/s",
              file=sys.stdout)
        if other is not None:
            print(f"  alternating with {' '.join(args.against)}: {out['scene_layer_steps_per_s']:.3e} against "
                  f"{out['against_layer_steps_per_s']:.3e} layer-steps/s, cost {out['cost']:+.1%}", file=sys.stdout)
    return 0
