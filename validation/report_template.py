"""The validation pages' shared library: an analysis returns every number, a template writes the prose.

A report is a list of Markdown blocks (format strings, joined by blank lines) and a dict
of row templates; a dict of numbers fills them. Values that format themselves:

* :class:`Span` (``lo-hi``), :class:`Seq` (a list), :class:`Named` (name, value, unit);
* :class:`Pick`, a choice of the template's own words: ``{flag:words if true|if false}``;
* :class:`Each`, rows rendered with a row template (tables, lists, a choice of sentence).

:class:`Templates` renders and checks: :meth:`Templates.typed` lists digits in the
templates' own words (a number typed into the prose instead of a field),
:meth:`Templates.unused` the numbers no template uses, :meth:`Templates.untyped_digits`
the digits of a rendered report that no field wrote. What every page shares besides:

* tables: :func:`table` writes a table's template (header, rule, the field of its rows);
* number formatting: :func:`one` (a single row of a row template: a sentence or a cell
  the analysis chooses), :func:`optional` (a value, or a dash where there is none),
  :func:`sci` (a power of ten as ``1e5``);
* the provenance header: :func:`provenance` and :data:`HEADER` state how a page was made
  (command, package version, commit, machine), :func:`header` renders the line alone;
* output: :func:`report_path`, :func:`write_page`, :func:`pyplot`, :func:`label_axes` and
  :func:`save_figure` (figures), :func:`summary_line` (the line ``run_all.py`` collects).
"""

import math
import os
import platform
import re
import string
import subprocess
from collections import ChainMap, namedtuple

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

#: where the pages and their figures go: ``validation/report``, or the folder that the
#: environment variable ``SIM_REPORT_DIR`` names (``run_all.py --out DIR`` sets it, so that
#: a quick check does not overwrite the committed pages)
REPORT_DIR = os.environ.get("SIM_REPORT_DIR") or os.path.join(ROOT, "validation", "report")
FIGURES_DIR = os.path.join(REPORT_DIR, "figures")


def report_path(name):
    """Path of a page or figure (``"stability.md"``, ``"figures/x.png"``) in :data:`REPORT_DIR`."""
    return os.path.join(REPORT_DIR, name)


def summary_line(page, text, ok):
    """The one line a script prints last and ``run_all.py`` collects: page, what it shows, verdict."""
    return f"{page}: {text} [{'ok' if ok else 'OUT OF TOLERANCE'}]"

#: digits that are names, not numbers, in any report: citations of the thesis
#: (Eq. 4-26, Eq. (6-16), Figs. 4-5..4-7, Sec. 4.4), exponents (w^2, kg/m^3), program names
COMMON_NOT_NUMBERS = (
    r"\b(?:Eqs?\.|Ch\.|Sec\.|Tables?|Figs?\.) \(?\d+(?:[-.]\d+)*\)?(?:\.\.\d+(?:[-.]\d+)*)?",
    r"\^\d",
    r"python3",
)


def not_numbers(*extra):
    """Pattern of the digits that are names: :data:`COMMON_NOT_NUMBERS` and ``extra``
    (regular expressions of a report's own formulas and names)."""
    return re.compile("|".join(COMMON_NOT_NUMBERS + extra))


NOT_NUMBERS = not_numbers()


# ----------------------------------------------------------------------------- values
class Span(namedtuple("Span", "lo hi")):
    """A range of values; formats as ``lo-hi``, ``lo to hi`` when signed, or one value
    when both ends format alike."""

    def __format__(self, spec):
        lo, hi = format(self.lo, spec), format(self.hi, spec)
        if lo == hi:
            return lo
        return f"{lo} to {hi}" if lo[0] in "+-" or hi[0] in "+-" else f"{lo}-{hi}"


def span(values):
    values = [float(v) for v in values]
    return Span(min(values), max(values))


class Seq(list):
    """Values formatted alike and joined with ``sep`` (``empty`` when there are none)."""

    def __init__(self, values, sep=", ", empty="none"):
        super().__init__(values)
        self.sep, self.empty = sep, empty

    def __format__(self, spec):
        return self.sep.join(format(v, spec) for v in self) if self else self.empty


