"""Regenerate the whole validation report: every page, one summary line each.

    python3 validation/run_all.py            # validation/report/ (the committed pages), ~15 min
    python3 validation/run_all.py --quick    # reduced inputs, same pages, into validation/report-quick/
    python3 validation/run_all.py --out DIR  # another folder
    python3 validation/run_all.py --only thesis.md,stability.md

Each page is made by its own script (a fresh process, so that one page's compiled
kernels or memory do not bend another's timings), given ``--quick`` when asked and when
the script takes it, with ``SIM_REPORT_DIR`` pointing at the output folder. A script
prints, as its last line, ``page: what it shows [ok]`` (``report_template.summary_line``)
and exits non-zero when a reproduction falls outside the tolerance its row states; this
prints those lines and exits 1 if any page failed, its script crashed or it printed no
summary. The pages that measure time (work-precision, performance) run alone; the others
two at a time. Work-precision runs before performance, which shows its ratios.

A quick run writes to ``validation/report-quick/`` by default (not committed), so that it
never replaces the full pages.
"""

import argparse
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

#: (page, script, takes --quick, measures time: runs alone), in the order they run
PAGES = (
    ("work_precision.md", "work_precision.py", True, True),
    ("thesis.md", "thesis_report.py", True, False),
    ("stability.md", "stability_report.py", True, False),
    ("steady_modes.md", "steady_report.py", True, False),
    ("thesis_physics.md", "protocol_report.py", True, False),
    ("pressure.md", "pressure_report.py", False, False),
    ("yade.md", "yade_crosscheck.py", False, False),
    ("compaction.md", "compaction_report.py", True, False),
    ("wheat_bin.md", "wheat_report.py", True, False),
    ("arch.md", "arch_report.py", False, False),
    ("above.md", "above_report.py", False, False),
    ("sweep.md", "sweep_report.py", True, True),
    ("performance.md", "performance_report.py", True, True),
)
#: parallel scripts for the pages that do not measure time (the machine's cores, at most 2)
WORKERS = max(1, min(2, os.cpu_count() or 1))


def run_page(page, script, quick, out):
    """(page, exit code, summary line, wall s, stderr tail) of one script."""
    cmd = [sys.executable, os.path.join(HERE, script)] + (["--quick"] if quick else [])
    env = dict(os.environ, SIM_REPORT_DIR=out, MPLBACKEND="Agg")
    t0 = time.perf_counter()
    p = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith(page + ":")]
    summary = lines[-1] if lines else None
    tail = " | ".join(p.stderr.strip().splitlines()[-3:])
    return page, p.returncode, summary, wall, tail


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="reduced inputs (each page's --quick), about 2 minutes")
    ap.add_argument("--out", help="output folder (default validation/report, or validation/report-quick with "
                                  "--quick)")
    ap.add_argument("--only", help="comma-separated pages to make (e.g. thesis.md,stability.md)")
    args = ap.parse_args(argv)
    out = os.path.abspath(args.out or os.path.join(HERE, "report-quick" if args.quick else "report"))
    pages = PAGES
    if args.only:
        wanted = [w.strip() for w in args.only.split(",") if w.strip()]
        known = {p[0] for p in PAGES}
        bad = [w for w in wanted if w not in known]
        if bad:
            print(f"run_all.py: --only: unknown page {bad[0]!r}; pages: {', '.join(sorted(known))}", file=sys.stderr)
            return 2
        pages = tuple(p for p in PAGES if p[0] in wanted)
    os.makedirs(os.path.join(out, "figures"), exist_ok=True)
    t0 = time.perf_counter()
    results = {}

    def go(p):
        return run_page(p[0], p[1], args.quick and p[2], out)

    timed_first = [p for p in pages if p[3] and p[0] == "work_precision.md"]
    shared = [p for p in pages if not p[3]]
    timed_last = [p for p in pages if p[3] and p[0] != "work_precision.md"]
    for p in timed_first:
        results[p[0]] = go(p)
        _report(results[p[0]])
    with ThreadPoolExecutor(WORKERS) as pool:
        for r in pool.map(go, shared):
            results[r[0]] = r
            _report(r)
    for p in timed_last:
        results[p[0]] = go(p)
        _report(results[p[0]])
    failed = [r for r in results.values() if r[1] != 0 or r[2] is None or not r[2].endswith("[ok]")]
    total = time.perf_counter() - t0
    print(f"run_all.py: {len(results) - len(failed)} of {len(results)} pages ok in {total:.0f} s "
          f"({'quick' if args.quick else 'full'}), written to {os.path.relpath(out, ROOT)}")
    return 1 if failed else 0


def _report(r):
    page, code, summary, wall, tail = r
    if summary is None:
        summary = f"{page}: no summary line (exit {code}){': ' + tail if tail else ''} [FAILED]"
    elif code != 0 and summary.endswith("[ok]"):
        summary += f" (exit {code})"
    print(f"{summary}  ({wall:.0f} s)", flush=True)


if __name__ == "__main__":
    sys.exit(main())
