"""Entry point of the ``sim`` console script.

Each subcommand lives in its own module ``sim.cli.<name>`` exposing
``add_args(parser)`` and ``run(args) -> int``. Package errors become one line on
stderr and their exit code (2 bad input, 3 numerical failure); no traceback.
"""

import argparse
import importlib
import sys

from sim import __version__
from sim.errors import SimError, cli_wording

#: subcommand name -> (module, one-line help)
COMMANDS = {
    "run": ("sim.cli.run", "time-domain shaker simulation of a scene -> HDF5 history"),
    "steady": ("sim.cli.steady", "steady-state (frequency-domain) settlement"),
    "modes": ("sim.cli.modes", "natural frequencies and mode shapes"),
    "arch": ("sim.cli.arch", "vibrator acceleration and thrust to break an arch, optimal frequencies"),
    "compare": ("sim.cli.compare", "compare two HDF5 histories"),
    "info": ("sim.cli.info", "summarise an HDF5 history"),
    "scenes": ("sim.cli.scenes", "list the named scenes shipped with the package"),
    "bench": ("sim.cli.bench", "kernel throughput: compiled vs numpy reference"),
    "plot": ("sim.cli.plot", "draw histories: time series, depth-time maps, profiles, protocol"),
    "export": ("sim.cli.export", "write a history's observables as CSV files"),
    "pressure": ("sim.cli.pressure", "lateral wall pressure: Janssen plus the vibration-induced parts (Ch. 5)"),
    "fit": ("sim.cli.fit", "fit scene keys to measured settlement histories (least squares)"),
    "sweep": ("sim.cli.sweep", "run a scene over a grid or samples of its keys (serial, process pool, Dask)"),
}


def _available():
    """Subcommands whose module is importable (a missing one is simply not offered)."""
    found = {}
    for name, (modname, helptext) in COMMANDS.items():
        try:
            found[name] = (importlib.import_module(modname), helptext)
        except ModuleNotFoundError as exc:
            if exc.name != modname:
                raise
    return found


def build_parser():
    parser = argparse.ArgumentParser(
        prog="sim",
        description="Bulk solids in storage bins under vertical vibration (layered model after Ge, 2003).",
    )
    parser.add_argument("--version", action="version", version=f"sim {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module, helptext) in _available().items():
        p = sub.add_parser(name, help=helptext, description=(module.__doc__ or helptext).strip().splitlines()[0])
        module.add_args(p)
        p.set_defaults(_run=module.run)
    return parser


def main(argv=None):
    try:
        return _main(argv)
    except KeyboardInterrupt:  # Ctrl-C while the commands' modules load (numpy, scipy, numba): no traceback
        print("sim: interrupted", file=sys.stderr)
        return 130


def _main(argv):
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help(sys.stderr)
        return 2
    try:
        with cli_wording():  # messages name options as --force, -o
            return int(args._run(args) or 0)
    except SimError as exc:
        print(f"sim {args.command}: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except BrokenPipeError:
        return 0
    except KeyboardInterrupt:
        print(f"sim {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
