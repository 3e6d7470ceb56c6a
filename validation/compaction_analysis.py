"""The compaction page's analysis: the stored DEM runs, their twins, the runs the page reports.

Data: :func:`dem_runs` reads every stored shaken YADE run (validation/data/yade/*.h5,
campaign/*.h5, general/*.h5; a campaign run supersedes the shorter run of the same case).
Twins: :func:`twin_scene` is a run's own scene with ``consolidation = "compaction"`` and the
DEM's sphere count and measured fill, :func:`model_run` runs it. The rest are the page's
measurements: each case against its twin (:func:`case_rows`), the cross-validation
(validation/compaction_fit.py), the structure angle, the twin's stiffness against the DEM's,
the Sec. 4.4 protocol with the calibrated law, the twin's own sensitivity and the evidence on
what drives compaction. ``compaction_numbers`` turns them into the page's numbers.
"""

import glob
import json
import math
import os
import re
import sys
import time
import tomllib

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

from report_template import Seq, span  # noqa: E402

ROOT = os.path.dirname(HERE)
DATA = os.path.join(HERE, "data", "yade")
#: measured (Table 4-2; floor amplitudes, Sec. 4.4) and the thesis' maximum settlement (Sec. 4.5)
MEASURED_AMPLITUDE = {23: 0.78e-3, 30: 0.44e-3, 48: 0.39e-3}
MEASURED_MAX = 30e-3
#: measured fundamental of the wheat column (Table 6-2)
MEASURED_WHEAT_F1 = 3.5
#: the fraction of its final value at which a protocol's settlement counts as "at its maximum"
AT_MAXIMUM = 0.95


# ----------------------------------------------------------------------------- DEM runs
def read_run(path):
    """The run dict of one stored shaken YADE history (None when it is not one: a deposit, a stiffness run)."""
    import h5py

    from compaction_fit import groups_of

    with h5py.File(path, "r") as f:
        y = f["yade"].attrs
        if "frequency" not in y or "settlement" not in f["observables"]:
            return None
        obs = f["observables/settlement"]
        run = {"name": os.path.basename(path)[:-3], "path": os.path.relpath(path, ROOT),
               "toml": f["scene"].attrs["toml"], "frequency": float(y["frequency"]),
               "gamma": float(y["gammas"][0]), "amplitude": float(y["amplitudes"][0]),
               "duration": float(y["vibration_duration"]), "seed": int(y["seed"]),
               "count": int(y["particle_count"]), "time": obs["time"][:], "settlement": obs["value"][:],
               "final": float(y["settlement"]), "fill": float(y["surface_height_before"]),
               "bin_diameter": float(y["bin_diameter"]), "particle_diameter": float(y["particle_diameter"]),
               "campaign": os.path.basename(os.path.dirname(path)) in ("campaign", "general"),
               "floor_force_ratio": float(y.get("floor_force_ratio_before", float("nan"))),
               "wall_time": float(y.get("wall_time", 0.0)),
               "solid_fraction": (float(y["solid_fraction_before"]), float(y["solid_fraction_after"])),
               "angles": {k: (float(y[f"structure_angle_{k}_before"]), float(y[f"structure_angle_{k}_after"]))
                          for k in ("mean", "median", "load_weighted")}}
        if "solid_fraction_bands" in f["yade"]:
            b = f["yade/solid_fraction_bands"]
            run["bands"] = (b["band_bottom"][:], b["band_top"][:], b["value"][:])
    data = tomllib.loads(run["toml"])
    run.update(friction=float(data["material"].get("friction_angle", 25.0)),
               en=float(data["dem"].get("en", 0.5)), young=float(data["dem"].get("young", 1e7)))
    run["groups"] = groups_of(run)
    return run


def dem_runs(target="stored"):
    """name -> run dict of every stored shaken DEM run (see the module doc for duplicates); ``target``
    "drive": each run's drive's part instead (:func:`drive_part`)."""
    found = {}
    paths = (glob.glob(os.path.join(DATA, "*.h5")) + glob.glob(os.path.join(DATA, "campaign", "*.h5"))
             + glob.glob(os.path.join(DATA, "general", "*.h5")))
    for path in sorted(paths):
        run = read_run(path)
        if run is None:
            continue
        key = run["name"]
        if key in found and found[key]["campaign"] and not run["campaign"]:
            continue
        found[key] = run
    if target == "drive":
        return drive_part(found)
    if target != "stored":
        raise ValueError(f"target: 'stored' or 'drive', got {target!r}")
    return found


