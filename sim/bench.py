"""Kernel throughput: compiled kernel vs the numpy reference, measured in one run.

Both backends step the same scene from the same state with the same drive samples.
``kernel`` figures time the kernel call alone (the drive is sampled beforehand, as the
driver does per chunk); ``stepping`` times the driver's ``advance`` (kernel plus drive
sampling and chunk bookkeeping). Figures are layer-steps per second (layers x steps /
wall seconds), best of ``repeats`` timings to damp machine noise. The reference is
timed over fewer steps (it is about 100x slower), which is exact for a per-step loop.
"""

import time

import numpy as np

from sim.core.state import Drive
from sim.integrate import Simulation


def _kernel_timer(scene, backend, n_steps):
    """(layers, call(n)): one kernel call of n steps from the same start, drive sampled beforehand."""
    sim = Simulation(scene, backend=backend)
    sim.set_initial()
    t = np.arange(n_steps + 1) * sim.dt
    z, zd, om, ph = sim.excitation.sample(t)
    rec = sim.make_recorder(capacity=n_steps // sim.rec_every + 2)
    bundles = sim.bundles._replace(records=rec.records)
    state0, acc0 = sim.state_block.copy(), sim.acc_block.copy()

    def call(n):
        sim.state_block[...] = state0
        sim.acc_block[...] = acc0
        sim.kernel(n, 0, 0, bundles, Drive(z[:n + 1], zd[:n + 1], om[:n + 1], *ph[:, :n + 1]))

    call(min(n_steps, 10))  # compile / warm caches outside the timing
    return sim.chain.n, call


def _kernel_rate(scene, backend, n_steps, repeats):
    n, call = _kernel_timer(scene, backend, n_steps)
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        call(n_steps)
        best = min(best, time.perf_counter() - t0)
    return n * n_steps / best


def compare(scene, other, n_steps=200_000, repeats=5):
    """Kernel layer-steps/s of ``scene`` and ``other``, timed alternately (best of ``repeats``
    each), so that machine noise hits both alike. Returns (rate, other_rate)."""
    timers = [_kernel_timer(sc, "numba", n_steps) for sc in (scene, other)]
    best = [float("inf"), float("inf")]
    for _ in range(repeats):
        for j, (_n, call) in enumerate(timers):
            t0 = time.perf_counter()
            call(n_steps)
            best[j] = min(best[j], time.perf_counter() - t0)
    return tuple(n * n_steps / b for (n, _c), b in zip(timers, best))


def stepping_rate(scene, n_steps, repeats):
    best = float("inf")
    for _ in range(repeats):
        sim = Simulation(scene)
        sim.set_initial()
        rec = sim.make_recorder(capacity=n_steps // sim.rec_every + 2)
        sim.advance(10, rec)
        t0 = time.perf_counter()
        sim.advance(n_steps, rec)
        best = min(best, time.perf_counter() - t0)
    return sim.chain.n * n_steps / best


def bench(scene, kernel_steps=200_000, reference_steps=2_000, repeats=5):
    """Return {kernel_layer_steps_per_s, reference_layer_steps_per_s, ratio,
    stepping_layer_steps_per_s, n_layers, scene}."""
    k = _kernel_rate(scene, "numba", kernel_steps, repeats)
    r = _kernel_rate(scene, "numpy", reference_steps, 1)
    s = stepping_rate(scene, kernel_steps, max(1, repeats // 2))
    return {"scene": scene.name, "n_layers": Simulation(scene).chain.n, "kernel_layer_steps_per_s": k,
            "reference_layer_steps_per_s": r, "ratio": k / r, "stepping_layer_steps_per_s": s}