class Named(namedtuple("Named", "name value unit")):
    """A value with a name before it and a unit after it: ``r20 893 kg/m^3``."""

    def __format__(self, spec):
        return f"{self.name} {format(self.value, spec)}{self.unit}"


class Pick:
    """A choice of words: ``{flag:words if true|words if false}``."""

    def __init__(self, flag):
        self.flag = bool(flag)

    def __format__(self, spec):
        yes, _, no = spec.partition("|")
        return yes if self.flag else no


class Each(namedtuple("Each", "rows item sep")):
    """Rows (dicts) rendered with the row template ``items[item]``, joined with ``sep``."""


def each(rows, item, sep="\n"):
    return Each(list(rows), item, sep)


def one(item, **fields):
    """A single row: the row template ``item`` filled with ``fields`` (a sentence or a cell that
    the analysis chooses among a page's row templates)."""
    return each([fields], item)


def optional(value, item, missing="dash"):
    """``value`` (field ``v``) in the row template ``item``, or the row template ``missing``
    (:data:`COMMON_ITEMS`: a dash) where it is None."""
    return one(item, v=value) if value is not None else one(missing)


def sci(x):
    """A power of ten as ``1e5`` / ``1e-9``, small counts as they are, anything else as ``%g``."""
    e = round(math.log10(abs(x))) if x else 0
    if x and x == 10.0 ** e and abs(e) > 2:
        return f"1e{e}"
    return f"{x:g}"


def table(columns, rows):
    """A Markdown table's template: a header of ``columns``, the rule, then ``rows`` (a field of
    :class:`Each` rows, ``"{rows}"``, or more template text)."""
    return "| " + " | ".join(columns) + " |\n" + "|---" * len(columns) + "|\n" + rows


# ----------------------------------------------------------------------------- rendering and checks
class _Renderer(string.Formatter):
    """Fills templates from the numbers; ``mark(text)`` (optional) wraps every field's text."""

    def __init__(self, items, numbers, mark=None):
        super().__init__()
        self.items, self.numbers, self.mark = items, numbers, mark

    def fill(self, template, row=None):
        return self.vformat(template, (), ChainMap(row or {}, self.numbers))

    def format_field(self, value, spec):
        if isinstance(value, Each):
            return value.sep.join(self.fill(self.items[value.item], row) for row in value.rows)
        if isinstance(value, Pick):  # words of the template, not a number
            return format(value, spec)
        text = format(value, spec)
        return self.mark(text) if self.mark else text


#: what :meth:`Templates.untyped_digits` wraps each field's text in
_OPEN, _CLOSE = "\x00", "\x01"


class Templates:
    """A report's templates: ``report`` (Markdown blocks), ``items`` (row templates of
    :class:`Each` values, by name) and the pattern of the digits that are names."""

    def __init__(self, report, items=None, not_numbers=NOT_NUMBERS):
        self.report, self.items, self.not_numbers = list(report), dict(items or {}), not_numbers

    def _all(self):
        return [(f"REPORT[{i}]", t) for i, t in enumerate(self.report)] + [
            (f"ITEMS[{k!r}]", t) for k, t in self.items.items()]

    def render(self, numbers, mark=None):
        """The report (Markdown) filled from ``numbers``; see :class:`_Renderer` for ``mark``."""
        r = _Renderer(self.items, numbers, mark)
        return "\n\n".join(r.fill(block) for block in self.report) + "\n"

    def texts(self):
        """(where, text) of every piece of the templates' own words: literal text and the
        alternatives of the word choices (``{flag:yes|no}``)."""
        out = []
        for where, template in self._all():
            for literal, field, spec, _conv in string.Formatter().parse(template):
                out.append((where, literal))
                if field is not None and spec and "|" in spec:
                    out.append((where, spec))
        return out

    def fields(self):
        """Names of the fields the templates use (first part of each field name)."""
        names = set()
        for _where, template in self._all():
            for _lit, field, _spec, _conv in string.Formatter().parse(template):
                if field:
                    names.add(re.split(r"[.\[]", field)[0])
        return names

    def typed_numbers(self, text):
        """Digit sequences in ``text`` that are not names (``not_numbers``)."""
        return re.findall(r"\d+(?:\.\d+)?", self.not_numbers.sub("", text))

    def typed(self):
        """(where, text, numbers) of every piece of the templates' words holding a number."""
        out = [(where, text, self.typed_numbers(text)) for where, text in self.texts()]
        return [t for t in out if t[2]]

    def unused(self, numbers):
        """Keys of ``numbers`` that no template uses (numbers computed in vain)."""
        return set(numbers) - self.fields()

    def untyped_digits(self, numbers):
        """Digits of the report rendered from ``numbers`` that no field wrote (names aside),
        each with its surroundings: what a row template or a word choice typed in."""
        marked = self.render(numbers, mark=lambda text: _OPEN + text + _CLOSE)
        words = re.sub(f"{_OPEN}[^{_OPEN}{_CLOSE}]*{_CLOSE}", "", marked)
        hidden = self.not_numbers.sub(lambda m: "#" * len(m.group()), words)
        return [words[max(0, m.start() - 40):m.end() + 10] for m in re.finditer(r"\d", hidden)]