def per_cycle_max(run):
    """(cycles, settlement) at the end of each drive cycle: the largest value in the cycle."""
    t, s, f = run["time"], run["settlement"], run["frequency"]
    n = int(math.floor(run["duration"] * f + 1e-9))
    cyc = np.arange(1, n + 1)
    out = np.array([np.max(s[(t > (k - 1) / f) & (t <= k / f)], initial=-np.inf) for k in cyc])
    return cyc, out


def t_half(times, values, final):
    """First time the series reaches half of ``final`` (s), or None."""
    hit = np.nonzero(np.asarray(values) >= 0.5 * final)[0]
    return float(times[hit[0]]) if hit.size and final > 0 else None


# ----------------------------------------------------------------------------- twins
def twin_scene(run, sets=()):
    """The DEM run's own scene with consolidation = "compaction" (and ``sets``); the scene loader gives
    it the calibration's wall (sim.model.compaction.TWIN_WALL)."""
    from sim.api import dump_toml, scene_from_text

    data = tomllib.loads(run["toml"])
    data.setdefault("model", {})["consolidation"] = "compaction"
    # the bed the DEM had: its sphere count and the fill it was measured at
    data["dem"]["count"] = run["count"]
    data["dem"]["measured_fill"] = run["fill"]
    data["run"]["duration"] = run["duration"]
    data["run"]["record_interval"] = min(0.25 / run["frequency"], data["run"].get("record_interval", 1.0))
    return scene_from_text(dump_toml(data), run["name"], list(sets))


def model_run(run, sets=(), record=()):
    from sim.api import simulate

    extra = [f"run.record={json.dumps(list(record))}"] if record else []
    sim, out = simulate(twin_scene(run, list(sets) + extra))
    return sim, out


def cross_validation(runs):
    """The grid fit on every case and the leave-one-group-out folds (validation/compaction_fit.py)."""
    import compaction_fit

    t0 = time.perf_counter()
    res = compaction_fit.analyse(runs)
    res["wall"] = time.perf_counter() - t0
    res["other_target"] = target_comparison(runs)
    return res


def target_comparison(runs):
    """The law fitted and cross-validated on each run's drive's part (:func:`drive_part`, the runs whose
    drive's part is not resolved left out) beside the shipped fit on the settlement as stored
    (compaction_fit.TARGET): the drive's parts of every run (with the unresolved) and compaction_fit.analyse
    of the resolved (its held-out predictions are their own twins, as the shipped fit's)."""
    import compaction_fit

    drive = drive_part(runs)
    return {"runs": drive, "cv": compaction_fit.analyse({n: r for n, r in drive.items() if r["resolved"]})}


def other_wall_comparison(runs):
    """The twin with the other wall (compaction_grid.other_wall: a Jenkins wall or none, whichever the
    shipped twin does not have; its own grid, compaction_grid.other_cache()): the cross-validation of its
    own fit (figures over every held-out prediction), and with that fit each run's final settlement and
    depth profile (in sample). None when that grid lacks a case."""
    import compaction_fit
    from compaction_grid import NODE_KEYS, other_cache, other_wall
    from sim.api import densest_fraction

    wall = other_wall()
    res = compaction_fit.analyse(runs, cache=other_cache(), wall=wall)
    if res["missing"]:
        return None
    preds = [e for f in res["folds"] for e in f["cases"]]
    errs = np.array([abs(e["final_error"]) for e in preds])
    rms = np.array([e["curve_rms"] for e in preds])
    node, densest = res["node"], res["densest"]
    sets = [f"compaction.{k}={float(node[k])!r}" for k in NODE_KEYS]
    sets += [f'compaction.kinetics="{node["kinetics"]}"', "compaction.tau0=1.0", f'model.wall="{wall}"']
    per_run = {}
    for name, r in sorted(runs.items()):
        phi = float(densest_fraction(r["friction"], r["en"], densest))
        sim, out = model_run(r, sets + [f"compaction.densest_fraction={phi!r}"], record=("consolidation",))
        per_run[name] = {"final": float(out["settlement"][-1]), "profile": depth_profile(r, sim, out)}
    return {"wall": wall, "node": node, "densest": densest, "n_pred": len(preds), "cv_mean": float(np.mean(errs)),
            "cv_worst": float(np.max(errs)), "curve_mean": float(np.mean(rms)), "curve_worst": float(np.max(rms)),
            "n_nodes": res["n_common_nodes"], "runs": per_run}


