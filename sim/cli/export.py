"""Export a history's observables as CSV files, units in the header.

``--csv DIR`` writes every table into DIR (made if missing): ``scalars.csv``
(``time [s]`` and one column per scalar observable), ``<name>.csv`` per per-layer
observable (``time [s]``, ``layer_1 (top) [m]`` ... ``layer_N (bottom) [m]``: top
layer first), ``protocol.csv`` (one row per amplitude step, when the history has
``/protocol``) and ``model.csv`` (``layer`` and the per-layer constants, when it has
``/model``). ``-o FILE`` writes one table to FILE instead (``-o -``: stdout): the
scalars, or the one table ``--only`` names. ``--only NAME`` (repeatable; an
observable, ``protocol`` or ``model``) restricts what is written. Numbers are
written at full precision (shortest repr: they read back to the bit); a missing value
(NaN) is an empty field, and a note on stderr says how many and why. Existing
files are never overwritten without ``--force``; when one of the CSV files exists,
nothing is written. A protocol column without any value (amplitudes not measured) is
left out, with a note on stderr saying why. ``--json`` prints ``{"files": [...],
"notes": [...]}`` on stdout. Details:
:mod:`sim.history.export`.
"""

import json
import os
import sys

from sim.errors import InputError
from sim.history.export import export_csv, open_output, scalar_names, tables, write_table
from sim.history.reader import open_history, status_note


def add_args(parser):
    parser.add_argument("history", metavar="HISTORY.h5", help="history file to export")
    where = parser.add_mutually_exclusive_group(required=True)
    where.add_argument("--csv", metavar="DIR", help="write every table as DIR/<table>.csv (DIR made if missing)")
    where.add_argument("-o", "--output", metavar="FILE",
                       help="write one table (the scalars, or the one --only names) to FILE; '-' for stdout")
    parser.add_argument("--only", metavar="NAME", action="append",
                        help="export only this observable, 'protocol' or 'model' (repeatable)")
    parser.add_argument("--force", action="store_true", help="overwrite existing output files")
    parser.add_argument("--json", action="store_true", help='print {"files": [...]} as one JSON object on stdout')


def _one_table(path, only):
    """The single table ``-o`` writes: the scalars by default, else the one ``only`` selects."""
    with open_history(path) as history:
        if not only:
            only = scalar_names(history)
            if not only:
                raise InputError(f"{path}: no scalar observables; name a table with --only")
        selected = tables(history, only)
    if len(selected) != 1:
        names = ", ".join(t.name for t in selected)
        raise InputError(f"-o writes one table, the selection gives {len(selected)} ({names}); use --csv DIR")
    return selected[0]


def _status(path):
    with open_history(path) as history:
        note = status_note(history)
    return [note] if note else []


def run(args):
    notes = _status(args.history)
    if args.csv is not None:
        files = export_csv(args.history, args.csv, only=args.only, force=args.force, notes=notes)
    else:
        if args.output == "-" and args.json:
            raise InputError("--json and -o - would both write to stdout; give -o FILE or --csv DIR")
        if args.output != "-" and os.path.exists(args.output) and os.path.samefile(args.output, args.history):
            raise InputError(f"{args.output}: is the history being read; choose another output")
        table = _one_table(args.history, args.only)
        notes = notes + table.notes
        if args.output == "-":
            write_table(table, sys.stdout)
            _say_notes(notes)
            return 0
        with open_output(args.output, force=args.force) as stream:
            write_table(table, stream)
        files = [args.output]
    if args.json:
        print(json.dumps({"files": files, "notes": notes}))
    else:
        _say_notes(notes)
        print(f"sim export: wrote {', '.join(files)}", file=sys.stderr)
    return 0


def _say_notes(notes):
    for note in notes:
        print(f"sim export: note: {note}", file=sys.stderr)

