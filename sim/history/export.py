"""Export a history's observables as CSV tables, units in the header (``sim export``).

A history becomes these tables, one CSV file each:

``scalars.csv``
    ``time [s]``, then one column per scalar observable recorded at those times
    (``settlement [m]``, ``floor_displacement [m]``, ...), names sorted. The
    reference times are those of ``settlement`` (else of the first scalar); a scalar
    recorded at other times gets a file of its own, ``<name>.csv``.
``<name>.csv``, one per per-layer observable (value shape (T, n_layers))
    ``time [s]``, ``layer_1 (top) [m]``, ``layer_2 [m]``, ..., ``layer_N (bottom) [m]``:
    the top layer first, as the chain is numbered; the bottom layer rests on the floor.
``protocol.csv``, when the history has a ``/protocol`` group (steps excitation)
    one row per amplitude step: ``amplitude``, ``floor_amplitude``, ``top_amplitude``,
    ``settlement`` and the other columns of the group, each with its unit. A column
    that holds no value at all (NaN in every row: amplitudes not measured) is left out,
    and the table's ``notes`` say why (the CLI prints them on stderr).
``model.csv``, when the history has a ``/model`` group (not YADE histories)
    ``layer`` (1 = top), then the per-layer constants (``mass [kg/m^2]``, ...).

A header cell is ``name [unit]`` (``name`` alone when the unit is empty). Numbers
are written as Python's ``repr`` of the float64: the shortest text that reads back
as the same value (at most 17 significant digits; ``inf`` as such), so the CSV holds
the stored values to the bit; integer columns as integers. A missing value (NaN: a
protocol step whose amplitudes were not measured, or a damaged record) is an empty
field, which CSV readers (numpy's ``genfromtxt``, pandas) read back as NaN; the
table's ``notes`` say how many and, for the protocol's columns, why.
"""

import contextlib
import csv
import os
from dataclasses import dataclass, field

import numpy as np

from sim.errors import HistoryError, InputError, OutputExistsError, option
from sim.history.reader import grouped_notes, open_history, protocol_notes

#: table names besides the observables
SCALARS, PROTOCOL, MODEL = "scalars", "protocol", "model"


def column_label(name, unit):
    """A header cell or axis label: ``"settlement [m]"``; ``name`` alone without a unit."""
    return f"{name} [{unit}]" if unit else name


def layer_labels(n_layers, unit):
    """Headers of a per-layer observable's columns: top layer first, the first and last marked."""
    labels = [f"layer_{k}" for k in range(1, n_layers + 1)]
    if n_layers > 1:
        labels[0] += " (top)"
        labels[-1] += " (bottom)"
    return [column_label(label, unit) for label in labels]


@dataclass
class CsvTable:
    """One CSV file: header cells and equally long 1-D columns.

    Attributes
    ----------
    name : str
        ``scalars``, ``protocol``, ``model`` or an observable name; the file is ``<name>.csv``.
    header : list of str
    columns : list of ndarray, each shape (rows,)
    notes : list of str
        What was left out and why (columns without any value), and how many values are
        missing (written as empty fields).
    """

    name: str
    header: list
    columns: list
    notes: list = field(default_factory=list)

    @property
    def filename(self):
        return f"{self.name}.csv"


def protocol_table(history):
    """The reader's ``/protocol`` table of a history; None when absent or without columns."""
    table = history.protocol
    return table if table is not None and table.columns else None


def scalar_names(history):
    """Observables of value shape (T,), sorted."""
    return [name for name in history.names if len(history.shape(name)) == 1]


def layer_names(history):
    """Observables of value shape (T, n_layers), sorted."""
    return [name for name in history.names if len(history.shape(name)) == 2]


def table_names(history):
    """Every name :func:`tables` accepts in ``only`` for this history."""
    names = list(history.names)
    if history.model:
        names.append(MODEL)
    if protocol_table(history) is not None:
        names.append(PROTOCOL)
    return names


def _scalar_tables(history, names):
    """``scalars`` (the names sharing the reference times), plus one table per other scalar."""
    if not names:
        return []
    reference = "settlement" if "settlement" in names else names[0]
    time = history.time(reference)
    shared, own = [], []
    for name in names:
        (shared if np.array_equal(history.time(name), time) else own).append(name)
    tables = [CsvTable(SCALARS, [column_label("time", "s")] + [column_label(n, history.unit(n)) for n in shared],
                    [time] + [history.value(n) for n in shared])]
    tables += [CsvTable(n, [column_label("time", "s"), column_label(n, history.unit(n))],
                     [history.time(n), history.value(n)]) for n in own]
    return tables


def _layer_table(history, name):
    value = history.value(name)
    return CsvTable(name, [column_label("time", "s")] + layer_labels(value.shape[1], history.unit(name)),
                 [history.time(name)] + list(value.T))


def _model_table(history):
    model = history.model
    lengths = {name: np.shape(array) for name, array in model.items()}
    n_layers = len(next(iter(model.values())))
    odd = [name for name, shape in lengths.items() if shape != (n_layers,)]
    if odd:
        raise HistoryError(f"model/{odd[0]} has shape {lengths[odd[0]]}, expected ({n_layers},) per layer",
                           path=history.path)
    return CsvTable(MODEL, ["layer"] + [column_label(n, history.model_unit(n)) for n in model],
                 [np.arange(1, n_layers + 1)] + list(model.values()))


