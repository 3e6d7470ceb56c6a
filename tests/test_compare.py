"""Tests of sim.history.compare and ``sim compare`` (exit 0 match, 1 differs, 2 bad input)."""

import json

import numpy as np
import pytest

from conftest import cli_runner
from sim.errors import InputError
from sim.history.compare import INTERP_SAFETY, compare
from test_history_reader import (BAD_FILES, N_LAYERS, cut_datasets, f_displacement, f_settlement, sim_time,
                                 write_history)

OMEGA = 2 * np.pi * 5.0  # rad/s of the sine in the fixture signals
AMPLITUDE = 1e-4  # m


def exact_interp_bound(dt, amplitude=AMPLITUDE, omega=OMEGA):
    """``dt^2/8 max|f''|`` of ``amplitude * sin(omega t)``: the linear-interpolation bound."""
    return dt**2 / 8 * amplitude * omega**2


def f_sine(t, omega=OMEGA, phase=0.0):
    return AMPLITUDE * np.sin(omega * t + phase)


run_cli = cli_runner("compare")

def run_json(capsys, *argv):
    code, out, err = run_cli(capsys, *argv, "--json")
    return code, json.loads(out)


@pytest.fixture
def pair(tmp_path):
    """Two identical histories in the full layout (shared times, 2-D observable, /model)."""
    return write_history(tmp_path / "a.h5"), write_history(tmp_path / "b.h5")


def test_identical_files_match(capsys, pair):
    code, result = run_json(capsys, *pair)
    assert code == 0
    assert result["match"] is True
    assert sorted(result["datasets"]) == ["displacement", "model/height", "model/mass", "model/stiffness", "settlement"]
    assert result["only_in_a"] == result["only_in_b"] == result["interpolated"] == []
    for entry in result["datasets"].values():
        assert (entry["max_abs"], entry["max_rel"], entry["rms"], entry["ok"]) == (0.0, 0.0, 0.0, True)
        assert entry["time_of_max"] is None


def test_json_keys(capsys, pair):
    _, result = run_json(capsys, *pair)
    assert {"match", "datasets", "only_in_a", "only_in_b", "interpolated"} <= set(result)
    assert {"max_abs", "max_rel", "rms", "ok", "time_of_max"} <= set(result["datasets"]["settlement"])


def test_perturbed_copy_differs_and_names_the_dataset(capsys, tmp_path):
    t = sim_time()
    d = f_displacement(t)
    d[300, 2] += 1e-6
    a = write_history(tmp_path / "a.h5", observables={"settlement": (f_settlement(t), "m"), "displacement": (d, "m")})
    b = write_history(tmp_path / "b.h5")
    code, out, _ = run_cli(capsys, a, b)
    assert code == 1
    assert "DIFFER in displacement" in out
    assert [line.split()[-1] for line in out.splitlines() if line.startswith("displacement")] == ["DIFFERS"]
    code, result = run_json(capsys, a, b)
    entry = result["datasets"]["displacement"]
    assert code == 1 and result["match"] is False and entry["ok"] is False
    assert entry["max_abs"] == pytest.approx(1e-6)
    assert entry["time_of_max"] == pytest.approx(0.3) and entry["layer_of_max"] == 2
    assert entry["n_differ"] == 1
    assert result["datasets"]["settlement"]["ok"] is True


B_REF = 4.0  # reference value; powers of two keep every threshold exact
#: (rtol, atol, a - b, ok): on the threshold |a - b| == atol + rtol |b| is ok, just above is not
BOUNDARIES = [
    (0.0, 2.0**-10, 2.0**-10, True),
    (0.0, 2.0**-10, 2.0**-10 + 2.0**-30, False),
    (2.0**-10, 0.0, 2.0**-8, True),
    (2.0**-10, 0.0, 2.0**-8 + 2.0**-30, False),
    (2.0**-10, 2.0**-9, 2.0**-8 + 2.0**-9, True),
    (2.0**-10, 2.0**-9, 2.0**-8 + 2.0**-9 + 2.0**-30, False),
    (2.0**-10, 2.0**-9, -(2.0**-8 + 2.0**-9), True),
    (0.0, 0.0, 0.0, True),
]


