"""Summarise an HDF5 history: scene, creator, status, time span, datasets and run statistics.

The text report goes to stdout; ``--json`` prints one JSON object instead, with keys
``file``, ``scene`` {``name``, ``source``}, ``creator``, ``created``,
``format_version``, ``status``, ``complete``, ``time`` {``start``, ``end``,
``span``} (simulated s, None when nothing is recorded; and ``unreadable``, why the
times could not be read, or None), ``n_records``,
``observables`` {name: {``shape``, ``unit``}}, ``model`` {name: {``shape``,
``unit``}}, ``run`` (run statistics, {} if absent) and ``groups``; and
``status_text`` (the status line of the text report), ``resumable`` (bool: ``sim
run --resume`` can continue it), ``writer_holds_lock`` (for a file whose status is
``running``: True if a process holds it open for writing, False if none does, None
if that cannot be told or was not asked), ``run_units`` {statistic: unit, ""
for counts and names}, ``protocol`` (list of row dicts, SI; None without
``/protocol``; a value not measured is null), ``protocol_notes`` {column: why it
holds no value, for each column with NaN in it; {} when none, None without
``/protocol``}, ``protocol_attrs`` and ``final_settlement`` {``recorded``,
``recorded_time`` (last record of ``observables/settlement``), ``final``,
``final_time`` (the run statistics' final state), ``at_final_time``, ``agree``,
``tolerance`` (m: how far the two may differ and agree), ``unreadable`` (why the last
record could not be read, or None)} (m, s; None where unknown).

The last record and the final state agree to :data:`SETTLEMENT_RTOL` (the same sum,
maybe reordered). Under the compaction law (``model.consolidation = "compaction"``)
they may differ by one step of it: the record of step n is taken inside the step n ->
n+1 (its time-centred velocity needs v_{n+1/2}), after that step's closure increment
was applied, while the final state has not taken it. The allowance is
:data:`STEP_SAFETY` times one step of the settlement rate over the last two record
intervals (a compaction rate decays through a hold, so the recent mean bounds it).

A status ``running`` does not say whether the writer still runs: a killed run leaves
it too. HDF5's file lock tells (the writer holds it until it closes the file, the
kernel drops it when the process dies), unless locking is switched off.

Files are written without SWMR, so a read may catch a live writer in the middle of a
flush: while a writer holds the file, a failed read is tried again a few times. A
killed writer can leave the chunks written since its last flush torn; for a history
that is not complete, unreadable times or last settlement record are reported, not
an error (``sim run --resume`` cuts the datasets back to the checkpoint). In a
complete history they are damage: one line, exit 2.
"""

import time
import tomllib

import numpy as np

from sim.cli import json_text
from sim.errors import HistoryError
from sim.history.reader import (file_locking_disabled, grouped_notes, open_history, protocol_notes, shape_text,
                                writer_holds_lock)

#: unit of each run statistic ``sim run`` stores in ``/run`` ("" for counts and names)
RUN_STAT_UNITS = {
    "duration": "s", "dt": "s", "dt_limit": "s", "wall_time": "s", "compile_time": "s",
    "settlement": "m", "max_settlement_amplitude": "m", "layer_steps_per_s": "1/s",
    "record_interval": "s", "steps": "", "n_layers": "", "integrator": "", "message": "", "error": "",
}
#: display unit and factor of each protocol column (stored in SI)
PROTOCOL_DISPLAY = {"amplitude": ("mm", 1e3), "floor_amplitude": ("mm", 1e3), "top_amplitude": ("mm", 1e3),
                    "settlement": ("mm", 1e3), "t_end": ("s", 1.0)}
#: relative agreement of the recorded and the final settlement (the same sum, maybe reordered)
SETTLEMENT_RTOL = 1e-9
#: margin on one step's settlement (the allowance of a compaction run, module doc)
STEP_SAFETY = 2.0
#: reads of a file that a live writer holds: attempts, and wall seconds between them
LIVE_ATTEMPTS = 10
LIVE_RETRY_S = 0.1


def add_args(parser):
    parser.add_argument("history", metavar="HISTORY.h5", help="history file (or sweep index) to summarise")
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


