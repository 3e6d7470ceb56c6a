"""The layers of ``sim`` import one way, and no function in ``sim/`` is over 60 lines (STYLE.md 19).

Every module under ``sim/`` is parsed (ast, not imported), with the imports inside
functions, so a lazy import cannot hide a climb back up the layers:

* ``sim/core`` (the compiled numerics) imports nothing of ``sim`` but itself and
  ``sim.errors``;
* ``sim/history`` (IO) imports no physics and nothing that drives it;
* ``sim/model`` (the physics) imports none of the solvers and drivers that use it:
  what both need lives in ``sim/model`` (or in ``sim.checks``) and is re-exported above;
* the low-level helpers ``sim.errors`` and ``sim.checks`` import nothing of ``sim`` but
  ``sim.errors``.

A failure lists every offender with its file and line. The allow-lists below name
offences in code that is being rewritten elsewhere, each with its reason; an entry that
no longer occurs fails :func:`test_allow_lists_are_current`, so the lists only shrink.
"""

import ast
import importlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "sim"

#: the physics: what the IO layer must not import
PHYSICS = ("sim.core", "sim.model", "sim.excitation", "sim.assemble", "sim.integrate", "sim.steady",
           "sim.modes", "sim.loads", "sim.arch")
#: the solvers and drivers built on the model, and the command line and Python API on top of them
SOLVERS_AND_DRIVERS = ("sim.steady", "sim.modes", "sim.loads", "sim.arch", "sim.fit", "sim.sweep", "sim.cli",
                       "sim.runner", "sim.integrate", "sim.assemble", "sim.bench", "sim.api")

#: modules inside the physics that any layer may import: the registry of observables (names and
#: units, nothing compiled; the history writer, reader and plots name what the kernels record)
NEUTRAL = ("sim.core.observables",)

#: layer -> (modules it may import, or None: any but the forbidden ones; modules it must not import)
RULES = {
    "sim.core": (("sim.core", "sim.errors"), ()),
    "sim.history": (None, PHYSICS + ("sim.runner", "sim.bench", "sim.fit", "sim.sweep", "sim.cli", "sim.api")),
    "sim.model": (None, SOLVERS_AND_DRIVERS),
    "sim.errors": ((), ()),
    "sim.checks": (("sim.errors",), ()),
}

#: (file, imported module) -> why it is allowed for now (none left; the list must not grow)
ALLOWED_IMPORTS = {}

#: longest function allowed (lines from ``def`` to its last line, docstring included)
MAX_FUNCTION_LINES = 60
#: (file, qualified name) -> why it may be longer for now; empty (the kernels' compiled loops were
#: the last, now split into their passes)
ALLOWED_LONG = {}


def _module_name(path):
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules():
    """(relative file name, module name, parsed tree) of every module under sim/."""
    out = []
    for path in sorted(PACKAGE.rglob("*.py")):
        out.append((path.relative_to(ROOT).as_posix(), _module_name(path), ast.parse(path.read_text(), str(path))))
    return out


MODULES = _modules()
KNOWN = {name for _, name, _ in MODULES}


def _is_package(path):
    return path.endswith("/__init__.py")


def _imports(path, module, tree):
    """(line, imported module) of every import of ``sim`` in a module, at any depth."""
    package = module if _is_package(path) else module.rpartition(".")[0]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name) for alias in node.names if alias.name.split(".")[0] == "sim"]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module
            if source.split(".")[0] != "sim":
                continue
            # ``from sim.model import compaction`` imports the module sim.model.compaction
            out += [(node.lineno, f"{source}.{alias.name}" if f"{source}.{alias.name}" in KNOWN else source)
                    for alias in node.names]
    return sorted(set(out))


def _within(name, prefix):
    return name == prefix or name.startswith(prefix + ".")


def _rule(module):
    """(layer, may, must not) of the most specific rule covering ``module``, or None."""
    layers = [layer for layer in RULES if _within(module, layer)]
    if not layers:
        return None
    layer = max(layers, key=len)
    return (layer,) + RULES[layer]


def _offences(modules=MODULES):
    """(file, line, imported module, rule) of every import against the layers."""
    out = []
    for path, module, tree in modules:
        rule = _rule(module)
        if rule is None:
            continue
        layer, may, must_not = rule
        for line, target in _imports(path, module, tree):
            if may is not None and not any(_within(target, ok) for ok in may):
                out.append((path, line, target, f"{layer} may import only {', '.join(may) or 'nothing of sim'}"))
            elif any(_within(target, bad) for bad in must_not) and not any(_within(target, ok) for ok in NEUTRAL):
                out.append((path, line, target, f"{layer} must not import {target}"))
    return out


