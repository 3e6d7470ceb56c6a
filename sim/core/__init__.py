"""Compiled kernels: plain float64 arrays in SI units in, arrays out.

Nothing here imports the scene, IO or CLI layers (or scipy). ``reference.py`` holds
a plain-numpy implementation of the same step: the oracle for tests and benchmarks.
"""
