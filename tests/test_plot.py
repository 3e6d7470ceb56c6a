"""Tests of sim.history.plot and ``sim plot``: each kind of panel renders a PNG without a display.

The axes are checked on the library's Figure (line data are the history's values in
display units, labels carry units, legend entries are the file names); the CLI runs
in-process with the Agg backend.
"""

import json
import re

import matplotlib
import numpy as np
import pytest

from conftest import cli_runner
from sim.cli.main import main
from sim.cli.plot import DEFAULT_OUTPUT, split_items
from sim.errors import InputError
from sim.history.plot import MAX_MAP_RECORDS, PROFILE_COUNT, panel_spec, plot, profile_indices
from sim.history.reader import open_history
from test_export import YADE
from test_history_reader import BAD_FILES, N_LAYERS, write_history

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(autouse=True)
def no_display(monkeypatch):
    """No X display: the command must not need one."""
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)


run_cli = cli_runner("plot")

def assert_png(path):
    """A valid, non-trivial PNG: magic bytes, decodable, not one flat colour."""
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC
    assert len(data) > 10_000
    pixels = matplotlib.image.imread(path)
    assert pixels.shape[0] > 200 and pixels.shape[1] > 400
    assert pixels[..., :3].std() > 0.05


def data_axes(fig):
    """The panels of a figure (colour-bar axes left out)."""
    return [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]


def legend_texts(ax):
    return [t.get_text() for t in ax.get_legend().get_texts()]


# -- scalars ------------------------------------------------------------------------------


def test_default_panels_render_a_png(capsys, layered, tmp_path):
    out = tmp_path / "fig.png"
    code, stdout, err = run_cli(capsys, layered, "-o", out)
    assert code == 0 and stdout == ""
    assert err == f"sim plot: wrote {out} (2 panels)\n"
    assert_png(out)
    assert matplotlib.get_backend().lower() == "agg"


def test_default_scalars_in_mm_against_time(layered):
    fig = plot([layered])
    settlement, motion = data_axes(fig)
    with open_history(layered) as h:
        (line,) = settlement.get_lines()
        np.testing.assert_array_equal(line.get_xdata(), h.time("settlement"))
        np.testing.assert_array_equal(line.get_ydata(), h.value("settlement") * 1e3)
        assert (settlement.get_xlabel(), settlement.get_ylabel()) == ("time [s]", "settlement [mm]")
        assert [ln.get_label() for ln in motion.get_lines()] == ["floor_displacement", "top_displacement"]
        np.testing.assert_array_equal(motion.get_lines()[1].get_ydata(), h.value("top_displacement") * 1e3)
        assert motion.get_ylabel() == "floor_displacement, top_displacement [mm]"
        assert legend_texts(motion) == ["floor_displacement", "top_displacement"]


def test_named_panels_and_units_other_than_metres(layered):
    fig = plot([layered], ["energy_kinetic+energy_elastic", "settlement"])
    energy, settlement = data_axes(fig)
    assert energy.get_ylabel() == "energy_kinetic, energy_elastic [J/m^2]"
    with open_history(layered) as h:
        np.testing.assert_array_equal(energy.get_lines()[0].get_ydata(), h.value("energy_kinetic"))  # not scaled
    assert settlement.get_ylabel() == "settlement [mm]"


def test_name_option_gives_a_panel(capsys, layered, tmp_path):
    out = tmp_path / "s.png"
    code, _, err = run_cli(capsys, layered, "--name", "settlement", "-o", out)
    assert code == 0 and err.endswith("(1 panel)\n")
    assert_png(out)


def test_overlay_with_a_yade_history(capsys, layered, tmp_path):
    out = tmp_path / "overlay.png"
    assert run_cli(capsys, layered, YADE, "-o", out)[0] == 0
    assert_png(out)
    fig = plot([layered, YADE])
    settlement, motion = data_axes(fig)
    assert legend_texts(settlement) == ["r.h5", "r27_30hz_gamma1.5.h5"]
    with open_history(YADE) as h:
        np.testing.assert_array_equal(settlement.get_lines()[1].get_ydata(), h.value("settlement") * 1e3)
    # the YADE history has no top_displacement: left out of the default panel
    assert legend_texts(motion) == ["r.h5: floor_displacement", "r.h5: top_displacement",
                                    "r27_30hz_gamma1.5.h5: floor_displacement"]
    assert len({ln.get_color() for ln in settlement.get_lines()}) == 2


