"""Tests of sim.history.export and ``sim export``: CSV tables that read back to the bit.

``run_history`` and the module fixtures (a short layered run, a two-step protocol)
are also used by test_plot.
"""

import csv
import io
import json
import re

import h5py
import numpy as np
import pytest

from conftest import cli_runner
from sim.errors import InputError
from sim.history.export import CsvTable, column_label, layer_labels, tables, write_table
from sim.history.reader import open_history
from test_history_reader import BAD_FILES, f_settlement, sim_time, write_history, write_yade_history

#: a stored YADE (DEM) history: the same layout, no /model
YADE = "validation/data/yade/r27_30hz_gamma1.5.h5"
HEADER_CELL = re.compile(r"^(?P<name>.+?)(?: \[(?P<unit>[^\]]*)\])?$")


run_cli = cli_runner("export")

def read_csv(path_or_text):
    """(header, columns as float64 arrays) of a CSV file or text."""
    text = path_or_text if isinstance(path_or_text, str) else path_or_text.read_text()
    rows = list(csv.reader(io.StringIO(text)))
    header, body = rows[0], rows[1:]
    columns = [np.array([float(row[k]) for row in body]) for k in range(len(header))]
    return header, columns


def split_cell(cell):
    """(name, unit) of a header cell ``name [unit]``; unit '' when absent."""
    match = HEADER_CELL.match(cell)
    return match["name"], match["unit"] or ""


def assert_bits_equal(actual, expected):
    """Equal to the bit (no tolerance), float64."""
    expected = np.asarray(expected, dtype=np.float64)
    assert actual.shape == expected.shape
    assert np.array_equal(actual.view(np.int64), expected.view(np.int64))


# -- the tables -------------------------------------------------------------------------


def test_csv_dir_holds_one_file_per_table(capsys, layered, tmp_path):
    out = tmp_path / "new" / "csv"  # made, parents too
    code, stdout, err = run_cli(capsys, layered, "--csv", out, "--json")
    assert code == 0
    names = ["scalars.csv", "consolidation.csv", "displacement.csv", "model.csv"]
    assert json.loads(stdout) == {"files": [str(out / n) for n in names], "notes": []}
    assert sorted(p.name for p in out.iterdir()) == sorted(names)


def test_scalars_round_trip_to_the_bit_with_units(capsys, layered, tmp_path):
    assert run_cli(capsys, layered, "--csv", tmp_path)[0] == 0
    header, columns = read_csv(tmp_path / "scalars.csv")
    with open_history(layered) as h:
        scalars = [n for n in h.names if len(h.shape(n)) == 1]
        assert header == ["time [s]"] + [f"{n} [{h.unit(n)}]" for n in scalars]
        assert_bits_equal(columns[0], h.time("settlement"))
        for cell, column in zip(header[1:], columns[1:]):
            name, unit = split_cell(cell)
            assert unit == h.unit(name)
            assert_bits_equal(column, h.value(name))


@pytest.mark.parametrize("name", ["displacement", "consolidation"])
def test_per_layer_table_top_layer_first(capsys, layered, tmp_path, name):
    assert run_cli(capsys, layered, "--csv", tmp_path)[0] == 0
    header, columns = read_csv(tmp_path / f"{name}.csv")
    with open_history(layered) as h:
        value = h.value(name)
        n_layers = value.shape[1]
        assert header[0] == "time [s]"
        assert header[1] == "layer_1 (top) [m]" and header[-1] == f"layer_{n_layers} (bottom) [m]"
        assert [split_cell(c) for c in header[1:]] == [(f"layer_{k}" + (" (top)" if k == 1 else " (bottom)"
                                                        if k == n_layers else ""), h.unit(name))
                                                       for k in range(1, n_layers + 1)]
        assert_bits_equal(columns[0], h.time(name))
        assert_bits_equal(np.column_stack(columns[1:]), value)