def _resumability(path, status, has_scene, checkpoint):
    """(resumable, the clause that says so) of a history."""
    if status == "complete":
        return False, "complete"
    if checkpoint is None:
        return False, "no checkpoint: not resumable"
    if not has_scene:
        return False, "no scene stored: not resumable"
    if checkpoint.get("checksum") == "damaged":
        return False, "not resumable: its checkpoint is damaged, its checksum does not match what it holds"
    return True, f"resumable with sim run --resume {path}"


def status_text(path, status, complete, run_stats, resume_clause, lock):
    """One coherent status line from the root attrs, the run statistics and the writer lock.

    ``lock`` is :func:`~sim.history.reader.writer_holds_lock` (asked only for ``running``).
    """
    if status == "complete":
        return "complete" if complete else \
            "complete? (status 'complete' but complete = false: the writer did not finish)"
    if status == "interrupted":
        return f"interrupted ({resume_clause})"
    if status == "failed":
        message = run_stats.get("message") or run_stats.get("error")
        return f"failed: {message}" if message else "failed (no message stored)"
    if status == "running":
        if lock is True:
            return "running (a writer holds the file)"
        if lock is False:
            return f"interrupted or killed (the writer did not finish and no process holds the file; {resume_clause})"
        why = "HDF5 file locking is off" if file_locking_disabled() else "the file lock could not be probed"
        return f"running or killed (the writer did not finish; cannot tell whether it still runs: {why}; {resume_clause})"
    return "unknown (no status attribute)" if status is None else f"unknown ({status!r})"


def _unless_torn(h, read, unreadable):
    """``(read(), None)``, or ``(unreadable, why)`` when a history that is not complete has a torn end.

    A killed writer can leave its last chunks unreadable (the records since its last
    flush); in a complete history that is damage, and the error is raised.
    """
    try:
        return read(), None
    except HistoryError as exc:
        if h.complete:
            raise
        return unreadable, str(exc).removeprefix(f"{h.path}: ")


def _last_settlement(h):
    """(value m, time s, rate m/s) of the last settlement record; Nones if there is none.

    ``rate``: the largest mean rate of change over the last two record intervals (None
    with fewer than two records).
    """
    if "settlement" not in h.names or not h.shape("settlement")[0]:
        return None, None, None
    value, time = h.value("settlement")[-3:], h.time("settlement")[-3:]
    rate = float(np.max(np.abs(np.diff(value) / np.diff(time)))) if len(time) > 1 else None
    return float(value[-1]), float(time[-1]), rate


def _compaction(toml_text):
    """Whether a stored scene uses the compaction law (False when absent or unparsable)."""
    try:
        model = tomllib.loads(toml_text or "").get("model", {})
    except tomllib.TOMLDecodeError:
        return False
    return isinstance(model, dict) and model.get("consolidation") == "compaction"


def _real(value):
    """A number as float; None for anything else (text, a list, a bool)."""
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else None


def _final_settlement(h):
    """The last record of ``settlement`` against the run statistics' final state (m, s; None if unknown)."""
    (recorded, recorded_time, rate), unreadable = _unless_torn(h, lambda: _last_settlement(h), (None, None, None))
    stats = {key: _real(value) for key, value in h.run_stats.items()}
    final = stats.get("settlement")
    final_time = stats.get("duration")
    if final_time is None and stats.get("steps") is not None and stats.get("dt") is not None:
        final_time = stats["steps"] * stats["dt"]
    at_final = agree = tolerance = None
    if recorded_time is not None and final_time is not None:
        at_final = abs(recorded_time - final_time) <= max(0.5 * (stats.get("dt") or 0.0), 1e-12 * abs(final_time))
    if at_final and final is not None:
        tolerance = SETTLEMENT_RTOL * max(abs(final), abs(recorded))
        if _compaction(h.scene_toml) and rate is not None and stats.get("dt") is not None:
            tolerance += STEP_SAFETY * rate * stats["dt"]
        agree = abs(recorded - final) <= tolerance
    return {"recorded": recorded, "recorded_time": recorded_time, "final": final, "final_time": final_time,
            "at_final_time": at_final, "agree": agree, "tolerance": tolerance, "unreadable": unreadable}


