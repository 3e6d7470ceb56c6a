"""``validation/run_all.py --quick`` regenerates every page of the validation report.

Every page is made once per test session, as the quick run makes it, and checked here: written,
its summary line printed once with the verdict ok, no ``nan``, its command stated. The pages that
other tests also check (their analyses) are made in-process by their script's ``main`` with
``--quick`` (``conftest.quick_page``), each on the worker of its page; the others (pressure, YADE)
by the driver itself, in fresh processes, as a user runs it. The driver's own logic (the order of
the pages, the timed ones alone, ``--quick`` and the output folder handed to each script, the
count, a failing or silent or crashing page failing the run) is checked on stand-in scripts. A
broken report script fails here, in CI, not when someone regenerates the report. How long the
quick run takes is measured by ``validation/bench_report.py``, not asserted here (a test that
asserts a wall time fails on a loaded machine).
"""

import os
import re
import subprocess
import sys

import pytest

from conftest import PAGES, quick_page

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "validation"))

import run_all  # noqa: E402

#: the pages no other test makes: made here by the driver, in fresh processes
DRIVEN = ("pressure.md", "yade.md")
#: the pages made in-process, shared with their own tests
SHARED = [pytest.param(page, marks=pytest.mark.quick_page(page)) for page in PAGES if page not in DRIVEN]


def check_page(page, code, lines, text):
    """A page written, its one summary line ok, no nan, its command stated."""
    assert code == 0, "\n".join(lines[-5:])
    mine = [ln for ln in lines if ln.startswith(page + ":")]
    # the verdict last, as run_all.py counts it (it prints the script's wall time after it)
    assert len(mine) == 1 and re.search(r"\[ok\](?:  \(\d+ s\))?$", mine[0]), lines[-5:]
    assert "nan" not in text.lower().split() and "Regenerate with `python3 validation/" in text


def test_every_page_is_made_once():
    """Each page of the table is made here by the driver or shared, not both; each has its script."""
    assert len(PAGES) == len(run_all.PAGES) and set(DRIVEN) < set(PAGES)
    for _page, script, _quick, _timed in run_all.PAGES:
        assert os.path.isfile(os.path.join(ROOT, "validation", script))


@pytest.mark.parametrize("page", SHARED)
def test_a_shared_page_is_written_with_its_summary(page):
    made = quick_page(page)
    check_page(page, made.code, made.out, made.text)
    # its last line is the summary line (run_all.py takes the last one)
    assert made.out[-1].startswith(page + ":")


def test_the_driven_pages_are_written_with_their_summary(tmp_path):
    out = tmp_path / "report"
    p = subprocess.run([sys.executable, os.path.join(ROOT, "validation", "run_all.py"), "--quick", "--only",
                        ",".join(DRIVEN), "--out", str(out)], cwd=ROOT, capture_output=True, text=True,
                       timeout=40 * 60)
    lines = p.stdout.splitlines()
    for page in DRIVEN:
        check_page(page, p.returncode, lines, (out / page).read_text())
    assert lines[-1].startswith(f"run_all.py: {len(DRIVEN)} of {len(DRIVEN)} pages ok")


# ----------------------------------------------------------------------------- the driver, on stand-ins
STAND_IN = """import os, sys, time
log = os.environ["STAND_IN_LOG"]
def note(what):
    with open(log, "a") as fh:
        fh.write(what + "\\n")
note("start {page} " + " ".join(sys.argv[1:]) + " | " + os.environ["SIM_REPORT_DIR"] + " | "
     + os.environ.get("MPLBACKEND", "") + " | " + os.getcwd())
time.sleep(0.05)
with open(os.path.join(os.environ["SIM_REPORT_DIR"], "{page}"), "w") as fh:
    fh.write("# {page}\\n")
note("end {page}")
print("{page}: a stand-in [ok]")
"""


@pytest.fixture
def stand_ins(tmp_path, monkeypatch):
    """A stand-in script for each page of the table (writes its page, logs its start and end); -> log path."""
    for page, script, _quick, _timed in run_all.PAGES:
        (tmp_path / script).write_text(STAND_IN.format(page=page))
    log = tmp_path / "log"
    monkeypatch.setattr(run_all, "HERE", str(tmp_path))
    monkeypatch.setenv("STAND_IN_LOG", str(log))
    return log


