"""Summarise an HDF5 history: scene, creator, status, time span, datasets and run statistics.

The text report goes to stdout; ``--json`` prints one JSON object instead, with keys
``file``, ``scene`` {``name``, ``source``}, ``creator``, ``created``,
``format_version``, ``status``, ``complete``, ``time`` {``start``, ``end``,
``span``} (simulated s, None when nothing is recorded), ``n_records``,
``observables`` {name: {``shape``, ``unit``}}, ``model`` {name: {``shape``,
``unit``}}, ``run`` (run statistics, {} if absent) and ``groups``.
"""

import json
import tomllib

from sim.history.reader import open_history, shape_text


def add_args(parser):
    parser.add_argument("history", metavar="HISTORY.h5", help="history file to summarise")
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def scene_name(toml_text):
    """The top-level ``name`` of a scene's TOML text; None if absent or unparsable."""
    if not toml_text:
        return None
    try:
        name = tomllib.loads(toml_text).get("name")
    except tomllib.TOMLDecodeError:
        return None
    return name if isinstance(name, str) else None


def summary(path):
    """The report of one history as a plain dict (the ``--json`` object)."""
    with open_history(path) as h:
        start, end = h.time_span
        return {
            "file": str(path),
            "scene": {"name": scene_name(h.scene_toml), "source": h.scene_source},
            "creator": h.attrs.get("creator"),
            "created": h.attrs.get("created"),
            "format_version": h.attrs.get("format_version"),
            "status": h.status,
            "complete": h.complete,
            "time": {"start": start, "end": end, "span": None if start is None else end - start},
            "n_records": h.n_records,
            "observables": {name: {"shape": list(h.shape(name)), "unit": h.unit(name)} for name in h.names},
            "model": {name: {"shape": list(array.shape), "unit": h.model_unit(name)}
                      for name, array in h.model.items()},
            "run": h.run_stats,
            "groups": h.groups,
        }


def _datasets(title, entries):
    if not entries:
        return [f"{title}: none"]
    width = max(len(name) for name in entries)
    lines = [f"{title}:"]
    lines += [f"  {name:<{width}}  {shape_text(e['shape']):<12}  {e['unit'] or '-'}" for name, e in entries.items()]
    return lines


def format_report(info):
    """The human-readable text of a :func:`summary` dict."""
    scene = info["scene"]
    span = info["time"]
    lines = [
        f"file:      {info['file']}",
        f"scene:     {scene['name'] or '-'} (source: {scene['source'] or '-'})",
        f"creator:   {info['creator'] or '-'}, created {info['created'] or '-'}",
        f"status:    {info['status'] or '-'} ({'complete' if info['complete'] else 'not complete'})",
        (f"time:      {span['start']:g} .. {span['end']:g} s ({span['span']:g} s simulated)"
         if span["start"] is not None else "time:      nothing recorded"),
        f"records:   {info['n_records']}",
    ]
    lines += _datasets("observables", info["observables"])
    lines += _datasets("model", info["model"])
    if info["run"]:
        lines.append("run:")
        lines += [f"  {key} = {value}" for key, value in info["run"].items()]
    else:
        lines.append("run: no statistics")
    lines.append(f"groups:    {', '.join(info['groups']) or 'none'}")
    return "\n".join(lines)


def run(args):
    info = summary(args.history)
    print(json.dumps(info, indent=2) if args.json else format_report(info))
    return 0
