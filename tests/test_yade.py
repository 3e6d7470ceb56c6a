"""YADE (DEM) cross-check scripts: a tiny deposit + short vibration, and bad arguments.

The scripts run in Debian's YADE as subprocesses (`yade -n -x yade_scripts/X.py ...`);
this module only reads the HDF5 histories they write.
"""

import json
import math
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from sim.system_python import system_python_env

pytestmark = pytest.mark.yade

if shutil.which("yade") is None:
    pytest.skip("the Debian 'yade' package is not installed (no 'yade' on PATH)",
                allow_module_level=True)

h5py = pytest.importorskip("h5py")

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCRIPTS = os.path.join(ROOT, "yade_scripts")
G = 9.81


def yade(script, *args, timeout=1800):
    env = system_python_env(OMP_NUM_THREADS=1)
    return subprocess.run(["yade", "-n", "-x", os.path.join(SCRIPTS, script), *map(str, args)],
                          check=False, capture_output=True, text=True, timeout=timeout, env=env,
                          cwd=ROOT)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """R 20 mm bin, 350 spheres (fill ~33 mm), deposit then 0.3 s at Gamma 1.5 + 0.1 s rest."""
    d = tmp_path_factory.mktemp("yade")
    pack = d / "tiny.yade.gz"
    rest = d / "tiny_rest.h5"
    vib = d / "tiny_vib.h5"
    r = yade("deposit.py", "--out", pack, "--history", rest, "--diameter", 0.04,
             "--count", 350, "--seed", 3, "--record-interval", 0.01, "--damping", 0.4,
             "--set", "dem.cloud_fraction=0.3")
    assert r.returncode == 0, r.stderr[-2000:]
    r = yade("vibrate.py", pack, "--history", vib, "--gamma", 1.5, "--frequency", 30,
             "--duration", 0.3, "--rest", 0.1, "--record-interval", 0.005)
    assert r.returncode == 0, r.stderr[-2000:]
    return rest, vib


def check_layout(f):
    assert f.attrs["format"] == "sim-history"
    assert int(f.attrs["format_version"]) == 1
    assert str(f.attrs["creator"]).startswith("yade ")
    assert "T" in str(f.attrs["created"])
    assert f.attrs["status"] == "complete"
    assert bool(f.attrs["complete"]) is True
    assert "toml" in f["scene"].attrs and "source" in f["scene"].attrs
    import tomllib
    scene = tomllib.loads(f["scene"].attrs["toml"])
    assert scene["material"]["particle_density"] == 1439.0
    for name in ("settlement", "floor_displacement", "solid_fraction", "structure_angle_mean",
                 "structure_angle_median", "surface_height"):
        g = f["observables"][name]
        assert g["step"].dtype.kind == "i" and g["step"].dtype.itemsize == 8
        assert g["time"].dtype.kind == "f" and g["time"].dtype.itemsize == 8
        assert g["value"].shape == g["time"].shape == g["step"].shape
        assert "unit" in g["value"].attrs
    units = {n: f["observables"][n]["value"].attrs["unit"] for n in f["observables"]}
    assert units["settlement"] == "m" and units["floor_displacement"] == "m"
    assert units["solid_fraction"] == "1" and units["structure_angle_mean"] == "deg"
    y = f["yade"].attrs
    for k in ("particle_count", "seed", "yade_version", "wall_time", "timestep", "young",
              "wall_per_simulated_second", "wall_per_particle_step"):
        assert k in y, k


def test_deposit_rest_state(tiny):
    rest, _ = tiny
    with h5py.File(rest, "r") as f:
        check_layout(f)
        s = f["yade/rest"].attrs
        n = int(f["yade"].attrs["particle_count"])
        assert n == 350
        assert bool(f["yade"].attrs["settled"])
        # at rest the container (floor + wall friction) carries the weight
        assert s["container_force_ratio"] == pytest.approx(1.0, abs=0.02)
        # the floor alone carries most of it (Janssen: walls take the rest)
        assert 0.8 < s["floor_force_ratio"] <= 1.02
        assert 0.5 < s["solid_fraction"] < 0.7
        assert 0.025 < s["surface_height"] < 0.045
        assert 25 < s["structure_angle_mean"] < 50
        hist = f["yade/rest/angle_histogram"][()]
        assert hist.sum() == s["contacts_sphere_sphere"]
        fab = f["yade/rest/fabric_tensor"][()]
        assert fab.shape == (3, 3) and math.isclose(fab.trace(), 1.0, rel_tol=1e-9)
        p = f["yade/rest/wall_pressure"][()]
        assert p.shape == f["yade/rest/band_center"].shape and (p >= 0).all()


