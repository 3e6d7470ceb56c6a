"""numba settings in one place. ``NUMBA_DISABLE_JIT=1`` runs the kernels as Python."""

import numba

JIT_FLAGS = {"cache": True, "fastmath": False, "error_model": "numpy"}


def jit(**overrides):
    """``numba.njit`` with the package flags, optionally overridden per kernel."""
    return numba.njit(**{**JIT_FLAGS, **overrides})
