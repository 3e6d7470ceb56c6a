"""Shake a stored packing vertically and record settlement and structure angle.

    yade -n -x yade_scripts/vibrate.py PACK.yade.gz --history H.h5 --gamma 1.5 [options]
    python3 yade_scripts/vibrate.py ...        (Debian's /usr/bin/python3; no ports)

The container (all its facets) moves with HarmonicMotionEngine, placed before
NewtonIntegrator, phase chosen so that it starts at rest at its lowest point:
    z_floor(t) - z_floor(0) = A (1 - cos(w t)),   t from the start of shaking,
i.e. it first moves up.  Local damping is 0 while shaking.  With run.relax > 0 the bed
first rests that long with the shaking's local damping (0) and the container still, and
the settlement is measured from the end of that rest: a deposit settled under local
damping dem.damping can collapse by itself once that damping is removed (a still bed,
Gamma 0, does), and without the relaxation that collapse is counted as settlement.
The relaxation's own drop of the surface is stored (attr relax_settlement).  The duration (and each
amplitude step) is rounded to whole cycles, so the container ends at rest where it
started; then it rests for run.rest seconds with local damping dem.damping and the
final state is measured.  Observables are recorded every run.record_interval.

Besides the observables, every sample records the solid fraction of the central region
in fixed height bands above the floor (measure.band_height wide, from the floor to one
band above the height at rest before shaking), in ``/yade/solid_fraction_bands``:
``value`` (T, bands), unit 1, with ``step``/``time`` hard links to the observables'
shared pair, and ``band_bottom``/``band_top`` (m).  A band is cut by the central region
(2 d above the floor, 2 d below the current surface); NaN where it holds no grid point.
"""

import json
import math
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))
import dem_bed as db  # noqa: E402
import dem_measure as dm  # noqa: E402
import dem_params as dp  # noqa: E402
from dem_history import History, observable_names  # noqa: E402
from dem_bed import O, HarmonicMotionEngine, utils  # noqa: E402

FREE_KEYS_PREFIX = ("excitation.", "run.", "measure.", "name")


class BandRecord:
    """``/yade/solid_fraction_bands``: the band solid fractions of every sample.

    ``step`` and ``time`` are hard links to the history's shared pair (written in
    batches by the history, so they may lag ``value`` until it is closed).
    """

    NAME = "solid_fraction_bands"

    def __init__(self, hist, edges):
        g = hist.yade.create_group(self.NAME)
        g["step"] = hist.step_ds
        g["time"] = hist.time_ds
        nb = len(edges) - 1
        self.value = g.create_dataset("value", shape=(0, nb), maxshape=(None, nb),
                                      dtype="float64", chunks=(256, nb))
        self.value.attrs["unit"] = "1"
        for name, arr in (("band_bottom", edges[:-1]), ("band_top", edges[1:])):
            ds = g.create_dataset(name, data=arr)
            ds.attrs["unit"] = "m"
        g.attrs["description"] = (
            "solid fraction of the central region (r < R - wall_margin d) in fixed height "
            "bands above the floor, grid of d/5 as the solid_fraction observable; a band is "
            "cut at floor_margin d above the floor and surface_margin d below the current "
            "surface; NaN: no grid point in the band")
        self.n = 0

    def append(self, row):
        self.value.resize((self.n + 1, self.value.shape[1]))
        self.value[self.n] = row
        self.n += 1


