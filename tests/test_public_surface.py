"""The package's public surface: what ``validation/`` and ``yade_scripts/`` may use of ``sim``.

Every script of ``validation/`` reaches into the package through :mod:`sim.api` only, and
only through the names it documents (``sim.api.SURFACE`` and the four of ``sim``'s own
API, each listed in ``docs/api.md``). No script imports or reads a name with a leading
underscore from another module (a module's own helpers stay its own). The YADE scripts
run under Debian's Python (no numba, no venv): they import nothing of ``sim`` and read one
file of it by path, ``sim/history/format.py``, which imports nothing itself.

The files are parsed (ast), imports inside functions included; a failure lists every
offender as ``file:line: what``.
"""

import ast
import glob
import os
import re

import pytest

import sim.api

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
VALIDATION = sorted(glob.glob(os.path.join(ROOT, "validation", "**", "*.py"), recursive=True))
YADE = sorted(glob.glob(os.path.join(ROOT, "yade_scripts", "**", "*.py"), recursive=True))
#: the one module of sim a script may import, and the file of sim the YADE scripts read by path
PUBLIC_MODULE = "sim.api"
FORMAT_FILE = ("sim", "history", "format.py")


def _private(name):
    """A name with a leading underscore that is not a dunder (``__version__`` is public)."""
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _is_sim(module):
    return module == "sim" or module.startswith("sim.")


def _parse(path):
    with open(path, encoding="utf-8") as fh:
        return ast.parse(fh.read(), path)


def offences(path, allow_sim):
    """(line, what) of every import that breaks the surface in the file at ``path``."""
    tree = _parse(path)
    public = set(sim.api.__all__)
    out, imported = [], set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if _is_sim(alias.name) and (not allow_sim or alias.name != PUBLIC_MODULE):
                    out.append((node.lineno, f"import {alias.name}"))
                imported.add(alias.asname or alias.name.split(".")[0])
        elif isinstance(node, ast.ImportFrom):
            module = "." * node.level + (node.module or "")
            names = [a.name for a in node.names]
            if _is_sim(module):
                if not allow_sim or module != PUBLIC_MODULE:
                    out.append((node.lineno, f"from {module} import {', '.join(names)}"))
                else:
                    out += [(node.lineno, f"from {module} import {n}: not a name sim.api documents")
                            for n in names if n not in public]
            else:
                out += [(node.lineno, f"from {module} import {n}: a private name") for n in names if _private(n)]
    for node in ast.walk(tree):
        # module._helper of an imported module (a namedtuple's _replace on an object is not one)
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in imported
                and _private(node.attr)):
            out.append((node.lineno, f"{node.value.id}.{node.attr}: a private name"))
    return out


def _report(found):
    return "\n".join(f"{os.path.relpath(path, ROOT)}:{line}: {what}" for path, line, what in found)


def test_there_are_scripts_to_check():
    assert len(VALIDATION) > 20 and len(YADE) > 5


def test_validation_uses_only_the_documented_surface():
    found = [(path, line, what) for path in VALIDATION for line, what in offences(path, allow_sim=True)]
    assert not found, "imports past sim.api's documented names:\n" + _report(found)


def test_yade_scripts_import_nothing_of_sim():
    found = [(path, line, what) for path in YADE for line, what in offences(path, allow_sim=False)]
    assert not found, "the YADE scripts run under Debian's Python and cannot import sim:\n" + _report(found)


def _paths_into_sim(tree):
    """The string arguments after ``"sim"`` of every ``os.path.join(..., "sim", ...)`` call."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and getattr(node.func, "attr", None) == "join":
            words = [a.value for a in node.args if isinstance(a, ast.Constant) and isinstance(a.value, str)]
            if "sim" in words:
                out.append((node.lineno, tuple(words[words.index("sim"):])))
    return out


def test_yade_scripts_read_only_the_format_file_of_sim():
    found, read = [], []
    for path in YADE:
        tree = _parse(path)
        for line, parts in _paths_into_sim(tree):
            (read if parts == FORMAT_FILE else found).append((path, line, "/".join(parts)))
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and re.search(r"\bsim/\w", node.value):
                if not node.value.startswith("/".join(FORMAT_FILE)) and "sim/history/format.py" not in node.value:
                    found.append((path, node.lineno, node.value[:60]))
    assert read, "yade_scripts/dem_history.py reads the format constants from sim/history/format.py"
    assert not found, "paths into sim other than sim/history/format.py:\n" + _report(found)


def test_the_format_file_imports_nothing():
    """Debian's Python loads sim/history/format.py by path: it must not import anything."""
    tree = _parse(os.path.join(ROOT, *FORMAT_FILE))
    assert not [n for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom))]


@pytest.mark.parametrize("name", sorted(sim.api.SURFACE))
def test_every_name_of_the_surface_resolves_and_says_what_it_is(name):
    module, attr, doc = sim.api.SURFACE[name]
    assert getattr(sim.api, name) is getattr(__import__(module, fromlist=[attr]), attr)
    assert doc.strip() and "\n" not in doc


def test_import_sim_stays_light():
    """The surface is imported on first use: ``import sim.api`` loads neither scipy nor numba."""
    import subprocess
    import sys

    code = "import sys, sim.api; print(sorted(m for m in ('scipy', 'numba', 'h5py') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env=dict(os.environ, PYTHONPATH=ROOT)).stdout
    assert "scipy" not in out and "numba" not in out


def test_docs_list_every_name():
    with open(os.path.join(ROOT, "docs", "api.md"), encoding="utf-8") as fh:
        text = fh.read()
    missing = [name for name in sim.api.__all__ if f"`{name}`" not in text]
    assert not missing, f"docs/api.md does not list {missing}"


def test_the_checks_catch_what_they_forbid(tmp_path):
    """The offences this test looks for, each in a file of its own."""
    bad = {
        "deep.py": "from sim.model.chain import build_chain\n",
        "package.py": "import sim\n",
        "private.py": "from sim.api import _load\n",
        "undocumented.py": "from sim.api import History\n",
        "helper.py": "from compaction_report import _refs\n",
        "inside.py": "def f():\n    from sim.integrate import Simulation\n",
        "attribute.py": "import bench\nbench._stepping_rate\n",
    }
    for name, code in bad.items():
        (tmp_path / name).write_text(code)
        assert offences(str(tmp_path / name), allow_sim=True), name
    (tmp_path / "good.py").write_text("from sim.api import natural_modes, load_scene, __version__\n"
                                      "import numpy as np\nx = np.zeros(1)\nt = x._fields if False else None\n")
    assert offences(str(tmp_path / "good.py"), allow_sim=True) == []
    assert offences(str(tmp_path / "good.py"), allow_sim=False)
