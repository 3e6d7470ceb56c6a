"""List the named scenes shipped with the package."""

import json


def add_args(p):
    p.add_argument("--json", action="store_true", help="print {name: description} as JSON")


def run(args):
    from sim.scene import named_scenes

    scenes = named_scenes()
    if args.json:
        print(json.dumps(scenes))
    else:
        width = max(map(len, scenes)) if scenes else 0
        for name, desc in scenes.items():
            print(f"{name:<{width}}  {desc}")
    return 0
