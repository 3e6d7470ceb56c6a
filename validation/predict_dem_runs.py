"""Predict DEM runs before they exist: each run's twin from its deposit alone, with the shipped law.

    python3 validation/predict_dem_runs.py general-grain       # a subset of make_yade_runs.py
    python3 validation/predict_dem_runs.py r36d6_25hz_gamma0.7  # or runs by name

A run of ``validation/make_yade_runs.py``'s second campaign needs its deposit
(``general/{bin}_seed{S}_rest.h5``, written first); from it this script takes the sphere count
and the fill the bed settled to, builds the DEM twin exactly as the compaction page does
(``compaction_analysis.twin_scene``: the scene file with ``consolidation = "compaction"``, the
DEM's count and measured fill, the run's frequency, Gamma or amplitude and duration), runs it
with the shipped calibration and stores its settlement at 25 / 50 / 100 % of the shaking in
``validation/data/yade/general/predictions.json`` with the commit it was made at. The compaction
page sets each DEM run beside the prediction made before it, so that a new grain size or bin is
judged on what the law said before it saw the run. A prediction already stored is kept (a run
predicted once stays predicted by the law of its day); ``--force`` redoes it.
"""

import argparse
import json
import os
import sys
import tomllib

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

from make_yade_runs import ABOVE, ABOVE_BY_NAME, DATA, GENERAL_BY_NAME, GENERAL_SUBSETS, ROOT, SCENES  # noqa: E402
from report_template import git_commit  # noqa: E402

PREDICTIONS = os.path.join(DATA, "general", "predictions.json")
#: the soft beds driven above their fundamental (``make_yade_runs.py above``) keep theirs beside their runs
ABOVE_PREDICTIONS = os.path.join(DATA, "above", "predictions.json")
FRACTIONS = (0.25, 0.5, 1.0)


def _option(args, name):
    return args[args.index(name) + 1] if name in args else None


def planned_run(name):
    """The run dict the twin needs (toml, count, fill, frequency, duration) from the run's deposit."""
    import h5py

    _, scene_bin, seed, args = GENERAL_BY_NAME.get(name) or ABOVE_BY_NAME[name]
    rest = os.path.join(DATA, _folder(name), f"{scene_bin}_seed{seed}_rest.h5")
    if scene_bin == "r20" and seed == "1":
        rest = os.path.join(DATA, "r20_rest.h5")
    if not os.path.exists(rest):
        raise FileNotFoundError(f"{name}: its deposit {os.path.relpath(rest, ROOT)} is not written yet")
    with open(os.path.join(ROOT, SCENES, f"wheat-bin-{scene_bin}.toml"), "rb") as fh:
        data = tomllib.load(fh)
    with h5py.File(rest, "r") as f:
        count = int(f["yade"].attrs["particle_count"])
        fill = float(f["observables/surface_height/value"][-1])
    exc = data["excitation"]
    exc["frequency"] = float(_option(args, "--frequency"))
    if _option(args, "--gamma") is not None:
        exc.pop("amplitude", None)
        exc["gamma"] = float(_option(args, "--gamma"))
    else:
        exc.pop("gamma", None)
        exc["amplitude"] = float(_option(args, "--amplitude"))
    data["dem"]["seed"] = int(seed)
    duration = float(_option(args, "--duration"))
    from sim.api import dump_toml

    return {"name": name, "toml": dump_toml(data), "count": count, "fill": fill, "duration": duration,
            "frequency": exc["frequency"]}


def predict(name):
    """The shipped law's settlement of run ``name`` (m) at :data:`FRACTIONS` of its shaking."""
    from compaction_analysis import model_run

    run = planned_run(name)
    _, out = model_run(run)
    t, s = out["time"], out["settlement"]
    at = [float(np.interp(q * run["duration"], t, s)) for q in FRACTIONS]
    return {"count": run["count"], "fill": run["fill"], "fractions": list(FRACTIONS), "settlement": at}


def _folder(name):
    """The stored runs' folder of run ``name``: ``above`` for the soft beds, else ``general``."""
    return "above" if name in ABOVE_BY_NAME else "general"


def stored_run(name):
    """True when the DEM run ``name`` is stored already (a prediction now would not be one)."""
    return os.path.exists(os.path.join(DATA, _folder(name), f"{name}.h5"))


def load(path=PREDICTIONS):
    if not os.path.exists(path):
        return {}
    with open(path) as fh:
        return json.load(fh)


def save(stored, path):
    tmp = path + ".part"
    with open(tmp, "w") as fh:
        json.dump(stored, fh, indent=1, sort_keys=True)
    os.replace(tmp, path)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("selectors", nargs="+", help="runs of make_yade_runs.py's second campaign, or a subset of it")
    ap.add_argument("--force", action="store_true", help="redo predictions already stored")
    args = ap.parse_args(argv)
    names = []
    for sel in args.selectors:
        if sel in GENERAL_SUBSETS:
            names += [r[0] for r in GENERAL_SUBSETS[sel]]
        elif sel == "above":
            names += [r[0] for r in ABOVE if "_still_" not in r[0]]
        elif sel in GENERAL_BY_NAME or sel in ABOVE_BY_NAME:
            names.append(sel)
        else:
            print(f"predict_dem_runs.py: not a run or subset of the second campaign: {sel}", file=sys.stderr)
            return 2
    files = {PREDICTIONS: load(PREDICTIONS), ABOVE_PREDICTIONS: load(ABOVE_PREDICTIONS)}
    rev = git_commit()
    for name in names:
        path = ABOVE_PREDICTIONS if name in ABOVE_BY_NAME else PREDICTIONS
        stored = files[path]
        if name in stored and not args.force:
            continue
        if stored_run(name) and not args.force:
            print(f"{name}: its DEM run is already stored; a prediction now would not be one (--force)",
                  file=sys.stderr)
            continue
        try:
            p = predict(name)
        except FileNotFoundError as exc:
            print(f"predict_dem_runs.py: {exc}", file=sys.stderr)
            continue
        p["commit"] = rev
        stored[name] = p
        print(f"{name}: {p['count']} spheres, fill {1e3 * p['fill']:.1f} mm: settlement "
              + " / ".join(f"{1e3 * s:.2f}" for s in p["settlement"]) + " mm at 25 / 50 / 100 %")
        save(stored, path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
