"""List the named scenes shipped with the package, or print one with --show NAME.

``sim scenes --show wheat-model-bin > my.toml`` copies a shipped scene, comments and
all, to start a new one from; ``--resolved`` prints the validated scene instead, every
default filled in (what a history stores). The keys are described in docs/keys.md.
"""

import json
import sys

from sim.errors import InputError


def add_args(p):
    p.add_argument("--show", metavar="NAME",
                   help="print the named scene's TOML file exactly as shipped (a .toml path works too)")
    p.add_argument("--resolved", action="store_true",
                   help="with --show: print the resolved scene (validated, defaults filled in)")
    p.add_argument("--json", action="store_true",
                   help="print {name: description} as JSON; with --show: {name, toml}")


def _show_text(ref, resolved):
    """TOML text of a scene: the file as shipped, or the resolved scene."""
    from sim.scene import load_scene
    from sim.scene.load import _read_source

    if resolved:
        return load_scene(ref).to_toml()
    return _read_source(ref)[0]


def run(args):
    from sim.scene import named_scenes

    if args.resolved and not args.show:
        raise InputError("--resolved needs --show NAME")
    if args.show:
        text = _show_text(args.show, args.resolved)
        if args.json:
            print(json.dumps({"name": args.show, "toml": text}))
        else:
            sys.stdout.write(text)
        return 0
    scenes = named_scenes()
    if args.json:
        print(json.dumps(scenes))
    else:
        width = max(map(len, scenes)) if scenes else 0
        for name, desc in scenes.items():
            print(f"{name:<{width}}  {desc}")
    return 0
