"""Package exceptions. The CLI turns each into one line on stderr and an exit code.

Each also subclasses the built-in a Python caller would catch: a bad value is a
``ValueError``, an unknown scene key or observable name a ``KeyError``, a missing scene
or history file a ``FileNotFoundError``, a blow-up an ``ArithmeticError``; so
``except ValueError`` around :func:`sim.load_scene` works without knowing this module.
The message is the text of the error (``str(exc)``), never the quoted ``repr`` a plain
``KeyError`` shows.

Options in messages. A message that names an option says it the way the caller gave
it: ``--force`` and ``-o`` on the command line, ``force=True`` and ``path`` from
Python. Messages write :func:`option` (``option("force")``); the CLI runs its commands
inside :func:`cli_wording`.
"""

import contextlib
import contextvars

#: option name -> (its command-line spelling, its Python spelling)
OPTIONS = {
    "force": ("--force", "force=True"),
    "another output": ("another -o", "another path"),
    "output FILE.h5": ("-o FILE.h5", "a file name as the path"),
    "output OUT.h5": ("-o OUT.h5", "another path"),
}
_CLI = contextvars.ContextVar("sim_cli_wording", default=False)


def option(name):
    """How a message names an option here: ``--force`` in the CLI, ``force=True`` from Python."""
    return OPTIONS[name][0 if _CLI.get() else 1]


def override(key, value):
    """How a message suggests setting a scene key: ``--set 'run.record=[...]'`` or ``run__record=[...]``."""
    if _CLI.get():
        return f"--set '{key}={value}'"
    return f"{key.replace('.', '__')}={value} (a keyword of sim.load_scene or sim.run)"


@contextlib.contextmanager
def cli_wording():
    """Within this block, messages name options as the command line spells them."""
    token = _CLI.set(True)
    try:
        yield
    finally:
        _CLI.reset(token)


class SimError(Exception):
    """Base class of every error the package raises on purpose."""

    exit_code = 2

    def __str__(self):
        # the message as given (KeyError would show its repr in quotes)
        return str(self.args[0]) if self.args else ""


class SceneError(SimError, ValueError):
    """A scene file or --set override is invalid. Carries the file and the key."""

    def __init__(self, message, key=None, source=None):
        self.key = key
        self.source = source
        prefix = f"{source}: " if source else ""
        super().__init__(prefix + message)


class UnknownKeyError(SceneError, KeyError):
    """A scene key that the schema does not know (the message names the nearest valid one)."""


class SceneNotFoundError(SceneError, FileNotFoundError):
    """No scene file or named scene of that name."""


class Interrupted(SimError):
    """A sweep stopped by SIGINT or SIGTERM: what it had finished is kept and the same command runs
    the rest (exit 130 / 143, as a single run's)."""

    def __init__(self, message, exit_code=130):
        self.exit_code = exit_code
        super().__init__(message)


class HistoryError(SimError, ValueError):
    """A history file is missing, unreadable, truncated or of another format."""

    def __init__(self, message, path=None):
        self.path = path
        prefix = f"{path}: " if path else ""
        super().__init__(prefix + message)


class HistoryNotFoundError(HistoryError, FileNotFoundError):
    """The history file does not exist."""


class OutputExistsError(HistoryError, FileExistsError):
    """The output file exists and may not be replaced (no ``force``), or appeared meanwhile."""


class UnknownNameError(HistoryError, KeyError):
    """An observable or model array that the history does not hold."""


class InputError(SimError, ValueError):
    """A bad command-line value (or function argument) that is not part of a scene."""


class NumericalError(SimError, ArithmeticError):
    """The integration blew up (non-finite state or runaway energy), or a result is not computable.

    ``result``: what a failed run recorded (:func:`sim.run` sets it), None for a failure
    before any step (a drive that cannot be computed).
    """

    exit_code = 3
    result = None
