"""Fit and cross-validate the compaction law on the stored DEM runs, by groups.

    python3 validation/compaction_fit.py --grid      # (re)make the grid cache, about 30-60 min on 2 cores
    python3 validation/compaction_fit.py             # the fit and the cross-validation from the cache
    python3 validation/compaction_fit.py --ship      # and write the fit into sim/model/compaction.py

``validation/compaction_report.py`` renders what :func:`analyse` returns.

Method. The law (``sim.model.compaction``) has two parts that separate:

* the kinetics, ``x0``, ``shape`` (B of the inverse-logarithmic law), ``x1`` and ``strain_ref``
  (``tau0`` = 1 cycle): how the reduced age grows with the drive, which the chain's
  dynamics set, so each twin must be run;
* the densest state, ``q_max / h = 1 - phi_0 / phi_inf`` with
  ``phi_inf = fraction + friction_slope (tan phi - tan 25 deg) + restitution_slope (en - 0.5)``
  (:func:`sim.model.compaction.densest_fraction`), which scales every closure of a run:
  at a fixed drive the kinetics moves q / q_max, so a twin run with a reference room
  ``REF_STRAIN`` gives the run at any room by proportion (checked here on every case at
  two rooms: :func:`separability`; the closures feed back on the dynamics only through
  the layers' thickness).

So the twins run once per node of a grid of the kinetics (:data:`GRIDS`), with
``compaction.max_strain = REF_STRAIN``; per node the densest-state parameters are a small
least-squares problem on the scaled curves, and the best node is the fit. The same cache
serves every fold of the leave-one-group-out cross-validation (:data:`GROUPS`): each fold
picks its node and densest state on the other cases and predicts its own, each held-out case by
its own twin run at that node and densest state at its own room (:func:`exact_errors`: the scaling
from ``REF_STRAIN`` chooses, it does not predict; ``COMPACTION_FIT_WORKERS`` processes). The grid's
spacing bounds how well the kinetics is resolved (the report states the node chosen).

Prediction band: each fold's prediction carries +-BAND_Z x the RMS relative error of the
final settlement on the cases the fold was fitted on; the report counts how often the
held-out DEM runs fall inside.

Residuals of a case: the final settlement over the DEM's final, and the settlement curve
(the DEM's per-cycle maximum, the bed resting on the floor) at :data:`CURVE_POINTS`
fractions of the run, over the DEM's final, weighted :data:`CURVE_WEIGHT`.
"""

import argparse
import atexit
import json
import math
import os
import re
import sys
import tomllib
from concurrent.futures import ProcessPoolExecutor

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

# the grid of twin runs and its cache (the names the tests and the page use of it too)
from compaction_grid import (CACHE, CURVE_POINTS, GRIDS, NODE_DEFAULTS, NODE_KEYS, REF_STRAIN, SEPARABILITY_TOL,  # noqa: E402,F401
                             load_cache, nodes, other_cache, other_wall, run_twins, save_cache, shipped_wall)

DATA = os.path.join(HERE, "data", "yade")
#: a case new to the cache runs only the nodes whose cost, fitted on the cases the cache holds at
#: every node, is within PRUNE times the best (the others are far from any fit: on the first 35 runs
#: 20 of 188 nodes were within 1.5 times the best, and every fold chose among them); a fit uses only
#: the nodes every one of its cases has
PRUNE = 1.5
CURVE_WEIGHT = 0.5
DENSEST_KEYS = ("fraction", "friction_slope", "restitution_slope")
#: half-width of a fold's prediction band, in RMS relative errors of the cases it was fitted on
BAND_Z = 2.0
DENSEST_START = (0.6, 0.0, 0.0)
#: the fit is robust (Cauchy loss: quadratic below this relative residual, logarithmic above), so that a
#: case the law cannot follow does not set the parameters of every other: the DEM at E 5e7 Pa and
#: Gamma 1 settles a quarter of the E 1e7 Pa bed's, which a law driven by the stress ratio alone
#: cannot see (validation/report/compaction.md, "Where the law fails")
ROBUST_SCALE = 0.2
DENSEST_BOUNDS = ((0.5, -0.5, -0.5), (0.74, 0.5, 0.5))
#: what the law is fitted to: "stored", the settlement as stored from the poured bed, or "drive", each
#: run's drive's part (the bed's own collapse, which its packing shows held still, taken off, from the
#: collapsed bed: compaction_analysis.drive_part; the grid's cached twins of such a run ran from its
#: stored fill, a few per cent above the collapsed bed's: they choose the node and the densest state, the
#: held-out predictions run each twin from the collapsed bed). The DEM chose "stored": two packings of
#: one case agree better on their stored settlement than on their drive's parts, and the law fitted to
#: the drive's parts predicts its held-out runs worse (validation/report/compaction.md, "The DEM beds'
#: own collapse"): a packing that collapses by itself has compacted what the drive would have
TARGET = "stored"
#: processes for the held-out twins (COMPACTION_FIT_WORKERS)
WORKERS = int(os.environ.get("COMPACTION_FIT_WORKERS", "2"))