def _protocol_rows(table):
    if table is None:
        return None
    n = min((len(column) for column in table.columns.values()), default=0)
    return [{name: float(column[k]) for name, column in table.columns.items()} for k in range(n)]


def summary(path):
    """The report of one history as a plain dict (the ``--json`` object).

    Raises
    ------
    HistoryError
        The file is missing, not a history, or damaged where the report reads it
        (after :data:`LIVE_ATTEMPTS` tries while a writer holds it).
    """
    for attempt in range(LIVE_ATTEMPTS):
        try:
            return _summary(path)
        except HistoryError:
            if attempt + 1 == LIVE_ATTEMPTS or writer_holds_lock(path) is not True:
                raise
            time.sleep(LIVE_RETRY_S)  # a live writer may be in the middle of a flush


def _summary(path):
    with open_history(path) as h:
        (start, end), time_unreadable = _unless_torn(h, lambda: h.time_span, (None, None))
        resumable, clause = _resumability(path, h.status, h.scene_toml is not None, h.checkpoint)
        protocol = h.protocol
        info = {
            "file": str(path),
            "scene": {"name": scene_name(h.scene_toml), "source": h.scene_source},
            "creator": h.attrs.get("creator"),
            "created": h.attrs.get("created"),
            "format_version": h.attrs.get("format_version"),
            "status": h.status,
            "complete": h.complete,
            "time": {"start": start, "end": end, "span": None if start is None else end - start,
                     "unreadable": time_unreadable},
            "n_records": h.n_records,
            "observables": {name: {"shape": list(h.shape(name)), "unit": h.unit(name)} for name in h.names},
            "model": {name: {"shape": list(array.shape), "unit": h.model_unit(name)}
                      for name, array in h.model.items()},
            "run": h.run_stats,
            "groups": h.groups,
            "resumable": resumable,
            "run_units": {key: RUN_STAT_UNITS[key] for key in h.run_stats if key in RUN_STAT_UNITS},
            "protocol": _protocol_rows(protocol),
            "protocol_notes": None if protocol is None else protocol_notes(protocol),
            "protocol_attrs": None if protocol is None else protocol.attrs,
            "final_settlement": _final_settlement(h),
        }
    # the lock is probed with the file closed here: HDF5 refuses a second open with other lock flags
    lock = writer_holds_lock(path) if info["status"] == "running" else None
    info["writer_holds_lock"] = lock
    info["status_text"] = status_text(path, info["status"], info["complete"], info["run"], clause, lock)
    return info


def _number(value):
    return f"{value:.6g}" if isinstance(value, float) else str(value)


def _metres(value):
    """A length in m with its value in mm: ``6e-05 m (0.06 mm)``."""
    return f"{value:.6g} m ({value * 1e3:.6g} mm)"


def _quantity(value, unit):
    """A run statistic with its unit (lengths also in mm); text and counts as they are."""
    if unit == "m" and isinstance(value, float):
        return _metres(value)
    return f"{_number(value)} {unit}" if unit else _number(value)


def _datasets(title, entries):
    if not entries:
        return [f"{title}: none"]
    width = max(len(name) for name in entries)
    lines = [f"{title}:"]
    lines += [f"  {name:<{width}}  {shape_text(e['shape']):<12}  {e['unit'] or '-'}" for name, e in entries.items()]
    return lines


def _cell(value, factor, width):
    """One protocol cell: the number in display units, ``-`` for a value not measured."""
    return f"{'-':>{width}}" if value != value else f"{value * factor:>{width}.6g}"