@pytest.mark.parametrize("rtol, atol, delta, ok", BOUNDARIES)
def test_tolerance_boundaries(capsys, tmp_path, rtol, atol, delta, ok):
    t = sim_time(0.01)
    b = np.full(len(t), B_REF)
    assert ((b + delta) - b == delta).all()  # the numbers really are exact
    path_a = write_history(tmp_path / "a.h5", time=t, observables={"x": (b + delta, "m")}, model=None)
    path_b = write_history(tmp_path / "b.h5", time=t, observables={"x": (b, "m")}, model=None)
    code, result = run_json(capsys, path_a, path_b, f"--rtol={rtol!r}", f"--atol={atol!r}")
    assert result["datasets"]["x"]["ok"] is ok
    assert code == (0 if ok else 1)
    assert result["datasets"]["x"]["max_rel"] == abs(delta) / B_REF


def _sampled(tmp_path, name, dt, bump=0.0, omega=OMEGA, phase=0.0):
    """A sine sampled every dt (a 1-D and a per-layer observable), optionally bumped near 0.5 s."""
    t = sim_time(1.0, dt)
    s = f_sine(t, omega, phase) + bump * np.exp(-(((t - 0.5) / 0.02) ** 2))
    layers = np.outer(s, np.arange(1, N_LAYERS + 1))
    return write_history(tmp_path / name, time=t, observables={"sine": (s, "m"), "layers": (layers, "m")})


def test_coarse_against_fine_sampling_matches_within_the_interpolation_bound(tmp_path):
    coarse, fine = _sampled(tmp_path, "coarse.h5", 1e-3), _sampled(tmp_path, "fine.h5", 2.5e-4)
    result = compare(coarse, fine, rtol=0.0, atol=0.0, resample=True)
    assert result["match"] is True
    assert result["interpolated"] == ["layers", "sine"] and "interp_error_bound" in result["note"]
    for name, scale in (("sine", 1), ("layers", N_LAYERS)):
        entry = result["datasets"][name]
        exact = scale * exact_interp_bound(1e-3)
        # the estimate of max|f''| from samples is within 1 % of the true one
        assert entry["interp_error_bound"] == pytest.approx(INTERP_SAFETY * exact, rel=1e-2)
        # the real error reaches the unsafetied bound within 1 % and never exceeds the reported one
        assert 0.99 * exact < entry["max_abs"] <= entry["interp_error_bound"]


def test_safety_factor_covers_curvature_peaks_between_samples(tmp_path):
    # 50 Hz at 1 ms, peaks half-way between samples: the sampled max|f''| is 2 % low
    omega, dt = 2 * np.pi * 50.0, 1e-3
    coarse = _sampled(tmp_path, "coarse.h5", dt, omega=omega, phase=omega * dt / 2)
    fine = _sampled(tmp_path, "fine.h5", dt / 4, omega=omega, phase=omega * dt / 2)
    result = compare(coarse, fine, rtol=0.0, atol=0.0, resample=True)
    entry = result["datasets"]["sine"]
    assert entry["interp_error_bound"] / INTERP_SAFETY < entry["max_abs"] <= entry["interp_error_bound"]
    assert entry["max_abs"] <= exact_interp_bound(dt, omega=omega)
    assert result["match"] is True


def test_fine_against_coarse_sampling_picks_samples_exactly(tmp_path):
    coarse, fine = _sampled(tmp_path, "coarse.h5", 1e-3), _sampled(tmp_path, "fine.h5", 2.5e-4)
    result = compare(fine, coarse, rtol=0.0, atol=0.0, resample=True)
    assert result["match"] is True and result["interpolated"] == []
    assert result["datasets"]["sine"]["max_abs"] == 0.0


