"""The compaction fit's grid: the nodes of the kinetics, the twin runs at each node, their cache.

The kinetics of the law (``sim.model.compaction``) sets how the reduced age grows with the
drive, which the chain's dynamics set, so each twin must be run: once per node of
:data:`GRIDS`, at the reference room :data:`REF_STRAIN`, its settlement curve at
:data:`CURVE_POINTS` kept in the cache (validation/data/compaction_grid.npz, NaN where a node was
not run). validation/compaction_fit.py fits the densest state on these curves and chooses the node.
"""

import itertools
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

#: the grid of the shipped twin (its wall: sim.model.compaction.TWIN_WALL), and of the twin with the other
#: wall (the page sets it beside the shipped one; a fresh grid runs its nodes in their cost order there)
CACHE = os.path.join(HERE, "data", "compaction_grid.npz")
OTHER_FILES = {"none": "compaction_grid_nowall.npz", "jenkins": "compaction_grid_jenkins.npz"}


def shipped_wall():
    """The wall of the shipped twin (sim.model.compaction.TWIN_WALL)."""
    from sim.api import TWIN_WALL

    return TWIN_WALL


def other_wall():
    """The wall the page compares the shipped twin's with: a Jenkins wall or none, whichever it is not."""
    return "none" if shipped_wall() == "jenkins" else "jenkins"


def other_cache():
    return os.path.join(HERE, "data", OTHER_FILES[other_wall()])
#: the room (q_max / h) the grid's twins run with: near the cases' own (0.12-0.22 with the fitted
#: densest state). The proportion held to 2.1 % at the first calibration's node (r27, 30 Hz, Gamma 1
#: at 0.12); at a node shipped since (knight, x0 0.8, B 0.2, x1 1.2) the same case is 11.6 % below it at
#: 0.12 and 5.3 % at 0.22 (the bed near Gamma 1 stiffens with its closure, which feeds back on X),
#: the tall bed at Gamma 2 within 0.5 %: the cross-validation's scaled predictions of the slow drives
#: carry up to SEPARABILITY_TOL of this approximation (the page's "Every case" table runs each twin
#: itself, unscaled). Running the grid at each case's own room removes it (not done yet)
REF_STRAIN = 0.17
SEPARABILITY_TOL = 0.12
#: the kinetics nodes: per entry a kinetics (sim.model.compaction) and its x0, shape (B), x1, strain_ref
#: (eps_ref of B's strain-amplitude factor, 0: off); tau0 = 1 cycle. knight: the drive sets the time
#: scale, tau0 exp(X0 / X); knight-rate: the rate of the logarithm, B exp(-X0 / X) (a slow drive creeps
#: from the first cycle, as the DEM at Gamma 0.5 does). The later entries add the cyclic strain
#: amplitude (the stiffer bed at Gamma 1 settles a quarter as much) around the nodes the stress
#: ratio alone chose (knight, and knight-rate, which the folds without the stiff bed chose) and
#: beyond the first strain nodes' edge (low x0, high B)
GRIDS = [("knight", {"x0": (0.0, 0.4, 0.8, 1.1, 1.4, 1.8, 2.3), "shape": (0.1, 0.2, 0.3, 0.4, 0.55),
                     "x1": (0.5, 0.8, 1.2, 2.0), "strain_ref": (0.0,)}),
         ("knight-rate", {"x0": (0.2, 0.4, 0.8, 1.2, 1.8), "shape": (0.2, 0.3, 0.6, 1.0, 1.6), "x1": (0.5, 0.8, 1.2),
                          "strain_ref": (0.0,)}),
         ("knight", {"x0": (0.4, 0.8, 1.1), "shape": (0.2, 0.3, 0.4), "x1": (1.2, 2.0),
                     "strain_ref": (1.5e-5, 2e-5, 3e-5, 4e-5)}),
         ("knight", {"x0": (0.0, 0.2), "shape": (0.4, 0.55, 0.7), "x1": (1.2,), "strain_ref": (2e-5, 3e-5, 4e-5)}),
         ("knight", {"x0": (0.4,), "shape": (0.55, 0.7), "x1": (1.2,), "strain_ref": (2e-5, 3e-5, 4e-5)}),
         ("knight-rate", {"x0": (0.2, 0.4, 0.8), "shape": (0.2, 0.3, 0.6), "x1": (0.8, 1.2),
                          "strain_ref": (2e-5, 3e-5, 4e-5)}),
         ("knight-rate", {"x0": (0.0, 0.1), "shape": (0.2, 0.3, 0.6), "x1": (0.5, 0.8),
                          "strain_ref": (2e-5, 3e-5, 4e-5)}),
         ("knight-rate", {"x0": (0.2,), "shape": (0.2, 0.3, 0.6), "x1": (0.5,), "strain_ref": (2e-5, 3e-5, 4e-5)}),
         # the amplitude function's exponent n below HCA's 2: the stiff beds at Gamma 1 settle alike at
         # E 5e7 and 1e8 Pa (a third to a half of the 1e7 Pa bed's), which n = 2 cannot give (it makes the
         # 1e8 Pa bed settle a third of the 5e7 Pa bed's)
         ("knight-rate", {"x0": (0.2, 0.4), "shape": (0.2, 0.3), "x1": (0.8,), "strain_ref": (2e-5, 4e-5, 6e-5, 1e-4),
                          "strain_exponent": (0.5, 1.0)}),
         # the flight factor (flight_ref): the stiff beds settle two thirds of the base bed's at Gamma 1.5, at
         # 30 and 60 Hz alike, where every landing's strain is above eps_ref
         ("knight-rate", {"x0": (0.2,), "shape": (0.3, 0.5), "x1": (0.8,), "strain_ref": (4e-5, 6e-5),
                          "strain_exponent": (0.5, 1.0), "flight_ref": (1.2, 1.6, 2.4)})]
