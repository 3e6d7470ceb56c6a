"""Run a time-domain shaker simulation of a scene and write its history (HDF5)."""

import sys

from sim.cli import add_set_option, json_text

from sim.scene.load import load_scene, scene_from_text


def add_args(p):
    p.add_argument("scene", nargs="?", default=None,
                   help="named scene (see `sim scenes`) or path to a .toml file (default: wheat-model-bin)")
    p.add_argument("-o", "--output", default=None,
                   help="history file to write (default: run.h5, or run-1.h5, run-2.h5, ... when it exists); "
                        "an existing file is refused unless --force")
    p.add_argument("--force", action="store_true",
                   help="replace an existing -o file (never the scene being read, a file another run is "
                        "writing, or an unfinished run that --resume can continue)")
    add_set_option(p)
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object on stdout")
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary on stderr")
    p.add_argument("--resume", metavar="HISTORY", default=None,
                   help="continue an interrupted or killed run in HISTORY to the scene's duration")
    p.add_argument("--allow-unstable", action="store_true", help="accept a run.dt above the stability limit")
    p.add_argument("--backend", choices=("numba", "numpy"), default="numba",
                   help="compiled kernel (default) or the numpy reference")


def run(args):
    from sim.errors import InputError
    from sim.history.writer import free_name
    from sim.runner import run_to_file, stored_scene_text

    if args.resume and args.output is not None:
        raise InputError(f"--resume continues {args.resume} in place; drop `-o {args.output}` "
                         "(copy the file first to keep the interrupted one)")
    if args.output is not None and not args.output.strip():
        raise InputError("`-o` must name a history file, got an empty name")
    if args.resume:
        path = args.resume
        if args.scene is None and not args.overrides:
            text, source = stored_scene_text(path)
            scene = scene_from_text(text, source)
        else:
            scene = load_scene(args.scene, args.overrides)
    else:
        scene = load_scene(args.scene, args.overrides)
        path = args.output if args.output is not None else free_name("run.h5")
    summary = run_to_file(scene, path, quiet=args.quiet or args.json, allow_unstable=args.allow_unstable,
                          resume=bool(args.resume), backend=args.backend, force=args.force)
    code = summary.pop("exit_code")
    message = summary.pop("message")
    if args.json:
        print(json_text(summary))
    if not args.quiet:
        _summary(scene, summary, message)
    if code == 3:
        print(f"sim run: error: {message} (history kept in {path}, status failed)", file=sys.stderr)
    return code


def _summary(scene, s, message):
    state = "complete" if s["complete"] else s["status"]
    lines = [
        f"sim run: {scene.name} -> {s['output']} ({state})",
        f"  settlement {s['settlement'] * 1e3:.4g} mm after {s['duration']:.4g} s simulated",
        f"  {s['steps']} steps of {s['dt']:.4g} s ({s['integrator']}, limit {s['dt_limit']:.4g} s), "
        f"wall {s['wall_time']:.3g} s, "
        f"{s['layer_steps_per_s']:.3g} layer-steps/s",
    ]
    if s.get("cycles_jumped") is not None:
        lines.append(f"  cycle-jumping: {s['cycles_jumped']} of {s['cycles']:.0f} drive cycles extrapolated in "
                     f"{s['cycle_jumps']} jumps (run.cycle_jumping; no records inside the jumps)")
    if message:
        lines.append(f"  {message}")
    for row in s.get("protocol", []):
        lines.append(f"  step {row['amplitude'] * 1e3:8.4f} mm -> settlement {row['settlement'] * 1e3:8.3f} mm")
    if s.get("max_settlement_amplitude") is not None:
        lines.append(f"  amplitude of maximum settlement {s['max_settlement_amplitude'] * 1e3:.4g} mm")
    print("\n".join(lines), file=sys.stderr)