def test_real_difference_is_detected_across_sampling_rates(tmp_path):
    bump = 10 * INTERP_SAFETY * exact_interp_bound(1e-3)
    coarse, fine = _sampled(tmp_path, "coarse.h5", 1e-3), _sampled(tmp_path, "fine.h5", 2.5e-4, bump=bump)
    result = compare(coarse, fine, rtol=0.0, atol=0.0, resample=True)
    assert result["match"] is False
    entry = result["datasets"]["sine"]
    assert entry["ok"] is False and entry["time_of_max"] == pytest.approx(0.5, abs=2e-3)
    assert entry["max_abs"] == pytest.approx(bump, rel=0.1)
    assert result["datasets"]["layers"]["layer_of_max"] == N_LAYERS - 1


def test_names_only_in_one_file_are_listed_and_do_not_differ(capsys, tmp_path):
    t = sim_time()
    a = write_history(tmp_path / "a.h5", observables={"settlement": (f_settlement(t), "m"), "velocity": (t, "m/s")})
    b = write_history(tmp_path / "b.h5", observables={"settlement": (f_settlement(t), "m"), "work_input": (t, "J")},
                      model=None)
    code, out, _ = run_cli(capsys, a, b)
    assert code == 0
    assert "only in A (not compared): model/height, model/mass, model/stiffness, velocity" in out
    assert "only in B (not compared): work_input" in out
    # the verdict itself says that the reference's work_input was not compared
    assert out.strip().splitlines()[-1].endswith("match on the 1 of B's 2 datasets that A has too (1 only in B, "
                                                 "not compared)")
    _, result = run_json(capsys, a, b)
    assert list(result["datasets"]) == ["settlement"]
    assert result["only_in_b"] == ["work_input"]


def test_yade_history_compares_on_common_observables(tmp_path):
    from test_history_reader import write_yade_history

    yade = write_yade_history(tmp_path / "yade.h5")
    result = compare(yade, write_history(tmp_path / "sim.h5"), rtol=0.0, atol=0.0, overlap=True, resample=True)
    assert list(result["datasets"]) == ["settlement"] and result["match"] is True
    assert result["only_in_a"] == ["top_displacement"]
    assert "displacement" in result["only_in_b"] and "model/mass" in result["only_in_b"]


@pytest.mark.parametrize("shape_a, shape_b, note", [
    ((60,), (30,), "shape (T,60) vs (T,30)"),
    ((), (30,), "shape (T,) vs (T,30)"),
])
def test_layer_shape_mismatch_is_reported(capsys, tmp_path, shape_a, shape_b, note):
    t = sim_time(0.1)
    a = write_history(tmp_path / "a.h5", time=t, observables={"displacement": (np.zeros(t.shape + shape_a), "m")},
                      model={"mass": (np.ones(shape_a or (1,)), "kg/m^2")})
    b = write_history(tmp_path / "b.h5", time=t, observables={"displacement": (np.zeros(t.shape + shape_b), "m")},
                      model={"mass": (np.ones(shape_b), "kg/m^2")})
    code, result = run_json(capsys, a, b)
    assert code == 1
    assert result["datasets"]["displacement"] == {"max_abs": None, "max_rel": None, "rms": None, "ok": False,
                                                  "time_of_max": None, "reason": "shape", "note": note}
    assert result["datasets"]["model/mass"]["note"] == f"shape ({shape_a[0] if shape_a else 1},) vs (30,)"
    code, out, _ = run_cli(capsys, a, b)
    assert f"  displacement: {note}" in out


def test_no_overlap_in_time_is_reported(tmp_path):
    t = sim_time(0.1)
    a = write_history(tmp_path / "a.h5", time=t, observables={"x": (f_sine(t), "m")})
    b = write_history(tmp_path / "b.h5", time=t + 10.0, observables={"x": (f_sine(t), "m")})
    entry = compare(a, b, overlap=True)["datasets"]["x"]
    assert entry["ok"] is False and entry["note"].startswith("no overlap in time")


@pytest.fixture
def killed_and_full(tmp_path):
    """A run killed at 0.399 s (400 records) and the same run complete (1 s, 1001 records)."""
    t = sim_time()
    killed = write_history(tmp_path / "killed.h5", time=t[:400],
                           observables={"x": (f_sine(t[:400]), "m")}, root={"status": "running", "complete": False})
    full = write_history(tmp_path / "full.h5", time=t, observables={"x": (f_sine(t), "m")})
    return killed, full