def _protocol_table(history):
    table = protocol_table(history)
    why = protocol_notes(table)
    empty = [n for n, c in table.columns.items() if n in why and np.isnan(c).all()]
    kept = [n for n in table.columns if n not in empty]
    notes = [f"{PROTOCOL}.csv: {names} left out: {reason}"
             for names, reason in grouped_notes({n: why[n] for n in empty})]
    out = CsvTable(PROTOCOL, [column_label(n, table.units[n]) for n in kept], [table.columns[n] for n in kept], notes)
    partial = {n: why[n] for n in kept if n in why}
    out.notes += [f"{PROTOCOL}.csv: {names} missing in some steps (empty fields): {reason}"
                  for names, reason in grouped_notes(partial)]
    return out


def _missing_note(table):
    """A note on the NaN values of an observables' or the model's table, or None (the protocol's table
    says its own, with the reason the file gives)."""
    if table.name == PROTOCOL:
        return None
    counts = [(label, int(np.isnan(c).sum())) for label, c in zip(table.header, table.columns)
              if np.asarray(c).dtype.kind == "f"]
    hit = [(label, k) for label, k in counts if k]
    if not hit:
        return None
    rows = len(table.columns[0]) if table.columns else 0
    first = ", ".join(label for label, _ in hit[:3]) + (f" and {len(hit) - 3} more" if len(hit) > 3 else "")
    return (f"{table.filename}: {sum(k for _, k in hit)} values missing (NaN: not stored) in {first} "
            f"({len(hit)} of {len(counts)} columns, {rows} rows), written as empty fields")


def tables(history, only=None):
    """The CSV tables of an open history, in the order of the module docstring.

    Parameters
    ----------
    history : sim.history.reader.History
    only : list of str, optional
        Observable names, ``"protocol"`` or ``"model"``; a scalar name keeps that
        column of ``scalars`` (the time column always stays). Default: everything.

    Returns
    -------
    list of CsvTable

    Raises
    ------
    InputError
        A name in ``only`` that the history does not hold (the message lists those it does).
    """
    available = table_names(history)
    wanted = set(available if not only else only)
    unknown = [name for name in (only or []) if name not in available]
    if unknown:
        raise InputError(f"{history.path}: no observable or table {unknown[0]!r} "
                         f"(available: {', '.join(available) or 'none'})")
    result = _scalar_tables(history, [n for n in scalar_names(history) if n in wanted])
    result += [_layer_table(history, n) for n in layer_names(history) if n in wanted]
    if PROTOCOL in wanted:
        result.append(_protocol_table(history))
    if MODEL in wanted:
        result.append(_model_table(history))
    for table in result:
        note = _missing_note(table)
        if note:
            table.notes.append(note)
    return result


def write_table(table, stream):
    """Write one table as CSV (header line, then one line per row) to a text stream."""
    writer = csv.writer(stream, lineterminator="\n")
    writer.writerow(table.header)
    # repr: the shortest text that reads back as the same float64 (int stays int); NaN, a missing
    # value, an empty field (the table's notes say how many and why)
    writer.writerows(zip(*(map(_cell, np.asarray(c).tolist()) for c in table.columns)))


def _cell(value):
    return "" if value != value else repr(value)


def export_csv(path, directory, only=None, force=False, notes=None):
    """Write the tables of a history as CSV files in ``directory`` (made if missing).

    Parameters
    ----------
    path : str or os.PathLike
        The history file.
    directory : str or os.PathLike
    only : list of str, optional
        As in :func:`tables`.
    force : bool
        Overwrite existing CSV files of the same names; without it, nothing is
        written when any of them exists.
    notes : list, optional
        Receives the tables' notes (what was left out and why).

    Returns
    -------
    list of str
        The files written, in table order.
    """
    with open_history(path) as history:
        selected = tables(history, only)
    if notes is not None:
        notes += [note for table in selected for note in table.notes]
    directory = os.fspath(directory)
    if os.path.exists(directory) and not os.path.isdir(directory):
        raise InputError(f"{directory}: exists and is not a directory")
    targets = [os.path.join(directory, t.filename) for t in selected]
    existing = [p for p in targets if os.path.exists(p)]
    if existing and not force:
        more = f" (and {len(existing) - 1} more)" if len(existing) > 1 else ""
        raise OutputExistsError(f"{existing[0]}: exists{more}; use {option('force')} to overwrite")
    try:
        os.makedirs(directory, exist_ok=True)
    except OSError as exc:
        raise InputError(f"{directory}: cannot create the directory: {exc.strerror or exc}") from None
    for table, target in zip(selected, targets):
        with open_output(target, force) as stream:
            write_table(table, stream)
    return targets


@contextlib.contextmanager
def open_output(path, force=False, binary=False):
    """Open a new output file for writing; an existing one only with ``force``.

    Without ``force`` the file is created exclusively (no race with another
    writer). A write that fails removes the partial file. Failures to open are
    one-line :class:`InputError` exceptions naming the file.
    """
    path = os.fspath(path)
    mode = ("w" if force else "x") + ("b" if binary else "")
    try:
        stream = open(path, mode, **({} if binary else {"newline": "", "encoding": "utf-8"}))
    except FileExistsError:
        raise OutputExistsError(f"{path}: exists; use {option('force')} to overwrite") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot write: {exc.strerror or exc}") from None
    try:
        with stream:
            yield stream
    except BaseException:
        os.remove(path)
        raise
