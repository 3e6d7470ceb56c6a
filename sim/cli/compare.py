"""Compare two HDF5 histories dataset by dataset; exit 0 when they match, 1 when not.

B is the reference: a value differs when ``|a - b| > atol + rtol * |b|``. Every
observable and ``/model`` array present in both files is compared (A is
interpolated onto B's times when their samples differ; see
:mod:`sim.history.compare`). Names present in only one file are listed but do not
make the files differ. Defaults: ``--rtol 1e-6`` (catches any change of physics,
tolerates reordered floating-point sums) and ``--atol 0`` (one absolute number
cannot suit m, J and N at once; give one when comparing values that cross zero).
Different time spans, record counts (sample times) or units of a dataset are
differences too (exit 1, the note names both sides), not numbers to compare:
``--overlap`` compares on the common time span only, ``--resample`` picks or
interpolates A at B's times; the verdict says when either was used.
Exit codes: 0 all within tolerance, 1 some dataset differs, 2 a file is missing,
unreadable, damaged or truncated (also when found while reading the values) or not
a history, or a bad option. When the two stored scenes differ, the differing keys
are listed (``scene differs: ...``; JSON ``scene_diff``); that alone does not change
the exit code.
"""

import json

from sim.cli import json_text
from sim.history.compare import DEFAULT_ATOL, DEFAULT_RTOL, check_tolerance, compare

COLUMNS = ("dataset", "max_abs", "max_rel", "rms", "t_max", "ok")
#: differing scene keys named in the text before "and N more" (JSON lists them all)
SCENE_KEYS_SHOWN = 10
#: longest scene value in the text (a longer one, e.g. a description, is cut with "...")
SCENE_VALUE_CHARS = 40


def add_args(parser):
    parser.add_argument("a", metavar="A.h5", help="history to check")
    parser.add_argument("b", metavar="B.h5", help="reference history")
    parser.add_argument("--rtol", type=float, default=DEFAULT_RTOL,
                        help=f"relative tolerance, against |b| (default {DEFAULT_RTOL:g})")
    parser.add_argument("--atol", type=float, default=DEFAULT_ATOL,
                        help=f"absolute tolerance, in each dataset's unit (default {DEFAULT_ATOL:g})")
    parser.add_argument("--only", metavar="NAME", action="append",
                        help="compare only this dataset (observable name, model/<name> or protocol/<column>); repeatable")
    parser.add_argument("--overlap", action="store_true",
                        help="compare histories of different time spans on their common span only "
                             "(e.g. a killed run against the full one); the verdict says so")
    parser.add_argument("--resample", action="store_true",
                        help="compare histories sampled at other times (other record counts): A is picked or "
                             "linearly interpolated at B's times, the interpolation error bound added to atol")
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def _number(x):
    return "-" if x is None else f"{x:.3e}"


def _scene_value(value):
    """A scene value as short TOML-like text; None (absent from that scene) as ``(absent)``."""
    if value is None:
        return "(absent)"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_scene_value(v) for v in value) + "]"
    return str(value)


def _short(text):
    return text if len(text) <= SCENE_VALUE_CHARS else text[:SCENE_VALUE_CHARS - 3] + "..."


def scene_line(result):
    """One line on the scenes (``scene differs: ...``, or the note); None when they agree."""
    if result["scene_note"]:
        return f"scene: {result['scene_note']}"
    diff = result["scene_diff"]
    if not diff:
        return None
    shown = [f"{d['key']} {_short(_scene_value(d['a']))} vs {_short(_scene_value(d['b']))}"
             for d in diff[:SCENE_KEYS_SHOWN]]
    if len(diff) > SCENE_KEYS_SHOWN:
        shown.append(f"and {len(diff) - SCENE_KEYS_SHOWN} more")
    return "scene differs: " + "; ".join(shown)


def format_table(result):
    """The human-readable report of a :func:`sim.history.compare.compare` result."""
    rows = [COLUMNS]
    for name, entry in result["datasets"].items():
        rows.append((name, _number(entry["max_abs"]), _number(entry["max_rel"]), _number(entry["rms"]),
                     _number(entry["time_of_max"]), "ok" if entry["ok"] else "DIFFERS"))
    width = max(len(row[0]) for row in rows)
    lines = [f"{row[0]:<{width}}  " + "  ".join(f"{cell:>9}" for cell in row[1:-1]) + f"  {row[-1]}"
             for row in rows]
    lines += [f"  {name}: {entry['note']}" for name, entry in result["datasets"].items() if "note" in entry]
    for side in ("a", "b"):
        if result[f"only_in_{side}"]:
            lines.append(f"only in {side.upper()} (not compared): {', '.join(result[f'only_in_{side}'])}")
    if result["interpolated"]:
        lines.append(f"interpolated: {', '.join(result['interpolated'])} ({result['note']})")
    scenes = scene_line(result)
    if scenes:
        lines.append(scenes)
    lines.append(f"{result['a']} vs {result['b']} (rtol {result['rtol']:g}, atol {result['atol']:g}): "
                 f"{verdict(result)}")
    return "\n".join(lines)


def verdict(result):
    """The last words of the report: ``match`` (and on what), or what differs and why."""
    differing = [name + (f" ({entry['reason']})" if entry.get("reason") not in (None, "values") else "")
                 for name, entry in result["datasets"].items() if not entry["ok"]]
    if differing:
        return f"DIFFER in {', '.join(differing)}"
    qualifiers = []
    if result.get("overlap_span"):
        lo, hi = result["overlap_span"]
        qualifiers.append(f"on the overlap [{lo:g}, {hi:g}] s only (--overlap)")
    if result["interpolated"]:
        qualifiers.append("with A interpolated at B's times (--resample)")
    missing = result["only_in_b"]
    if missing:
        # B is the reference: a candidate that lacks some of its data matches only on what both hold
        shared = len(result["datasets"])
        qualifiers.append(f"on the {shared} of B's {shared + len(missing)} datasets that A has too "
                          f"({len(missing)} only in B, not compared)")
    return " ".join(["match"] + qualifiers)


def run(args):
    rtol = check_tolerance("--rtol", args.rtol)
    atol = check_tolerance("--atol", args.atol)
    result = compare(args.a, args.b, rtol=rtol, atol=atol, only=args.only, overlap=args.overlap,
                     resample=args.resample)
    print(json_text(result, indent=2) if args.json else format_table(result))
    return 0 if result["match"] else 1