# ----------------------------------------------------------------------------- cases
def campaign_runs(target=None):
    """name -> run dict of every stored shaken DEM run the fit uses, with its material and groups;
    ``target`` (default :data:`TARGET`): "stored", the settlement as stored, or "drive", each run's drive's
    part (compaction_analysis.drive_part), a run whose drive's part is not resolved left out."""
    from compaction_analysis import dem_runs

    runs = dem_runs(target or TARGET)
    return {n: r for n, r in runs.items() if r.get("resolved", True)}


def groups_of(run):
    """The groups a case belongs to: its material, its frequency band, its bin and depth, a long hold."""
    name = run["name"]
    mat = "base"
    if run["friction"] != 25.0:
        mat = f"friction {run['friction']:g} deg"
    elif run["en"] != 0.5:
        mat = f"restitution {run['en']:g}"
    elif run["young"] != 1e7:
        mat = f"E {run['young']:g} Pa"
    f = run["frequency"]
    band = "15-20 Hz" if f <= 20 else "25-30 Hz" if f <= 30 else "40-45 Hz" if f <= 45 else "50-80 Hz"
    bin_ = name.split("_")[0]
    other = re.fullmatch(r"(r\d+(?:d\d+)?)(?:f\d+|e\d+|y\d+e\d+)", bin_)
    if other:  # another material in a bin (r20f15, r36d6y5e7): that bin
        bin_ = other.group(1)
    out = {"material": mat, "frequency": band, "bin": bin_}
    if run["duration"] >= 10.0:
        out["hold"] = "long hold"
    return out


def dem_curve(run, points=CURVE_POINTS):
    """The DEM's settlement at ``points`` (fractions, default :data:`CURVE_POINTS`) of its shaking: the
    per-cycle maximum (bed on the floor)."""
    from compaction_analysis import per_cycle_max

    cyc, s = per_cycle_max(run)
    return np.interp(np.asarray(points) * run["duration"], cyc / run["frequency"], s)


# ----------------------------------------------------------------------------- grid runs
def make_grid(runs, workers=2, cache=CACHE, wall=None):
    """Run the twins (with ``wall``, default the shipped twin's) the cache lacks and store it: first the
    nodes missing from the cases it holds, then the cases new to it, at the nodes :func:`promising` ranks
    on the cases that hold every node."""
    wall = wall or shipped_wall()
    have = load_cache(cache, wall)
    # the nodes most cases lack (a grid grown since, its run perhaps interrupted); a case that was run only
    # at the promising nodes keeps its gaps at the others
    held = np.sum([np.isfinite(c["final"]) for c in have["cases"].values()], axis=0) if have["cases"] else 0
    fresh = set(np.nonzero(held < 0.5 * len(have["cases"]))[0]) if have["cases"] else set()
    old = [(name, i) for name, c in have["cases"].items() if name in runs
           for i in np.nonzero(~np.isfinite(c["final"]))[0] if i in fresh]
    run_twins(have, runs, old, workers, cache, wall)
    new = [name for name in runs if name not in have["cases"]]
    if new and not have["cases"]:
        # a fresh grid (the twin changed): every node for every case, node by node in the order of the
        # nodes' cost on the prior grid, so that an interrupted grid holds the likely best nodes whole
        order = ranked_nodes(runs, cache)
        print(f"grid: {len(new)} cases at all {len(order)} nodes, in the prior grid's order", file=sys.stderr)
        for name in new:
            have["cases"][name] = {"curve": np.full((len(nodes()), len(CURVE_POINTS)), np.nan),
                                   "final": np.full(len(nodes()), np.nan)}
        run_twins(have, runs, [(name, i) for i in order for name in new], workers, cache, wall)
        new = []
    if new:
        complete = {n for n, c in have["cases"].items() if n in runs and np.all(np.isfinite(c["final"]))}
        wanted = promising(_prepared({n: runs[n] for n in complete}, have)) if complete else range(len(nodes()))
        print(f"grid: {len(new)} new cases at {len(wanted)} of {len(nodes())} nodes", file=sys.stderr)
        for name in new:
            have["cases"][name] = {"curve": np.full((len(nodes()), len(CURVE_POINTS)), np.nan),
                                   "final": np.full(len(nodes()), np.nan)}
        run_twins(have, runs, [(name, i) for name in new for i in wanted], workers, cache, wall)
    save_cache(have, cache, wall)
    return have


