"""No consolidation (``model.consolidation = "none"``): the layers never settle; every phase is empty."""

import sys
from collections import namedtuple

from sim.core.jit import jit
from sim.model.laws.registry import Filled, law_from_module

NAME = "none"
State = namedtuple("State", [])
Acc = namedtuple("Acc", [])
Const = namedtuple("Const", [])
Params = namedtuple("Params", [])
Tables = namedtuple("Tables", [])


def fill(ctx):
    return Filled()


@jit(inline="always")
def pre(b, i, dn):
    return 0.0


@jit(inline="always")
def post(b, i, dq, f):
    pass


@jit(inline="always")
def after(b, step, dn, V):
    pass


@jit(inline="always")
def fold(b):
    pass


def ref_pre(b, dn):
    return None


def ref_post(b, dq, f):
    pass


def ref_after(b, step, dn, V, z_next):
    pass


def ref_fold(b):
    pass


LAW = law_from_module(sys.modules[__name__], closes=False, amplitude=False)