def depth_profile(run, sim, out):
    """(band centres m, DEM strain, model strain) of the run's height bands, or None."""
    if "bands" not in run or "consolidation" not in out:
        return None
    bottom, top, sf = run["bands"]
    first = sf[0]
    last = sf[-1]
    heights = sim.chain.height
    strain = out["consolidation"][-1] / sim.chain.thickness
    rows = []
    for lo, hi, a, b in zip(bottom, top, first, last):
        sel = (heights >= lo) & (heights < hi)
        if not (np.isfinite(a) and np.isfinite(b)) or not sel.any():
            continue
        rows.append((0.5 * (lo + hi), 1.0 - a / b, float(np.mean(strain[sel]))))
    return rows or None


def cv_errors(cv):
    """case name -> {kind: relative error of the final settlement when its group of that kind was left out}."""
    out = {}
    for fold in cv["folds"]:
        for e in fold["cases"]:
            out.setdefault(e["name"], {})[fold["kind"]] = e
    return out


def _case_twins(args):
    """What a case's row takes from its twins (shipped law and thesis' wedge-in rule): run in a worker of
    compaction_fit.twin_pool, the twin's own wall time measured there."""
    r, sets = args
    t0 = time.perf_counter()
    sim, out = model_run(r, sets, record=("consolidation",))
    wall = time.perf_counter() - t0
    _, wedge = model_run(r, list(sets) + ['model.consolidation="wedge-in"', 'model.contact="unilateral"',
                                          'model.damping="viscous"', 'model.damping_reference="relative"',
                                          f"model.restitution={tomllib.loads(r['toml']).get('dem', {}).get('en', 0.5)!r}"])
    chain = sim.chain
    return {"time": out["time"], "settlement": out["settlement"], "wedge": float(wedge["settlement"][-1]),
            "wall": wall, "layers": chain.n, "profile": depth_profile(r, sim, out),
            # the twin's wall shear stiffness k_ws (Pa/m) from its wall springs 4 le k_ws / D
            "k_ws": (float(chain.ground[0] * r["bin_diameter"] / (4.0 * chain.thickness[0]))
                     if chain.ground is not None else None)}


def case_rows(runs, sets=(), cv=None):
    import compaction_fit

    held = cv_errors(cv) if cv else {}
    names = sorted(runs)
    twins = compaction_fit.twin_map(_case_twins, [(runs[n], tuple(sets)) for n in names])
    rows = []
    for name, tw in zip(names, twins):
        r = runs[name]
        cyc, dem_curve = per_cycle_max(r)
        model_final = float(tw["settlement"][-1])
        rows.append({
            "name": name, "held_out": name in held, "cv": held.get(name, {}), "groups": r["groups"],
            "frequency": r["frequency"], "gamma": r["gamma"], "amplitude": r["amplitude"], "young": r["young"],
            "dem_wall": r["wall_time"],
            "duration": r["duration"], "seed": r["seed"], "dem_settlement": r["final"],
            "layered_settlement": model_final, "rel_error": (model_final - r["final"]) / r["final"],
            "wedge_settlement": tw["wedge"],
            "dem_t_half": t_half(cyc / r["frequency"], dem_curve, r["final"]),
            "layered_t_half": t_half(tw["time"], tw["settlement"], model_final),
            "fill": r["fill"], "bin_diameter": r["bin_diameter"], "particle_diameter": r["particle_diameter"],
            "layers": tw["layers"], "wall": tw["wall"], "profile": tw["profile"], "k_ws": tw["k_ws"],
            "dem_curve": (cyc / r["frequency"], dem_curve), "model_curve": (tw["time"], tw["settlement"])})
    return rows


