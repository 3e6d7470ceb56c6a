"""The controls of the DEM's own protocol (validation/data/yade/controls/, make_yade_runs.py ``controls``).

A still control is the stored protocol with no drive: its container must not move, so whatever it
settles is the bed's own. A relaxed control rests first without local damping (``vibrate.py
--relax``) and is paired with the stored run of the same packing and drive. Checked against the
stored HDF5 files themselves (read here with h5py, not through the analysis), and the finding the
compaction page draws from them: the base bed's packings collapse by themselves about as much as
they settle at the slowest drive, Gamma 0.3.
"""

import glob
import os

import numpy as np
import pytest

from conftest import validation_script

h5py = pytest.importorskip("h5py")

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CONTROLS = os.path.join(ROOT, "validation", "data", "yade", "controls")


@pytest.fixture(scope="module")
def analysis():
    return validation_script("compaction_analysis")


@pytest.fixture(scope="module")
def runs(analysis):
    return analysis.dem_runs()


@pytest.fixture(scope="module")
def controls(analysis, runs):
    found = analysis.dem_controls(runs)
    if not found:
        pytest.skip("no DEM controls stored")
    return {c["name"]: c for c in found}


def test_every_planned_control_that_is_stored_is_read(controls):
    mod = validation_script("make_yade_runs")
    stored = {os.path.basename(p)[:-3] for p in glob.glob(os.path.join(CONTROLS, "*.h5"))}
    assert stored <= set(mod.CONTROLS_BY_NAME)
    assert set(controls) == stored


def test_a_still_control_has_a_still_container(controls):
    for name, c in controls.items():
        if c["kind"] != "still":
            continue
        with h5py.File(os.path.join(ROOT, c["path"]), "r") as f:
            floor = f["observables/floor_displacement/value"][()]
            assert np.max(np.abs(floor)) < 1e-9, name
            assert float(f["yade"].attrs["relax_duration"]) == 0.0
            # what the analysis calls its settlement is the surface's drop over the run
            y = f["yade"].attrs
            assert c["final"] == pytest.approx(y["surface_height_before"] - y["surface_height_after"], abs=1e-12)


def test_a_relaxed_control_is_paired_with_the_stored_run_of_its_packing_and_drive(controls, runs):
    relaxed = [c for c in controls.values() if c["kind"] == "relaxed"]
    if not relaxed:
        pytest.skip("no relaxed controls stored")
    for c in relaxed:
        assert c["relax"] > 0.5
        if c["gamma"] == 0.0:
            assert c["stored"] is None
            continue
        stored = runs[c["stored"]]
        # the same deposit (its bin and seed) and the same drive, named as the control without its relaxation
        assert (c["name"].split("_")[0], stored["seed"]) == c["packing"]
        assert stored["frequency"] == c["frequency"] and stored["gamma"] == pytest.approx(c["gamma"])
        expected = c["name"].replace("_relax1s", "")
        assert c["stored"] in (expected, expected.replace("_seed1", ""))


def test_the_base_bed_collapses_by_itself_about_as_much_as_at_the_slowest_drive(controls, runs):
    """The known miss at Gamma 0.3 (compaction_report.KNOWN_MISSES) is the deposit's own collapse."""
    pairs = [(controls.get(f"r20_still_seed{s}"), f"r20_30hz_gamma0.3{'' if s == 1 else f'_seed{s}'}") for s in (1, 2)]
    pairs = [(c, runs[n]) for c, n in pairs if c is not None and n in runs]
    if not pairs:
        pytest.skip("the base bed's still controls are not stored")
    for still, shaken in pairs:
        assert still["final"] > 0.5 * shaken["final"], (still["name"], still["final"], shaken["final"])
        assert still["final"] / still["fill"] > validation_script("compaction_numbers").COLLAPSE_SHARE


@pytest.fixture(scope="module")
def drive(analysis, runs, controls):
    return analysis.drive_part(runs, list(controls.values()))


def test_the_drive_part_of_a_collapsing_packing_is_its_run_less_its_still_bed(analysis, runs, controls, drive):
    """Checked against the stored files: the still bed's surface drop taken off the run's, time by time, from the
    collapsed bed; a packing that stays still, or has no still control, keeps its run as stored."""
    still = {c["packing"]: c for c in controls.values() if c["kind"] == "still"}
    less = [n for n, r in drive.items() if r["target"] == "less still"]
    assert less
    for name in less:
        run, d = runs[name], drive[name]
        c = still[analysis.packing_of(name, run["seed"])]
        with h5py.File(os.path.join(ROOT, c["path"]), "r") as f:
            drop = f["yade"].attrs["surface_height_before"] - f["yade"].attrs["surface_height_after"]
            t, s = f["observables/settlement/time"][()], f["observables/settlement/value"][()]
        assert drop > analysis.COLLAPSE_SHARE * c["fill"]
        assert d["final"] == pytest.approx(run["final"] - drop, abs=1e-12)
        assert d["fill"] == pytest.approx(run["fill"] - drop, abs=1e-12)
        assert d["stored_final"] == run["final"] and d["collapse"] == pytest.approx(drop, abs=1e-12)
        # after the still run's end its collapse holds at its final value
        late = run["time"] > t[-1]
        assert np.allclose(d["settlement"][late], run["settlement"][late] - s[-1])
    # a drive's part too small to tell from the surface's noise is only ever a slow drive's
    assert all(runs[n]["gamma"] <= 1.0 for n, d in drive.items() if not d["resolved"])
    for name, d in drive.items():
        c = still.get(analysis.packing_of(name, runs[name]["seed"]))
        if d["target"] == "stored":
            assert c is None or c["final"] <= analysis.COLLAPSE_SHARE * c["fill"], name
            assert d["final"] == runs[name]["final"] and d["fill"] == runs[name]["fill"]


def test_a_relaxed_run_stands_for_its_stored_run_as_the_drive_part(controls, runs, drive):
    """From the bed after its relaxation: the relaxed file's own settlement and fill, under the stored run's name."""
    relaxed = {c["stored"]: c for c in controls.values() if c["kind"] == "relaxed" and c["stored"]}
    if not relaxed:
        pytest.skip("no relaxed controls stored")
    for name, c in relaxed.items():
        with h5py.File(os.path.join(ROOT, c["path"]), "r") as f:
            y = f["yade"].attrs
            assert drive[name]["target"] == "relaxed"
            assert drive[name]["final"] == float(y["settlement"]) and drive[name]["fill"] == float(y["surface_height_before"])
            # the relaxed bed starts lower than the stored run's by the relaxation's drop
            assert drive[name]["fill"] == pytest.approx(runs[name]["fill"] - float(y["relax_settlement"]), abs=2e-4)
        assert drive[name]["stored_final"] == runs[name]["final"] and drive[name]["groups"] == runs[name]["groups"]
