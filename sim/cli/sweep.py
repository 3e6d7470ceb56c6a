"""Run a scene over a grid or random samples of its keys, on one core, a process pool or a Dask cluster.

    sim sweep wheat-model-bin --grid excitation.amplitude=2e-4,4e-4 --grid excitation.frequency=20,30 -o map.h5
    sim sweep wheat-model-bin --samples 50 --dist material.unit_area_rigidity=normal:6.63e5,5e4 -o band.h5 \\
        --executor local --workers 2
    sim sweep SCENE ... --executor dask --scheduler tcp://host:8786

Every point's scene is checked before anything runs (a bad key or value: exit 2). Each
point runs into its own history in ``SWEEP.points/``; the index ``SWEEP.h5`` holds the
table of points (parameters, status, settlement, amplitude of maximum settlement, wall
time) and links to the histories; ``sim info`` and ``sim plot`` read it. Rerunning the
same command resumes: finished points are skipped. Ctrl-C or SIGTERM stops the sweep (exit
130 / 143; the index is marked interrupted, the point under way pending). A point that fails is
recorded with its error and does not stop the sweep; the exit code is then 3.
"""

import sys

from sim.cli import add_set_option, json_text
from sim.sweep import EXECUTORS, sweep
from sim.sweep.points import parse_dist, parse_grid


def add_args(p):
    p.add_argument("scene", help="named scene (sim scenes) or path to a .toml file")
    p.add_argument("--grid", action="append", default=[], metavar="KEY=V1,V2,...",
                   help="values of a dotted scene key (TOML values, comma-separated; repeatable: a full grid)")
    p.add_argument("--zip", action="store_true", help="take the grid lists side by side instead of every combination")
    p.add_argument("--samples", type=int, default=0, metavar="N", help="random draws of the --dist keys")
    p.add_argument("--dist", action="append", default=[], metavar="KEY=KIND:A,B",
                   help="distribution of a key: normal:MEAN,SD, uniform:LO,HI or lognormal:MEDIAN,SIGMA")
    p.add_argument("--seed", type=int, default=0, help="seed of the random draws (default 0)")
    add_set_option(p, "run.duration=2")
    p.add_argument("-o", "--output", required=True, metavar="SWEEP.h5", help="the index file (histories go to "
                   "SWEEP.points/)")
    p.add_argument("--executor", choices=EXECUTORS, default="serial",
                   help="serial (this process), local (a process pool) or dask (a Dask cluster)")
    p.add_argument("--workers", type=int, help="worker processes of local or of a started LocalCluster "
                   "(default: the number of cores)")
    p.add_argument("--scheduler", metavar="ADDR", help="address of a running Dask scheduler (tcp://host:8786); "
                   "without it --executor dask starts a LocalCluster")
    p.add_argument("--json", action="store_true", help="print the table of points as one JSON object")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines")


def run(args):
    grids = [parse_grid(g) for g in args.grid]
    dists = [parse_dist(d) for d in args.dist]
    res = sweep(args.scene, args.output, grids=grids, zipped=args.zip, samples=args.samples, dists=dists,
                seed=args.seed, sets=args.overrides, executor=args.executor, workers=args.workers,
                scheduler=args.scheduler, quiet=args.quiet or args.json)
    if args.json:
        print(json_text({k: v for k, v in res.items()}))
    else:
        done = len(res["points"]) - res["failed"]
        print(f"{args.output}: {done} of {len(res['points'])} points complete ({res['skipped']} from before), "
              f"{res['run']} run in {res['wall_time']:.1f} s on {res['executor']} x {res['workers']}"
              + (f"; {res['failed']} failed (see sim info {args.output})" if res["failed"] else ""))
    if res["failed"]:
        print(f"sim sweep: {res['failed']} point(s) failed; their errors are in the index", file=sys.stderr)
        return 3
    return 0