def structure_angles(runs):
    """The DEM's contact angles before and after shaking against the twin's theta relations.

    Per run (3 s or longer, seed 1): the central solid fraction before and after gives the
    closure fraction q = 1 - phi_before / phi_after; ``density`` predicts the change of
    Eq. (4-26)'s theta from the particle-to-bulk density ratio 1 / phi, ``contact``
    tan(theta) = (1 - q) tan(theta0) (sim.model.consolidation.stiffness_table); the DEM's
    change is that of its load-weighted contact-normal angle above the horizontal (the
    angle of the contacts that carry the weight) and of the mean.
    """
    from sim.api import RATIO_DENSEST, RATIO_LOOSEST, structure_angle_from_ratio

    rows = []
    for r in runs.values():
        a, b = r["solid_fraction"]
        if b <= a:
            continue
        q = 1.0 - a / b
        th = [structure_angle_from_ratio(min(max(1.0 / phi, RATIO_DENSEST), RATIO_LOOSEST)) for phi in (a, b)]
        lw = r["angles"]["load_weighted"]
        contact = math.degrees(math.atan((1.0 - q) * math.tan(math.radians(lw[0]))))
        rows.append({"name": r["name"], "q": q, "dem_lw": lw, "dem_mean": r["angles"]["mean"],
                     "d_dem": lw[1] - lw[0], "d_dem_mean": r["angles"]["mean"][1] - r["angles"]["mean"][0],
                     "d_density": th[1] - th[0], "d_contact": contact - lw[0], "theta_density": th})
    d = np.array([x["d_dem"] for x in rows])
    return {"rows": rows, "n": len(rows), "rising": int(np.sum(d > 0)),
            "d_dem_mean": float(np.mean(d)), "d_density_mean": float(np.mean([x["d_density"] for x in rows])),
            "d_contact_mean": float(np.mean([x["d_contact"] for x in rows])),
            "d_dem_mean_angle": float(np.mean([x["d_dem_mean"] for x in rows])),
            "lw_before": span([x["dem_lw"][0] for x in rows]), "lw_after": span([x["dem_lw"][1] for x in rows]),
            "theta_density_before": span([x["theta_density"][0] for x in rows])}


def twin_moduli():
    """(scene name, affine modulus M in Pa) of the YADE scenes' twins."""
    from sim.api import TWIN_COORDINATION, TWIN_SOLID_FRACTION, load_scene, twin_modulus

    out = []
    for path in sorted(glob.glob(os.path.join(ROOT, "yade_scripts", "scenes", "*.toml"))):
        sc = load_scene(path, ["run.duration=1.0"])
        out.append((os.path.basename(path)[:-5], twin_modulus(sc.section("dem"), sc.get(
            "material.solid_fraction", TWIN_SOLID_FRACTION), sc.get("material.coordination_number",
                                                                    TWIN_COORDINATION))))
    return out


def stiffness_checks():
    """Twin stiffness (affine) against the DEM's own measurement, per stored stiffness file."""
    import h5py

    from sim.api import (TWIN_COORDINATION, TWIN_SOLID_FRACTION, build_chain, natural_modes, scene_from_text,
                         twin_modulus)

    out = []
    for path in sorted(glob.glob(os.path.join(DATA, "*_stiffness.h5")) + glob.glob(os.path.join(DATA, "stiffness",
                                                                                                "*.h5"))):
        with h5py.File(path, "r") as f:
            y = dict(f["yade"].attrs)
            scene_toml = f["scene"].attrs["toml"] if "scene" in f else None
        if scene_toml is None:
            continue
        sc = scene_from_text(scene_toml, os.path.basename(path), ["run.duration=1.0", "excitation.gamma=[0.5]"]
                             if "frequency" not in tomllib.loads(scene_toml).get("excitation", {}) else
                             ["run.duration=1.0"])
        chain = build_chain(sc)
        f1 = math.sqrt(max(natural_modes(chain.mass, chain.stiffness, count=1, vectors=False).omega2[0], 0)) / (
            2 * math.pi)
        m_twin = twin_modulus(sc.section("dem"), sc.get("material.solid_fraction", TWIN_SOLID_FRACTION),
                              sc.get("material.coordination_number", TWIN_COORDINATION))
        m_affine = twin_modulus(sc.section("dem"), sc.get("material.solid_fraction", TWIN_SOLID_FRACTION),
                                sc.get("material.coordination_number", TWIN_COORDINATION), correction=1.0)
        out.append({"name": os.path.basename(path)[:-3], "m_twin": m_twin, "f1_twin": f1, "m_affine": m_affine,
                    "m_dem": float(y["modulus_unloading"]), "m_dem_loading": float(y["modulus"]),
                    "m_dem_f": float(y["modulus_from_frequency"]), "f1_dem": float(y["fundamental_frequency"]),
                    "floor_share": float(y["floor_share"])})
    return out


