"""History IO: HDF5 files after H5MD (step/time/value triplets), see the README, "History files".

``reader`` opens a history for reading; ``compare`` diffs two of them.
"""

from sim.history.reader import History, open_history

__all__ = ["History", "open_history"]