def test_vibration_history(tiny):
    _, vib = tiny
    with h5py.File(vib, "r") as f:
        check_layout(f)
        o = f["observables"]
        s = o["settlement"]["value"][()]
        t = o["settlement"]["time"][()]
        assert all(math.isfinite(x) for x in s)
        assert s[0] == 0.0 and s[-1] >= 0.0
        assert (t[1:] > t[:-1]).all()
        assert t[-1] == pytest.approx(0.4, abs=0.01)
        zf = o["floor_displacement"]["value"][()]
        A = 1.5 * G / (2 * math.pi * 30) ** 2
        assert zf.min() >= -1e-6 and zf.max() <= 2 * A + 1e-6
        assert zf.max() > 1.5 * A        # the container really moved (up first, to 2A)
        assert abs(zf[-1]) < 1e-5        # and is back at rest where it started
        phi = o["solid_fraction"]["value"][()]
        assert 0.5 < phi[0] < 0.7 and 0.5 < phi[-1] < 0.7
        b, a = f["yade/before"].attrs, f["yade/after"].attrs
        assert b["container_force_ratio"] == pytest.approx(1.0, abs=0.02)
        assert a["container_force_ratio"] == pytest.approx(1.0, abs=0.02)
        assert a["surface_height"] <= b["surface_height"]
        assert f["yade"].attrs["settlement"] == pytest.approx(s[-1], abs=1e-9)


def test_relaxation_before_shaking_is_measured_apart(tiny, tmp_path):
    """--relax T: the bed rests T without local damping before the drive; the settlement is counted
    from its end (the state /yade/before), and the surface's drop during it is stored apart."""
    rest, vib = tiny
    pack = os.path.join(os.path.dirname(rest), "tiny.yade.gz")
    out = tmp_path / "relaxed.h5"
    r = yade("vibrate.py", pack, "--history", out, "--gamma", 0, "--frequency", 30, "--duration", 0.1,
             "--rest", 0.05, "--relax", 0.2, "--record-interval", 0.01)
    assert r.returncode == 0, r.stderr[-2000:]
    with h5py.File(out, "r") as f, h5py.File(vib, "r") as g:
        check_layout(f)
        y, b = f["yade"].attrs, f["yade/before"].attrs
        dt = float(y["timestep"])
        assert y["relax_duration"] == pytest.approx(0.2, abs=dt)
        # the drop is the surface before the relaxation less the surface the settlement starts from
        assert y["relax_settlement"] == pytest.approx(y["relax_surface_height_before"] - b["surface_height"],
                                                      abs=1e-12)
        # the surface before the relaxation is the packing's own, as a run without it starts from
        assert y["relax_surface_height_before"] == pytest.approx(g["yade/before"].attrs["surface_height"],
                                                                 abs=1e-6)
        assert f["observables"]["settlement"]["value"][0] == 0.0
        # without --relax nothing is relaxed
        assert g["yade"].attrs["relax_duration"] == 0.0 and g["yade"].attrs["relax_settlement"] == 0.0