def protocol(quick, hold=None, freqs=None):
    """The compaction protocol scenes at ``freqs`` (default all three) -> per-frequency summary."""
    from sim.api import load_scene, simulate

    rows = []
    for f in sorted(MEASURED_AMPLITUDE) if freqs is None else freqs:
        sets = []
        if quick or hold:
            hold = hold or 30.0
            sets = [f"excitation.hold={hold!r}", f"run.duration={15 * hold + 15 * 3.0 / f + 1.0!r}"]
        sc = load_scene(f"wheat-protocol-{f}hz-compaction", sets)
        t0 = time.perf_counter()
        sim, out = simulate(sc)
        wall = time.perf_counter() - t0
        ex = sc.section("excitation")
        amps = ex["amplitudes"]
        hold = ex["hold"][0] if isinstance(ex["hold"], list) else ex["hold"]
        ramp = ex.get("ramp_time") or 3.0 / f
        ends = np.cumsum(np.full(len(amps), hold + ramp))
        s = out["settlement"]
        at_end = np.interp(np.minimum(ends, out["time"][-1]), out["time"], s)
        top = float(at_end.max())
        k = int(np.argmax(at_end >= AT_MAXIMUM * top)) if top > 0 else None
        rows.append({"frequency": f, "hold": hold, "steps_run": sim.step, "wall": wall,
                     "max_settlement": top, "amplitude_at_max": amps[k] if k is not None else float("nan"),
                     "measured_amplitude": MEASURED_AMPLITUDE[f], "at_end": at_end, "amps": np.array(amps),
                     "gamma_at_max": (amps[k] if k is not None else float("nan")) * (2 * math.pi * f) ** 2 / 9.81})
    return rows


# ----------------------------------------------------------------------------- the page's other runs
def case_name(name):
    """A run's case: its name without the packing's ``_seed{S}`` (the first packing's run has none)."""
    return re.sub(r"_seed\d+$", "", name)


def by_case(items):
    """``items`` (dicts with a run's ``name``) grouped by their case, in the order of the items' cases."""
    by = {}
    for it in items:
        by.setdefault(case_name(it["name"]), []).append(it)
    return by


def seed_groups(rows):
    """The rows of each case that has more than one packing stored, in the order of the rows' cases."""
    return [sorted(g, key=lambda r: r["name"]) for g in by_case(rows).values() if len(g) > 1]


def packing_of(name, seed):
    """A run's packing: its bin (the name's first part, with its material) and its seed."""
    return name.split("_")[0], int(seed)


#: the end of a deposit over which its surface's creep is measured (s)
CREEP_WINDOW = 0.05


def _deposit_key(attrs):
    """What tells one deposit from another in a history's ``/yade`` attrs (its bed, material and seed)."""
    return tuple(round(float(attrs[k]), 9) for k in ("seed", "particle_count", "bin_diameter", "particle_diameter",
                                                     "young", "en", "friction_angle"))


def _deposits():
    """deposit key -> the surface's rate of fall (m/s) over the last :data:`CREEP_WINDOW` of every stored
    deposit (``*_rest.h5``): how far from rest a deposit was when it was declared settled."""
    import h5py

    out = {}
    for path in sorted(glob.glob(os.path.join(DATA, "**", "*_rest.h5"), recursive=True)):
        with h5py.File(path, "r") as f:
            if "yade" not in f or "observables/surface_height" not in f:
                continue
            g = f["observables/surface_height"]
            t = g["time"][:] if "time" in g else f["observables/coordination_number/time"][:]
            h = g["value"][:]
            i = int(np.searchsorted(t, t[-1] - CREEP_WINDOW))
            out.setdefault(_deposit_key(f["yade"].attrs), float((h[i] - h[-1]) / (t[-1] - t[i])))
    return out


