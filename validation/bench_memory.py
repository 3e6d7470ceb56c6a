"""Memory of a long run with full per-layer recording: peak RSS stays bounded by the
record buffer, not the run length. Runs 1e8 layer-steps (1000 layers x 1e5 steps)
recording every per-layer observable, and prints the peak RSS and the file size.
Usage: ``python validation/bench_memory.py [OUT.h5]``.
"""

import os
import resource
import sys
import tempfile
import time

from sim.api import load_scene, run_to_file

if __name__ == "__main__":
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(tempfile.mkdtemp(), "memory.h5")
    scene = load_scene("wheat-model-bin-thesis", [
        "layers.count=1000", 'model.contact="linear"', "run.dt=1e-4", "run.duration=10.0",
        "run.record_interval=1e-2", 'run.record=["displacement", "velocity", "contact_force"]',
    ])
    t0 = time.perf_counter()
    s = run_to_file(scene, out, quiet=True)
    wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    layer_steps = s["steps"] * 1000
    print(f"layer-steps {layer_steps:.3g}  wall {wall:.1f} s  peak RSS {peak:.0f} MB  "
          f"file {os.path.getsize(out) / 2**20:.1f} MB  goal < 300 MB: {'met' if peak < 300 else 'NOT met'}")