def test_model_table(capsys, layered, tmp_path):
    assert run_cli(capsys, layered, "--csv", tmp_path)[0] == 0
    header, columns = read_csv(tmp_path / "model.csv")
    with open_history(layered) as h:
        assert header == ["layer"] + [f"{n} [{h.model_unit(n)}]" for n in h.model]
        n_layers = len(h.model["height"])
        np.testing.assert_array_equal(columns[0], np.arange(1, n_layers + 1))
        for cell, column in zip(header[1:], columns[1:]):
            assert_bits_equal(column, h.model[split_cell(cell)[0]])
        # layer 1 is the top: the highest above the floor
        assert columns[header.index("height [m]")][0] == columns[header.index("height [m]")].max()
    assert (tmp_path / "model.csv").read_text().splitlines()[1].startswith("1,")  # integers stay integers


def test_protocol_table_against_the_hdf5_group(capsys, protocol, tmp_path):
    assert run_cli(capsys, protocol, "--csv", tmp_path)[0] == 0
    header, columns = read_csv(tmp_path / "protocol.csv")
    assert [split_cell(c)[0] for c in header[:4]] == ["amplitude", "floor_amplitude", "top_amplitude", "settlement"]
    with h5py.File(protocol, "r") as f:
        group = f["protocol"]
        assert sorted(split_cell(c)[0] for c in header) == sorted(group)
        for cell, column in zip(header, columns):
            name, unit = split_cell(cell)
            assert unit == group[name].attrs["unit"]
            assert_bits_equal(column, group[name][()])
    assert len(columns[0]) == 2
    assert_bits_equal(columns[0], [1e-4, 2e-4])


def test_stdout_is_the_scalars_file(capsys, layered, tmp_path):
    assert run_cli(capsys, layered, "--csv", tmp_path)[0] == 0
    code, stdout, err = run_cli(capsys, layered, "-o", "-")
    assert code == 0 and err == ""
    assert stdout == (tmp_path / "scalars.csv").read_text()


def test_output_file_of_one_named_table(capsys, layered, tmp_path):
    target = tmp_path / "d.csv"
    assert run_cli(capsys, layered, "-o", target, "--only", "displacement")[0] == 0
    assert run_cli(capsys, layered, "--csv", tmp_path / "all")[0] == 0
    assert target.read_text() == (tmp_path / "all" / "displacement.csv").read_text()


def test_only_keeps_the_named_scalars_and_tables(capsys, layered, tmp_path):
    code, _, _ = run_cli(capsys, layered, "--csv", tmp_path, "--only", "settlement", "--only", "top_displacement",
                         "--only", "model")
    assert code == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model.csv", "scalars.csv"]
    assert read_csv(tmp_path / "scalars.csv")[0] == ["time [s]", "settlement [m]", "top_displacement [m]"]


def test_yade_history_has_no_model_or_protocol(capsys, tmp_path):
    assert run_cli(capsys, YADE, "--csv", tmp_path)[0] == 0
    assert [p.name for p in tmp_path.iterdir()] == ["scalars.csv"]
    header, columns = read_csv(tmp_path / "scalars.csv")
    with open_history(YADE) as h:
        assert header[1:] == [column_label(n, h.unit(n)) for n in h.names]
        assert_bits_equal(columns[header.index("settlement [m]")], h.value("settlement"))


def test_scalar_with_its_own_times_gets_its_own_file(tmp_path):
    t = sim_time(0.1)
    own = sim_time(0.1, 2e-3)
    path = write_history(tmp_path / "h.h5", time=t, model=None,
                         observables={"settlement": (f_settlement(t), "m"),
                                      "energy_kinetic": (f_settlement(own), "J/m^2", own)})
    with open_history(path) as h:
        found = tables(h)
    assert [(tb.name, tb.header) for tb in found] == [("scalars", ["time [s]", "settlement [m]"]),
                                                      ("energy_kinetic", ["time [s]", "energy_kinetic [J/m^2]"])]
    assert_bits_equal(found[1].columns[0], own)


