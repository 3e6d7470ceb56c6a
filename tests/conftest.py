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
* :func:`quick_page` makes a page of the validation report once per test session, as
  ``validation/run_all.py --quick`` makes it (its script's ``main``), into the session's report
  folder: ``SIM_REPORT_DIR`` points at a temporary folder for the whole session, so no test
  writes the committed pages. ``tests/test_run_all.py`` checks the page and its summary line,
  the page's own tests the analysis behind it.
* under pytest-xdist (``--dist loadgroup``) the tests of a module that share a module-scoped
  fixture run on one worker, so that its fixture (a report's analysis, a run) is made once; a
  test marked ``quick_page(PAGE)`` (or one of a marked module that shares a module-scoped
  fixture) runs on the worker of the page's group, where :func:`quick_page` made the page
  (:func:`pytest_collection_modifyitems`). Every other test goes to whichever worker is free; the
  groups that take longest are handed out first.
"""

import contextlib
import importlib.util
import io
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter, namedtuple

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
                # a checkpoint is complete once its slot is named current (the group exists before that)
                if ("checkpoint" in f and "current" in f["checkpoint"].attrs
                        and f["observables/settlement/value"].shape[0] > 0):
                    return
        except OSError:
            pass
    raise AssertionError("no records flushed")


def make_history(path, scene="wheat-model-bin-thesis", *sets):
    """Run ``scene`` with ``--set`` values into ``path`` (quiet); return the path."""
    argv = ["run", scene, "-o", str(path), "--quiet"]
    for s in sets:
        argv += ["--set", s]
    assert main(argv) == 0
    return path


@pytest.fixture(scope="session")
def short_history(tmp_path_factory):
    """0.2 s of the default scene (complete, with a checkpoint, no per-layer records)."""
    return make_history(tmp_path_factory.mktemp("short") / "s.h5", "wheat-model-bin-thesis", "run.duration=0.2")


@pytest.fixture(scope="session")
def layered(tmp_path_factory):
    """0.2 s of the default scene recording displacement and consolidation per layer."""
    return make_history(tmp_path_factory.mktemp("layered") / "r.h5", "wheat-model-bin-thesis", "run.duration=0.2",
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


# ----------------------------------------------------------------------------- the report's pages
#: a page's script and whether it takes --quick, from validation/run_all.py's table
PAGES = {page: (script[:-3], quick) for page, script, quick, _timed in validation_script("run_all").PAGES}
#: pages made after another in the same folder, as run_all.py orders them: the performance page
#: reads the work-precision page's work_precision.json (made first, failed or not, as run_all.py does)
MADE_AFTER = {"performance.md": "work_precision.md"}

#: what :func:`quick_page` returns: the script's module, what its ``analyse`` and ``numbers`` returned
#: (their last call; None if it has no ``numbers``), the exit code of its ``main``, the lines it printed and the page it wrote
QuickPage = namedtuple("QuickPage", "module result numbers code out text")
_made = {}


def page_group(page):
    """The xdist group of the tests that share ``page``: the first page of its folder's chain."""
    while page in MADE_AFTER:
        page = MADE_AFTER[page]
    return page


def quick_page(page):
    """``page`` (e.g. ``"stability.md"``) made as ``validation/run_all.py --quick`` makes it: its script's
    ``main``, given ``--quick`` when it takes it, into ``SIM_REPORT_DIR``; made once per process (a
    failure is raised again to every later caller, not made again). Tests that call it are marked
    ``quick_page(page)`` so that they share the worker that makes it."""
    if page not in _made:
        try:
            if page in MADE_AFTER:
                with contextlib.suppress(Exception):  # its own tests report it
                    quick_page(MADE_AFTER[page])
            _made[page] = _make_page(page)
        except Exception as exc:  # noqa: BLE001 - kept for the next test that asks for the page
            _made[page] = exc
    if isinstance(_made[page], Exception):
        raise _made[page]
    return _made[page]


def _make_page(page):
    script, quick = PAGES[page]
    mod = validation_script(script)
    path = os.path.join(os.environ["SIM_REPORT_DIR"], page)
    if os.path.exists(path):
        os.remove(path)
    kept = {name: _Kept(getattr(mod, name)) for name in ("analyse", "numbers") if hasattr(mod, name)}
    out = io.StringIO()
    try:
        for name, spy in kept.items():
            setattr(mod, name, spy)
        with contextlib.redirect_stdout(out):
            code = mod.main(["--quick"]) if quick else mod.main()
    finally:
        for name, spy in kept.items():
            setattr(mod, name, spy.fn)
    with open(path) as fh:
        text = fh.read()
    numbers = kept["numbers"].value if "numbers" in kept else None
    return QuickPage(mod, kept["analyse"].value, numbers, code, out.getvalue().splitlines(), text)


class _Kept:
    """A function that keeps what it returned last (``value``)."""

    def __init__(self, fn):
        self.fn, self.value = fn, None

    def __call__(self, *args, **kwargs):
        self.value = self.fn(*args, **kwargs)
        return self.value


def pytest_configure(config):
    """The session's report folder (``SIM_REPORT_DIR``, read when a page script is first imported): a
    temporary folder of each process, removed at the end. Under xdist the groups are handed out in the
    order of :func:`pytest_collection_modifyitems`, not sorted by their number of tests."""
    folder = tempfile.mkdtemp(prefix="sim-report-")
    os.environ["SIM_REPORT_DIR"] = folder
    config.add_cleanup(lambda: shutil.rmtree(folder, ignore_errors=True))
    if hasattr(config.option, "loadscopereorder"):  # pytest-xdist >= 3.8
        config.option.loadscopereorder = False


# ----------------------------------------------------------------------------- xdist groups
#: the groups that take longest (a page's analysis and the tests on it), handed out first in this order
LONGEST = ("compaction.md", "thesis.md", "work_precision.md", "stability.md", "sweep.md")


def _shares_fixture(item):
    defs = getattr(getattr(item, "_fixtureinfo", None), "name2fixturedefs", {})
    return any(d.scope in ("module", "class", "package") for fixdefs in defs.values() for d in fixdefs)


def _group(item):
    """The item's xdist group (None: any worker)."""
    mark = item.get_closest_marker("quick_page")
    marked_itself = any(m.name == "quick_page" for m in item.own_markers)
    if mark is not None and (marked_itself or _shares_fixture(item)):
        return page_group(mark.args[0])
    return item.module.__name__ if _shares_fixture(item) else None


def pytest_collection_modifyitems(config, items):
    """Group the tests that share a page or a module-scoped fixture onto one xdist worker (see the
    module doc). xdist hands out the groups (and each other test) in the order of the items: the
    groups of :data:`LONGEST` first, then the other groups, most tests first, then the other tests as
    collected."""
    groups = [_group(item) for item in items]
    for item, group in zip(items, groups):
        if group is not None:
            item.add_marker(pytest.mark.xdist_group(group))
    count = Counter(groups)

    def rank(i):
        g = groups[i]
        if g in LONGEST:
            return 0, LONGEST.index(g), i
        return (1, -count[g], i) if g is not None else (2, 0, i)

    items[:] = [items[i] for i in sorted(range(len(items)), key=rank)]