def test_every_page_runs_once_in_order(stand_ins, tmp_path, capsys):
    out = tmp_path / "out"
    assert run_all.main(["--quick", "--out", str(out)]) == 0
    printed = capsys.readouterr().out.splitlines()
    n = len(run_all.PAGES)
    assert printed[-1].startswith(f"run_all.py: {n} of {n} pages ok")
    assert printed[-1].endswith(f"(quick), written to {os.path.relpath(out, ROOT)}")
    log = stand_ins.read_text().splitlines()
    starts = [ln.split()[1] for ln in log if ln.startswith("start ")]
    assert sorted(starts) == sorted(p[0] for p in run_all.PAGES)
    for page, _script, quick, timed in run_all.PAGES:
        assert sum(ln.startswith(page + ": a stand-in [ok]") for ln in printed) == 1
        assert (out / page).is_file()
        start = next(ln for ln in log if ln.startswith(f"start {page} "))
        argv, folder, backend, cwd = (part.strip() for part in start.split(" ", 2)[2].split("|"))
        # --quick only to a script that takes it; the output folder, a backend without a display, the root
        assert argv == ("--quick" if quick else "") and folder == str(out) and backend == "Agg" and cwd == ROOT
        if timed:  # alone: nothing starts or ends between its start and its end
            i = log.index(start)
            assert log[i + 1] == f"end {page}", log
    # work-precision first (performance shows its ratios), performance last
    assert starts[0] == "work_precision.md" and starts[-1] == "performance.md"
    shared = [p[0] for p in run_all.PAGES if not p[3]]
    assert set(starts[1:1 + len(shared)]) == set(shared)


def test_only_runs_the_pages_named(stand_ins, tmp_path, capsys):
    assert run_all.main(["--only", "stability.md, thesis.md", "--out", str(tmp_path / "out")]) == 0
    assert sorted(ln.split()[1] for ln in stand_ins.read_text().splitlines() if ln.startswith("start ")) == [
        "stability.md", "thesis.md"]
    assert "2 of 2 pages ok" in capsys.readouterr().out
    assert sorted(os.listdir(tmp_path / "out")) == ["figures", "stability.md", "thesis.md"]


def test_a_failing_page_fails_the_run(tmp_path, monkeypatch, capsys):
    """A script that exits non-zero, prints no summary or crashes makes run_all exit 1."""
    bad = tmp_path / "bad_report.py"
    bad.write_text("import sys\nprint('bad.md: a reproduction out of tolerance [OUT OF TOLERANCE]')\nsys.exit(1)\n")
    silent = tmp_path / "silent_report.py"
    silent.write_text("raise SystemExit(0)\n")
    crash = tmp_path / "crash_report.py"
    crash.write_text("raise ValueError('no such run')\n")
    late = tmp_path / "late_report.py"
    late.write_text("import sys\nprint('late.md: all rows within tolerance [ok]')\nsys.exit(3)\n")
    monkeypatch.setattr(run_all, "HERE", str(tmp_path))
    monkeypatch.setattr(run_all, "PAGES", (("bad.md", "bad_report.py", False, False),
                                           ("silent.md", "silent_report.py", False, False),
                                           ("crash.md", "crash_report.py", False, False),
                                           ("late.md", "late_report.py", False, False)))
    assert run_all.main(["--out", str(tmp_path / "out")]) == 1
    out = capsys.readouterr().out
    assert "bad.md: a reproduction out of tolerance [OUT OF TOLERANCE]" in out
    assert "silent.md: no summary line (exit 0) [FAILED]" in out
    assert re.search(r"crash\.md: no summary line \(exit 1\): .*ValueError: no such run \[FAILED\]", out)
    assert "late.md: all rows within tolerance [ok] (exit 3)" in out
    assert "0 of 4 pages ok" in out


def test_unknown_page_is_refused(capsys):
    assert run_all.main(["--only", "nope.md"]) == 2
    assert "unknown page 'nope.md'" in capsys.readouterr().err