def test_awkward_floats_read_back_exactly():
    values = np.array([0.1, 1 / 3, 5e-324, 1.7976931348623157e308, -0.0, 2.0**-1074 * 3, np.pi * 1e-17])
    stream = io.StringIO()
    write_table(CsvTable("x", ["x [m]"], [values]), stream)
    _, columns = read_csv(stream.getvalue())
    assert_bits_equal(columns[0], values)


def test_layer_labels_of_one_layer():
    assert layer_labels(1, "m") == ["layer_1 [m]"]
    assert layer_labels(3, "") == ["layer_1 (top)", "layer_2", "layer_3 (bottom)"]


# -- writing: never over an existing file without --force --------------------------------


def test_existing_csv_is_refused_and_left_unchanged(capsys, layered, tmp_path):
    (tmp_path / "displacement.csv").write_text("mine\n")
    code, out, err = run_cli(capsys, layered, "--csv", tmp_path)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and "displacement.csv: exists" in err and "--force" in err
    assert (tmp_path / "displacement.csv").read_text() == "mine\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["displacement.csv"]  # nothing else written


def test_force_overwrites(capsys, layered, tmp_path):
    (tmp_path / "scalars.csv").write_text("mine\n")
    assert run_cli(capsys, layered, "--csv", tmp_path, "--force")[0] == 0
    assert read_csv(tmp_path / "scalars.csv")[0][0] == "time [s]"


def test_existing_output_file_is_refused(capsys, layered, tmp_path):
    target = tmp_path / "s.csv"
    target.write_text("mine\n")
    code, _, err = run_cli(capsys, layered, "-o", target)
    assert code == 2 and "exists; use --force" in err
    assert target.read_text() == "mine\n"


# -- bad input: exit 2, one line ---------------------------------------------------------

BAD_ARGS = {
    "unknown-name": (["--csv", "{tmp}/o", "--only", "velocity"],
                     r"no observable or table 'velocity' \(available: consolidation, displacement, .*, model\)"),
    "no-protocol": (["--csv", "{tmp}/o", "--only", "protocol"], "no observable or table 'protocol'"),
    "two-tables-to-one-file": (["-o", "-", "--only", "displacement", "--only", "model"],
                               r"-o writes one table, the selection gives 2 \(displacement, model\); use --csv"),
    "json-and-stdout": (["-o", "-", "--json"], "--json and -o - would both write to stdout"),
    "dir-is-a-file": (["--csv", "{tmp}/file"], "exists and is not a directory"),
    "output-is-the-history": (["-o", "{history}", "--force"], "is the history being read"),
}


@pytest.mark.parametrize("case", BAD_ARGS)
def test_bad_arguments_exit_2_with_one_line(capsys, layered, tmp_path, case):
    args, message = BAD_ARGS[case]
    (tmp_path / "file").write_text("")
    args = [a.format(tmp=tmp_path, history=layered) for a in args]
    code, out, err = run_cli(capsys, layered, *args)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("sim export: error: ")
    assert re.search(message, err)


def test_model_of_a_yade_history_is_an_unknown_table(tmp_path):
    with open_history(write_yade_history(tmp_path / "y.h5")) as h, pytest.raises(InputError, match="'model'"):
        tables(h, ["model"])


@pytest.mark.parametrize("kind", BAD_FILES)
def test_bad_history_file_exits_2(capsys, tmp_path, kind):
    make, message = BAD_FILES[kind]
    code, out, err = run_cli(capsys, make(tmp_path), "--csv", tmp_path / "out")
    assert code == 2 and out == "" and err.count("\n") == 1
    assert re.search(message, err)
    assert not (tmp_path / "out").exists()


#: a /protocol table whose measured amplitudes are NaN (records sparser than the drive period), with its note
NOT_MEASURED = "floor_amplitude, top_amplitude not measured for every step: fewer than 2 records (every 0.5 s) ..."


