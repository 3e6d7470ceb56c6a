"""Helpers and fixtures shared by the test modules.

* :func:`cli_runner` runs one ``sim`` subcommand in-process: ``run_cli = cli_runner("info")``
  then ``code, out, err = run_cli(capsys, path, "--json")``.
* :func:`one_error_line` asserts that stderr holds exactly one line and no traceback.
* :func:`wait_for_records` waits for a running ``sim run`` to flush.
* the fixture ``h5_modes`` records the mode of every ``h5py.File`` open (a read must be "r").
* :func:`validation_script` imports a script of ``validation/`` as a module (the reports).
* :func:`make_history` writes a real history with ``sim run``; the session fixtures
  ``short_history``, ``layered`` (per-layer records) and ``protocol`` (amplitude steps)
  are made once per test session (per worker under pytest-xdist; treat them as read-only).
* under pytest-xdist (``--dist loadgroup``) the tests of a module that share a module-scoped
  fixture run on one worker, so that its fixture (a report's analysis, a run) is made once
  (:func:`pytest_collection_modifyitems`); every other test goes to whichever worker is free.
"""

import importlib.util
import os
import re
import signal
import subprocess
import sys
import time

import h5py
import pytest

from sim.cli.main import main


VALIDATION = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "validation")


def validation_script(name):
    """The script ``validation/<name>.py`` imported as a module (its folder goes on sys.path)."""
    spec = importlib.util.spec_from_file_location(f"validation_{name}", os.path.join(VALIDATION, name + ".py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def cli_runner(command):
    """A function ``(capsys, *argv) -> (exit code, stdout, stderr)`` running ``sim <command>``."""

    def run(capsys, *argv):
        code = main([command, *map(str, argv)])
        out, err = capsys.readouterr()
        return code, out, err

    run.__doc__ = f"Run ``sim {command}`` in-process; return (exit code, stdout, stderr)."
    return run


#: progress lines a long command prints every few seconds of wall time (sim fit): how many appear
#: depends on the machine's load, so the one-line checks leave them out
PROGRESS_LINE = re.compile(r"^sim fit: \d+ model runs, \d+ s: cost ")


def one_error_line(err):
    """The only line of ``err`` besides progress lines; fails if there are more, none, or a traceback."""
    lines = [line for line in err.strip().splitlines() if line and not PROGRESS_LINE.match(line)]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def sim_process(args, env=None, **kwargs):
    """``python -m sim.cli.main ARGS`` started in the background, pipes as text, taking Ctrl-C as a
    terminal gives it: a process started from a non-interactive shell's background job, or from a
    pytest-xdist worker, inherits SIGINT ignored (then Python never raises KeyboardInterrupt)."""
    return subprocess.Popen([sys.executable, "-m", "sim.cli.main", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL), **kwargs)


def wait_for_records(path, timeout=900):
    """Wait until a running ``sim run`` has flushed records and a checkpoint to ``path``."""
    t0 = time.time()
    while time.time() - t0 < timeout:
        time.sleep(0.3)
        try:
            # the running writer holds the HDF5 file lock; read without taking it
            with h5py.File(path, "r", locking=False) as f:
                if "checkpoint" in f and f["observables/settlement/value"].shape[0] > 0:
                    return
        except OSError:
            pass
    raise AssertionError("no records flushed")


def make_history(path, scene="wheat-model-bin", *sets):
    """Run ``scene`` with ``--set`` values into ``path`` (quiet); return the path."""
    argv = ["run", scene, "-o", str(path), "--quiet"]
    for s in sets:
        argv += ["--set", s]
    assert main(argv) == 0
    return path


@pytest.fixture(scope="session")
def short_history(tmp_path_factory):
    """0.2 s of the default scene (complete, with a checkpoint, no per-layer records)."""
    return make_history(tmp_path_factory.mktemp("short") / "s.h5", "wheat-model-bin", "run.duration=0.2")


@pytest.fixture(scope="session")
def layered(tmp_path_factory):
    """0.2 s of the default scene recording displacement and consolidation per layer."""
    return make_history(tmp_path_factory.mktemp("layered") / "r.h5", "wheat-model-bin", "run.duration=0.2",
                        'run.record=["displacement", "consolidation"]')


@pytest.fixture(scope="session")
def protocol(tmp_path_factory):
    """A two-step protocol (0.1 and 0.2 mm, 0.1 s ramp + 0.1 s hold each): /protocol has two rows."""
    return make_history(tmp_path_factory.mktemp("protocol") / "p.h5", "wheat-protocol-30hz",
                        "excitation.amplitudes=[1e-4, 2e-4]", "excitation.hold=0.1", "run.duration=0.4")


@pytest.fixture
def h5_modes(monkeypatch):
    """The modes in which h5py.File opens each file during the test: real path -> list of modes.

    Reading a history must never open it for writing; running as root, mode 0444 alone
    would not show a write.
    """
    opened = {}
    original = h5py.File.__init__

    def spy(self, name, mode="r", *args, **kwargs):
        if isinstance(name, (str, os.PathLike)):
            opened.setdefault(os.path.realpath(name), []).append(mode)
        original(self, name, mode, *args, **kwargs)

    monkeypatch.setattr(h5py.File, "__init__", spy)
    return opened


def pytest_collection_modifyitems(config, items):
    """Group each module whose tests share a module-scoped fixture onto one xdist worker."""
    for item in items:
        defs = getattr(getattr(item, "_fixtureinfo", None), "name2fixturedefs", {})
        if any(d.scope in ("module", "class", "package") for fixdefs in defs.values() for d in fixdefs):
            item.add_marker(pytest.mark.xdist_group(item.module.__name__))
