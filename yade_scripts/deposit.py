"""Pour spheres into a cylindrical bin, let them settle, save the packing.

    yade -n -x yade_scripts/deposit.py --out PACK.yade.gz [--history H.h5] [options]
    python3 yade_scripts/deposit.py ...        (Debian's /usr/bin/python3; no ports)

A random cloud (makeCloud, seeded) above the floor of a facet cylinder (floor + side)
falls under gravity with local damping dem.damping until the unbalanced force and the
kinetic energy are small; the rest state is measured and written to the history
(/yade/rest) and the packing is saved with its parameters for vibrate.py.
"""

import json
import math
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))
import dem_bed as db  # noqa: E402
import dem_params as dp  # noqa: E402
from dem_history import History, observable_names  # noqa: E402
import numpy as np  # noqa: E402
from dem_bed import O, pack, utils  # noqa: E402


def make_cloud(p, n):
    """Seeded random cloud of n spheres inside the cylinder, above the floor."""
    R = p["bin.diameter"] / 2
    d = p["dem.particle_diameter"]
    s = p["dem.size_spread"]
    r = d / 2
    rmax = r * (1 + s)
    keep_frac = math.pi * (R - rmax) ** 2 / (4 * R * R)
    vol = n * math.pi / 6 * d ** 3 * (1 + s * s)
    height = vol / (p["dem.cloud_fraction"] * math.pi * (R - rmax) ** 2)
    for attempt in range(8):
        sp = pack.SpherePack()
        want = int(math.ceil(n / keep_frac * 1.05)) + 5
        sp.makeCloud((-R, -R, rmax), (R, R, rmax + height), rMean=r, rRelFuzz=s,
                     num=want, seed=int(p["dem.seed"]))
        inside = [(c, rad) for c, rad in sp
                  if math.hypot(c[0], c[1]) < R - rad - 1e-6]
        if len(inside) >= n:
            return inside[:n], rmax + height
        height *= 1.3
    raise dp.UsageError("could not place %d spheres in the cloud (bin too narrow?)" % n)


def sphere_energy_p95(bed):
    """95th percentile of the spheres' kinetic energy (translation + rotation).

    A percentile, not the total: a single sphere rolling without slip on the free
    surface feels no unbalanced force, so local damping cannot stop it, and it would
    hold the total kinetic energy up long after the bed is at rest.
    """
    e = []
    for i in bed.spheres:
        b = O.bodies[i]
        v, w = b.state.vel, b.state.angVel
        m, r = b.state.mass, b.shape.radius
        e.append(0.5 * m * v.dot(v) + 0.2 * m * r * r * w.dot(w))
    return float(np.percentile(e, 95))