# ----------------------------------------------------------------------------- provenance
#: the line that says how a page was made; fields from :func:`provenance`
HEADER = ("Regenerate with `{command}`. This page: package `sim` {version}, commit `{commit}`{tree}; "
          "machine: {cpu}, {cores:d} cores.")

#: row templates of :data:`HEADER` (merge them into a report's items)
HEADER_ITEMS = {
    "tree_clean": "",
    "tree_modified": " with uncommitted changes to {files}",
}
#: row templates every page may use (:func:`optional`); merge them into a report's items
COMMON_ITEMS = {"dash": "-"}


def _git(*args):
    try:
        out = subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout if out.returncode == 0 else None


def cpu_model():
    """The CPU's model name from /proc/cpuinfo (or what ``platform`` knows)."""
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                key, _, value = line.partition(":")
                if key.strip() in ("model name", "Model", "Hardware") and value.strip():
                    return value.strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown CPU"


def git_commit():
    """The checkout's commit, 12 hex digits ("unknown" outside a git checkout)."""
    return (_git("rev-parse", "--short=12", "HEAD") or "unknown").strip()


def provenance(command, quick=False):
    """The fields of :data:`HEADER`: ``command`` (what regenerates the page, with ``--quick``
    appended when ``quick``), the package version, the git commit (and the files of the package
    and the validation scripts that differ from it, pages aside), the CPU model and the number of
    cores."""
    from sim.api import __version__

    commit = git_commit()
    status = _git("status", "--porcelain", "--", "sim", "validation", ":(exclude)validation/report") or ""
    files = Seq((f"`{line[3:]}`" for line in status.splitlines() if line.strip()), sep=", ")
    return {"command": command + (" --quick" if quick else ""), "version": __version__, "commit": commit,
            "tree": each([{"files": files}], "tree_modified" if files else "tree_clean"),
            "cpu": cpu_model(), "cores": os.cpu_count() or 1}


def header(command, quick=False):
    """The provenance line (:data:`HEADER`) rendered, for a page that places it as a field."""
    return Templates([HEADER], HEADER_ITEMS).render(provenance(command, quick)).strip()


# ----------------------------------------------------------------------------- output
def write_page(path, text):
    """Write a page (making its folder)."""
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as fh:
        fh.write(text)


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend (pages are drawn without a display)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def label_axes(ax, xlabel, ylabel, title, legend=7):
    """Name a panel's axes, title it and draw its legend (font size ``legend``)."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(fontsize=legend)


def save_figure(fig, path, dpi):
    """Write ``fig`` to ``path`` (making its folder) at ``dpi`` and close it."""
    os.makedirs(os.path.dirname(path), exist_ok=True)
    fig.savefig(path, dpi=dpi)
    pyplot().close(fig)