def main(argv):
    ap = dp.OneLineParser("Vibrate a packing made by deposit.py (YADE).")
    ap.add_argument("packing", metavar="PACK.yade.gz", help="packing written by deposit.py")
    ap.add_argument("--history", required=True, metavar="H.h5", help="HDF5 history to write")
    ap.add_argument("--save", metavar="OUT.yade.gz", help="also save the final packing")
    ap.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    ap.add("--frequency", "excitation.frequency")
    ap.add("--amplitude", "excitation.amplitude")
    ap.add("--gamma", "excitation.gamma")
    ap.add("--step-duration", "excitation.step_duration")
    ap.add("--duration", "run.duration")
    ap.add("--rest", "run.rest")
    ap.add("--relax", "run.relax")
    ap.add("--record-interval", "run.record_interval")
    ap.add("--band-height", "measure.band_height")
    args, over = ap.parse(argv)
    # check the free keys before the (slower) load
    free = {k: v for k, v in over.items() if k.startswith(FREE_KEYS_PREFIX)}
    probe = dp.resolve(free)
    wall0 = time.time()
    stored = db.load_packing(args.packing)
    p = dp.packing_params(stored, over)
    for k in dp.SCHEMA:
        if k.startswith(FREE_KEYS_PREFIX) and k not in over:
            p[k] = dp.SCHEMA[k][1]
    if p["excitation.amplitude"] is None and p["excitation.gamma"] is None:
        p["excitation.gamma"] = [1.5]
    if p["excitation.amplitude"] is not None and p["excitation.gamma"] is not None:
        raise dp.UsageError("give --amplitude or --gamma, not both")
    del probe
    f = p["excitation.frequency"]
    w = 2 * math.pi * f
    if p["excitation.gamma"] is not None:
        gammas = list(p["excitation.gamma"])
        amps = [g_ * dp.G / (w * w) for g_ in gammas]
    else:
        amps = list(p["excitation.amplitude"])
        gammas = [a * w * w / dp.G for a in amps]
    nsteps_amp = len(amps)
    step_dur = p["excitation.step_duration"] or p["run.duration"] / nsteps_amp
    cycles = [max(1, int(round(step_dur * f))) for _ in amps]

    bed = db.Bed()
    O.engines = db.engines(p["dem.damping"])
    O.run(20, True)  # forces are empty after loading: a few resting steps
    dt = O.dt
    n_relax, h_pre = 0, None
    if (p["run.relax"] or 0.0) > 0:
        # the deposit without its local damping, container still: its own collapse, not counted (the
        # state measured next, /yade/before, is the relaxed bed's)
        h_pre = db.full_measure(p, bed)[0]["surface_height"]
        O.engines = db.engines(0.0)
        n_relax = int(round(p["run.relax"] / dt))
        O.run(n_relax, True)
    src = "vibrate.py %s" % os.path.basename(args.packing)
    hist = History(args.history, p, src, observable_names(), db.CREATOR)
    hist.set_attrs(db.dem_attrs(p, bed))
    sc0, ar0 = db.full_measure(p, bed)
    hist.write_state("before", sc0, ar0)
    h0 = sc0["surface_height"]
    relax = {"relax_duration": n_relax * dt, "relax_settlement": 0.0 if h_pre is None else h_pre - h0}
    if h_pre is not None:
        relax["relax_surface_height_before"] = h_pre
        dp.note("vibrate: relaxed %.3g s without local damping: surface %.4f -> %.4f m" % (n_relax * dt, h_pre, h0))
    zf0 = bed.floor_z()
    edges = dm.band_edges(h0, p["measure.band_height"])
    bands = BandRecord(hist, edges)
    i0, t0 = O.iter, O.time

    # timeline (in steps from i0): amplitude steps on whole cycles, then the rest
    bounds = []
    acc = 0
    for c in cycles:
        acc += int(round(c / f / dt))
        bounds.append(acc)
    n_vib = bounds[-1]
    n_rest = int(round(p["run.rest"] / dt))
    n_total = n_vib + n_rest
    rec = max(1, int(round(p["run.record_interval"] / dt)))

    phase = math.pi - w * t0  # v = -A w sin(w t + phase) = A w sin(w (t - t0)): at rest at t0
    shaker = HarmonicMotionEngine(ids=bed.walls, A=(0, 0, amps[0]), f=(0, 0, f),
                                  fi=(0, 0, phase), label="shaker")
    O.engines = db.engines(0.0, shaker=shaker)
    hist.set_attrs({
        "script": "vibrate.py", "packing_file": os.path.basename(args.packing),
        "frequency": f, "amplitudes": amps, "gammas": gammas, "cycles": cycles,
        "step_end_times": [b * dt for b in bounds],
        "vibration_duration": n_vib * dt, "rest_duration": n_rest * dt,
        "motion": "z_floor - z_floor(0) = A (1 - cos(2 pi f t)), t = time from the start",
        "local_damping_shaking": 0.0,
        "time_origin": "start of vibration (observables time = O.time - t_start)",
        "settlement_reference": "surface height of /yade/before (at rest, before shaking)",
        "start_time_in_packing": t0, "start_iter_in_packing": int(i0),
    })
    hist.set_attrs(relax)
    clock = db.Clock()

    def sample():
        q = dm.quick_measure(p, bed.packing(), h0, edges)  # db.quick_measure with the bands
        q["energy_kinetic"] = float(utils.kineticEnergy())
        q["floor_displacement"] = bed.floor_z() - zf0
        hist.append(O.iter - i0, O.time - t0, q)
        bands.append(q["solid_fraction_bands"])
        return q

    try:
        sample()
        k = 0  # current amplitude step
        events = sorted(set(bounds + [n_total]))
        while True:
            done = O.iter - i0
            if done >= n_total:
                break
            nxt_rec = (done // rec + 1) * rec
            nxt_evt = min(e for e in events if e > done)
            target = min(nxt_rec, nxt_evt)
            clock.run(target - done)
            done = O.iter - i0
            if done == n_vib:  # stop the container, back on local damping
                O.engines = db.engines(p["dem.damping"])
                bed.set_wall_velocity((0, 0, 0))
            elif done in bounds and done < n_vib:
                k += 1
                shaker.A = (0, 0, amps[k])
            if done % rec == 0 or done in events:
                sample()
    except BaseException:
        hist.close("interrupted")
        raise
    sc1, ar1 = db.full_measure(p, bed)
    hist.write_state("after", sc1, ar1)
    if args.save:
        O.tags["yade_scripts_params"] = json.dumps(stored)
        O.save(args.save)
    sim_t = O.time - t0
    wall = time.time() - wall0
    settle = h0 - sc1["surface_height"]
    summary = {
        "history": args.history, "particle_count": len(bed.spheres), "frequency": f,
        "amplitudes": amps, "gammas": gammas, "simulated_time": sim_t,
        "wall_time": wall, "wall_time_stepping": clock.step_wall,
        "wall_per_simulated_second": clock.step_wall / sim_t,
        "wall_per_particle_step": clock.step_wall / (clock.steps * len(bed.spheres)),
        "wall_total_per_simulated_second": clock.total() / sim_t,
        "settlement": settle, "settlement_percent": 100 * settle / h0,
        "surface_height_before": h0, "surface_height_after": sc1["surface_height"],
        "solid_fraction_before": sc0["solid_fraction"], "solid_fraction_after": sc1["solid_fraction"],
        "bulk_density_before": sc0["bulk_density"], "bulk_density_after": sc1["bulk_density"],
    }
    for tag, sc in (("before", sc0), ("after", sc1)):
        for key in ("structure_angle_mean", "structure_angle_median",
                    "structure_angle_load_weighted", "floor_force_ratio",
                    "container_force_ratio", "apparent_K_lower"):
            summary["%s_%s" % (key, tag)] = sc[key]
    hist.set_attrs({k: v for k, v in summary.items()
                    if k not in ("history", "amplitudes", "gammas", "frequency", "particle_count")})
    hist.set_attrs({"steps": int(O.iter - i0)})
    hist.close("complete")
    dp.note("vibrate: %d spheres, %g Hz, Gamma %s: h %.4f -> %.4f m (%.2f %%), solid fraction "
            "%.4f -> %.4f, %.0f s wall (%.1f s per simulated s)"
            % (len(bed.spheres), f, ",".join("%.3g" % g_ for g_ in gammas), h0,
               sc1["surface_height"], summary["settlement_percent"], sc0["solid_fraction"],
               sc1["solid_fraction"], wall, summary["wall_per_simulated_second"]))
    if args.json:
        print(json.dumps(summary))
        sys.stdout.flush()


dp.main_guard(main)