def test_named_observable_a_history_lacks_is_a_note(capsys, layered, tmp_path):
    code, _, err = run_cli(capsys, layered, YADE, "top_displacement", "-o", tmp_path / "t.png")
    assert code == 0
    assert f"sim plot: note: {YADE}: does not record 'top_displacement'\n" in err


def test_clashing_file_names_are_told_apart_by_path(layered, tmp_path):
    other = tmp_path / "r.h5"
    other.write_bytes(layered.read_bytes())
    fig = plot([layered, other], ["settlement"])
    assert legend_texts(data_axes(fig)[0]) == [str(layered), str(other)]


# -- per layer: depth-time maps and profiles ------------------------------------------------


@pytest.mark.parametrize("name", ["displacement", "consolidation"])
def test_depth_time_map(capsys, layered, tmp_path, name):
    out = tmp_path / f"{name}.png"
    assert run_cli(capsys, layered, name, "-o", out)[0] == 0
    assert_png(out)
    fig = plot([layered], [name])
    (ax,) = data_axes(fig)
    (mesh,) = ax.collections
    with open_history(layered) as h:
        value = h.value(name)
        assert len(value) <= MAX_MAP_RECORDS  # drawn whole
        np.testing.assert_array_equal(np.asarray(mesh.get_array()).reshape(value.T.shape), value.T * 1e3)
        assert ax.get_ylabel() == "height above the floor [mm]"
        y_low, y_high = ax.get_ylim()
        assert y_low < y_high and y_high >= h.model["height"].max() * 1e3  # top layer up
    assert ax.get_xlabel() == "time [s]"
    assert [c.get_label() for c in fig.axes if c.get_label() == "<colorbar>"] == ["<colorbar>"]
    assert mesh.colorbar.ax.get_ylabel() == f"{name} [mm]"


def test_map_without_model_uses_the_layer_number(tmp_path):
    path = write_history(tmp_path / "nomodel.h5", model=None)
    (ax,) = data_axes(plot([path], ["displacement"]))
    assert ax.get_ylabel() == "layer (1 = top)"
    assert ax.yaxis_inverted()
    assert ax.collections[0].get_array().size == 1001 * N_LAYERS


def test_map_of_a_long_history_draws_every_kth_record(tmp_path):
    t = np.arange(MAX_MAP_RECORDS * 2 + 1) * 1e-3
    path = write_history(tmp_path / "long.h5", time=t,
                         observables={"displacement": (np.outer(np.sin(t), np.ones(N_LAYERS)) * 1e-4, "m")})
    (ax,) = data_axes(plot([path], ["displacement"]))
    assert ax.get_title() == "long.h5 (every 3rd record)"
    assert ax.collections[0].get_array().size == len(t[::3]) * N_LAYERS


def test_profiles_at_given_times(capsys, layered, tmp_path):
    out = tmp_path / "profiles.png"
    assert run_cli(capsys, layered, "displacement", "--profiles", "--times", "0.05,0.1", "-o", out)[0] == 0
    assert_png(out)
    (ax,) = data_axes(plot([layered], ["displacement"], profiles=True, times=[0.05, 0.1]))
    with open_history(layered) as h:
        time, value, height = h.time("displacement"), h.value("displacement"), h.model["height"]
        lines = ax.get_lines()
        assert len(lines) == 2
        for line, t in zip(lines, (0.05, 0.1)):
            k = int(np.argmin(np.abs(time - t)))
            np.testing.assert_array_equal(line.get_xdata(), value[k] * 1e3)
            np.testing.assert_array_equal(line.get_ydata(), height * 1e3)
            assert line.get_label() == f"t = {time[k]:.4g} s"
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("displacement [mm]", "height above the floor [mm]")


def test_default_profiles_are_evenly_spaced(layered):
    (ax,) = data_axes(plot([layered], ["consolidation"], profiles=True))
    assert len(ax.get_lines()) == PROFILE_COUNT
    assert profile_indices(np.arange(101) * 0.01) == [0, 25, 50, 75, 100]
    assert profile_indices(np.arange(3) * 0.01) == [0, 1, 2]


