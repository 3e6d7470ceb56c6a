"""Package exceptions. The CLI turns each into one line on stderr and an exit code."""


class SimError(Exception):
    """Base class of every error the package raises on purpose."""

    exit_code = 2


class SceneError(SimError):
    """A scene file or --set override is invalid. Carries the file and the key."""

    def __init__(self, message, key=None, source=None):
        self.key = key
        self.source = source
        prefix = f"{source}: " if source else ""
        super().__init__(prefix + message)


class HistoryError(SimError):
    """A history file is missing, unreadable, truncated or of another format."""

    def __init__(self, message, path=None):
        self.path = path
        prefix = f"{path}: " if path else ""
        super().__init__(prefix + message)


class InputError(SimError):
    """A bad command-line value that is not part of a scene."""


class NumericalError(SimError):
    """The integration blew up (non-finite state or runaway energy), or a result is not computable.

    ``result``: what a failed run recorded (:func:`sim.run` sets it), None for a failure
    before any step (a drive that cannot be computed).
    """

    exit_code = 3
    result = None
