"""Layered simulator of bulk solids in storage bins under vertical vibration.

The physics follows T. Ge (2003), "Behavior of bulk solid materials subject to
vertical vibration in storage bins" (PhD thesis): a chain of layers with masses,
inter-layer springs set by the structure angle (Eq. 4-5, 4-14), friction dampers
(Eq. 4-3) and wedge-in consolidation (Sec. 4.3), stepped in the time domain.
"""

__version__ = "0.1.0"


def open_history(path):
    """Open a history file for reading; see :class:`sim.history.reader.History`."""
    from sim.history.reader import open_history as _open

    return _open(path)


__all__ = ["__version__", "open_history"]
