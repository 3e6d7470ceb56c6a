"""The stability page's numbers and templates: the verdict, the table, the boundary chains."""

from report_template import (COMMON_ITEMS, HEADER, HEADER_ITEMS, Templates, each, not_numbers,
                             optional, provenance, table)
from sim.api import NumericalError, SimError
from stability_cases import (BISECT_STEPS, BOUNDARY_STEPS, COMMAND, CONTACT_TOL, CUTOFF_F, LIMIT_TOL, PAIRS_TOL,
                             RESPONSE_TOL, ROUND_OFF)


def _note(row):
    if row["verdict"] in ("refused", "failed") or (row["verdict"] == "silent" and row["message"]):
        return each([{"message": row["message"].replace("|", "\\|")}], "message")
    note = row["note"]
    if isinstance(note, dict) and "opened" in note:
        return each([note], "flies" if note["flies"] else "stays")
    if isinstance(note, dict) and "peak" in note:
        return each([note], "peak")
    return each([{}], "empty")


def _summary(rows):
    k = sum(r["verdict"] == "stable" for r in rows)
    j = sum(r["verdict"] in ("refused", "failed") for r in rows)
    s = sum(r["verdict"] == "silent" for r in rows)
    return k, j, s


def ok(res):
    """No silent failure, every row as expected, the predicted limit observed on every chain."""
    return (all(r["as_expected"] for r in res["rows"]) and _summary(res["rows"])[2] == 0
            and all(c["match"] for c in res["chains"]) and res["subprocess"]["same"])


def summary_text(res):
    k, j, s = _summary(res["rows"])
    return f"{len(res['rows'])} cases: {k} stable, {j} refused with a clear message (exit 2/3), {s} silent failures"


def numbers(res):
    """Every number (and choice of words) the page states."""
    rows = res["rows"]
    k, j, s = _summary(rows)
    unexpected = [r for r in rows if not r["as_expected"]]
    N = provenance(COMMAND, res["quick"])
    N.update({
        "n_cases": len(rows), "n_stable": k, "n_refused": j, "n_silent": s,
        "verdict": each([{"n": len(unexpected), "labels": "; ".join(r["label"] for r in unexpected)}],
                        "all_expected" if not unexpected and s == 0 else "not_expected"),
        "chains": each(({"name": c["name"], "w_exact": c["w_exact"], "dt_exact": 2 / c["w_exact"],
                         "w_gersh": c["w_gersh"], "dt_gersh": 2 / c["w_gersh"],
                         "gersh_ratio": c["w_exact"] / c["w_gersh"],
                         "stable": ", ".join(f"{f:g}" for f in c["stable_factors"]) or "none",
                         "unstable": ", ".join(f"{f:g}" for f in c["unstable_factors"]) or "none",
                         "refused": each([{"n": len(c["refused_factors"])}], "refused_some" if c["refused_factors"]
                                         else "refused_none"),
                         "lo": c["observed"][0], "hi": c["observed"][1],
                         "match": each([{}], "match" if c["match"] else "no_match")} for c in res["chains"]), "chain"),
        "bisect_steps": BISECT_STEPS, "boundary_steps": BOUNDARY_STEPS,
        "rows": each(({"group": r["group"], "label": r["label"], "stable": "yes" if r["stable"] else "no",
                       "exit": optional(r["exit"], "int"), "words": r["words"], "error": optional(r["error"], "error"),
                       "tol": each([{"v": r["tol"]}], "tol"), "dt": optional(r["dt"], "dt"),
                       "ratio": optional(r["ratio"], "ratio"), "steps": optional(r["steps"], "int"), "wall": r["wall"],
                       "note": _note(r), "verdict": r["verdict"]} for r in rows), "row"),
        "cutoff": res["cutoff"], "cutoff_drive": CUTOFF_F,
        "round_off": ROUND_OFF, "contact_tol": CONTACT_TOL, "response_tol": RESPONSE_TOL, "pairs_tol": PAIRS_TOL,
        "sub_command": res["subprocess"]["command"], "sub_code": res["subprocess"]["code"],
        "sub_message": res["subprocess"]["message"],
        "sub_same": each([{}], "same" if res["subprocess"]["same"] else "different"),
        "wall_total": res["wall"], "limit_tol": LIMIT_TOL,
        "exit_done": 0, "exit_input": SimError.exit_code, "exit_numerical": NumericalError.exit_code,
    })
    return N


