"""The thesis page's analysis: every number of the thesis the package computes, computed.

:func:`analyse` runs everything (the closed forms of Ch. 4, the protocols of ``protocol_report``,
the Appendix A port, Sec. 5.3 with ``sim pressure``, the modes of Ch. 6, Table 6-2's
transmissibility, the arch criteria of Ch. 7-8 and the compaction protocol of
``compaction_analysis``) and returns the results dict that ``thesis_rows`` turns into the page's rows.
"""

import functools
import math
import multiprocessing
import tempfile
import time

import numpy as np

import compaction_analysis
import protocol_report
from sim.api import (arch, build_chain, column_limit, cutoff_frequency, damping_from_amplitude_ratio, density_ratio,
                     face_heights, inverse_superposition, load_scene, natural_modes, peak_heights, pressure,
                     RATIO_DENSEST, required_acceleration, steady, structure_angle_from_ratio, thesis_normalised)
from thesis_values import *  # noqa: F403  (the thesis' values and the page's choices)


def closed_form():
    """Eq. 4-24..4-26 and the Sec. 4.5 densities."""
    rho_twin = load_scene(TWIN.format(f=30)).get("material.max_bulk_density")
    chain = build_chain(load_scene("wheat-model-bin-thesis"))
    return {"theta": structure_angle_from_ratio(PARTICLE_DENSITY / BULK_DENSITY),
            "theta_rounded": structure_angle_from_ratio(RATIO_PRINTED),
            "ratio_578": density_ratio(THETA_SEC_6_5), "ratio_60": RATIO_DENSEST,
            "ratio_60_printed_ny": RATIO_DENSEST * NY_EQ_4_24 / NY_PRINTED,
            "limit_measured": column_limit(chain), "rho_twin": rho_twin,
            "rho_for_30mm": BULK_DENSITY_SEC_4_5 * FILL_MM / (FILL_MM - MAX_SETTLEMENT_MM),
            "increase": (MAX_BULK_DENSITY - BULK_DENSITY_SEC_4_5) / BULK_DENSITY_SEC_4_5}


def _steady_pairs(f, amplitude):
    """Closures (m, top first) of the thesis-compatible model at the top amplitude (recurrence)."""
    sc = load_scene(TWIN.format(f=f))
    return steady(sc, frequency=f, amplitude=amplitude, method="thesis")["results"][0]["pairs"], build_chain(sc)


def depth_profile(f, amplitude):
    """(height of each layer's lower face, m; settlement of that face, m) of the Appendix A port."""
    pairs, chain = _steady_pairs(f, amplitude)
    faces = face_heights(chain) - chain.thickness    # lower faces, top first: pair i sits on face i
    below = np.cumsum(pairs[::-1])[::-1]             # settlement of face i: the closures beneath it
    return np.append(faces[:-1], 0.0)[::-1], np.append(below, 0.0)[::-1]


def band_ratio(f, amplitude, band):
    """Settlement increase through the bottom ``band`` over that through the top ``band`` (Fig. 4-8)."""
    y, s = depth_profile(f, amplitude)
    top = y[-1] + build_chain(load_scene(TWIN.format(f=f))).thickness[0]
    at = functools.partial(np.interp, xp=y, fp=s)
    total = s[-1]
    return float((at(band) - at(0.0)) / (total - at(top - band))), total


def port_curves(amplitudes):
    """Settlement (m, column cap) of the Appendix A port against the top amplitude, per frequency."""
    out = {}
    for f in FREQS:
        res = steady(load_scene(TWIN.format(f=f)), frequency=f, amplitude=list(amplitudes), method="thesis")
        out[f] = np.array([r["settlement"] for r in res["results"]])
    return out


def compaction_protocol(quick):
    """The compaction law's protocol at the three frequencies (``compaction_analysis.protocol``)."""
    hold = QUICK_HOLD if quick else None
    if quick:
        return compaction_analysis.protocol(True, hold)
    run = functools.partial(compaction_analysis.protocol, False, None)
    try:
        ctx = multiprocessing.get_context("fork")
    except ValueError:
        ctx = multiprocessing.get_context()
    with ctx.Pool(PROCESSES) as pool:
        parts = pool.map(run, [[f] for f in sorted(T42_MEASURED)])
    return [row for part in parts for row in part]


def hao():
    """Sec. 5.3: Hao's bin and the full-size bin (``sim pressure``)."""
    h = pressure("hao-bin")
    w = h["windowed"]
    ratio = w["total"] / w["janssen"]
    i = int(np.argmax(ratio))
    full_scene = load_scene("full-size-bin")
    full = pressure(full_scene)
    return {"hao": h, "ratio": float(ratio[i]), "ratio_height": float(w["height"][i]),
            "p2_mean": float(np.mean(h["expansion"])), "full": full,
            "full_ratio": float(full["total"][-1] / full["janssen"][-1]),
            "full_cutoff": cutoff_frequency(build_chain(full_scene)),
            "full_frequency": full_scene.get("excitation.frequency"),
            "full_dh": float(full["consolidation"][-1])}


def three_dof():
    ch = build_chain(load_scene("three-dof"))
    exact = natural_modes(ch.mass, ch.stiffness, 3)
    port = inverse_superposition(ch.mass, ch.stiffness, 3)
    return {"exact": exact.frequencies, "exact_vectors": thesis_normalised(exact.shapes),
            "port": port.frequencies, "port_vectors": thesis_normalised(port.shapes),
            "omega2": exact.omega2 * ch.mass[0] / ch.stiffness[0],
            "rounded": [math.sqrt(c * ch.stiffness[0] / ch.mass[0]) / (2 * APPENDIX_C_PI)
                        for c in THREE_DOF_COEFFICIENTS]}


