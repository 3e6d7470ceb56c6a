"""Vertical stiffness of a stored packing: a sudden small step of gravity, and the ringing.

    python3 yade_scripts/stiffness.py PACK.yade.gz --scene SCENE.toml --history OUT.h5
        [--step 0.05] [--duration 0.15] [--settle 0.1] [--settle-max 1] [--settle-tol 3e-9]
        [--record-every 5]
    yade -n -x yade_scripts/stiffness.py ...    (the launcher works too; opens ports)

Method. The packing (from deposit.py) is loaded with the container at rest and local
damping 0, so the only damping is the contact law's own (ViscElMat, restitution dem.en),
as while shaking in vibrate.py. It settles at gravity g until it is at rest: a packing
from deposit.py, settled with local damping, creeps once that is off (the r27 bed about
0.15 mm in its first 0.2 s, the r20 bed 1.5 mm in 0.66 s, both by bursts), so the settle
lasts at least --settle seconds and ends when the means of the surface height and of the
top layer's height over the last 0.025 s and the 0.025 s before differ by less than
--settle-tol (dem_stiffness.settled), or at --settle-max (then /yade attr settled is
false). Then gravity steps suddenly to g (1 + step) for --duration seconds, then back to
g for --duration seconds. Every --record-every time steps (the settle 10 times less
often) the record holds: the surface height (the definition of dem_measure and
vibrate.py: the median over the d-wide columns of the central disc r < 0.7 R of the
highest sphere top, above the floor; but with each column's spheres frozen at the start
of the record, dem_stiffness.FrozenSurface, since a sphere whose centre crosses a
column's edge would make it jump by far more than a gravity step moves it; equal at the
start, and surface_definition_gap gives the largest difference at the measured states),
the mean centre height of the top layer (the spheres of that disc whose top was within
one diameter of the surface at the start), the floor force and the vertical force the
side wall carries.

From the record (dem_stiffness.analyse):
 1. compression delta = surface height at rest before the step - at rest under the
    raised gravity (the means over the last 0.05 s of the settle and over the last third
    of the raised phase); the apparent constrained modulus of a uniform bed without
    wall friction (rho dg z of extra stress at depth z, integrated over the fill H):
        delta = rho dg H^2 / (2 M),   M = rho dg H^2 / (2 delta) = (m dg / A) H / (2 delta)
    with rho = m / (A H) (bed mass over floor area and fill: rho H is the bed's mass per
    unit area), dg = step g. Wall friction carries part of the extra weight (the share
    the floor gets is reported, floor_share), so M is an apparent, upper value. The same
    from the top layer's drop (Eq. 1 of dem_stiffness at its height) and from the
    recovery after the step back (modulus_unloading).
 2. the fundamental vertical frequency from the zero crossings of the surface height
    minus its new rest value after the step: a crossing counts once the signal is past a
    threshold (dem_stiffness.NOISE_SIGMAS standard deviations of the surface about its
    drift at rest before the step, at least REL_THRESHOLD delta) on the other side, timed by a line
    through the samples between; crossings are used while the half cycles on both sides
    reach MIN_EXTREME thresholds and the half periods stay near their median;
    f = (n - 1) / (2 (t_n - t_1)). The FFT peak of the same signal (linear trend
    removed, Hann window) is reported as a check, and is the fundamental_frequency when
    fewer than 3 crossings are usable (fundamental_frequency_method says which). Damping: the ratio from the exponential decay of the half-cycle extremes over
    the usable crossings (damping_ratio; NaN below 3 of them), and that of the first
    swing, from the overshoot past the new rest value (damping_ratio_overshoot, the
    single-mode -ln(os) / sqrt(pi^2 + ln(os)^2)): in a frictional bed the first swing is
    damped far more than the ringing after it. The same for the step back, the top
    layer and the floor force. Beside them, f1 = sqrt(M / rho) / (4 H) of the uniform
    column from the static M (frequency_from_modulus) and the M of the measured f1,
    rho (4 H f1)^2 (modulus_from_frequency).
 3. reversibility: residual = surface before - surface at rest after the step back
    (> 0: the bed crept down and stayed).

Output: an HDF5 history in the project's layout: observables settlement (surface height
at the start of the record - current, m), floor_displacement (0, the container is at
rest), surface_height, energy_kinetic; /yade/stiffness_record the other series
(top_layer_height, floor_force, wall_vertical_force, gravity) with step/time hard links
to the observables' pair; states /yade/before (end of the settle), /yade/loaded (end of
the raised gravity), /yade/after (end); /yade attrs the results (stiffness_units: their
units; wall_time is the whole run's, cpu_time this process's CPU time, which a shared
machine's load does not inflate). One JSON line of the scalar results on stdout. Bad input: one line, exit 2.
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
import dem_stiffness as ds  # noqa: E402
from dem_history import History  # noqa: E402
from dem_bed import O, utils  # noqa: E402
import numpy as np  # noqa: E402

#: observables of the history (the per-sample rest of the record is in RECORD)
OBSERVABLES = ("settlement", "floor_displacement", "surface_height", "energy_kinetic")
RECORD = "stiffness_record"
RECORD_SERIES = {"top_layer_height": "m", "floor_force": "N", "wall_vertical_force": "N",
                 "gravity": "m/s^2"}
#: the settle is recorded this many times less often than the steps
SETTLE_THINNING = 10
#: s, the windows of the rest test (dem_stiffness.settled); the rest values before the
#: step are the means over the last two
SETTLE_WINDOW = 0.025
#: the top layer: spheres whose top is within this many diameters of the surface
TOP_LAYER_DEPTH = 1.0

#: flag: (default, low, high, low_open, unit, help)
OPTIONS = {
    "--step": (0.05, 0.0, 1.0, True, "1", "gravity step, a fraction of g"),
    "--duration": (0.15, 0.0, 10.0, True, "s",
                   "time at the raised gravity, and again after the step back"),
    "--settle": (0.1, 0.0, 10.0, True, "s", "shortest settle at g before the step"),
    "--settle-max": (1.0, 0.0, 10.0, True, "s",
                     "longest settle: the step comes then even if the bed still creeps"),
    "--settle-tol": (3e-9, 0.0, 1e-3, True, "m",
                     "at rest when the means of the surface and of the top layer over two "
                     "successive windows of 0.025 s differ by less than this"),
    "--record-every": (5, 1, 100000, False, "1", "time steps between recorded samples"),
}


def number(flag, raw):
    """The value of one of :data:`OPTIONS`, checked (UsageError naming the range)."""
    default, lo, hi, low_open, unit, _ = OPTIONS[flag]
    kind = int if isinstance(default, int) else float
    rng = "%s%g, %g]%s" % ("(" if low_open else "[", lo, hi, "" if unit == "1" else " " + unit)
    try:
        v = float(raw)
        if kind is int:
            if not v.is_integer():
                raise ValueError
            v = int(v)
    except ValueError:
        raise dp.UsageError("%s must be %s in %s, got %r"
                            % (flag, "an integer" if kind is int else "a number", rng, raw))
    if not math.isfinite(v) or v < lo or v > hi or (low_open and v == lo):
        raise dp.UsageError("%s must be in %s, got %r" % (flag, rng, v))
    return v


class SeriesRecord:
    """``/yade/<name>``: extra per-sample series beside the observables.

    ``step`` and ``time`` are hard links to the history's shared pair; the values are kept
    in memory (the analysis needs them) and written in blocks.
    """

    BLOCK = 500

    def __init__(self, hist, name, units, description):
        g = hist.yade.create_group(name)
        g["step"] = hist.step_ds
        g["time"] = hist.time_ds
        g.attrs["description"] = description
        self.ds = {}
        for key, unit in units.items():
            ds_ = g.create_dataset(key, shape=(0,), maxshape=(None,), dtype="float64",
                                   chunks=(1024,))
            ds_.attrs["unit"] = unit
            self.ds[key] = ds_
        self.data = {key: [] for key in units}
        self.written = 0

    def append(self, values):
        for key in self.data:
            self.data[key].append(float(values[key]))
        if len(self.data[next(iter(self.data))]) - self.written >= self.BLOCK:
            self.flush()

    def flush(self):
        n = len(self.data[next(iter(self.data))])
        for key, ds_ in self.ds.items():
            ds_.resize((n,))
            ds_[self.written:n] = self.data[key][self.written:n]
        self.written = n

    def array(self, key):
        return np.array(self.data[key], dtype=float)


def json_safe(v):
    if isinstance(v, (float, np.floating)):
        return float(v) if math.isfinite(v) else None
    if isinstance(v, np.integer):
        return int(v)
    return v


def main(argv):
    ap = dp.OneLineParser("Vertical stiffness of a packing made by deposit.py (YADE): a sudden "
                          "gravity step, the compression and the ringing of the surface.")
    ap.add_argument("packing", metavar="PACK.yade.gz", help="packing written by deposit.py")
    ap.add_argument("--history", required=True, metavar="H.h5", help="HDF5 history to write")
    for flag, (default, lo, hi, low_open, unit, text) in OPTIONS.items():
        ap.add_argument(flag, default=str(default), metavar="X",
                        help="%s%s, range %s%g, %g] (default %g)"
                        % (text, "" if unit == "1" else " [%s]" % unit,
                           "(" if low_open else "[", lo, hi, default))
    ap.add("--surface-radius-fraction", "measure.surface_radius_fraction")
    args, over = ap.parse(argv)
    opt = {flag: number(flag, getattr(args, flag[2:].replace("-", "_"))) for flag in OPTIONS}
    if opt["--settle-max"] < opt["--settle"]:
        raise dp.UsageError("--settle-max must be at least --settle (%g s), got %g"
                            % (opt["--settle"], opt["--settle-max"]))
    wall0, cpu0 = time.time(), time.process_time()
    stored = db.load_packing(args.packing)
    p = dp.packing_params(stored, over, free=lambda k: k.startswith("measure."))
    step, duration, settle, settle_max, tol, every = (
        opt[f] for f in ("--step", "--duration", "--settle", "--settle-max", "--settle-tol",
                         "--record-every"))

    bed = db.Bed()
    bed.set_wall_velocity((0, 0, 0))
    O.engines = db.engines(0.0)       # the contact law's own damping only
    newton = O.engines[-1]
    O.run(1, True)                    # forces are empty after loading
    dt = O.dt
    g0 = dp.G
    dg = step * g0
    n_phase = max(1, int(round(duration / dt)))
    R = p["bin.diameter"] / 2
    d = p["dem.particle_diameter"]
    disc = p["measure.surface_radius_fraction"] * R

    # the spheres that carry the surface (columns frozen), and the top layer, at the start
    pos = bed.positions()
    zf0 = bed.floor_z()
    surf = ds.FrozenSurface(pos, bed.radius, disc, d)
    h_all = dm.surface_height(pos, bed.radius, zf0, disc, d)
    top = pos[:, 2] + bed.radius - zf0
    in_disc = pos[:, 0] ** 2 + pos[:, 1] ** 2 < disc * disc
    layer = np.nonzero(in_disc & (top > h_all - TOP_LAYER_DEPTH * d))[0]
    read = np.union1d(surf.members, layer)    # one read serves both
    read_ids = [bed.spheres[i] for i in read]
    at_surf, at_layer = np.searchsorted(read, surf.members), np.searchsorted(read, layer)

    src = "stiffness.py %s" % os.path.basename(args.packing)
    hist = History(args.history, p, src, OBSERVABLES, db.CREATOR)
    hist.set_attrs(db.dem_attrs(p, bed))
    hist.set_attrs({
        "script": "stiffness.py", "packing_file": os.path.basename(args.packing),
        "gravity": g0, "gravity_step": step, "gravity_increase": dg,
        "step_duration": n_phase * dt, "settle_min": settle, "settle_max": settle_max,
        "settle_tolerance": tol, "settle_window": SETTLE_WINDOW,
        "record_every": int(every), "record_interval": every * dt,
        "record_interval_settle": SETTLE_THINNING * every * dt,
        "local_damping": 0.0, "top_layer_count": int(len(layer)),
        "surface_sphere_count": int(len(surf.members)),
        "surface_columns": int(surf.n_columns),
        "time_origin": "one step after loading the packing (observables time = O.time - t0)",
        "modulus_formula": "M = rho dg H^2 / (2 delta), rho = m / (pi R^2 H): uniform bed, "
                           "no wall friction; delta = surface height before - loaded",
        "frequency_method": "zero crossings of the surface height minus its rest value after "
                            "the step, hysteresis max(%g noise std, %g delta), half cycles "
                            "reaching %g thresholds: f = (n - 1) / (2 (t_n - t_1)); the FFT "
                            "peak as a check, and instead when fewer than 3 crossings are "
                            "usable" % (ds.NOISE_SIGMAS, ds.REL_THRESHOLD, ds.MIN_EXTREME),
        "damping_method": "damping_ratio: least-squares decay rate sigma of ln(half-cycle "
                          "extremes) over time, zeta = sigma / sqrt(sigma^2 + (2 pi f)^2); "
                          "damping_ratio_overshoot: first swing past the new rest value, "
                          "zeta = -ln(os) / sqrt(pi^2 + ln(os)^2)",
        "rest_values": "before the step: mean over the last 2 settle windows; loaded and "
                       "after: mean over the last third of each phase",
    })
    rec = SeriesRecord(hist, RECORD, RECORD_SERIES,
                       "per-sample series beside the observables: top_layer_height (mean "
                       "centre height above the floor of the top layer), floor_force "
                       "(downward push on the floor), wall_vertical_force (friction the side "
                       "wall carries, upwards on the bed), gravity (magnitude acting during "
                       "the steps before the sample)")
    i0, t0 = O.iter, O.time
    state = {"gravity": g0, "h_first": None}
    times = []
    clock = db.Clock()

    def sample():
        z = np.array([O.bodies[i].state.pos[2] for i in read_ids], dtype=float)
        zf = bed.floor_z()
        h = surf.height(z[at_surf], zf)
        if state["h_first"] is None:
            state["h_first"] = h
        ff = -sum(O.forces.f(i)[2] for i in bed.floor)
        fw = -sum(O.forces.f(i)[2] for i in bed.side)
        times.append(O.time - t0)
        hist.append(O.iter - i0, O.time - t0, {
            "settlement": state["h_first"] - h, "floor_displacement": zf - zf0,
            "surface_height": h, "energy_kinetic": float(utils.kineticEnergy())})
        rec.append({"top_layer_height": float(z[at_layer].mean() - zf),
                    "floor_force": ff, "wall_vertical_force": fw, "gravity": state["gravity"]})
        return h

    checks = {}
    rec_h = []
    states = {}

    def measure(name):
        sc, ar = db.full_measure(p, bed)
        hist.write_state(name, sc, ar)
        checks[name] = sc["surface_height"] - rec_h[-1]
        return sc

    def set_gravity(g):
        newton.gravity = (0, 0, -g)
        state["gravity"] = g

    try:
        rec_h.append(sample())
        # 1. settle at g until at rest (recorded less often: it is only the reference)
        thin = every * SETTLE_THINNING
        n_min, n_max = int(round(settle / dt)), int(round(settle_max / dt))
        keep = int(2 * SETTLE_WINDOW / (thin * dt)) + 3
        while True:
            clock.run(thin)
            rec_h.append(sample())
            done = O.iter - i0
            at_rest = done >= n_min and ds.settled(
                times[-keep:], (rec_h[-keep:], rec.data["top_layer_height"][-keep:]),
                SETTLE_WINDOW, tol)
            if at_rest or done >= n_max:
                break
        if not at_rest:
            dp.note("the bed still moved after --settle-max %g s: the step comes anyway "
                    "(/yade attr settled false)" % settle_max)
        n_up = O.iter - i0
        n_down = n_up + n_phase
        n_total = n_down + n_phase
        states["before"] = measure("before")
        set_gravity(g0 + dg)
        # 2. raised gravity, 3. back to g, recorded every `every` steps
        events = {n_down: ("loaded", g0), n_total: ("after", None)}
        while True:
            done = O.iter - i0
            if done >= n_total:
                break
            target = min((done // every + 1) * every, min(e for e in events if e > done))
            clock.run(target - done)
            done = O.iter - i0
            if done % every == 0 or done in events:
                rec_h.append(sample())
            if done in events:
                name, g_next = events[done]
                states[name] = measure(name)
                if g_next is not None:
                    set_gravity(g_next)
    except BaseException:
        rec.flush()
        hist.close("interrupted")
        raise
    rec.flush()
    hist.flush()
    data = {"time": np.asarray(hist.time_ds[()], dtype=float), "surface_height": np.array(rec_h),
            "top_layer_height": rec.array("top_layer_height"),
            "floor_force": rec.array("floor_force"),
            "wall_vertical_force": rec.array("wall_vertical_force")}
    res = ds.analyse(data, n_up * dt, n_down * dt, n_total * dt, dg, float(bed.mass.sum()),
                     math.pi * R * R, before=2 * SETTLE_WINDOW)
    sim_t = O.time - t0
    wall = time.time() - wall0
    b = states["before"]
    res.update({
        "settled": bool(at_rest), "settle_duration": n_up * dt, "step_up_time": n_up * dt,
        "step_down_time": n_down * dt, "gravity_step": step, "particle_count": len(bed.spheres),
        "normal_stiffness_mean": float(p["dem.young"] * bed.radius.mean()),
        "coordination_number": b["coordination_number"], "bulk_density": b["bulk_density"],
        "solid_fraction": b["solid_fraction"], "floor_force_ratio": b["floor_force_ratio"],
        "structure_angle_mean": b["structure_angle_mean"],
        "coordination_number_loaded": states["loaded"]["coordination_number"],
        "coordination_number_after": states["after"]["coordination_number"],
        "surface_definition_gap": max(checks.values(), key=abs),
        "simulated_time": sim_t, "wall_time": wall, "cpu_time": time.process_time() - cpu0,
        "wall_time_stepping": clock.step_wall,
        "wall_per_simulated_second": clock.step_wall / sim_t,
        "wall_per_particle_step": clock.step_wall / (clock.steps * len(bed.spheres)),
        "steps": int(O.iter - i0),
    })
    units = dict(ds.UNITS, bulk_density="kg/m^3", normal_stiffness_mean="N/m",
                 settle_duration="s", step_up_time="s", step_down_time="s",
                 surface_definition_gap="m", simulated_time="s", wall_time="s", cpu_time="s",
                 wall_time_stepping="s", wall_per_simulated_second="1",
                 wall_per_particle_step="s")
    hist.set_attrs(res)
    hist.set_attrs({"stiffness_units": json.dumps({k: units.get(k, "1") for k in res})})
    hist.close("complete")
    dp.note("stiffness: %d spheres, fill %.2f mm, gravity +%g %%: compression %.3g um, "
            "M %.3g Pa (unloading %.3g), f1 %.1f Hz (FFT %.1f; from M %.1f), damping ratio "
            "%.3g (first swing %.3g), residual %.3g um, %.0f s wall"
            % (len(bed.spheres), 1e3 * res["fill_height"], 100 * step, 1e6 * res["compression"],
               res["modulus"], res["modulus_unloading"], res["fundamental_frequency"],
               res["fundamental_frequency_fft"], res["frequency_from_modulus"],
               res["damping_ratio"], res["damping_ratio_overshoot"], 1e6 * res["residual"], wall))
    out = {"history": args.history}
    out.update({k: json_safe(v) for k, v in res.items()})
    print(json.dumps(out))
    sys.stdout.flush()


dp.main_guard(main)