def dem_controls(runs):
    """The controls of the DEM's own protocol (``validation/data/yade/controls/``, make_yade_runs.py's
    ``controls``), each a dict: ``name``, ``kind`` ("still": the stored protocol at Gamma 0; "relaxed": the
    bed rested without local damping, ``--relax``, before the drive), ``packing`` (bin, seed), ``gamma``,
    ``frequency``, ``fill`` (m, the deposit's surface before any of it), ``final`` (m, the settlement the
    run counts), ``relax_drop`` (m, the surface's drop while relaxing), ``t_half`` (s, to half of
    ``final``), and ``stored``: the name of the stored shaken run of the same packing, frequency, Gamma and
    duration (None when there is none; for a still bed, that packing's stored runs are ``same_packing``,
    name -> (gamma, final))."""
    import h5py

    out = []
    deposits = _deposits()
    for path in sorted(glob.glob(os.path.join(DATA, "controls", "*.h5"))):
        with h5py.File(path, "r") as f:
            if f.attrs.get("status") != "complete":
                continue
            y = f["yade"].attrs
            obs = f["observables/settlement"]
            name = os.path.basename(path)[:-3]
            relax = float(y.get("relax_duration", 0.0))
            c = {"name": name, "path": os.path.relpath(path, ROOT), "packing": packing_of(name, y["seed"]),
                 "gamma": float(y["gammas"][0]), "frequency": float(y["frequency"]),
                 "duration": float(y["vibration_duration"]), "relax": relax,
                 "relax_drop": float(y.get("relax_settlement", 0.0)), "final": float(y["settlement"]),
                 "fill": float(y.get("relax_surface_height_before", y["surface_height_before"])),
                 "count": int(y["particle_count"])}
            c["kind"] = "relaxed" if relax > 0 else "still"
            c["creep"] = deposits.get(_deposit_key(y))
            c["t_half"] = t_half(obs["time"][:], obs["value"][:], c["final"])
        same = {n: r for n, r in runs.items() if packing_of(n, r["seed"]) == c["packing"]}
        c["same_packing"] = {n: (r["gamma"], r["final"]) for n, r in sorted(same.items(), key=lambda i: i[1]["gamma"])}
        match = [n for n, r in same.items() if abs(r["frequency"] - c["frequency"]) < 1e-9
                 and abs(r["gamma"] - c["gamma"]) < 1e-6 and abs(r["duration"] - c["duration"]) < 0.05]
        c["stored"] = match[0] if match else None
        out.append(c)
    return out


#: a still bed "collapses" when it settles more than this share of its fill: 0.73 mm in the r20 bed,
#: about a seventh of its grain, above the surface's own noise (a still bed's surface may rise by a few
#: tenths of a millimetre as its top rearranges); a drive's part below it is not resolved (see drive_part)
COLLAPSE_SHARE = 0.01


def drive_part(runs, controls=None):
    """name -> run dict of each run's drive's part: what the drive compacted, the DEM bed's own collapse
    taken off (validation/report/compaction.md, "The DEM beds' own collapse"). A deposit is settled under
    local damping and shaken with none; some collapse then by themselves, which no drive did. Per run:

    - a relaxed control of the same packing and drive (``--relax``, :func:`dem_controls`): that run, which
      starts from the bed after its collapse and counts from there;
    - else, where its packing's still control settles more than :data:`COLLAPSE_SHARE` of its fill: the
      run less the still bed, time by time (the two add: the relaxed runs' drop plus their settlement is
      the stored run within a few per cent), from the collapsed bed (the fill less the collapse, its
      depth bands from the still bed's end);
    - else the stored run (a bed that does not collapse, or a packing without a still control yet).

    Each run gains ``target`` ("relaxed", "less still" or "stored"), ``collapse`` (m, its packing's still
    settlement; None without a still control), ``stored_final`` (m) and ``resolved``: whether the drive's
    part is above COLLAPSE_SHARE of the fill (below it the subtraction is within the surface's noise; the
    compaction fit leaves such a run out, the page gives it in millimetres)."""
    controls = dem_controls(runs) if controls is None else controls
    still = {c["packing"]: c for c in controls if c["kind"] == "still"}
    relaxed = {c["stored"]: c for c in controls if c["kind"] == "relaxed" and c["stored"]}
    out = {}
    for name, run in runs.items():
        pack = packing_of(name, run["seed"])
        c = still.get(pack)
        new = dict(run, target="stored", collapse=c["final"] if c else None, stored_final=run["final"])
        if name in relaxed:
            rel = read_run(os.path.join(ROOT, relaxed[name]["path"]))
            new.update({k: v for k, v in rel.items() if k not in ("name", "groups", "campaign")}, target="relaxed")
        elif c is not None and c["final"] / c["fill"] > COLLAPSE_SHARE:
            sr = read_run(os.path.join(ROOT, c["path"]))
            new.update(target="less still", final=run["final"] - sr["final"], fill=run["fill"] - sr["final"],
                       settlement=run["settlement"] - np.interp(run["time"], sr["time"], sr["settlement"]),
                       solid_fraction=(sr["solid_fraction"][1], run["solid_fraction"][1]))
            new.pop("bands", None)
            if "bands" in run and "bands" in sr and np.array_equal(run["bands"][0], sr["bands"][0]):
                new["bands"] = (run["bands"][0], run["bands"][1], np.vstack([sr["bands"][2][-1], run["bands"][2][-1]]))
        new["resolved"] = bool(new["final"] > COLLAPSE_SHARE * new["fill"])
        out[name] = new
    return out


