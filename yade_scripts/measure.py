"""Measure a packing at rest (no vibration) and write a one-sample history.

    yade -n -x yade_scripts/measure.py PACK.yade.gz --history H.h5 [--json]
    python3 yade_scripts/measure.py ...        (Debian's /usr/bin/python3; no ports)

Runs a few resting steps (forces are empty after loading), then writes the full
measurement (surface height, central solid fraction, structure angles, fabric,
wall pressure bands, floor force / weight) to /yade/rest.
"""

import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))
import demcommon as dc  # noqa: E402
from demcommon import O  # noqa: E402


def main(argv):
    ap = dc.OneLineParser("Measure a packing made by deposit.py (YADE).")
    ap.add_argument("packing", metavar="PACK.yade.gz", help="packing written by deposit.py")
    ap.add_argument("--history", required=True, metavar="H.h5", help="HDF5 history to write")
    ap.add_argument("--json", action="store_true", help="print the scalars as JSON on stdout")
    ap.add_argument("--steps", type=int, default=20,
                    help="resting steps before measuring, range [1, 10000000] (default 20)")
    ap.add("--band-height", "measure.band_height")
    args, over = ap.parse(argv)
    if not 1 <= args.steps <= 10_000_000:
        raise dc.UsageError("--steps must be in [1, 10000000], got %d" % args.steps)
    stored = dc.load_packing(args.packing)
    p = dict(stored)
    for k, v in over.items():
        if k.startswith("measure."):
            p[k] = dc.check_value(k, v)
        else:
            dc.note("%s ignored: only measure.* keys apply to a stored packing" % k)
    bed = dc.Bed()
    O.engines = dc.engines(p["dem.damping"])
    O.run(args.steps, True)
    names = ["settlement", "floor_displacement", "surface_height", "solid_fraction",
             "structure_angle_mean", "structure_angle_median", "structure_angle_load_weighted",
             "coordination_number", "energy_kinetic"]
    hist = dc.History(args.history, p, "measure.py %s" % os.path.basename(args.packing), names)
    hist.set_attrs(dc.dem_attrs(p, bed))
    hist.set_attrs({"script": "measure.py", "packing_file": os.path.basename(args.packing)})
    sc, arrays = dc.full_measure(p, bed)
    q = dc.quick_measure(p, bed, sc["surface_height"])
    q["floor_displacement"] = 0.0
    hist.append(0, 0.0, q)
    hist.write_state("rest", sc, arrays)
    hist.close("complete")
    if args.json:
        print(json.dumps(sc))
        sys.stdout.flush()


dc.main_guard(main)