def test_killed_run_differs_from_the_full_run_by_its_span(capsys, killed_and_full):
    """The records both hold agree, but a run that stopped early is not the run: exit 1, both spans named."""
    result = compare(*killed_and_full, rtol=0.0, atol=0.0)
    entry = result["datasets"]["x"]
    assert result["match"] is False and entry["ok"] is False and entry["reason"] == "span"
    assert entry["note"].startswith("spans differ: A [0, 0.399] s, B [0, 1] s")
    assert entry["span_a"] == [0.0, 0.399] and entry["span_b"] == [0.0, 1.0]
    assert result["spans"] == {"a": [0.0, 0.399], "b": [0.0, 1.0]} and result["overlap_span"] is None
    code, out, _ = run_cli(capsys, *killed_and_full)
    assert code == 1
    assert out.splitlines()[-1].endswith(": DIFFER in x (span)")
    assert "  x: spans differ: A [0, 0.399] s, B [0, 1] s (--overlap compares on the common span only)" in out


def test_killed_run_compares_on_the_overlap_when_asked(capsys, killed_and_full):
    result = compare(*killed_and_full, rtol=0.0, atol=0.0, overlap=True)
    entry = result["datasets"]["x"]
    assert result["match"] is True and result["interpolated"] == [] and result["overlap"] is True
    assert entry["n_compared"] == 400 and "400 of 1001 records of B" in entry["note"]
    assert result["overlap_span"] == [0.0, 0.399]
    code, out, _ = run_cli(capsys, *killed_and_full, "--overlap")
    assert code == 0
    assert out.splitlines()[-1].endswith(": match on the overlap [0, 0.399] s only (--overlap)")


def test_two_durations_of_one_scene_differ(capsys, tmp_path):
    """A 2 s run against a 1 s run of the same scene (the same records up to 1 s): exit 1, not a match."""
    t = sim_time(2.0)
    a = write_history(tmp_path / "a.h5", time=t, observables={"settlement": (f_settlement(t), "m")}, scene=SCENE_A)
    b = write_history(tmp_path / "b.h5", time=t[:1001], observables={"settlement": (f_settlement(t[:1001]), "m")},
                      scene=SCENE_B)
    code, result = run_json(capsys, a, b)
    assert code == 1 and result["match"] is False
    assert result["datasets"]["settlement"]["reason"] == "span"


def test_other_record_counts_differ_unless_resampled(capsys, tmp_path):
    coarse, fine = _sampled(tmp_path, "coarse.h5", 1e-3), _sampled(tmp_path, "fine.h5", 2.5e-4)
    result = compare(coarse, fine)
    entry = result["datasets"]["sine"]
    assert result["match"] is False and entry["reason"] == "records"
    assert entry["note"] == ("record counts differ: A 1001 records every 0.001 s, B 4001 records every 0.00025 s "
                             "(--resample compares A at B's times)")
    assert entry["n_records_a"] == 1001 and entry["n_records_b"] == 4001
    code, out, _ = run_cli(capsys, coarse, fine)
    assert code == 1 and "DIFFER in layers (records), sine (records)" in out
    code, out, _ = run_cli(capsys, coarse, fine, "--resample")
    assert code == 0 and out.splitlines()[-1].endswith(": match with A interpolated at B's times (--resample)")


def test_same_count_at_other_times_differs_unless_resampled(tmp_path):
    t = sim_time(0.1)
    a = write_history(tmp_path / "a.h5", time=t, observables={"x": (f_sine(t), "m")}, model=None)
    shifted = t.copy()
    shifted[1:-1] -= 5e-4  # the same span and count, other times inside
    b = write_history(tmp_path / "b.h5", time=shifted, observables={"x": (f_sine(shifted), "m")}, model=None)
    entry = compare(a, b)["datasets"]["x"]
    assert entry["reason"] == "records" and entry["note"].startswith("sample times differ: A 101 records")
    assert compare(a, b, resample=True)["datasets"]["x"]["reason"] is None


