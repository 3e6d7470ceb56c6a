"""Python API of the arch analysis: ``sim.arch.arch(scene)``, what ``sim arch`` prints (Ch. 7, 8).

For each candidate vibrator frequency of the scene's ``[arch]`` table, the
acceleration amplitude and thrust that break the arch (Eq. 7-26..7-28,
:mod:`sim.arch.criterion`), with the products ``U_ij U_1j`` either as the scene
gives them (Table 7-1) or from the chain's own mass-normalised modes
(:func:`sim.modes.api.modes`; the mode nearest the candidate frequency, its
component at the arch layer times that at the bottom layer). Both are reported;
``arch.use_modes`` picks the one called ``criteria``.

Then the Ch. 8 selection (Sec. 8.3.2, Appendix D): the natural frequencies whose
first or second amplitude peak (:func:`sim.modes.peak_heights`, layer upper faces
above the floor, i.e. the outlet) lies within ``arch.peak_tolerance`` of the arch.

Every cross-check between keys is made here, once, as a :class:`SceneError`
naming the key (the loader checks each value's type and range).
"""

import math

import numpy as np

from sim.arch.criterion import (corrective_factor, damping_from_amplitude_ratio, net_stress_term,
                                required_acceleration, thrust)
from sim.arch.timedomain import time_domain_check
from sim.errors import SceneError
from sim.model.chain import build_chain
from sim.modes.api import modes
from sim.modes.checks import as_scene
from sim.modes.shapes import face_heights

#: Ch. 8: peaks above the second "occurred in the upper part of the bin, and thus had little effect on arches"
PEAKS_SEARCHED = 2


def _fail(scene, key, message):
    raise SceneError(message, key=key, source=scene.source)


def _per_frequency(scene, key, values, n):
    """A per-frequency list of length n from one value or a list of 1 or n values."""
    values = values if isinstance(values, list) else [values]
    if len(values) not in (1, n):
        _fail(scene, f"arch.{key}", f"`arch.{key}` must hold one value or one per frequency ({n}), "
              f"got {len(values)}")
    return np.broadcast_to(np.asarray(values, float), (n,)).copy()


def parameters(scene, use_modes=None):
    """The checked inputs of the arch analysis of a loaded scene (dict, SI units)."""
    a = scene.section("arch")
    if not a:
        _fail(scene, "arch", f"scene `{scene.name}` has no [arch] table (hopper, outlet and arch of Ch. 7)")
    if "chain" in scene.data:
        _fail(scene, "chain", "the arch analysis needs [material] (bulk density) and [layers], not a raw [chain]")
    diameter = scene.get("bin.diameter")
    if diameter is None:
        _fail(scene, "bin.diameter", "the arch analysis needs `bin.diameter` (thrust of Eq. 7-28 over the bin area)")
    if a["outlet_size"] > diameter:
        _fail(scene, "arch.outlet_size", f"`arch.outlet_size` must be at most `bin.diameter` ({diameter:g} m), "
              f"got {a['outlet_size']:g}")
    fill = a.get("fill_height", scene.get("bin.height"))
    if a["height"] >= fill:
        _fail(scene, "arch.height", f"`arch.height` must be below the fill surface (`arch.fill_height` or "
              f"`bin.height`, {fill:g} m), got {a['height']:g}")
    freqs = np.asarray(a["frequencies"] if isinstance(a["frequencies"], list) else [a["frequencies"]], float)
    n = freqs.size
    if ("damping_ratios" in a) == ("amplitude_ratios" in a):
        _fail(scene, "arch.damping_ratios", "give exactly one of `arch.damping_ratios` and `arch.amplitude_ratios`")
    if "damping_ratios" in a:
        xi = _per_frequency(scene, "damping_ratios", a["damping_ratios"], n)
    else:
        ratios = _per_frequency(scene, "amplitude_ratios", a["amplitude_ratios"], n)
        xi = np.array([damping_from_amplitude_ratio(r) for r in ratios])
    use = a["use_modes"] if use_modes is None else bool(use_modes)
    products = None
    if "mode_products" in a:
        products = _per_frequency(scene, "mode_products", a["mode_products"], n)
    elif not use:
        _fail(scene, "arch.mode_products", "`arch.mode_products` (U_ij x U_1j, Table 7-1) is required unless "
              "`arch.use_modes` = true")
    rho = scene.get("material.bulk_density")
    return {
        "frequencies": freqs, "damping_ratios": xi, "table_products": products, "use_modes": use,
        "alpha": a["hopper_angle"], "shape": a["outlet_shape"], "size": a["outlet_size"],
        "arch_height": a["height"], "fill_height": fill, "material_height": fill - a["height"],
        "f_c": a["unconfined_strength"], "rho": rho, "g": scene.get("model.g", 9.81),
        "area": math.pi * diameter ** 2 / 4.0, "tolerance": a.get("peak_tolerance"),
        "mode_count": a.get("mode_count"), "max_frequency": a.get("max_frequency", math.inf),
    }