REPORT = [
    "# Stability and failure modes",
    HEADER,
    "Each row is a `sim run` (or `sim steady`) command line run through the console script's entry point "
    "(`sim.cli.main.main`) in this process: its exit code ({exit_done:d} done, {exit_input:d} bad input, "
    "{exit_numerical:d} numerical failure), its one-line message, its `--json` summary and its history. Stable: the "
    "command completed, every recorded value is finite and the error against the row's reference is within the "
    "row's tolerance. A case that cannot be computed must end in exit {exit_input:d} or {exit_numerical:d} with a "
    "message (the last column). Silent failure: exit {exit_done:d} with a non-finite value in the output or an "
    "error beyond the tolerance, a traceback, another exit code, or a failure without a message. "
    "Tolerances: energy balance {round_off:.0e} of the largest energy for linear springs (round-off) and "
    "{contact_tol:.2g} with unilateral contact (O(h^2) at each contact change, `sim/core/kernel.py`); frequency "
    "response {response_tol:.0e} of the largest amplitude (the integrator's error at the default steps per period, "
    "`work_precision.md`); recurrence against banded {pairs_tol:.0e}; nothing may move where nothing drives "
    "(exactly zero). Wall time: of the command, kernel compilation aside.",
    "**{n_cases:d} cases: {n_stable:d} stable, {n_refused:d} refused with a clear message (exit {exit_input:d} or "
    "{exit_numerical:d}), "
    "{n_silent:d} silent failures.** {verdict}",
    "## The dt/dt_crit boundary",
    "Runs of {boundary_steps:d} steps with `run.dt` at each factor of the predicted limit 2 / w_max, w_max from "
    "`scipy.linalg.eigh` of the chain's M^-1 K; a factor the package refuses (its `dt_limit` is 2 / the "
    "Gershgorin bound of w_max, conservative) is a row with exit {exit_input:d}, then run again with "
    "`--allow-unstable`. The observed limit is bracketed by bisection (runs of {bisect_steps:d} steps, "
    "`sim.run(..., allow_unstable=True)`); it matches the predicted one when the bracket lies within "
    "{limit_tol:.0e} of it, the runs at the factor just below the limit are stable and one above it blows up.",
    "{chains}",
    "## The table",
    table(("group", "case", "stable", "exit", "check", "error", "tolerance", "dt (s)", "dt / exact limit", "steps",
           "wall (s)", "message or note"), "{rows}"),
    "Above the cut-off ({cutoff:.1f} Hz for the model bin) the layer equations' solutions grow or decay "
    "geometrically with depth: a floor drive at {cutoff_drive:g} Hz is an evanescent response the integrator "
    "follows; a prescribed top needs the growing solution, and its floor amplitude is refused as `sim steady` "
    "refuses it. A floor amplitude below the resolution of the spring forces (the static preload carried to "
    "float64 precision) is refused too: such a drive would leave every layer exactly at rest.",
    "The console script in a subprocess gives the same for the first row that ends in exit {exit_numerical:d}: "
    "`{sub_command} ...` exits "
    "{sub_code:d} with \"{sub_message}\", no traceback ({sub_same}). All cases: {wall_total:.0f} s of wall time.",
]
ITEMS = dict(HEADER_ITEMS, **COMMON_ITEMS, **{
    "chain": "* {name}: exact w_max {w_exact:.6g} rad/s, predicted limit {dt_exact:.6g} s; the Gershgorin bound "
             "{w_gersh:.6g} rad/s gives {dt_gersh:.6g} s ({gersh_ratio:.4f} of the exact limit){refused}. Observed: "
             "stable at {stable} x, blown up (exit {exit_numerical:d}) at {unstable} x the exact limit; bisection: "
             "stable at "
             "{lo:.6f} x, blown up at {hi:.6f} x. {match}",
    "refused_some": ", so without `--allow-unstable` the package refuses {n:d} of the factors",
    "refused_none": "",
    "match": "The observed limit is the predicted one.",
    "no_match": "The observed limit is NOT the predicted one.",
    "all_expected": "Every row ends as expected: stable, or a clear message where the case cannot be computed.",
    "not_expected": "{n:d} rows NOT as expected: {labels}.",
    "row": "| {group} | {label} | {stable} | {exit} | {words} | {error} | {tol} | {dt} | {ratio} | {steps} | "
           "{wall:.2f} | {note} |",
    "int": "{v:d}",
    "error": "{v:.1e}",
    "tol": "{v:.2g}",
    "dt": "{v:.3g}",
    "ratio": "{v:.4f}",
    "empty": "",
    "message": "{message}",
    "peak": "bounded: the top moves at most {peak:.3g} x the floor amplitude",
    "flies": "the bed leaves the floor; springs that lost contact: {opened:d} of {springs:d}",
    "stays": "the bed stays on the floor; springs that lost contact: {opened:d} of {springs:d}",
    "same": "same exit code and message as in this process",
    "different": "NOT the same exit code and message as in this process",
})
#: the page's formulas and names that hold digits
NOT_NUMBERS = not_numbers(r"\b2 / (?:the Gershgorin bound of )?w_max", r"\^-1", r"float64")
TEMPLATES = Templates(REPORT, ITEMS, NOT_NUMBERS)