@pytest.mark.parametrize("kind", ["observable", "model"])
def test_other_units_differ_and_are_not_compared_as_numbers(capsys, tmp_path, kind):
    """J against J/m^2 of equal numbers: a difference, no statistics of the numbers."""
    t = sim_time(0.1)
    energy = np.linspace(0.0, 2.0, len(t))
    a = write_history(tmp_path / "a.h5", time=t, observables={"energy_kinetic": (energy, "J")},
                      model={"mass": (np.ones(3), "kg")})
    b = write_history(tmp_path / "b.h5", time=t, observables={"energy_kinetic": (energy, "J/m^2")},
                      model={"mass": (np.ones(3), "kg/m^2")})
    name, (unit_a, unit_b) = {"observable": ("energy_kinetic", ("J", "J/m^2")),
                              "model": ("model/mass", ("kg", "kg/m^2"))}[kind]
    code, result = run_json(capsys, a, b)
    entry = result["datasets"][name]
    assert code == 1 and entry["ok"] is False and entry["reason"] == "units"
    assert entry["max_abs"] is None and entry["rms"] is None
    assert entry["note"] == f"units differ: A {unit_a}, B {unit_b}: not compared as numbers"


@pytest.mark.parametrize("nan_a, nan_b, ok", [([5], [5], True), ([5], [], False), ([], [7], False), ([5], [7], False)])
def test_nan_counts_as_a_difference_unless_at_the_same_place(tmp_path, nan_a, nan_b, ok):
    t = sim_time(0.01)
    va, vb = f_sine(t), f_sine(t)
    va[nan_a], vb[nan_b] = np.nan, np.nan
    a = write_history(tmp_path / "a.h5", time=t, observables={"x": (va, "m")}, model=None)
    b = write_history(tmp_path / "b.h5", time=t, observables={"x": (vb, "m")}, model=None)
    entry = compare(a, b)["datasets"]["x"]
    assert entry["ok"] is ok
    assert ("NaN" in entry.get("note", "")) is (not ok)
    assert entry["max_abs"] == 0.0


def test_only_restricts_the_datasets(capsys, pair):
    code, result = run_json(capsys, *pair, "--only", "settlement", "--only", "model/mass")
    assert code == 0 and sorted(result["datasets"]) == ["model/mass", "settlement"]


def test_unknown_only_name_lists_the_available_ones(capsys, pair):
    with pytest.raises(InputError, match=r"unknown dataset 'velocity' \(available: displacement, model/height"):
        compare(*pair, only=["velocity"])
    code, _, err = run_cli(capsys, *pair, "--only", "velocity")
    assert code == 2 and "unknown dataset 'velocity'" in err


@pytest.mark.parametrize("option, value, message", [
    ("--rtol", "-1", "--rtol must be >= 0, got -1"),
    ("--atol", "-0.5", "--atol must be >= 0, got -0.5"),
    ("--atol", "inf", "--atol must be finite, got inf"),
    ("--rtol", "nan", "--rtol must be finite, got nan"),
])
def test_bad_tolerance_exits_2(capsys, pair, option, value, message):
    code, out, err = run_cli(capsys, *pair, f"{option}={value}")
    assert code == 2 and out == ""
    assert err == f"sim compare: error: {message}\n"


@pytest.mark.parametrize("kind", ["missing", "text", "truncated", "future-version", "no-format"])
@pytest.mark.parametrize("side", ["a", "b"])
def test_unreadable_file_exits_2_with_one_line(capsys, tmp_path, kind, side):
    make, message = BAD_FILES[kind]
    bad, good = make(tmp_path), write_history(tmp_path / "good.h5")
    code, out, err = run_cli(capsys, *((bad, good) if side == "a" else (good, bad)))
    assert code == 2 and out == ""
    assert err.startswith(f"sim compare: error: {bad}: ") and err.count("\n") == 1
    assert "Traceback" not in err


