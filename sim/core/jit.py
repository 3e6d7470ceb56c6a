"""numba settings in one place. ``NUMBA_DISABLE_JIT=1`` runs the kernels as Python.

The on-disk cache is keyed on every compiled source (STYLE.md 20). numba checks a
cached kernel only against the file of the decorated function, but a kernel inlines
helpers from other files (``sim.core.friction.coefficient`` into ``sim.core.kernel``):
an edit there would be served the stale machine code. :class:`SourceKeyedCache` adds
:func:`source_key`, a hash of every file whose code a kernel can inline, to the
freshness stamp of each cache index, so an edit anywhere in compiled code
recompiles every kernel (the stale index is dropped, as numba does when the
decorated function's own file changes).
"""

import functools
import hashlib
import inspect
import pathlib
import pickle

import numba
from numba.core.caching import FunctionCache, IndexDataCacheFile

JIT_FLAGS = {"cache": True, "fastmath": False, "error_model": "numpy"}

_CORE = pathlib.Path(__file__).resolve().parent
_PACKAGE = _CORE.parent
#: text that marks a module outside ``sim/core`` as compiled (it imports this module)
_MARK = "sim.core.jit"


def compiled_sources(package=_PACKAGE):
    """The files whose code a kernel can inline, sorted: every module of ``sim/core``
    (the kernels import nothing above it) and any other module of the package that
    compiles with :func:`jit`."""
    core = package / "core"
    others = [p for p in package.rglob("*.py")
              if core not in p.parents and _MARK in p.read_text(encoding="utf-8", errors="replace")]
    return sorted(core.glob("*.py")) + sorted(others)


@functools.lru_cache(maxsize=None)
def source_key(package=_PACKAGE):
    """sha256 (hex) of the names and contents of :func:`compiled_sources`."""
    h = hashlib.sha256()
    for path in compiled_sources(package):
        h.update(path.relative_to(package).as_posix().encode())
        h.update(b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


class _StampedIndex(IndexDataCacheFile):
    """numba's index file whose freshness stamp also holds :func:`source_key` (computed when first read)."""

    @property
    def _source_stamp(self):
        return (self._file_stamp, source_key())

    @_source_stamp.setter
    def _source_stamp(self, stamp):
        self._file_stamp = stamp


def _stable(value):
    """A picklable stand-in of a closure variable that is the same in every process.

    numba keys a closure's cache entry on the pickle of its cell contents, and a jitted
    function (a consolidation law's phase that the kernel factory closes over) pickles
    differently in each process: every run would compile again. A dispatcher stands here
    for its module, name and source text (a law defined outside the package is then
    recompiled when its own source changes); namedtuples, tuples and objects with a
    ``key`` (a Law) by their parts.
    """
    if hasattr(value, "py_func"):
        fn = value.py_func
        try:
            text = inspect.getsource(fn)
        except (OSError, TypeError):
            text = repr(fn.__code__.co_code)
        # a closure's compiled code depends on its cells too (the kernel factory's inlined closures)
        cells = tuple(_stable(cell.cell_contents) for cell in (fn.__closure__ or ()))
        return ("jitted", fn.__module__, fn.__qualname__, hashlib.sha256(text.encode()).hexdigest(), cells)
    if isinstance(value, tuple):
        return (type(value).__name__,) + tuple(_stable(v) for v in value)
    if hasattr(value, "key") and not isinstance(value, (str, bytes, int, float, bool)):
        return ("keyed", type(value).__name__, _stable(value.key), _stable(tuple(
            getattr(value, name) for name in ("pre", "post", "pre_at", "post_at", "update", "fold")
            if hasattr(value, name))))
    return value


class SourceKeyedCache(FunctionCache):
    """numba's function cache, stale when any compiled source changes (module doc); closures over
    jitted functions are keyed on :func:`_stable`, so they are served from disk in a new process."""

    def __init__(self, py_func):
        super().__init__(py_func)
        self._cache_file = _StampedIndex(self._cache_path, self._impl.filename_base, self._cache_file._source_stamp)

    def _index_key(self, sig, codegen):
        key = super()._index_key(sig, codegen) if self._py_func.__closure__ is None else None
        if key is not None:
            return key
        cvars = tuple(_stable(cell.cell_contents) for cell in self._py_func.__closure__)
        digest = hashlib.sha256(pickle.dumps(cvars)).hexdigest()
        code = hashlib.sha256(self._py_func.__code__.co_code).hexdigest()
        return (sig, codegen.magic_tuple(), (code, digest))

    def has_entry(self, codegen):
        """True when the index holds machine code of this function's code and closure for the
        present sources (any signature): loading it will not compile."""
        wanted = self._index_key(None, codegen)[1:]
        return any(key[1:] == wanted for key in self._cache_file._load_index())


def jit(**overrides):
    """``numba.njit`` with the package flags, optionally overridden per kernel; ``cache=True``
    caches on disk with :class:`SourceKeyedCache`."""
    flags = {**JIT_FLAGS, **overrides}
    cache = flags.pop("cache", False)

    def decorate(fn):
        dispatcher = numba.njit(**flags)(fn)
        if cache and hasattr(dispatcher, "enable_caching"):  # not under NUMBA_DISABLE_JIT=1
            dispatcher._cache = SourceKeyedCache(fn)
        return dispatcher

    return decorate


def is_ready(dispatcher):
    """True when calling ``dispatcher`` will not compile: it holds compiled code in this process
    or its disk cache has an entry for the present sources (False when unsure)."""
    if getattr(dispatcher, "overloads", None):
        return True
    cache = getattr(dispatcher, "_cache", None)
    if not isinstance(cache, SourceKeyedCache):
        return not hasattr(dispatcher, "enable_caching")  # NUMBA_DISABLE_JIT=1: plain Python
    try:
        return cache.has_entry(dispatcher.targetctx.codegen())
    except Exception:  # an unreadable or foreign index: it will compile
        return False
