"""No consolidation (``model.consolidation = "none"``): the layers never settle; the law has no phases."""

import sys
from collections import namedtuple

from sim.model.laws.registry import Filled, law_from_module

NAME = "none"
State = namedtuple("State", [])
Acc = namedtuple("Acc", [])
Const = namedtuple("Const", [])
Params = namedtuple("Params", [])
Tables = namedtuple("Tables", [])


def fill(ctx):
    return Filled()


LAW = law_from_module(sys.modules[__name__], closes=False, amplitude=False)