NODE_KEYS = ("x0", "shape", "x1", "strain_ref", "strain_exponent", "flight_ref")
#: a key an entry of GRIDS leaves out, and a cache written before the key existed, take its value here
#: (the law's value when the key was added)
NODE_DEFAULTS = {"strain_ref": 0.0, "strain_exponent": 2.0, "flight_ref": 0.0}
#: fractions of a run's shaking at which its curve is compared (the last is the end of shaking)
CURVE_POINTS = np.linspace(0.025, 1.0, 40)


def nodes():
    """Every node of :data:`GRIDS`: dicts of kinetics (name), x0, shape, x1, strain_ref, strain_exponent."""
    return [dict(kinetics=kin, **dict(zip(NODE_KEYS, v))) for kin, grid in GRIDS
            for v in itertools.product(*(grid.get(k, (NODE_DEFAULTS.get(k),)) for k in NODE_KEYS))]


def _node_key(node):
    """The node as numbers (the kinetics by its kernel code, sim.model.compaction.KINETICS), as the cache keys it."""
    from sim.api import KINETICS

    return (float(KINETICS[node["kinetics"]]),) + tuple(float(node[k]) for k in NODE_KEYS)


def _twin_curve(args):
    """(case, node index, model curve at CURVE_POINTS, final) of one twin run at the reference room."""
    name, i, node, run, wall = args
    from compaction_analysis import model_run

    sets = [f"compaction.{k}={float(node[k])!r}" for k in NODE_KEYS]
    sets += [f'compaction.kinetics="{node["kinetics"]}"', "compaction.tau0=1.0", f"compaction.max_strain={REF_STRAIN!r}",
             f'model.wall="{wall}"']
    _, out = model_run(run, sets)
    curve = np.interp(CURVE_POINTS * run["duration"], out["time"], out["settlement"])
    return name, i, curve, float(out["settlement"][-1])


def run_twins(have, runs, pairs, workers, cache, wall):
    """Run the (case, node index) twins (with ``wall``) on a process pool into ``have``, saving every 200."""
    if not pairs:
        return
    slim = {name: {k: v for k, v in runs[name].items() if k != "bands"} for name in {n for n, _ in pairs}}
    todo = [(name, int(i), nodes()[i], slim[name], wall) for name, i in pairs]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(workers) as pool:
        for k, (name, i, curve, final) in enumerate(pool.map(_twin_curve, todo, chunksize=4)):
            have["cases"][name]["curve"][i], have["cases"][name]["final"][i] = curve, final
            if k % 200 == 0:
                print(f"grid: {k} of {len(todo)} twin runs, {time.perf_counter() - t0:.0f} s", file=sys.stderr)
                if k:
                    save_cache(have, cache, wall)  # an interrupted grid keeps what it ran


def load_cache(cache=CACHE, wall=None):
    """The cached twin curves, each case's arrays on :func:`nodes` (NaN where a node was not run); empty
    when the cache's twins had another wall than ``wall`` (default: the shipped twin's for CACHE)."""
    wall = wall or (shipped_wall() if os.path.abspath(cache) == os.path.abspath(CACHE) else None)
    out = {"cases": {}, "grid": GRIDS, "ref_strain": REF_STRAIN, "points": CURVE_POINTS}
    if not os.path.exists(cache):
        return out
    z = np.load(cache, allow_pickle=False)
    meta = json.loads(str(z["meta"]))
    if meta["ref_strain"] != REF_STRAIN or len(meta["points"]) != len(CURVE_POINTS):
        return out  # another reference room or other curve points: start again
    if wall is not None and meta.get("twin_wall", "none") != wall:
        return out  # twins of another wall (a cache from before the key: none): start again
    # nodes stored before a key existed have its NODE_DEFAULTS value
    index = {tuple(node) + tuple(NODE_DEFAULTS[k] for k in NODE_KEYS[len(node) - 1:]): j
             for j, node in enumerate(meta["nodes"])}
    where = [index.get(_node_key(node)) for node in nodes()]
    for name in meta["cases"]:
        curve = np.full((len(where), len(CURVE_POINTS)), np.nan)
        final = np.full(len(where), np.nan)
        stored_curve, stored_final = z[name + "/curve"], z[name + "/final"]  # each read (unpacked) once
        for i, j in enumerate(where):
            if j is not None:
                curve[i], final[i] = stored_curve[j], stored_final[j]
        out["cases"][name] = {"curve": curve, "final": final}
    return out


def save_cache(have, cache, wall):
    meta = {"nodes": [list(_node_key(node)) for node in nodes()], "keys": ["kinetics"] + list(NODE_KEYS),
            "ref_strain": REF_STRAIN, "points": [float(v) for v in CURVE_POINTS],
            "cases": sorted(have["cases"]), "tau0": 1.0, "twin_wall": wall}
    arrays = {"meta": np.array(json.dumps(meta))}
    for name, c in have["cases"].items():
        arrays[name + "/curve"] = c["curve"]
        arrays[name + "/final"] = c["final"]
    tmp = cache + ".part.npz"
    np.savez_compressed(tmp, **arrays)
    os.replace(tmp, cache)