def test_profiles_of_two_histories_share_a_panel(layered, tmp_path):
    other = tmp_path / "other.h5"
    other.write_bytes(layered.read_bytes())
    (ax,) = data_axes(plot([layered, other], ["displacement"], profiles=True, times=[0.1]))
    assert legend_texts(ax) == ["r.h5, t = 0.1 s", "other.h5, t = 0.1 s"]
    assert [ln.get_linestyle() for ln in ax.get_lines()] == ["-", "--"]


# -- protocol -------------------------------------------------------------------------------


def test_protocol_panel_added_when_present(capsys, protocol, tmp_path):
    out = tmp_path / "p.png"
    code, _, err = run_cli(capsys, protocol, "-o", out)
    assert code == 0 and err.endswith("(3 panels)\n")
    assert_png(out)


def test_protocol_settlement_against_amplitude(protocol):
    (ax,) = data_axes(plot([protocol], ["protocol"]))
    (line,) = ax.get_lines()
    with open_history(protocol) as h:
        table = h.protocol
        np.testing.assert_array_equal(line.get_xdata(), table.columns["amplitude"] * 1e3)
        np.testing.assert_array_equal(line.get_ydata(), table.columns["settlement"] * 1e3)
    np.testing.assert_allclose(line.get_xdata(), [0.1, 0.2], rtol=1e-15)
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("amplitude [mm]", "settlement [mm]")
    assert ax.get_xscale() == "linear"  # one octave: no log axis


def test_protocols_overlay(protocol, tmp_path):
    other = tmp_path / "p2.h5"
    other.write_bytes(protocol.read_bytes())
    (ax,) = data_axes(plot([protocol, other], ["protocol"]))
    assert legend_texts(ax) == ["p.h5", "p2.h5"]


# -- the positional-argument rule ----------------------------------------------------------


def test_histories_are_h5_names_or_existing_files(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "saved-run").write_bytes(b"")  # an existing file, any name
    items = ["a.h5", "settlement", "B.HDF5", "saved-run", "floor_displacement+top_displacement", "protocol",
             "missing.hdf5"]
    assert split_items(items) == (["a.h5", "B.HDF5", "saved-run", "missing.hdf5"],
                                  ["settlement", "floor_displacement+top_displacement", "protocol"])


def test_panel_spec():
    assert panel_spec("settlement") == ("settlement",)
    assert panel_spec("floor_displacement+top_displacement") == ("floor_displacement", "top_displacement")
    with pytest.raises(InputError, match="cannot be joined"):
        panel_spec("protocol+settlement")
    with pytest.raises(InputError, match="bad observable name"):
        panel_spec("settlement+")