#: the densest fraction's step (absolute) of :func:`twin_sensitivity`; a twin moved by more than
#: SENS_TOL is named on the page
SENS_DELTA, SENS_TOL = 1e-5, 0.01


def twin_sensitivity(runs):
    """Per run, half the range of the shipped twin's final settlement at the densest fraction -SENS_DELTA, 0,
    +SENS_DELTA, over the middle one: the twin's own scatter under a change no fit resolves."""
    import compaction_fit
    from sim.api import CALIBRATION, DENSEST

    names = sorted(runs)
    node = {k: CALIBRATION[k] for k in ("kinetics",) + compaction_fit.NODE_KEYS}
    rest = [DENSEST[k] for k in compaction_fit.DENSEST_KEYS[1:]]
    steps = (-SENS_DELTA, 0.0, SENS_DELTA)
    got = compaction_fit.exact_twins([runs[n] for n in names for _ in steps], node,
                                     [[DENSEST["fraction"] + d] + rest for _ in names for d in steps])
    got = np.array([g[0] for g in got]).reshape(len(names), len(steps))
    return {n: float(0.5 * (g.max() - g.min()) / g[1]) for n, g in zip(names, got)}


#: the r27 frequency triple at each Gamma, and the cycles at which the runs are compared (the 60 Hz run's)
EVIDENCE_FREQS, EVIDENCE_GAMMAS, EVIDENCE_CYCLES, GAMMA_SPLIT = (15, 30, 60), ("0.5", "1", "1.5", "2", "3"), 20, 1.5


def final_without_strain(run):
    """The run's twin's final settlement (m) with the shipped law but no strain-amplitude factor."""
    return float(model_run(run, ["compaction.strain_ref=0.0"])[1]["settlement"][-1])


def law_evidence(runs):
    """Per Gamma: the r27 runs at EVIDENCE_FREQS compared after the same cycles, time and floor travel."""
    out = []
    fhi = max(EVIDENCE_FREQS)
    for g in EVIDENCE_GAMMAS:
        group = [runs.get(f"r27_{f}hz_gamma{g}") for f in EVIDENCE_FREQS]
        if any(r is None for r in group):
            continue
        ref = group[-1]
        row = {"gamma": float(g)}
        for key, axis, at in (("cycles", lambda r, c: c, EVIDENCE_CYCLES),
                              ("time", lambda r, c: c / r["frequency"], EVIDENCE_CYCLES / fhi),
                              ("travel", lambda r, c: 4.0 * r["amplitude"] * c, 4.0 * ref["amplitude"] * EVIDENCE_CYCLES)):
            vals = []
            for r in group:
                c, s = per_cycle_max(r)
                vals.append(float(np.interp(at, axis(r, c), s)))
            row[key] = Seq(f"{1e3 * v:.2f}" for v in vals)
            row["sp_" + key] = float(np.std(vals) / np.mean(vals))
        out.append(row)
    return out


def wheat_f1():
    """Fundamental (Hz) of the protocol scenes' wheat column."""
    from sim.api import build_chain, load_scene, natural_modes

    chain = build_chain(load_scene("wheat-protocol-30hz-compaction"))
    modes = natural_modes(chain.mass, chain.stiffness, count=1, vectors=False, ground=chain.ground)
    return math.sqrt(modes.omega2[0]) / (2 * math.pi)

