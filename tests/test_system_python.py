"""The environment handed to Debian's Python (YADE) cannot see the project's venv."""

import os
import subprocess
import sys

import pytest

from sim.system_python import system_python_env

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _fake_venv(tmp_path):
    venv = tmp_path / "venv"
    (venv / "bin").mkdir(parents=True)
    (venv / "pyvenv.cfg").write_text("home = /usr/bin\n")
    return venv


def test_env_drops_the_venv(tmp_path):
    venv = _fake_venv(tmp_path)
    environ = {"VIRTUAL_ENV": str(venv), "PYTHONPATH": "/somewhere", "PYTHONHOME": "/x",
               "PATH": os.pathsep.join([str(venv / "bin"), "/usr/local/bin", "/usr/bin"]), "HOME": "/root"}
    env = system_python_env(environ, OMP_NUM_THREADS=1)
    assert "VIRTUAL_ENV" not in env and "PYTHONPATH" not in env and "PYTHONHOME" not in env
    assert env["PATH"].split(os.pathsep) == ["/usr/local/bin", "/usr/bin"]
    assert env["HOME"] == "/root" and env["OMP_NUM_THREADS"] == "1" and env["PYTHONNOUSERSITE"] == "1"
    assert environ["VIRTUAL_ENV"] == str(venv)  # the caller's mapping is untouched


def test_env_drops_a_venv_on_path_without_virtual_env(tmp_path):
    venv = _fake_venv(tmp_path)
    env = system_python_env({"PATH": os.pathsep.join([str(venv / "bin"), "/usr/bin"])})
    assert env["PATH"] == "/usr/bin"


@pytest.mark.skipif(not os.path.exists("/usr/bin/python3"), reason="no system python3")
def test_system_python_sees_no_venv_site_packages():
    """Run from this (venv) interpreter, Debian's python3 gets none of its site-packages."""
    probe = "import sys, json; print(json.dumps(sys.path))"
    out = subprocess.run(["/usr/bin/python3", "-c", probe], capture_output=True, text=True, check=True,
                         env=system_python_env()).stdout
    prefix = sys.prefix if sys.prefix != sys.base_prefix else None
    if prefix is None:
        pytest.skip("the tests do not run in a virtual environment")
    assert not [p for p in __import__("json").loads(out) if p.startswith(prefix)]


def test_make_yade_runs_hides_the_venv(tmp_path):
    """validation/make_yade_runs.sh starts its runner without the venv's variables or PATH entry.

    The script runs from a copy of the tree in tmp_path (so nothing stored is touched),
    with a fake runner that logs its environment and creates the files it is asked for.
    """
    import shutil

    venv = _fake_venv(tmp_path)
    tree = tmp_path / "tree"
    (tree / "validation").mkdir(parents=True)
    shutil.copy(os.path.join(ROOT, "validation", "make_yade_runs.sh"), tree / "validation")
    shutil.copy(os.path.join(ROOT, "validation", "make_yade_runs.py"), tree / "validation")
    shutil.copytree(os.path.join(ROOT, "yade_scripts", "scenes"), tree / "yade_scripts" / "scenes")
    log = tmp_path / "env.log"
    runner = tmp_path / "runner.sh"
    runner.write_text(f"""#!/bin/sh
env >> "{log}"
echo ---- >> "{log}"
while [ $# -gt 0 ]; do
    case "$1" in --out|--history) touch "$2"; shift ;; esac
    shift
done
""")
    runner.chmod(0o755)
    env = dict(os.environ, VIRTUAL_ENV=str(venv), PYTHONPATH="/somewhere", YADE_RUNNER=str(runner),
               SIM_PYTHON=sys.executable,
               YADE_WORK=str(tmp_path / "work"),
               PATH=os.pathsep.join([str(venv / "bin"), os.environ.get("PATH", "/usr/bin")]))
    r = subprocess.run(["sh", str(tree / "validation" / "make_yade_runs.sh"), "r20"], env=env,
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    blocks = [b for b in log.read_text().split("----\n") if b.strip()]
    assert len(blocks) == 4  # deposit + three vibrations
    for block in blocks:
        names = dict(line.split("=", 1) for line in block.splitlines() if "=" in line)
        assert "VIRTUAL_ENV" not in names and "PYTHONPATH" not in names
        assert str(venv / "bin") not in names["PATH"].split(os.pathsep)
        assert names["OMP_NUM_THREADS"] == "1"
