"""Kernel throughput benchmark: compiled kernel vs numpy reference, in one run.

Prints layer-steps per second of both backends on the default scene (and a few
component combinations), their ratio, and the driver's stepping rate (kernel plus
drive sampling). Goal: >= 1e8 layer-steps/s on one core
and >= 30x the reference. Usage: ``python validation/bench_kernel.py``.
"""

from sim.bench import bench
from sim.scene import load_scene

CASES = [
    ("default: friction + wedge-in", []),
    ("linear, no damping", ['model.contact="linear"', 'model.damping="none"', 'model.consolidation="none"']),
    ("viscous, no consolidation", ['model.damping="viscous"', "model.damping_ratio=0.05",
                                   'model.consolidation="none"']),
    ("relative viscous", ['model.damping="viscous"', "model.damping_ratio=0.05",
                          'model.damping_reference="relative"', 'model.consolidation="none"']),
    ("coulomb (absolute)", ['model.damping="coulomb"']),
]

if __name__ == "__main__":
    print(f"{'case':32s} {'kernel':>12s} {'reference':>12s} {'ratio':>7s} {'stepping':>12s}")
    for label, ov in CASES:
        r = bench(load_scene("wheat-model-bin", ov))
        print(f"{label:32s} {r['kernel_layer_steps_per_s']:12.3e} {r['reference_layer_steps_per_s']:12.3e} "
              f"{r['ratio']:7.1f} {r['stepping_layer_steps_per_s']:12.3e}")