def extend_other_grid(runs, workers=2):
    """The other wall's cache (the page's comparison of the twin's walls, compaction_grid.other_cache()):
    the cases new to it, at the nodes that every case it holds has (the comparison fits on those)."""
    cache, wall = other_cache(), other_wall()
    have = load_cache(cache, wall)
    held = [name for name in have["cases"] if name in runs]
    complete = [i for i in range(len(nodes())) if held and all(np.isfinite(have["cases"][n]["final"][i]) for n in held)]
    new = [name for name in runs if name not in have["cases"]]
    if not (new and complete):
        return have
    print(f"grid ({wall} wall): {len(new)} new cases at its {len(complete)} complete nodes", file=sys.stderr)
    for name in new:
        have["cases"][name] = {"curve": np.full((len(nodes()), len(CURVE_POINTS)), np.nan),
                               "final": np.full(len(nodes()), np.nan)}
    run_twins(have, runs, [(name, i) for name in new for i in complete], workers, cache, wall)
    save_cache(have, cache, wall)
    return have


def ranked_nodes(runs, cache=CACHE):
    """Every node's index, cheapest first by its fitted cost on the other grid (the other of CACHE and
    compaction_grid.other_cache(): the cases it holds at every node); the grid's own order without one."""
    prior_path = other_cache() if os.path.abspath(cache) == os.path.abspath(CACHE) else CACHE
    prior = load_cache(prior_path, other_wall() if prior_path != CACHE else shipped_wall())
    complete = {n for n, c in prior["cases"].items() if n in runs and np.all(np.isfinite(c["final"]))}
    if not complete:
        return list(range(len(nodes())))
    cases = _prepared({n: runs[n] for n in complete}, prior)
    costs = np.array([_fit_node(cases, i)[1] for i in range(len(nodes()))])
    return [int(i) for i in np.argsort(np.where(np.isfinite(costs), costs, np.inf), kind="stable")]


def promising(cases):
    """Indices of the nodes whose fitted cost on ``cases`` is within :data:`PRUNE` times the best."""
    costs = np.array([_fit_node(cases, i)[1] for i in range(len(nodes()))])
    return [int(i) for i in np.nonzero(costs <= PRUNE * np.nanmin(costs))[0]]