def wheat():
    sc = load_scene(WHEAT_COLUMN)
    ch = build_chain(sc)
    return {"lapack": natural_modes(ch.mass, ch.stiffness, 3).frequencies,
            "port": inverse_superposition(ch.mass, ch.stiffness, 3).frequencies,
            "theta": sc.get("material.structure_angle"), "layers": ch.n}


def _transmissibility(sets, freqs, amplitudes):
    """|top / floor| of the wheat column's steady floor-driven response (banded) at each frequency."""
    sc = load_scene(WHEAT_COLUMN, ['excitation.type="sine"', 'excitation.applied_at="floor"',
                                   f"excitation.frequency={float(freqs[0])!r}", f"excitation.amplitude={float(amplitudes[0])!r}",
                                   *sets])
    out = []
    for f, a in zip(freqs, amplitudes):
        r = steady(sc, frequency=float(f), amplitude=float(a), method="banded")["results"][0]
        out.append(r["top_amplitude"] / r["floor_amplitude"])
    return np.array(out), sc


def table_6_2():
    """Table 6-2 against the wheat column's transmissibility: viscous (Eq. 7-17) and Eq. 4-3 friction."""
    peak = max(r[3] for r in TABLE_6_2 if r[0] < 5.0)          # the measured fundamental's peak ratio
    xi = damping_from_amplitude_ratio(peak)
    viscous = ['model.damping="viscous"', 'model.damping_reference="absolute"', f"model.damping_ratio={xi!r}"]
    friction = ['model.damping="friction"', 'model.friction_form="eq-4-3"', 'model.damping_reference="absolute"']
    freqs = [r[0] for r in TABLE_6_2]
    base = [1e-3 * r[1] for r in TABLE_6_2]
    vis, sc = _transmissibility(viscous, freqs, base)
    fri, sc_f = _transmissibility(friction, freqs, base)
    curve, _ = _transmissibility(viscous, T62_GRID, np.full(T62_GRID.size, base[0]))
    return {"xi": xi, "peak": peak, "viscous": vis, "friction": fri, "curve": curve,
            "damping": sc.get("model.damping"), "reference": sc.get("model.damping_reference"),
            "friction_damping": sc_f.get("model.damping"), "friction_form": sc_f.get("model.friction_form")}


def arch_analysis():
    out = arch(FEED)
    p = load_scene(FEED).section("arch")
    crit = out["criteria"]
    radians = [required_acceleration(r["damping_ratio"], r["mode_product"], p["unconfined_strength"],
                                     p["outlet_size"], load_scene(FEED).get("material.bulk_density"),
                                     out["material_height"], math.radians(p["hopper_angle"]), p["outlet_shape"])
               for r in crit]
    f, top, bottom, _xi = SEC_7_2_2
    sc = load_scene(FEED)
    ch = build_chain(sc)
    m = natural_modes(ch.mass, ch.stiffness)
    j34 = int(np.argmin(np.abs(m.frequencies - FEED_OPTIMAL[0])))
    return {"out": out, "radians": radians, "xi": damping_from_amplitude_ratio(top / bottom),
            "eq_7_32": [math.sqrt(2) * 1e-3 * a * math.pi ** 2 * fr ** 2
                        for a, fr in zip(TABLE_7_2_DISPLACEMENT, TABLE_7_2_F)],
            "unit_mass": float(ch.mass[0]), "layers": ch.n, "thickness": float(ch.thickness[0]),
            "height": sc.get("bin.height"), "k_scene": sc.get("material.unit_area_rigidity"),
            "kd": EQ_8_9["rho"] * EQ_8_9["L"] * EQ_8_9["A"] * EQ_8_9["f"] ** 2 * math.pi ** 2 / (
                EQ_8_9["Rc"] * EQ_8_9["x"]),
            "frequencies": m.frequencies, "peaks": peak_heights(ch, m.shapes), "j34": j34,
            "shape34": m.shapes[j34], "faces": face_heights(ch), "arch_height": p["height"],
            "tolerance": out["peak_tolerance"], "max_frequency": p["max_frequency"]}


def analyse(quick=False):
    """Everything the page states -> results dict. ``quick``: the compaction protocol with
    :data:`QUICK_HOLD` s holds (sequential) instead of the experiment's 15 minutes (a pool)."""
    t0 = time.perf_counter()
    res = {"quick": quick, "closed": closed_form()}
    with tempfile.TemporaryDirectory() as tmp:
        res["protocols"], _timing, _compiling = protocol_report.protocols(tmp, FREQS)
    res["port"] = {f: protocol_report.steady_port(f) for f in FREQS}
    amps = res["protocols"][TWIN.format(f=FREQS[0])]["protocol"]
    res["curve_amplitudes"] = np.geomspace(amps[0]["amplitude"], amps[-1]["amplitude"], PORT_CURVE_POINTS)
    res["port_curves"] = port_curves(res["curve_amplitudes"])
    res["fig_4_8"] = {a: depth_profile(FIG_4_8_FREQ, a) for a in FIG_4_8_AMPLITUDES}
    res["fig_4_9"] = {f: depth_profile(f, FIG_4_9_AMPLITUDE) for f in FREQS}
    res["band_ratio"], res["band_total"] = band_ratio(FIG_4_8_FREQ, FIG_4_8_AMPLITUDE, FIG_4_8_BAND)
    res["pressure"] = hao()
    res["three_dof"] = three_dof()
    res["wheat"] = wheat()
    res["table_6_2"] = table_6_2()
    res["arch"] = arch_analysis()
    res["wheat_f1"] = compaction_analysis.wheat_f1()
    t1 = time.perf_counter()
    res["compaction"] = compaction_protocol(quick)
    res["wall"] = {"compaction": time.perf_counter() - t1, "rest": t1 - t0}
    return res

