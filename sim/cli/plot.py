"""Draw histories: time series, depth-time maps or profiles, protocol settlement; one image file.

Positional arguments: one that ends in ``.h5`` or ``.hdf5`` (any case) or names an
existing file is a history; any other is an observable name (``--name NAME`` also
names one, e.g. an observable that is also a file name here). Each name is a panel;
``a+b`` draws several scalars in one panel; ``protocol`` is the settlement against
amplitude of a steps protocol. Without names: ``settlement``,
``floor_displacement+top_displacement``, and ``protocol`` when a history has it.
Several histories overlay in the same axes (legend: their file names); a per-layer
observable is a depth-time map per history, or with ``--profiles`` depth profiles at
``--times T1,T2,...`` (default 5 evenly spaced). Lengths in mm, time in s.

The image goes to ``-o FIG`` (format from the extension: .png, .pdf, .svg, ...),
default ``plot.png`` in the current directory; an existing file is never
overwritten without ``--force`` (nor ever a history being read). ``--json`` prints
``output``, ``panels`` (``kind``, ``names``, ``histories``) and ``notes``.
Details: :mod:`sim.history.plot`.
"""

import contextlib
import json
import os
import sys

from sim.errors import InputError
from sim.history.reader import open_history, status_note

#: image written when -o is not given (in the current directory)
DEFAULT_OUTPUT = "plot.png"
#: extensions that make a positional argument a history even before it exists
HISTORY_SUFFIXES = (".h5", ".hdf5")


def add_args(parser):
    parser.add_argument("items", nargs="+", metavar="HISTORY.h5|NAME",
                        help="history files (*.h5, *.hdf5 or existing files) and observable names "
                             "(one panel each; 'a+b' shares a panel; 'protocol')")
    parser.add_argument("--name", action="append", default=[], metavar="NAME",
                        help="an observable name (panel) given explicitly; repeatable, after the positional names")
    parser.add_argument("-o", "--output", default=DEFAULT_OUTPUT, metavar="FIG",
                        help=f"image file, format from the extension (default: {DEFAULT_OUTPUT} here)")
    parser.add_argument("--force", action="store_true", help="overwrite an existing image file")
    parser.add_argument("--profiles", action="store_true",
                        help="per-layer observables as profiles along the depth instead of depth-time maps")
    parser.add_argument("--times", type=_times, default=None, metavar="T1,T2,...",
                        help="times of the --profiles, s (default: 5 evenly spaced over the records)")
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def _times(text):
    """``--times`` value: comma-separated finite seconds."""
    import argparse
    import math

    try:
        times = [float(part) for part in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds separated by commas, got {text!r}") from None
    if not all(math.isfinite(t) for t in times):
        raise argparse.ArgumentTypeError(f"times must be finite, got {text!r}")
    return times


def is_history_argument(text):
    """True if a positional argument names a history: a .h5/.hdf5 name or an existing file."""
    return text.lower().endswith(HISTORY_SUFFIXES) or os.path.isfile(text)


def split_items(items):
    """(history paths, observable names) of the positional arguments, each in order."""
    paths = [item for item in items if is_history_argument(item)]
    names = [item for item in items if not is_history_argument(item)]
    return paths, names


def _check_output(output, paths, force):
    from sim.history.plot import image_format

    image_format(output)
    for path in paths:
        if os.path.exists(output) and os.path.exists(path) and os.path.samefile(output, path):
            raise InputError(f"{output}: is a history being read; choose another output")
    if os.path.exists(output) and not force:
        raise InputError(f"{output}: exists; use --force to overwrite")


def run(args):
    import matplotlib

    matplotlib.use("Agg")  # no display needed; the library draws without pyplot anyway
    from sim.history.plot import draw_panels, panel_spec, plan_panels, save_figure

    paths, names = split_items(args.items)
    names += args.name
    if not paths:
        raise InputError(f"no history file given (a name ending in .h5/.hdf5 or an existing file; "
                         f"read as observable names: {', '.join(names)})")
    if args.times is not None and not args.profiles:
        raise InputError("--times goes with --profiles")
    _check_output(args.output, paths, args.force)
    from sim.sweep.index import is_sweep

    sweeps = [p for p in paths if os.path.exists(p) and is_sweep(p)]
    if sweeps:
        return _plot_sweep(args, paths, names, sweeps)
    specs = [panel_spec(name) for name in names]
    with contextlib.ExitStack() as stack:
        histories = [stack.enter_context(open_history(p)) for p in paths]
        panels, notes = plan_panels(histories, specs, profiles=args.profiles)
        notes = [n for n in map(status_note, histories) if n] + notes
        notes += [f"{h.path}: {h.run_stats['record_phase_warning']}" for h in histories  # records in phase
                  if "record_phase_warning" in h.run_stats]
        fig = draw_panels(histories, panels, times=args.times)
    output = save_figure(fig, args.output, force=args.force)
    if args.json:
        print(json.dumps({"output": output, "notes": notes,
                          "panels": [{"kind": p.kind, "names": list(p.names),
                                      "histories": [paths[i] for i in p.members]} for p in panels]}))
    else:
        for note in notes:
            print(f"sim plot: note: {note}", file=sys.stderr)
        print(f"sim plot: wrote {output} ({len(panels)} panel{'s' if len(panels) != 1 else ''})", file=sys.stderr)
    return 0


def _plot_sweep(args, paths, names, sweeps):
    """A sweep index: settlement against its key, a map over two keys, or the samples' spread."""
    from sim.history.plot import save_figure
    from sim.sweep.plot import plot_sweep

    if len(paths) > 1 or names:
        raise InputError(f"{sweeps[0]}: a sweep index is drawn alone (no other histories or observable names)")
    fig, kind = plot_sweep(paths[0])
    output = save_figure(fig, args.output, force=args.force)
    if args.json:
        print(json.dumps({"output": output, "notes": [], "panels": [{"kind": f"sweep-{kind}", "names": ["settlement"],
                                                                     "histories": paths}]}))
    else:
        print(f"sim plot: wrote {output} (sweep, {kind})", file=sys.stderr)
    return 0