# ----------------------------------------------------------------------------- the fit
class Cases:
    """The cases of one fit or fold as arrays: DEM curves and finals, reference model curves, materials."""

    def __init__(self, prepared):
        self.items = list(prepared)
        self.names = [c["run"]["name"] for c in self.items]
        self.dem = np.array([c["dem"] for c in self.items])                      # (cases, points) m
        self.dem_final = np.array([c["dem_final"] for c in self.items])          # (cases,) m
        self.curve = np.array([c["curve"] for c in self.items])                  # (cases, nodes, points) m
        self.final = np.array([c["final"] for c in self.items])                  # (cases, nodes) m
        self.phi0 = np.array([c["phi0"] for c in self.items])
        self.friction = np.array([c["run"]["friction"] for c in self.items])  # deg
        self.en = np.array([c["run"]["en"] for c in self.items])

    def scale(self, densest):
        """Each case's room (sim.model.compaction.densest_fraction with these parameters) over REF_STRAIN."""
        from sim.api import densest_fraction

        phi_inf = densest_fraction(self.friction, self.en, dict(zip(DENSEST_KEYS, densest)))
        return (1.0 - self.phi0 / phi_inf) / REF_STRAIN

    def residuals(self, node, densest):
        k = self.scale(densest)
        r_final = k * self.final[:, node] / self.dem_final - 1.0
        r_curve = (CURVE_WEIGHT / math.sqrt(len(CURVE_POINTS))) * (
            k[:, None] * self.curve[:, node, :] - self.dem) / self.dem_final[:, None]
        return np.concatenate([r_final, r_curve.ravel()])

    def subset(self, keep):
        out = object.__new__(Cases)
        for key, value in vars(self).items():
            out.__dict__[key] = [v for v, k in zip(value, keep) if k] if isinstance(value, list) else value[keep]
        return out


def _prepared(runs, have):
    """Per case: DEM curve and final, the model's reference curves (nodes x points), phi_0."""
    from sim.api import twin_fill

    out = []
    for name, run in runs.items():
        if name not in have["cases"]:
            continue
        data = tomllib.loads(run["toml"])
        data["dem"]["count"], data["dem"]["measured_fill"] = run["count"], run["fill"]
        out.append({"run": run, "dem": dem_curve(run), "dem_final": run["final"], "phi0": twin_fill(data)[1],
                    "curve": have["cases"][name]["curve"], "final": have["cases"][name]["final"]})
    return Cases(out)


def _fit_node(cases, i):
    """(densest parameters, cost) of the least-squares fit at node ``i`` (cost NaN where a case lacks it)."""
    from scipy.optimize import least_squares

    if not np.all(np.isfinite(cases.final[:, i])):
        return None, float("nan")
    # a material term only where the cases hold more than one value of it
    free = np.array([True, np.ptp(cases.friction) > 0, np.ptp(cases.en) > 0])
    start = np.array(DENSEST_START)
    lo, hi = np.array(DENSEST_BOUNDS[0])[free], np.array(DENSEST_BOUNDS[1])[free]

    def full(p):
        x = start.copy()
        x[free] = p
        return x

    sol = least_squares(lambda p: cases.residuals(i, full(p)), start[free], bounds=(lo, hi), loss="cauchy",
                        f_scale=ROBUST_SCALE)
    return tuple(float(v) for v in full(sol.x)), float(sol.cost)


def fit(cases, fits=None):
    """(node index, densest parameters, cost) minimising the residuals over the grid (nodes every case has);
    ``fits``: :func:`_fit_node` of every node, when already computed."""
    fits = fits if fits is not None else [_fit_node(cases, i) for i in range(len(nodes()))]
    best = None
    for i, (densest, cost) in enumerate(fits):
        if densest is not None and (best is None or cost < best[2]):
            best = (i, densest, cost)
    return best


def exponent_costs(fits):
    """The fit's cost at its best node of each strain exponent the grid holds (strain_ref on): n -> cost,
    from :func:`_fit_node` of every node."""
    best = {}
    for node, (_, cost) in zip(nodes(), fits):
        n = node["strain_exponent"]
        if node["strain_ref"] > 0.0 and np.isfinite(cost) and cost < best.get(n, np.inf):
            best[n] = cost
    return dict(sorted(best.items()))


def case_errors(cases, node, densest):
    """Per case: final error, curve RMS over the DEM's final, errors at 25 / 50 / 100 % of the run."""
    k = cases.scale(densest)
    out = []
    for j, name in enumerate(cases.names):
        curve, dem, d = k[j] * cases.curve[j, node], cases.dem[j], cases.dem_final[j]
        at = {f: float(np.interp(f, CURVE_POINTS, curve) / np.interp(f, CURVE_POINTS, dem) - 1.0)
              for f in (0.25, 0.5, 1.0)}
        out.append({"name": name, "final_error": float(k[j] * cases.final[j, node] / d - 1.0),
                    "curve_rms": float(np.sqrt(np.mean((curve - dem) ** 2)) / d), "at": at, "dem": float(d),
                    "model": float(k[j] * cases.final[j, node]), "groups": cases.items[j]["run"]["groups"]})
    return out