def test_default_output_in_the_current_directory(capsys, layered, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, stdout, _ = run_cli(capsys, layered, "--json")
    assert code == 0
    assert DEFAULT_OUTPUT == "plot.png"
    assert_png(tmp_path / "plot.png")
    result = json.loads(stdout)
    assert result["output"] == "plot.png" and result["notes"] == []
    assert result["panels"] == [
        {"kind": "scalars", "names": ["settlement"], "histories": [str(layered)]},
        {"kind": "scalars", "names": ["floor_displacement", "top_displacement"], "histories": [str(layered)]}]


# -- writing: never over an existing file without --force ----------------------------------


def test_existing_image_is_refused_and_left_unchanged(capsys, layered, tmp_path):
    out = tmp_path / "fig.png"
    out.write_bytes(b"mine")
    code, _, err = run_cli(capsys, layered, "-o", out)
    assert code == 2 and err == f"sim plot: error: {out}: exists; use --force to overwrite\n"
    assert out.read_bytes() == b"mine"
    assert run_cli(capsys, layered, "-o", out, "--force")[0] == 0
    assert_png(out)


# -- bad input: exit 2, one line -------------------------------------------------------------

BAD_ARGS = {
    "unknown-name": (["{layered}", "velocty"],
                     r"no observable 'velocty' in .*r\.h5 \(available: consolidation, displacement, "
                     r"energy_dissipated, .*, work_input\)"),
    "per-layer-not-recorded": (["{layered}", "velocity"],
                               r"per-layer observable 'velocity' is not recorded; the scene must record it "
                               r"\(run\.record"),
    "per-layer-not-in-yade": (["{yade}", "displacement"], "the scene must record it"),
    "no-protocol": (["{layered}", "protocol"], r"no /protocol group in .*r\.h5"),
    "no-history": (["settlement", "r.h"], r"no history file given .*read as observable names: settlement, r\.h"),
    "units-differ": (["{layered}", "settlement+energy_kinetic"], r"units differ \(J/m\^2, mm\)"),
    "per-layer-joined": (["{layered}", "displacement+settlement"], "per-layer observables go one per panel"),
    "profiles-without-per-layer": (["{layered}", "--profiles"], "--profiles needs a per-layer observable"),
    "times-without-profiles": (["{layered}", "displacement", "--times", "0.1"], "--times goes with --profiles"),
    "time-outside-records": (["{layered}", "displacement", "--profiles", "--times", "5"],
                             r"time 5 s is outside the records \(0 \.\. 0\.[0-9]+ s\)"),
    "image-format": (["{layered}", "-o", "{tmp}/fig.xyz"], r"unknown image format \.xyz \(use one of .*\.png"),
    "output-is-a-history": (["{layered}", "-o", "{layered}", "--force"], "unknown image format .h5"),
    "output-is-the-history": (["{copy}", "-o", "{copy}", "--force"], "is a history being read"),
}


@pytest.mark.parametrize("case", BAD_ARGS)
def test_bad_arguments_exit_2_with_one_line(capsys, layered, tmp_path, case):
    args, message = BAD_ARGS[case]
    copy = tmp_path / "copy.png"  # a history under an image name
    copy.write_bytes(layered.read_bytes())
    args = [a.format(layered=layered, yade=YADE, tmp=tmp_path, copy=copy) for a in args]
    out = tmp_path / "bad.png"
    code, stdout, err = run_cli(capsys, *args, *([] if "-o" in args else ["-o", out]))
    assert code == 2 and stdout == ""
    assert err.count("\n") == 1 and err.startswith("sim plot: error: ")
    assert re.search(message, err), err
    assert not out.exists()
    assert copy.read_bytes() == layered.read_bytes()


def test_bad_times_value_is_an_argparse_error(capsys, layered):
    with pytest.raises(SystemExit) as info:
        main(["plot", str(layered), "displacement", "--profiles", "--times", "0.1,x"])
    assert info.value.code == 2
    assert "expected seconds separated by commas" in capsys.readouterr().err


@pytest.mark.parametrize("kind", BAD_FILES)
def test_bad_history_file_exits_2(capsys, tmp_path, kind):
    make, message = BAD_FILES[kind]
    code, _, err = run_cli(capsys, make(tmp_path), "-o", tmp_path / "f.png")
    assert code == 2 and err.count("\n") == 1
    assert re.search(message, err)
    assert not (tmp_path / "f.png").exists()


@pytest.mark.parametrize("n, text", [(1, "1st"), (2, "2nd"), (3, "3rd"), (4, "4th"), (11, "11th"), (12, "12th"),
                                     (13, "13th"), (21, "21st"), (22, "22nd"), (101, "101st"), (112, "112th")])
def test_ordinal(n, text):
    from sim.history.plot import ordinal

    assert ordinal(n) == text


def test_every_second_record_is_said_so(tmp_path):
    t = np.arange(MAX_MAP_RECORDS + 2) * 1e-3
    path = write_history(tmp_path / "long.h5", time=t,
                         observables={"displacement": (np.outer(np.sin(t), np.ones(N_LAYERS)) * 1e-4, "m")})
    (ax,) = data_axes(plot([path], ["displacement"]))
    assert ax.get_title() == "long.h5 (every 2nd record)"


def test_time_series_figure_is_titled_with_the_scene_names(tmp_path):
    a = write_history(tmp_path / "a.h5", scene='name = "wheat-model-bin-thesis"\n')
    b = write_history(tmp_path / "b.h5", scene='name = "hao-bin"\n')
    nameless = write_history(tmp_path / "c.h5", scene=None)
    assert plot(str(a))._suptitle.get_text() == "wheat-model-bin-thesis"
    assert plot([a, b, a, nameless])._suptitle.get_text() == "wheat-model-bin-thesis, hao-bin, c.h5"


def test_every_axis_of_a_history_figure_has_a_unit_or_is_a_count(tmp_path, layered):
    for fig in (plot([layered]), plot([layered], ["displacement"]), plot([layered], ["consolidation"], profiles=True)):
        for ax in fig.axes:
            for label in (ax.get_xlabel(), ax.get_ylabel()):
                assert label == "" or label.endswith("]") or label == "layer (1 = top)", label
