"""Kernel throughput: compiled kernel vs the numpy reference, measured in one run.

Both backends step the same scene from the same state; the figure is layer-steps
per second (layers x steps / wall seconds) of the stepping alone (no file IO),
best of ``repeats`` timings to damp machine noise. The reference is timed over
fewer steps (it is about 100x slower) and its rate extrapolated linearly, which
is exact for a per-step loop.
"""

import time

from sim.integrate import Simulation


def _rate(scene, backend, n_steps, repeats):
    best = float("inf")
    for _ in range(repeats):
        sim = Simulation(scene, backend=backend)
        sim.set_initial()
        rec = sim.make_recorder(capacity=max(16, n_steps // sim.rec_every + 2))
        sim.advance(min(n_steps, 10), rec)  # compile / warm caches outside the timing
        rec.count = 0
        t0 = time.perf_counter()
        sim.advance(n_steps, rec)
        best = min(best, time.perf_counter() - t0)
    return sim.chain.n * n_steps / best


def bench(scene, kernel_steps=200_000, reference_steps=2_000, repeats=3):
    """Return {kernel_layer_steps_per_s, reference_layer_steps_per_s, ratio, n_layers, scene}."""
    k = _rate(scene, "numba", kernel_steps, repeats)
    r = _rate(scene, "numpy", reference_steps, 1)
    return {"scene": scene.name, "n_layers": Simulation(scene).chain.n, "kernel_layer_steps_per_s": k,
            "reference_layer_steps_per_s": r, "ratio": k / r}
