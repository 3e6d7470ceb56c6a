"""Measure kernel throughput (layer-steps/s) of the compiled kernel and the numpy reference."""

import json
import sys

from sim.cli import add_set_option
from sim.scene.load import load_scene


def add_args(p):
    p.add_argument("scene", nargs="?", default=None, help="scene to step (default: wheat-model-bin)")
    add_set_option(p)
    p.add_argument("--steps", type=int, default=200_000, help="kernel steps per timing (default 200000)")
    p.add_argument("--json", action="store_true")


def run(args):
    from sim.bench import bench
    from sim.errors import InputError

    if args.steps < 100:
        raise InputError(f"--steps must be >= 100, got {args.steps}")
    out = bench(load_scene(args.scene, args.overrides), kernel_steps=args.steps)
    if args.json:
        print(json.dumps(out))
    else:
        print(f"scene {out['scene']} ({out['n_layers']} layers)\n"
              f"  compiled kernel  {out['kernel_layer_steps_per_s']:.3e} layer-steps/s\n"
              f"  numpy reference  {out['reference_layer_steps_per_s']:.3e} layer-steps/s\n"
              f"  ratio            {out['ratio']:.1f}x\n"
              f"  stepping (kernel + drive sampling) {out['stepping_layer_steps_per_s']:.3e} layer-steps/s",
              file=sys.stdout)
    return 0
