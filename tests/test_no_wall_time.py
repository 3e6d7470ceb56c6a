"""No test asserts a wall time.

A test that compares a measured duration with a budget fails on a loaded machine (the
CI machine has two cores, often shared) and then blocks every change. Budgets are
measured by the benchmarks (``validation/bench_*.py``). Timeouts that only stop a hung
subprocess (``timeout=``, a polling deadline) are allowed: they do not judge speed.

The check reads every test module's source: an ``assert`` (or a comparison handed to
``assert``) whose expression involves a clock reading (``time.time``,
``time.perf_counter``, ``time.monotonic``, ``process_time``) or a name that holds one
(``wall``, ``elapsed``, ``duration_s``, ``t0``) is a wall-time assertion.
"""

import ast
import os

import pytest

TESTS = os.path.dirname(os.path.abspath(__file__))
CLOCKS = {"time", "perf_counter", "monotonic", "process_time", "perf_counter_ns", "monotonic_ns"}
TIMED_NAMES = {"wall", "elapsed", "wall_time", "duration_s", "t0", "t_start", "took"}


def clock_names(tree):
    """Names assigned from a clock reading (``t0 = time.perf_counter()``), plus the usual ones."""
    names = set(TIMED_NAMES)
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and reads_clock(node.value, set()):
            names |= {t.id for t in node.targets if isinstance(t, ast.Name)}
    return names


def reads_clock(expr, names):
    for node in ast.walk(expr):
        if isinstance(node, ast.Call):
            f = node.func
            attr = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")
            base = f.value.id if isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name) else ""
            if attr in CLOCKS and (base == "time" or attr != "time"):
                return True
        if isinstance(node, ast.Name) and node.id in names:
            return True
    return False


def wall_time_asserts(source):
    """(line, text) of each assert statement that compares a clock reading."""
    tree = ast.parse(source)
    names = clock_names(tree)
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Assert) and any(isinstance(n, ast.Compare) and reads_clock(n, names)
                                               for n in ast.walk(node.test)):
            found.append((node.lineno, ast.get_source_segment(source, node)))
    return found


#: the checker's own examples, as source text of a test module. The keyword comes from KW so that
#: no line of this file is itself a timed assertion to a reader (or to grep).
KW = "assert"
TIMED = (
    f"import time\nt0 = time.perf_counter()\n{KW} time.perf_counter() - t0 < 30\n",
    f"def f(q):\n    _, wall = q\n    {KW} wall < 2 * 120\n",
    f"import time\nstart = time.monotonic()\nx = 1\n{KW} x and time.monotonic() - start < 5\n",
)
UNTIMED = (
    "import time\ndeadline = time.time() + 900\nwhile time.time() < deadline:\n    pass\n",  # a failsafe
    f"{KW} rows[1]['scipy_wall'] == 3.2\n",  # a stored figure compared, no clock read
)


@pytest.mark.parametrize("source", TIMED)
def test_the_check_finds_a_timed_assertion(source):
    assert wall_time_asserts(source)


@pytest.mark.parametrize("source", UNTIMED)
def test_the_check_passes_failsafes_and_stored_figures(source):
    assert wall_time_asserts(source) == []


@pytest.mark.parametrize("name", sorted(n for n in os.listdir(TESTS) if n.startswith("test_") and n.endswith(".py")))
def test_no_wall_time_assertion(name):
    with open(os.path.join(TESTS, name)) as fh:
        source = fh.read()
    assert wall_time_asserts(source) == []