def _protocol_lines(rows, attrs, notes=None):
    drive = f"applied at {attrs.get('applied_at', '-')}"
    if _real(attrs.get("frequency")) is not None:
        drive += f", {_real(attrs['frequency']):g} Hz"
    lines = [f"protocol ({drive}): {len(rows)} steps"]
    notes = notes or {}
    # a column with no value at all is left out of the table; its note says why
    names = [name for name in (rows[0] if rows else ()) if not all(row[name] != row[name] for row in rows)]
    if names:
        shown = {name: PROTOCOL_DISPLAY.get(name, ("", 1.0)) for name in names}
        width = max(len(name) for name in names)
        lines.append("  " + "  ".join(f"{name:>{width}}" for name in names))
        lines.append("  " + "  ".join(f"{shown[name][0] or '-':>{width}}" for name in names))
        lines += ["  " + "  ".join(_cell(row[name], shown[name][1], width) for name in names) for row in rows]
    lines += [f"  {names}: {reason}" for names, reason in grouped_notes(notes)]
    for key in ("settlement_limit", "max_settlement_amplitude"):
        if (_real(attrs.get(key)) or 0.0) > 0:  # the writer stores limit 0.0 for "none"
            lines.append(f"  {key} = {_metres(_real(attrs[key]))}")
    return lines


def _settlement_lines(final):
    if final["unreadable"]:
        return [f"settlement: last record unreadable ({final['unreadable']}): the writer did not finish and may "
                "have left its last chunk torn; sim run --resume cuts it back to the checkpoint"]
    if final["recorded"] is None:
        return ["settlement: nothing recorded" + ("" if final["final"] is None else
                                                 f"; final state {_metres(final['final'])} (run statistics)")]
    last = f"{_metres(final['recorded'])} at t = {final['recorded_time']:g} s"
    if final["final"] is None:
        return [f"settlement: last record {last} (no final state stored)"]
    if final["at_final_time"] and final["agree"]:
        gap = abs(final["final"] - final["recorded"])
        if gap > SETTLEMENT_RTOL * max(abs(final["final"]), abs(final["recorded"])):
            return [f"settlement: {last} (last record = final state to within one step of the compaction law: "
                    f"{gap:.3g} m, allowed {final['tolerance']:.3g} m)"]
        return [f"settlement: {last} (last record = final state)"]
    lines = [f"settlement: last record {last}; final state {_metres(final['final'])} at t = "
             f"{final['final_time']:g} s (run statistics)"]
    if final["at_final_time"] is False:
        gap = final["final_time"] - final["recorded_time"]
        lines.append(f"  note: the last record is {gap:.6g} s before the final time: the final state is not recorded")
    elif final["at_final_time"]:
        lines.append("  MISMATCH: the last record is at the final time but differs from the final state by "
                     f"{abs(final['final'] - final['recorded']):.6g} m")
    return lines


def _time_line(span):
    if span["unreadable"]:
        return f"time:      unreadable ({span['unreadable']})"
    if span["start"] is None:
        return "time:      nothing recorded"
    return f"time:      {span['start']:g} .. {span['end']:g} s ({span['span']:g} s simulated)"


def format_report(info):
    """The human-readable text of a :func:`summary` dict."""
    scene = info["scene"]
    span = info["time"]
    lines = [
        f"file:      {info['file']}",
        f"scene:     {scene['name'] or '-'} (source: {scene['source'] or '-'})",
        f"creator:   {info['creator'] or '-'}, created {info['created'] or '-'}",
        f"status:    {info['status_text']}",
        _time_line(span),
        f"records:   {info['n_records']}",
    ]
    lines += _datasets("observables", info["observables"])
    lines += _datasets("model", info["model"])
    if info["run"]:
        lines.append("run:")
        lines += [f"  {key} = {_quantity(value, info['run_units'].get(key, ''))}"
                  for key, value in info["run"].items()]
    else:
        lines.append("run: no statistics")
    if info["protocol"] is not None:
        lines += _protocol_lines(info["protocol"], info["protocol_attrs"], info.get("protocol_notes"))
    lines += _settlement_lines(info["final_settlement"])
    lines.append(f"groups:    {', '.join(info['groups']) or 'none'}")
    return "\n".join(lines)


def run(args):
    from sim.sweep.index import is_sweep

    if is_sweep(args.history):  # a sweep's index: the table of its points
        from sim.sweep.plot import format_summary, summary as sweep_summary

        info = sweep_summary(args.history)
        print(json_text(info, indent=2) if args.json else format_summary(info))
        return 0
    info = summary(args.history)
    print(json_text(info, indent=2) if args.json else format_report(info))
    return 0