def _exact_twin(args):
    """(final m, curve at CURVE_POINTS m) of a case's own twin at a node and densest state, at its own room."""
    run, node, densest, extra = args
    from compaction_analysis import model_run
    from sim.api import ALL_KEYS, densest_fraction

    phi_inf = float(densest_fraction(run["friction"], run["en"], dict(zip(DENSEST_KEYS, densest))))
    # a fold fitted on one variant of a material's property may extrapolate its slope beyond what a
    # sphere packing can reach: the prediction holds it to the key's range (closest packing 0.74)
    key = ALL_KEYS["compaction.densest_fraction"]
    phi_inf = min(max(phi_inf, key.lo), key.hi)
    sets = [f"compaction.{k}={float(node[k])!r}" for k in NODE_KEYS]
    sets += [f'compaction.kinetics="{node["kinetics"]}"', "compaction.tau0=1.0",
             f"compaction.densest_fraction={phi_inf!r}"]
    _, out = model_run(run, sets + list(extra))
    return float(out["settlement"][-1]), np.interp(CURVE_POINTS * run["duration"], out["time"], out["settlement"])


def exact_twins(runs, node, densests, workers=WORKERS, extra=()):
    """[(final m, curve m)] of :func:`_exact_twin` for each run and densest-state triple, on ``workers``
    processes (the runs without their depth bands, which the twin does not use; ``extra``: more scene
    sets, e.g. the wall of the grid the fit came from)."""
    todo = [({k: v for k, v in run.items() if k != "bands"}, node, densest, tuple(extra))
            for run, densest in zip(runs, densests)]
    return twin_map(_exact_twin, todo, workers)


def twin_map(fn, items, workers=WORKERS):
    """``[fn(item) for item in items]``, on :func:`twin_pool` when ``workers`` > 1 and there are several."""
    if workers > 1 and len(items) > 1:
        return list(twin_pool(workers).map(fn, items))
    return [fn(item) for item in items]


_POOLS = {}


def twin_pool(workers):
    """A process pool of ``workers`` kept for the whole analysis (shut down at exit): a cross-validation
    runs its held-out twins fold by fold, and a pool per fold paid each time its processes' start, the
    package's import and the kernels' load from disk, about as long as the fold's own twins."""
    if workers not in _POOLS:
        _POOLS[workers] = ProcessPoolExecutor(workers)
        atexit.register(_POOLS[workers].shutdown)
    return _POOLS[workers]


def exact_errors(cases, node, densest, workers=WORKERS, extra=()):
    """:func:`case_errors` from each case's own twin run at its own room (no scaling from REF_STRAIN)."""
    got = exact_twins([c["run"] for c in cases.items], nodes()[node], [densest] * len(cases.items), workers, extra)
    out = []
    for j, (final, curve) in enumerate(got):
        dem, d = cases.dem[j], cases.dem_final[j]
        at = {f: float(np.interp(f, CURVE_POINTS, curve) / np.interp(f, CURVE_POINTS, dem) - 1.0)
              for f in (0.25, 0.5, 1.0)}
        out.append({"name": cases.names[j], "final_error": float(final / d - 1.0),
                    "curve_rms": float(np.sqrt(np.mean((curve - dem) ** 2)) / d), "at": at, "dem": float(d),
                    "model": final, "groups": cases.items[j]["run"]["groups"]})
    return out