def test_stiffness_of_the_tiny_packing(tiny, tmp_path):
    """A gravity step of 20 % on the tiny packing (0.05-0.1 s settle, 0.03 s up, 0.03 s back):
    the history's layout and record, the JSON line = the /yade attrs, and the container
    carrying the raised weight while loaded."""
    rest, _ = tiny
    out = tmp_path / "stiff.h5"
    step = 0.2
    r = yade("stiffness.py", rest.parent / "tiny.yade.gz", "--history", out, "--step", step,
             "--settle", 0.05, "--settle-max", 0.1, "--duration", 0.03)
    assert r.returncode == 0, r.stderr[-2000:]
    lines = [ln for ln in r.stdout.splitlines() if ln.startswith("{")]
    assert len(lines) == 1
    res = json.loads(lines[0])
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "complete" and bool(f.attrs["complete"])
        o = f["observables"]
        assert sorted(o) == ["energy_kinetic", "floor_displacement", "settlement", "surface_height"]
        t = o["surface_height"]["time"][()]
        h = o["surface_height"]["value"][()]
        assert (t[1:] > t[:-1]).all() and np.isfinite(h).all()
        assert o["floor_displacement"]["value"][()].max() == 0.0   # the container at rest
        y = f["yade"].attrs
        rec = f["yade/stiffness_record"]
        assert rec["time"] == o["settlement"]["time"]                # hard links to the pair
        g = rec["gravity"][()]
        assert g.shape == t.shape
        up = (t > y["step_up_time"] + 1e-9) & (t <= y["step_down_time"] + 1e-9)
        assert np.allclose(g[up], G * (1 + step)) and np.allclose(g[~up], G)
        for name in ("before", "loaded", "after"):
            assert name in f["yade"]
        assert y["particle_count"] == res["particle_count"] == 350
        for key in ("compression", "modulus", "fill_height", "bulk_density", "residual",
                    "coordination_number", "normal_stiffness_mean", "wall_time", "floor_share"):
            assert key in y and key in res, key
            assert res[key] is None or res[key] == pytest.approx(float(y[key]), rel=1e-12)
        assert y["gravity_step"] == step
        assert 0.05 <= y["settle_duration"] <= 0.1 + 1e-3
        assert y["step_down_time"] - y["step_up_time"] == pytest.approx(0.03, abs=1e-4)
        with h5py.File(rest, "r") as fr:           # the packing crept a little, no more
            assert y["surface_height_before"] == pytest.approx(
                fr["yade/rest"].attrs["surface_height"], abs=1e-3)
        # the frozen columns drift from the live ones only as far as the bed crept
        assert abs(y["surface_definition_gap"]) < 1e-3
        # at rest the floor and the walls together carry the weight, raised or not
        w = y["weight"]
        assert y["floor_force_before"] + y["wall_vertical_force_before"] == pytest.approx(w, rel=0.05)
        assert (y["floor_force_loaded"] + y["wall_vertical_force_loaded"]
                == pytest.approx(w * (1 + step), rel=0.05))
        assert y["floor_share"] + y["wall_share"] == pytest.approx(1.0, abs=0.25)


@pytest.mark.parametrize("script,args,needle", [
    ("deposit.py", ["--out", "x.yade.gz", "--diameter", "-0.1"], "--diameter must be in (0.005, 2] m, got -0.1"),
    ("deposit.py", ["--out", "x.yade.gz", "--set", "dem.yong=1e7"], "did you mean dem.young"),
    ("vibrate.py", ["missing.yade.gz", "--history", "v.h5"], "file not found: missing.yade.gz"),
    ("stiffness.py", ["missing.yade.gz", "--history", "s.h5"], "file not found: missing.yade.gz"),
    ("stiffness.py", ["x.yade.gz", "--history", "s.h5", "--step", "2"], "--step must be in (0, 1], got 2.0"),
    ("stiffness.py", ["x.yade.gz", "--history", "s.h5", "--record-every", "2.5"],
     "--record-every must be an integer in [1, 100000], got '2.5'"),
])
def test_bad_arguments(tmp_path, script, args, needle):
    env = system_python_env(OMP_NUM_THREADS=1)
    r = subprocess.run(["yade", "-n", "-x", os.path.join(SCRIPTS, script), *args],
                       check=False, capture_output=True, text=True, timeout=900, env=env,
                       cwd=tmp_path)
    assert r.returncode == 2
    err = [ln for ln in r.stderr.splitlines() if "error:" in ln]
    assert len(err) == 1 and needle in err[0], r.stderr
    assert "Traceback" not in r.stderr and "Traceback" not in r.stdout


@pytest.mark.skipif(not os.path.exists("/usr/bin/python3"), reason="no Debian python3")
def test_plain_python_mode_bad_argument(tmp_path):
    """The port-free way (Debian's python3 importing YADE's modules) reports the same."""
    r = subprocess.run(["/usr/bin/python3", os.path.join(SCRIPTS, "deposit.py"),
                        "--out", "x.yade.gz", "--en", "2"],
                       check=False, capture_output=True, text=True, timeout=900, cwd=tmp_path,
                       env=system_python_env())
    if "No module named" in r.stderr:
        pytest.skip("Debian's python3 cannot import YADE's modules here")
    assert r.returncode == 2
    assert "--en must be in (0, 1], got 2" in r.stderr
    assert sys.executable  # the project's python only drives the subprocess
