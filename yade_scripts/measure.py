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
import dem_bed as db  # noqa: E402
import dem_params as dp  # noqa: E402
from dem_history import History, observable_names  # noqa: E402
from dem_bed import O  # noqa: E402


def main(argv):
    ap = dp.OneLineParser("Measure a packing made by deposit.py (YADE).")
    ap.add_argument("packing", metavar="PACK.yade.gz", help="packing written by deposit.py")
    ap.add_argument("--history", required=True, metavar="H.h5", help="HDF5 history to write")
    ap.add_argument("--json", action="store_true", help="print the scalars as JSON on stdout")
    ap.add_argument("--steps", type=int, default=20,
                    help="resting steps before measuring, range [1, 10000000] (default 20)")
    ap.add("--band-height", "measure.band_height")
    args, over = ap.parse(argv)
    if not 1 <= args.steps <= 10_000_000:
        raise dp.UsageError("--steps must be in [1, 10000000], got %d" % args.steps)
    stored = db.load_packing(args.packing)
    p = dict(stored)
    for k, v in over.items():
        if k.startswith("measure."):
            p[k] = dp.check_value(k, v)
        else:
            dp.note("%s ignored: only measure.* keys apply to a stored packing" % k)
    bed = db.Bed()
    O.engines = db.engines(p["dem.damping"])
    O.run(args.steps, True)
    hist = History(args.history, p, "measure.py %s" % os.path.basename(args.packing),
                   observable_names(), db.CREATOR)
    hist.set_attrs(db.dem_attrs(p, bed))
    hist.set_attrs({"script": "measure.py", "packing_file": os.path.basename(args.packing)})
    sc, arrays = db.full_measure(p, bed)
    q = db.quick_measure(p, bed, sc["surface_height"])
    q["floor_displacement"] = 0.0
    hist.append(0, 0.0, q)
    hist.write_state("rest", sc, arrays)
    hist.close("complete")
    if args.json:
        print(json.dumps(sc))
        sys.stdout.flush()


dp.main_guard(main)