def cross_validate(cases, exact=True, workers=WORKERS, extra=()):
    """Leave out each group of each kind, refit on the rest, predict the group.

    Each fold chooses its node and densest state on the grid's scaled curves; with ``exact`` its
    predictions are the held-out cases' own twins run at that node and densest state, at their own
    room (the scaling from REF_STRAIN, good to SEPARABILITY_TOL, then only chooses, it does not predict)."""
    folds = []
    groups = [c["run"]["groups"] for c in cases.items]
    for kind in sorted({k for g in groups for k in g}):
        labels = sorted({g[kind] for g in groups if kind in g})
        if len(labels) < 2 and kind != "hold":
            continue
        for label in labels:
            if kind == "material" and label == "base":
                continue  # the reference material: without it only the other materials' r20 runs at 30 Hz remain
            test = np.array([g.get(kind) == label for g in groups])
            if test.all():
                continue
            train = cases.subset(~test)
            node, densest, _ = fit(train)
            held = cases.subset(test)
            errs = exact_errors(held, node, densest, workers, extra) if exact else case_errors(held, node, densest)
            # the prediction band: BAND_Z times the RMS relative error of the fold's own fitted cases
            half = BAND_Z * float(np.sqrt(np.mean([e["final_error"] ** 2 for e in case_errors(train, node, densest)])))
            for e in errs:
                e["band"] = half
                e["inside"] = abs(e["final_error"]) <= half
            folds.append({"kind": kind, "group": label, "node": nodes()[node], "densest": densest, "cases": errs,
                          "mean": float(np.mean([abs(e["final_error"]) for e in errs])),
                          "worst": float(np.max([abs(e["final_error"]) for e in errs])),
                          "curve_rms_worst": float(np.max([e["curve_rms"] for e in errs]))})
    return folds


def analyse(runs=None, cache=CACHE, wall=None):
    """The fit on every case of ``cache`` and its cross-validation (each held-out case's own twin, with
    the wall the cache's twins had: ``wall``, default the shipped twin's)."""
    runs = runs if runs is not None else campaign_runs()
    wall = wall or shipped_wall()
    cases = _prepared(runs, load_cache(cache, wall))
    fits = [_fit_node(cases, i) for i in range(len(nodes()))]
    node, densest, cost = fit(cases, fits)
    extra = (f'model.wall="{wall}"',)
    return {"node": nodes()[node], "densest": dict(zip(DENSEST_KEYS, densest)), "cost": cost,
            "exponent_costs": exponent_costs(fits),
            "cases": case_errors(cases, node, densest), "folds": cross_validate(cases, extra=extra),
            "missing": sorted(set(runs) - set(cases.names)), "n_cases": len(cases.names),
            "n_common_nodes": int(np.sum(np.all(np.isfinite(cases.final), axis=0)))}


LAW = os.path.join(os.path.dirname(HERE), "sim", "model", "compaction.py")


def ship(res, path=LAW):
    """Write the fit on every case into the shipped CALIBRATION (kinetics node) and DENSEST of ``path``."""
    import re

    text = open(path, encoding="utf-8").read()
    for key, value in list(res["node"].items()) + list(res["densest"].items()):
        pattern = rf'("{key}": )("[a-z-]+"|[-+0-9.e]+)'
        if len(re.findall(pattern, text)) != 1:
            raise SystemExit(f"compaction_fit: {path} has no single '\"{key}\": value' to replace")
        new = f'"{value}"' if isinstance(value, str) else f"{value:.5g}"
        new = new + ".0" if new.lstrip("-").isdigit() else new  # a float stays a float (1.0, not 1)
        text = re.sub(pattern, lambda m: m.group(1) + new, text)
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", action="store_true", help="run the twins of the cases missing from the cache, and of "
                    "the cases missing from the other wall's cache at the nodes complete there")
    ap.add_argument("--ship", action="store_true",
                    help="write the fit on every case into sim/model/compaction.py (CALIBRATION, DENSEST)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--target", choices=("drive", "stored"), default=TARGET,
                    help=f"fit each run's drive's part or its settlement as stored (default {TARGET})")
    args = ap.parse_args(argv)
    runs = campaign_runs(args.target)
    if args.grid:
        make_grid(runs, args.workers)
        extend_other_grid(runs, args.workers)
    res = analyse(runs)
    if args.ship:
        ship(res)
    print(json.dumps({k: res[k] for k in ("node", "densest", "cost", "n_cases", "missing")}, indent=1))
    for f in res["folds"]:
        print(f"{f['kind']:10s} {f['group']:22s} n={len(f['cases']):2d} mean {f['mean']:.3f} worst {f['worst']:.3f} "
              f"curve rms worst {f['curve_rms_worst']:.3f}  node {f['node']} densest "
              + " ".join(f"{v:.4f}" for v in f["densest"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())