# -- scenes: reported, never the verdict --------------------------------------------------

SCENE_A = 'name = "three-dof"\n[excitation]\namplitude = 0.00044\ntype = "sine"\n[run]\nduration = 5.0\n'
SCENE_B = 'name = "three-dof"\n[excitation]\namplitude = 0.00078\ntype = "sine"\n[run]\nduration = 2.0\n'


def test_scene_difference_is_listed_but_the_data_decide(capsys, tmp_path):
    a = write_history(tmp_path / "a.h5", scene=SCENE_A)
    b = write_history(tmp_path / "b.h5", scene=SCENE_B)
    code, out, _ = run_cli(capsys, a, b)
    assert code == 0
    assert "scene differs: excitation.amplitude 0.00044 vs 0.00078; run.duration 5 vs 2" in out.splitlines()
    code, result = run_json(capsys, a, b)
    assert code == 0 and result["match"] is True
    assert result["scene_diff"] == [{"key": "excitation.amplitude", "a": 0.00044, "b": 0.00078},
                                    {"key": "run.duration", "a": 5.0, "b": 2.0}]
    assert result["scene_note"] is None


def test_same_scene_says_nothing(capsys, pair):
    code, out, _ = run_cli(capsys, *pair)
    assert not [line for line in out.splitlines() if line.startswith("scene")]
    _, result = run_json(capsys, *pair)
    assert result["scene_diff"] == [] and result["scene_note"] is None


def test_keys_in_one_scene_only_and_values_of_other_types(capsys, tmp_path):
    a = write_history(tmp_path / "a.h5", scene='name = "a"\n[layers]\ncount = 60\n[run]\nrecord = ["velocity"]\n')
    b = write_history(tmp_path / "b.h5", scene='name = "b"\n[layers]\nthickness = 0.005\n[model]\ngravity = false\n')
    _, out, _ = run_cli(capsys, a, b)
    assert ('scene differs: name "a" vs "b"; layers.count 60 vs (absent); layers.thickness (absent) vs 0.005; '
            'model.gravity (absent) vs false; run.record ["velocity"] vs (absent)') in out
    _, result = run_json(capsys, a, b)
    assert result["scene_diff"][:2] == [{"key": "name", "a": "a", "b": "b"}, {"key": "layers.count", "a": 60, "b": None}]


def test_long_scene_values_are_shortened_in_the_text_only(capsys, tmp_path):
    text = "Ch. 4 model bin: 150 mm x 292 mm of red spring wheat (Table 4-1)"
    a = write_history(tmp_path / "a.h5", scene=f'description = "{text}"\n')
    b = write_history(tmp_path / "b.h5", scene="")
    _, out, _ = run_cli(capsys, a, b)
    assert 'scene differs: description "Ch. 4 model bin: 150 mm x 292 mm of ... vs (absent)' in out.splitlines()
    assert run_json(capsys, a, b)[1]["scene_diff"] == [{"key": "description", "a": text, "b": None}]


def test_long_scene_differences_are_cut_after_ten(capsys, tmp_path):
    keys = [f"k{i:02d}" for i in range(14)]
    a = write_history(tmp_path / "a.h5", scene="[run]\n" + "".join(f"{k} = 1\n" for k in keys))
    b = write_history(tmp_path / "b.h5", scene="[run]\n" + "".join(f"{k} = 2\n" for k in keys))
    _, out, _ = run_cli(capsys, a, b)
    line = next(line for line in out.splitlines() if line.startswith("scene differs: "))
    assert line.count(" vs ") == 10 and line.endswith("; and 4 more")
    assert len(run_json(capsys, a, b)[1]["scene_diff"]) == 14