def _criteria(p, products, mode_freqs):
    rows = []
    for f, xi, u, fm in zip(p["frequencies"], p["damping_ratios"], products, mode_freqs):
        a_v = required_acceleration(xi, u, p["f_c"], p["size"], p["rho"], p["material_height"], p["alpha"],
                                    p["shape"], p["g"])
        rows.append({"frequency": float(f), "damping_ratio": float(xi), "mode_product": float(u),
                     "mode_frequency": float(fm), "required_acceleration": float(a_v),
                     "thrust": float(thrust(a_v, p["rho"], p["material_height"], p["area"]))})
    return rows


def source_ratio(out):
    """Each frequency's acceleration from the chain's modes over that from the scene's products. The two
    sources of U_ij U_1j need not agree: Table 7-1's products are not the feed column's own mass-normalised
    modes (validation/report/arch.md), and a user must see by how much they differ."""
    return [m["required_acceleration"] / t["required_acceleration"]
            for m, t in zip(out["criteria_modes"], out["criteria_table"])]


def arch(scene, use_modes=None, time_domain=False):
    """Arch-destruction criteria and optimal frequencies of a scene with an ``[arch]`` table.

    Parameters
    ----------
    scene : Scene, str or dict  a loaded scene, a named scene, a path or a scene dict
    use_modes : bool or None  take U_ij U_1j from the chain's modes (None: ``arch.use_modes``)
    time_domain : bool  also run each candidate frequency in the time domain
        (:mod:`sim.arch.timedomain`, a few seconds each)

    Returns
    -------
    dict
        ``criteria`` : list of {``frequency`` Hz, ``damping_ratio``, ``mode_product`` (U_ij U_1j,
        m^2/kg), ``mode_frequency`` (Hz, the natural frequency nearest), ``required_acceleration``
        (m/s^2, vibrator amplitude, Eq. 7-26/7-27), ``thrust`` (N, Eq. 7-28)}, from the
        source ``products`` ("table" or "modes"); ``criteria_table`` (when the scene gives
        products) and ``criteria_modes``, both, and then ``source_ratio`` (each frequency's
        acceleration from the chain's modes over that from the scene's products); ``corrective_factor``
        H(alpha);
        ``material_height`` h (m, above the arch); ``arch_layer_height`` (m, upper face of
        the arch layer above the outlet); ``natural_frequencies`` (Hz); ``peak_heights`` (m,
        first and second peak of each mode); ``peak_tolerance`` (m);
        ``optimal_frequencies`` (Hz, at most ``arch.max_frequency``) and ``optimal_peaks``
        (m, their first two peaks); with ``time_domain``, ``time_domain_check``: list of
        {``frequency``, ``damping_ratio``, ``duration`` (s), ``peak_acceleration_ratio`` (arch
        layer's steady acceleration amplitude per unit floor acceleration, modal damping),
        ``frequency_domain`` (the same, exact steady state of those equations),
        ``modal_prediction_table``, ``modal_prediction_modes`` (Eq. 7-25: |U_ij U_1j| rho h / 2 xi)}.
    """
    scene = as_scene(scene)
    p = parameters(scene, use_modes)
    chain = build_chain(scene)
    found = modes(scene, count=min(p["mode_count"] or chain.n, chain.n))
    fn, shapes = found["frequencies"], found["shapes"]
    faces = face_heights(chain)
    i_arch = int(np.argmin(np.abs(faces - p["arch_height"])))
    nearest = np.array([int(np.argmin(np.abs(fn - f))) for f in p["frequencies"]])
    mode_products = shapes[nearest, i_arch] * shapes[nearest, -1]
    out = {"scene": scene.name, "products": "modes" if p["use_modes"] else "table",
           "corrective_factor": corrective_factor(p["alpha"], p["shape"]),
           "stress_term": net_stress_term(p["f_c"], p["size"], p["rho"], p["alpha"], p["shape"], p["g"]),
           "material_height": p["material_height"], "arch_height": p["arch_height"],
           "arch_layer_height": float(faces[i_arch])}
    out["criteria_modes"] = _criteria(p, mode_products, fn[nearest])
    if p["table_products"] is not None:
        out["criteria_table"] = _criteria(p, p["table_products"], fn[nearest])
    out["criteria"] = out["criteria_modes"] if p["use_modes"] else out["criteria_table"]
    if "criteria_table" in out:
        out["source_ratio"] = source_ratio(out)
    tol = p["tolerance"] if p["tolerance"] is not None else float(chain.thickness[0])
    first = [[float(h) for h in peaks[:PEAKS_SEARCHED]] for peaks in found["peaks"]]
    hit = [j for j, peaks in enumerate(first) if fn[j] <= p["max_frequency"]
           and any(abs(h - p["arch_height"]) <= tol * (1 + 1e-9) for h in peaks)]
    out.update({"natural_frequencies": fn, "peak_heights": first, "peak_tolerance": tol,
                "optimal_frequencies": [float(fn[j]) for j in hit], "optimal_peaks": [first[j] for j in hit]})
    if time_domain:
        out["time_domain_check"] = time_domain_check(scene, out, p, i_arch)
    return out
