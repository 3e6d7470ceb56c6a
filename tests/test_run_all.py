"""``validation/run_all.py --quick`` regenerates every page of the validation report.

One quick run (reduced inputs, the same pages) into a temporary folder: every page is
written, each script printed its summary line with the verdict ok and the run exits 0.
A broken report script fails here, in CI, not when someone regenerates the report. How
long the quick run takes is measured by ``validation/bench_report.py``, not asserted here
(a test that asserts a wall time fails on a loaded machine).
"""

import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "validation"))

import run_all  # noqa: E402

@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    p = subprocess.run([sys.executable, os.path.join(ROOT, "validation", "run_all.py"), "--quick", "--out", str(out)],
                       cwd=ROOT, capture_output=True, text=True, timeout=40 * 60)
    return p, out


def test_every_page_is_written_with_its_summary(quick_run):
    p, out = quick_run
    assert p.returncode == 0, p.stdout + p.stderr
    lines = p.stdout.splitlines()
    for page, _script, _quick, _timed in run_all.PAGES:
        assert (out / page).is_file()
        mine = [ln for ln in lines if ln.startswith(page + ":")]
        assert len(mine) == 1 and "[ok]" in mine[0], p.stdout
        text = (out / page).read_text()
        assert "nan" not in text.lower().split() and "Regenerate with `python3 validation/" in text
    assert lines[-1].startswith(f"run_all.py: {len(run_all.PAGES)} of {len(run_all.PAGES)} pages ok")


def test_a_failing_page_fails_the_run(tmp_path, monkeypatch, capsys):
    """A script that exits non-zero, or prints no summary, makes run_all exit 1."""
    bad = tmp_path / "bad_report.py"
    bad.write_text("import sys\nprint('bad.md: a reproduction out of tolerance [OUT OF TOLERANCE]')\nsys.exit(1)\n")
    silent = tmp_path / "silent_report.py"
    silent.write_text("raise SystemExit(0)\n")
    monkeypatch.setattr(run_all, "HERE", str(tmp_path))
    monkeypatch.setattr(run_all, "PAGES", (("bad.md", "bad_report.py", False, False),
                                           ("silent.md", "silent_report.py", False, False)))
    assert run_all.main(["--out", str(tmp_path / "out")]) == 1
    out = capsys.readouterr().out
    assert "bad.md: a reproduction out of tolerance [OUT OF TOLERANCE]" in out
    assert "silent.md: no summary line (exit 0) [FAILED]" in out
    assert "0 of 2 pages ok" in out


def test_unknown_page_is_refused(capsys):
    assert run_all.main(["--only", "nope.md"]) == 2
    assert "unknown page 'nope.md'" in capsys.readouterr().err