def _long_functions():
    """(file, qualified name, lines) of every function under sim/ over MAX_FUNCTION_LINES."""
    out = []

    def visit(path, node, prefix):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                name = f"{prefix}{child.name}"
                lines = child.end_lineno - child.lineno + 1
                if lines > MAX_FUNCTION_LINES:
                    out.append((path, name, lines))
                visit(path, child, name + ".")
            elif isinstance(child, ast.ClassDef):
                visit(path, child, f"{prefix}{child.name}.")
            else:
                visit(path, child, prefix)

    for path, _, tree in MODULES:
        visit(path, tree, "")
    return out


def test_the_check_sees_lazy_relative_and_module_imports():
    """Imports inside functions count, ``from . import x`` and ``from sim.x import module`` resolve."""
    code = ("from . import chain\nfrom sim import __version__\n"
            "def f():\n    from sim.steady import banded\n    import sim.modes.api\n")
    tree = ast.parse(code)
    assert sorted(name for _, name in _imports("sim/model/x.py", "sim.model.x", tree)) == [
        "sim", "sim.model.chain", "sim.modes.api", "sim.steady.banded"]
    offences = _offences([("sim/model/x.py", "sim.model.x", tree),
                          ("sim/core/y.py", "sim.core.y", ast.parse("from sim.model.chain import net_forces\n"))])
    assert [(path, line, target) for path, line, target, _ in offences] == [
        ("sim/model/x.py", 4, "sim.steady.banded"), ("sim/model/x.py", 5, "sim.modes.api"),
        ("sim/core/y.py", 1, "sim.model.chain")]


def test_layers_import_one_way():
    offences = [o for o in _offences() if (o[0], o[2]) not in ALLOWED_IMPORTS]
    assert not offences, "imports against the layers:\n" + "\n".join(
        f"  {path}:{line} imports {target} ({why})" for path, line, target, why in offences)


def test_no_function_over_60_lines():
    long = [f for f in _long_functions() if (f[0], f[1]) not in ALLOWED_LONG]
    assert not long, f"functions over {MAX_FUNCTION_LINES} lines (split them into named helpers):\n" + "\n".join(
        f"  {path}: {name} ({lines} lines)" for path, name, lines in long)


@pytest.mark.parametrize("allowed,found", [
    (ALLOWED_IMPORTS, lambda: {(path, target) for path, _, target, _ in _offences()}),
    (ALLOWED_LONG, lambda: {(path, name) for path, name, _ in _long_functions()}),
], ids=["imports", "long-functions"])
def test_allow_lists_are_current(allowed, found):
    """An allowed offence that no longer occurs is struck from its list (the lists only shrink)."""
    stale = sorted(set(allowed) - found())
    assert not stale, "no longer needed, remove from the allow-list in tests/test_layers.py: " + ", ".join(
        f"{a} -> {b}" for a, b in stale)


@pytest.mark.parametrize("old,new,names", [
    ("sim.model.compaction", "sim.model.twin", ["twin_fill", "twin_fill_notes", "twin_rigidity", "twin_modulus",
                                                "twin_count", "rule_fill", "TWIN_COORDINATION", "TWIN_SOLID_FRACTION",
                                                "TWIN_STIFFNESS_CORRECTION", "DEM_DEFAULTS", "YADE_DEFAULTS"]),
    ("sim.model.compaction", "sim.model.packing", ["FRICTION_REF", "friction_term"]),
    ("sim.loads.pressure", "sim.model.janssen", ["janssen", "lateral_ratio", "K_METHODS", "G"]),
    ("sim.steady.thesis", "sim.model.recurrence", ["recurrence", "cutoff_frequency", "ThesisResult"]),
    ("sim.steady.banded", "sim.model.banded", ["solve", "floor_driven", "floor_for_top", "SteadyResult"]),
    ("sim.steady.api", "sim.model.bounds", ["check_top_prescription", "MAX_AMPLITUDE", "ABSURD_RATIO"]),
    ("sim.modes.lapack", "sim.model.eigen", ["natural_modes", "Modes", "check_count"]),
    ("sim.modes.checks", "sim.checks", ["check_int", "check_number", "check_tol", "check_choice", "check_key"]),
])
def test_moved_names_keep_their_old_homes(old, new, names):
    """What moved below the solvers is still importable where callers found it."""
    before, after = importlib.import_module(old), importlib.import_module(new)
    assert [name for name in names if getattr(before, name) is not getattr(after, name)] == []