@pytest.mark.parametrize("scene_a, scene_b, note", [
    (None, SCENE_B, "A stores no scene: scenes not compared"),
    (SCENE_A, None, "B stores no scene: scenes not compared"),
    ("name = \n", SCENE_B, "the scene stored in A is not valid TOML (Invalid value (at line 1, column 8)): "
                            "scenes not compared"),
])
def test_missing_or_unparsable_scene_is_a_note(capsys, tmp_path, scene_a, scene_b, note):
    a = write_history(tmp_path / "a.h5", scene=scene_a)
    b = write_history(tmp_path / "b.h5", scene=scene_b)
    code, out, _ = run_cli(capsys, a, b)
    assert code == 0 and f"scene: {note}" in out.splitlines()
    _, result = run_json(capsys, a, b)
    assert result["scene_diff"] == [] and result["scene_note"] == note


def test_yade_history_scene_against_a_sim_scene(capsys, tmp_path):
    """A YADE history stores its own scene (a [dem] table, other keys): listed, not an error."""
    from pathlib import Path

    yade = Path(__file__).parent.parent / "validation" / "data" / "yade" / "r20_rest.h5"
    code, out, _ = run_cli(capsys, yade, write_history(tmp_path / "sim.h5"))
    assert code in (0, 1)
    line = next(line for line in out.splitlines() if line.startswith("scene differs: "))
    assert line.startswith('scene differs: name "yade-wheat-r20" vs "three-dof"; ') and line.endswith(" more")


@pytest.mark.parametrize("side", ["a", "b"])
def test_damage_found_while_reading_values_exits_2_not_1(capsys, tmp_path, side):
    """The file opens and lists its datasets; a chunk past the end shows only when compare reads it."""
    bad = cut_datasets(tmp_path)
    good = write_history(tmp_path / "good.h5", time=sim_time(4.0))
    code, out, err = run_cli(capsys, *((bad, good) if side == "a" else (good, bad)))
    assert code == 2 and out == "" and err.count("\n") == 1
    assert err.startswith(f"sim compare: error: {bad}: damaged or truncated history: observables/")


@pytest.fixture(scope="module")
def protocol_runs(tmp_path_factory):
    """The 30 Hz steps protocol run for 10 s (3 of its 15 steps) and for 7 s (2 steps)."""
    from sim.cli.main import main

    folder = tmp_path_factory.mktemp("protocol")
    runs = {}
    for name, duration in (("long", 10), ("short", 7)):
        runs[name] = folder / f"{name}.h5"
        assert main(["run", "wheat-protocol-30hz", "--set", f"run.duration={duration}", "-o", str(runs[name]),
                     "--quiet"]) == 0
    return runs


def test_the_protocol_table_is_compared_column_by_column(capsys, tmp_path, protocol_runs):
    """A steps run's /protocol table (what Table 4-2 is read from) is compared as protocol/<column>: a copy
    whose second step's settlement was changed differs there, and only there."""
    import shutil

    import h5py

    good = protocol_runs["long"]
    changed = tmp_path / "changed.h5"
    shutil.copy(good, changed)
    with h5py.File(changed, "r+") as f:
        f["protocol/settlement"][1] += 1e-4
    code, same = run_json(capsys, str(shutil.copy(good, tmp_path / "copy.h5")), str(good))
    assert code == 0 and same["match"] and "protocol/settlement" in same["datasets"]
    code, result = run_json(capsys, str(changed), str(good))
    bad = [name for name, entry in result["datasets"].items() if not entry["ok"]]
    assert code == 1 and bad == ["protocol/settlement"]
    assert result["datasets"]["protocol/settlement"]["max_abs"] == pytest.approx(1e-4, rel=1e-9)


def test_a_shorter_protocol_differs_and_on_the_overlap_matches_on_its_steps(capsys, protocol_runs):
    """2 steps against 3: the table differs by its length; with --overlap its 2 steps are compared and match."""
    short, long = str(protocol_runs["short"]), str(protocol_runs["long"])
    code, result = run_json(capsys, short, long)
    entry = result["datasets"]["protocol/amplitude"]
    assert code == 1 and entry["reason"] == "shape" and entry["note"] == "2 steps vs 3 steps"
    code, result = run_json(capsys, short, long, "--overlap")
    entry = result["datasets"]["protocol/settlement"]
    assert code == 0 and entry["ok"] and entry["n_compared"] == 2 and "the first 2 steps" in entry["note"]