def main(argv):
    ap = dp.OneLineParser("Pour and settle spheres in a cylindrical bin (YADE).")
    ap.add_argument("--out", required=True, metavar="PACK.yade.gz",
                    help="packing file to write (O.save; .yade.gz or .xml.bz2)")
    ap.add_argument("--history", metavar="H.h5", help="HDF5 history (default: next to --out)")
    ap.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    ap.add("--diameter", "bin.diameter")
    ap.add("--fill-height", "dem.fill_height")
    ap.add("--count", "dem.count")
    ap.add("--seed", "dem.seed")
    ap.add("--particle-diameter", "dem.particle_diameter")
    ap.add("--size-spread", "dem.size_spread")
    ap.add("--young", "dem.young")
    ap.add("--en", "dem.en")
    ap.add("--damping", "dem.damping")
    ap.add("--density", "material.particle_density")
    ap.add("--friction-angle", "material.friction_angle")
    ap.add("--wall-friction-angle", "dem.wall_friction_angle")
    ap.add("--settle-max", "run.settle_max")
    ap.add("--record-interval", "run.record_interval")
    args, over = ap.parse(argv)
    p = dp.resolve(over)
    out = args.out
    if not (out.endswith(".gz") or out.endswith(".bz2") or out.endswith(".xml") or out.endswith(".yade")):
        raise dp.UsageError("--out must end in .yade.gz, .yade, .xml or .xml.bz2, got %r" % out)
    odir = os.path.dirname(os.path.abspath(out))
    if not os.path.isdir(odir):
        raise dp.UsageError("--out: folder does not exist: %s" % odir)
    hpath = args.history or (out.split(".yade")[0].split(".xml")[0] + "_deposit.h5")
    n = dp.particle_count(p)
    wall0 = time.time()

    O.reset()
    mat, wmat = db.make_materials(p)
    spheres, top = make_cloud(p, n)
    d = p["dem.particle_diameter"]
    fill_guess = p["dem.fill_height"] or p["bin.height"]
    wall_h = max(top + d, 1.5 * fill_guess)
    db.build_container(p, wmat, wall_h)
    for c, rad in spheres:
        O.bodies.append(utils.sphere(c, rad, material=mat))
    O.engines = db.engines(p["dem.damping"])
    O.dt = p["dem.timestep_factor"] * utils.PWaveTimeStep()
    bed = db.Bed()
    source = "deposit.py" + ("" if not args.scene else " --scene " + os.path.basename(args.scene))
    hist = History(hpath, p, source, observable_names(deposit=True), db.CREATOR)
    hist.set_attrs(db.dem_attrs(p, bed))
    hist.set_attrs({"script": "deposit.py", "container_wall_height": wall_h,
                    "cloud_top": top,
                    "settlement_reference": "surface height of the first sample (the cloud)"})
    rec = max(1, int(round(p["run.record_interval"] / O.dt)))
    max_steps = int(round(p["run.settle_max"] / O.dt))
    m1 = float(bed.mass.mean())
    clock = db.Clock()
    h_first = None
    settled = False
    try:
        while O.iter < max_steps:
            clock.run(rec)
            q = db.quick_measure(p, bed, h_first)
            if h_first is None:
                h_first = q["surface_height"]
                q["settlement"] = 0.0
            unb = float(utils.unbalancedForce())
            q["unbalanced_force"] = unb
            q["floor_displacement"] = 0.0
            hist.append(O.iter, O.time, q)
            ek = sphere_energy_p95(bed) / (m1 * dp.G * d)
            if (O.time > 0.05 and math.isfinite(unb) and unb < p["run.unbalanced_max"]
                    and ek < p["run.kinetic_max"]):
                settled = True
                break
    except BaseException:
        hist.close("interrupted")
        raise
    sc, arrays = db.full_measure(p, bed)
    hist.write_state("rest", sc, arrays)
    p_store = dict(p)
    O.tags["yade_scripts_params"] = json.dumps(p_store)
    O.tags["yade_scripts_rest_height"] = repr(sc["surface_height"])
    O.save(out)
    wall = time.time() - wall0
    sim_t = O.time
    hist.set_attrs({
        "settled": settled, "settle_time": sim_t, "steps": int(O.iter),
        "wall_time": wall, "wall_time_stepping": clock.step_wall,
        "wall_per_simulated_second": clock.step_wall / sim_t,
        "wall_per_particle_step": clock.step_wall / (clock.steps * len(bed.spheres)),
        "packing_file": os.path.basename(out),
    })
    hist.close("complete")  # not settled within settle_max: attr settled = False
    summary = {"history": hpath, "packing": out, "particle_count": len(bed.spheres),
               "settled": settled, "settle_time": sim_t, "wall_time": wall,
               "surface_height": sc["surface_height"], "solid_fraction": sc["solid_fraction"],
               "bulk_density": sc["bulk_density"], "floor_force_ratio": sc["floor_force_ratio"],
               "container_force_ratio": sc["container_force_ratio"],
               "structure_angle_mean": sc["structure_angle_mean"],
               "structure_angle_median": sc["structure_angle_median"],
               "structure_angle_load_weighted": sc["structure_angle_load_weighted"],
               "apparent_K_lower": sc["apparent_K_lower"]}
    if not settled:
        dp.note("warning: not settled within run.settle_max = %g s (unbalanced %.3g)"
                % (p["run.settle_max"], utils.unbalancedForce()))
    dp.note("deposit: %d spheres, h %.4f m, solid fraction %.4f, floor/weight %.3f, "
            "(floor+wall)/weight %.3f, %.0f s wall"
            % (len(bed.spheres), sc["surface_height"], sc["solid_fraction"],
               sc["floor_force_ratio"], sc["container_force_ratio"], wall))
    if args.json:
        print(json.dumps(summary))
        sys.stdout.flush()


dp.main_guard(main)
