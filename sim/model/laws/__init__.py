"""Consolidation laws, one module each (``model.consolidation``); see :mod:`sim.model.laws.registry`.

To add a law: write a module like :mod:`sim.model.laws.wedge_in` (its namedtuples, ``fill``,
the jitted phases and their numpy twins) and register its ``LAW``, here for a built-in law or
with :func:`register` from anywhere else.
"""

from sim.model.laws import compaction, none, wedge_in
from sim.model.laws.registry import (LAWS, FillContext, Filled, Law, law_for, law_from_module, register,
                                     unregister)

for _module in (none, wedge_in, compaction):
    register(_module.LAW)

__all__ = ["LAWS", "FillContext", "Filled", "Law", "law_for", "law_from_module", "register", "unregister"]