def test_protocol_columns_without_values_are_left_out_and_said_why(capsys, tmp_path):
    from test_history_reader import PROTOCOL, PROTOCOL_ATTRS, add_protocol

    columns = {**PROTOCOL, "floor_amplitude": ([np.nan, np.nan], "m"), "top_amplitude": ([np.nan, np.nan], "m")}
    path = add_protocol(write_history(tmp_path / "p.h5"), columns, {**PROTOCOL_ATTRS, "amplitude_note": NOT_MEASURED})
    code, out, err = run_cli(capsys, path, "-o", "-", "--only", "protocol")
    assert code == 0 and "nan" not in out.lower()
    header, values = read_csv(out)
    assert header == ["amplitude [m]", "settlement [m]", "t_end [s]"]
    np.testing.assert_array_equal(values[1], PROTOCOL["settlement"][0])
    assert err == ("sim export: note: protocol.csv: floor_amplitude, top_amplitude left out: not measured for "
                   "every step: fewer than 2 records (every 0.5 s) ...\n")
    code, out, _ = run_cli(capsys, path, "--csv", tmp_path / "csv", "--json")
    assert code == 0 and json.loads(out)["notes"] == [err.removeprefix("sim export: note: ").strip()]


def test_a_step_whose_amplitudes_were_not_measured_is_an_empty_field_and_said_why(capsys, tmp_path):
    """No NaN on stdout: a missing value is an empty field (read back as NaN), the note says why."""
    from test_history_reader import PROTOCOL, PROTOCOL_ATTRS, add_protocol

    columns = {**PROTOCOL, "floor_amplitude": ([np.nan, 4.1e-4], "m"), "top_amplitude": ([np.nan, 6e-4], "m")}
    path = add_protocol(write_history(tmp_path / "p.h5"), columns, {**PROTOCOL_ATTRS, "amplitude_note": NOT_MEASURED})
    code, out, err = run_cli(capsys, path, "-o", "-", "--only", "protocol")
    assert code == 0 and "nan" not in out.lower()
    header = out.splitlines()[0].split(",")
    assert header[:3] == ["amplitude [m]", "floor_amplitude [m]", "top_amplitude [m]"]
    back = np.genfromtxt(io.StringIO(out), delimiter=",", skip_header=1)
    assert np.isnan(back[0, 1]) and np.isnan(back[0, 2]) and back[1, 1] == 4.1e-4 and back[1, 2] == 6e-4
    np.testing.assert_array_equal(back[:, 0], PROTOCOL["amplitude"][0])
    assert err == ("sim export: note: protocol.csv: floor_amplitude, top_amplitude missing in some steps (empty "
                   "fields): not measured for every step: fewer than 2 records (every 0.5 s) ...\n")


def test_a_damaged_record_is_an_empty_field_and_counted(capsys, tmp_path):
    t = sim_time(0.1)
    s = f_settlement(t)
    s[[3, 7]] = np.nan
    path = write_history(tmp_path / "h.h5", time=t, model=None, observables={"settlement": (s, "m")})
    code, out, err = run_cli(capsys, path, "-o", "-")
    assert code == 0 and "nan" not in out.lower()
    back = np.genfromtxt(io.StringIO(out), delimiter=",", skip_header=1)
    assert np.isnan(back[[3, 7], 1]).all() and np.isfinite(np.delete(back[:, 1], [3, 7])).all()
    assert "scalars.csv: 2 values missing (NaN: not stored) in settlement [m] (1 of 2 columns" in err
    assert "written as empty fields" in err and err.count("\n") == 1


def test_a_history_that_is_not_a_finished_run_is_said_so(capsys, layered, tmp_path):
    """An interrupted history exports (what it holds is valid) with a note that it is not a finished run;
    a complete one has no such note."""
    copy = tmp_path / "cut.h5"
    copy.write_bytes(layered.read_bytes())
    with h5py.File(copy, "a") as f:
        f.attrs["status"], f.attrs["complete"] = "interrupted", False
    code, _, err = run_cli(capsys, copy, "-o", tmp_path / "cut.csv")
    assert code == 0 and re.search(r"note: .*cut.h5: not a finished run \(status interrupted; its records end at t = ",
                                   err)
    code, _, err = run_cli(capsys, layered, "-o", tmp_path / "whole.csv")
    assert code == 0 and "not a finished run" not in err
