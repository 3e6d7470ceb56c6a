"""Every number of the thesis the package can compute, side by side with ours.

    python3 validation/thesis_report.py            # writes validation/report/thesis.md + figures
    python3 validation/thesis_report.py --quick    # the compaction protocol with short holds

One row per thesis number: the thesis' value, ours, the measured value where the
thesis has one, the difference, the tolerance (a reproduction claim) or "shown" (a
known difference between the physical model and the thesis or the measurement, with
its explanation), the verdict. Covered: Table 4-1's structure angle, Table 4-2 (the
Appendix A port, the thesis-compatible and physical protocols in the time domain, the
compaction law), the 30 mm / 10.3 % maximum settlement, Fig. 4-8's depth ratio,
Sec. 5.3 (Hao's bin, the full-size bin), Sec. 6.4 and Table 6-1, Sec. 6.5, Table 6-2
(the wheat column's transmissibility), Table 7-2, Sec. 8.3.2; figures of our curves
for Figs. 4-5..4-9, 5-4, 5-5, 6-4, 8-5 and 8-6.

The numbers are computed by the package (and by the other reports' functions: the
protocols of ``protocol_report``, the compaction protocol of ``compaction_report``),
then written: :func:`analyse` runs everything, :func:`numbers` returns every number
the page states and :data:`TEMPLATES` renders them; no number is typed into the
prose (``tests/test_thesis_report.py`` checks it). The thesis' values are the named
constants below, each with its table or section. Where the thesis contradicts itself
the choice follows ``THESIS_NOTES.md`` and the row says so.

The full run takes about four minutes (the compaction protocol, 15 steps held
15 minutes at three frequencies, in a pool of two processes); ``--quick`` holds each
step :data:`QUICK_HOLD` s and takes about half a minute.
"""

import argparse
import functools
import math
import multiprocessing
import os
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

import compaction_report  # noqa: E402
import protocol_report  # noqa: E402
from report_template import (HEADER, HEADER_ITEMS, Seq, Templates, each, not_numbers, provenance,  # noqa: E402
                             report_path, summary_line, write_page)

from sim.arch import arch, damping_from_amplitude_ratio, required_acceleration  # noqa: E402
from sim.loads.api import pressure  # noqa: E402
from sim.model.chain import build_chain  # noqa: E402
from sim.model.packing import RATIO_DENSEST, density_ratio, structure_angle_from_ratio  # noqa: E402
from sim.modes import inverse_superposition, natural_modes, peak_heights, thesis_normalised  # noqa: E402
from sim.modes.inverse import THESIS_MAX_ITER, THESIS_TOL  # noqa: E402
from sim.modes.shapes import face_heights  # noqa: E402
from sim.scene import load_scene  # noqa: E402
from sim.steady import column_limit, cutoff_frequency, steady  # noqa: E402

COMMAND = "python3 validation/thesis_report.py"
PAGE = report_path("thesis.md")
FIGURES = report_path("figures")

# ----------------------------------------------------------------------------- the thesis' values
PARTICLE_DENSITY = 1439.0                 # kg/m^3, Table 4-1
BULK_DENSITY = 798.0                      # kg/m^3, Table 4-1
RATIO_PRINTED = 1.804                     # particle / bulk density, Sec. 4.5 and Sec. 6.5 (rounded)
THETA_TABLE_4_1 = 56.1                    # deg, Table 4-1 (Eq. 4-26)
THETA_SEC_6_5 = 57.8                      # deg, Sec. 6.5 (and Appendix A, C) for the same ratio
RATIO_60_PRINTED = 1.562                  # Eq. 4-25 at theta = 60 deg, as printed
NY_PRINTED = 10.78                        # the N_y Eq. 4-25 multiplies by (Eq. 4-24 gives 10.72)
NY_EQ_4_24 = 10.72                        # N_y of Eq. 4-24 at 60 deg, as printed
FILL_MM = 292.0                           # mm, Table 4-1
MAX_SETTLEMENT_MM = 30.0                  # mm, Sec. 4.5
MAX_SETTLEMENT_PCT = 10.3                 # % of the fill, Sec. 4.5
MAX_BULK_DENSITY = 890.6                  # kg/m^3, Sec. 4.5 (measured densest state)
DENSITY_INCREASE_PCT = 10.4               # %, Sec. 4.5: (890.6 - 797.6) / 797.6 as printed
BULK_DENSITY_SEC_4_5 = 797.6              # kg/m^3, the initial bulk density of Sec. 4.5's sum
FREQS = (23, 30, 48)                      # Hz, Sec. 4.4
T42_MEASURED = {23: 0.78, 30: 0.44, 48: 0.39}    # mm, Table 4-2, measured (floor amplitude)
T42_PREDICTED = {23: 0.93, 30: 0.44, 48: 0.18}   # mm, Table 4-2, predicted (top amplitude)
T42_NOTES_PORT = {23: 0.84, 30: 0.455, 48: 0.164}  # mm, the port recomputed in THESIS_NOTES.md
FIG_4_8_FREQ = 30                         # Hz, Sec. 4.5 on Fig. 4-8
FIG_4_8_AMPLITUDE = 0.4e-3                # m, Sec. 4.5 on Fig. 4-8
FIG_4_8_BAND = 0.050                      # m, the 50 mm layers at the bottom and the top, Sec. 4.5
FIG_4_8_RATIO = 23.0                      # bottom / top settlement increase, Sec. 4.5 on Fig. 4-8
FIG_4_8_AMPLITUDES = (0.1e-3, 0.2e-3, 0.3e-3, 0.4e-3)  # m, our curves of Fig. 4-8 (30 Hz)
FIG_4_9_AMPLITUDE = 0.1e-3                # m, Fig. 4-9 (23 / 30 / 48 Hz)
HAO_MEASURED = 2541.7                     # Pa, Sec. 5.3, six-point average of Hao et al.
HAO_MODEL = 2736.9                        # Pa, Sec. 5.3, the thesis' model
HAO_JANSSEN = 1924.3                      # Pa, Sec. 5.3, Janssen
HAO_CONSOLIDATION_MM = 50.0               # mm, Sec. 5.3, measured total
HAO_BOTTOM_FACTOR = 2.2                   # total / static near the bottom, Sec. 5.3
FULL_BOTTOM_RATIO = 1.5                   # total / Janssen at the full-size bin's bottom, Sec. 5.3 ("50 % larger")
JANSSEN_TOL = 0.02                        # as pressure_report.JANSSEN_TOL
THREE_DOF_NUMERICAL = (2.2400, 6.2783, 9.0611)   # Hz, Sec. 6.4
THREE_DOF_ANALYTICAL = (2.2395, 6.266, 9.0732)   # Hz, Eq. 6-25
THREE_DOF_COEFFICIENTS = (0.198, 1.55, 3.25)     # Eq. 6-23, lambda k / m as printed
APPENDIX_C_PI = 3.14159                          # Eq. 6-25 and Appendix C
TABLE_6_1_ANALYTICAL = ((2.247, 1.802, 1.0), (-0.802, 0.445, 1.0), (0.555, -1.247, 1.0))
TABLE_6_1_NUMERICAL = ((2.258, 1.806, 1.0), (-0.813, 0.490, 1.0), (0.459, -1.147, 1.0))
WHEAT_PREDICTED = (2.044, 6.131, 10.210)  # Hz, Sec. 6.5
WHEAT_MEASURED = (3.5, 7.0, 11.0)         # Hz, Sec. 6.5 from Table 6-2
#: Table 6-2: frequency (Hz), base (input) amplitude (mm), top amplitude (mm), ratio as printed
TABLE_6_2 = ((3.0, 3.71, 4.05, 1.09), (3.5, 1.82, 3.0, 1.65), (4.0, 1.03, 0.77, 0.75),
             (6.0, 0.37, 0.73, 1.97), (7.0, 0.43, 1.02, 2.37), (8.0, 0.47, 0.85, 1.81),
             (10.0, 0.70, 0.61, 0.87), (11.0, 0.40, 0.63, 1.58), (12.0, 0.37, 0.54, 1.46))
TABLE_7_2_F = (18.0, 33.0, 50.0, 70.0, 90.0)              # Hz
TABLE_7_2_DISPLACEMENT = (2.36, 0.61, 0.49, 0.09, 0.06)   # mm, measured (effective value)
TABLE_7_2_EXPERIMENTAL = (10.66, 9.28, 17.39, 11.45, 6.78)  # m/s^2, Eq. 7-32
TABLE_7_2_THEORY = (10.75, 8.5, 15.3, 12.70, 6.41)       # m/s^2, Eq. 7-27
TABLE_7_2_MISPRINTED = (50.0, 70.0)       # Hz: experimental values that Eq. 7-32 does not give (THESIS_NOTES.md)
SEC_7_2_2 = (33.0, 0.21, 0.048, 0.12)     # Hz, top mm, bottom mm, damping ratio (Sec. 7.2.2, Eq. 7-17)
FEED_UNIT_MASS = 1.42                     # kg/m^2, Sec. 8.3.2
#: Eq. 8-9's printed inputs: rho, L (m), A (m), f (Hz), R_c, x (m), and its result k_D (N/m per m^2)
EQ_8_9 = {"rho": 568.0, "L": 0.1685, "A": 4 * 0.17e-3, "f": 33.0, "Rc": 0.12, "x": 2.5e-3}
EQ_8_9_KD = 2.13e6
FEED_F1 = 3.8                             # Hz, Sec. 8.3.2
FEED_COUNT = 27                           # natural frequencies from 3.8 to 200.7 Hz, Sec. 8.3.2
FEED_HIGHEST = 200.7                      # Hz, the 27th
FEED_OPTIMAL = (34.4, 94.8)               # Hz, Sec. 8.3.2
FEED_MEASURED_BEST = (33.0, 90.0)         # Hz, lowest inertial force for arch destruction, Sec. 8.3.1
FEED_PEAKS_MM = (23.0, 68.0, 113.0)       # mm above the outlet, Fig. 8-5 / Sec. 8.3.2

# ----------------------------------------------------------------------------- this page's choices
TOL_TABLE_4_2 = 0.12      # relative: the Appendix A port against the printed prediction (tests/test_steady.py)
TOL_THETA = 0.1           # deg: Table 4-1 prints one decimal
TOL_PROTOCOL_MAX = 2e-3   # relative: the twins' final settlement against the 30 mm (test_thesis_physics.py)
TOL_PCT = 0.05            # percentage points: half the last printed digit of 10.3 %
TOL_3DOF = 6e-5           # relative: Sec. 6.4's numerical frequencies (tests/test_modes.py)
TOL_VECTOR = 1e-3         # absolute: Table 6-1's components, printed to 3 decimals (mode 2 is 8e-4 off)
TOL_WHEAT = 1e-3          # Hz: Sec. 6.5 prints 3 decimals
TOL_TABLE_7_2 = 0.03      # relative: Eq. 7-27 against the theoretical column (tests/test_arch.py)
TOL_EQ_7_32 = 0.01        # relative: Eq. 7-32 against the experimental column
TOL_XI = 0.005            # Eq. 7-17's damping ratio, printed to two decimals
TOL_UNIT_MASS = 0.005     # kg/m^2, printed to two decimals
TOL_FEED_F1 = 0.01        # relative (tests/test_arch.py)
TOL_OPTIMAL = 0.03        # relative (tests/test_arch.py)
TWIN = "wheat-protocol-{f}hz-thesis"      # the thesis-compatible protocol scenes
COMPACTION = "wheat-protocol-{f}hz-compaction"
WHEAT_COLUMN = "wheat-column"             # Sec. 6.5's column (theta 57.8, 60 layers)
FEED = "feed-hopper-bin"
QUICK_HOLD = 30.0         # s per step of the compaction protocol in --quick (the experiment: 900 s)
PORT_CURVE_POINTS = 60    # amplitudes of the steady port's curves in Figs. 4-5..4-7
T62_GRID = np.linspace(2.0, 13.0, 221)    # Hz, our transmissibility curve (Fig. 6-4)
PROCESSES = 2             # the compaction protocol's pool


# ----------------------------------------------------------------------------- analysis
def closed_form():
    """Eq. 4-24..4-26 and the Sec. 4.5 densities."""
    rho_twin = load_scene(TWIN.format(f=30)).get("material.max_bulk_density")
    chain = build_chain(load_scene("wheat-model-bin"))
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
    """The compaction law's protocol at the three frequencies (``compaction_report.protocol``)."""
    hold = QUICK_HOLD if quick else None
    if quick:
        return compaction_report.protocol(True, hold)
    run = functools.partial(compaction_report.protocol, False, None)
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
    res["wheat_f1"] = compaction_report.wheat_f1()
    t1 = time.perf_counter()
    res["compaction"] = compaction_protocol(quick)
    res["wall"] = {"compaction": time.perf_counter() - t1, "rest": t1 - t0}
    return res


# ----------------------------------------------------------------------------- rows
def _cell(values, fmt):
    """A table cell: '-' for None, one value or several joined by ' / ', formatted by ``fmt``."""
    if values is None:
        return each([{}], "cell_none")
    if isinstance(values, str):
        return each([{}], "cell_" + values)
    vals = list(values) if np.ndim(values) else [values]
    return each([{"v": Seq([float(v) for v in vals], sep=" / ")}], "cell_" + fmt)


def row(where, what, why, ours, thesis=None, measured=None, tol=None, kind="rel", fmt="f3", dfmt=None,
        vector=False):
    """One row: thesis, ours, measured, the difference from the thesis (else from the measured value),
    the tolerance (None: shown) and the verdict.

    ``kind`` "rel" (ours / ref - 1) or "abs" (ours - ref); several values (a list) are compared
    element by element and the largest difference by magnitude is the row's (``vector``: the
    largest absolute difference of the components).
    """
    ref = thesis if thesis is not None else measured
    diff = None
    if ref is not None and ours is not None and not isinstance(ours, str):
        o, r = np.atleast_1d(np.asarray(ours, float)), np.atleast_1d(np.asarray(ref, float))
        d = o / r - 1.0 if kind == "rel" else o - r
        diff = float(d[int(np.argmax(np.abs(d)))])
    if tol is None:
        verdict = "shown"
    else:
        verdict = "ok" if diff is not None and abs(diff) <= tol * (1 + 1e-12) else "out"
    dfmt = dfmt or ("pct" if kind == "rel" else fmt)
    return {"where": where, "what": what, "why": why, "verdict_key": verdict,
            "thesis": _cell(thesis, fmt), "ours": _cell(ours, fmt), "measured": _cell(measured, fmt),
            "diff": each([{"v": diff}], "d_" + dfmt) if diff is not None else each([{}], "cell_none"),
            "tol": (each([{}], "tol_shown") if tol is None else
                    each([{"v": tol}], "tol_" + ("pct" if kind == "rel" and tol >= 1e-3 else
                                                "rel_e" if kind == "rel" else "abs"))),
            "verdict": each([{}], "verdict_" + verdict)}


def _w(key, **fields):
    return each([fields], key)


def rows(res):
    """The page's rows, in the thesis' order."""
    c, out = res["closed"], []
    out.append(row("Table 4-1", _w("q_theta", rho_p=PARTICLE_DENSITY, rho=BULK_DENSITY), _w(
        "w_theta", rounded=RATIO_PRINTED, theta_rounded=c["theta_rounded"]), c["theta"], THETA_TABLE_4_1,
        tol=TOL_THETA, kind="abs", fmt="f3"))
    out.append(row("Sec. 6.5", _w("q_theta_65", ratio=RATIO_PRINTED), _w(
        "w_theta_65", thesis=THETA_SEC_6_5, ratio=c["ratio_578"]), c["theta_rounded"], THETA_SEC_6_5, kind="abs",
        fmt="f3"))
    out.append(row("Eq. 4-25", _w("q_ratio_60"), _w("w_ratio_60", ny=NY_EQ_4_24, printed=NY_PRINTED,
                                                    with_printed=c["ratio_60_printed_ny"]),
                   c["ratio_60"], RATIO_60_PRINTED, fmt="f4"))

    twins = {f: res["protocols"][TWIN.format(f=f)] for f in FREQS}
    phys = {f: res["protocols"][protocol_report.PROTOCOL.format(f=f, kind="")] for f in FREQS}
    comp = {r["frequency"]: r for r in res["compaction"]}
    for f in FREQS:
        a = res["port"][f]
        out.append(row("Table 4-2", _w("q_t42_port", f=f), _w("w_t42_port", notes=T42_NOTES_PORT[f]), 1e3 * a,
                       T42_PREDICTED[f], T42_MEASURED[f], tol=TOL_TABLE_4_2))
    for f in FREQS:
        a = twins[f]["max_settlement_amplitude"]
        out.append(row("Table 4-2", _w("q_t42_twin", f=f), _w("w_t42_twin", scene=TWIN.format(f=f),
                                                             vs_port=a / res["port"][f] - 1),
                       1e3 * a, T42_PREDICTED[f], T42_MEASURED[f], tol=TOL_TABLE_4_2))
    for f in FREQS:
        prot = phys[f]["protocol"]
        a = phys[f]["max_settlement_amplitude"]
        out.append(row("Table 4-2", _w("q_t42_phys", f=f), _w(
            "w_t42_phys", last=1e3 * prot[-1]["settlement"], amp=1e3 * prot[-1]["amplitude"],
            share=prot[-1]["settlement"] / prot[-1]["amplitude"]), 1e3 * a if a else "never",
            T42_PREDICTED[f], T42_MEASURED[f]))
    for f in FREQS:
        p = comp[f]
        out.append(row("Table 4-2", _w("q_t42_comp", f=f), _w(
            "w_t42_comp", share=compaction_report.AT_MAXIMUM, max=1e3 * p["max_settlement"],
            gamma=p["gamma_at_max"], hold=p["hold"], quick=_quick(res)), 1e3 * p["amplitude_at_max"],
            T42_PREDICTED[f], T42_MEASURED[f]))

    finals = [1e3 * twins[f]["protocol"][-1]["settlement"] for f in FREQS]
    out.append(row("Sec. 4.5", _w("q_max_twin"), _w("w_max_twin", rho_max=c["rho_twin"]), finals,
                   MAX_SETTLEMENT_MM, MAX_SETTLEMENT_MM, tol=TOL_PROTOCOL_MAX, fmt="f2", dfmt="pct2"))
    out.append(row("Sec. 4.5", _w("q_pct_twin"), _w("w_pct_twin", fill=FILL_MM),
                   [100 * s / FILL_MM for s in finals], MAX_SETTLEMENT_PCT, MAX_SETTLEMENT_PCT, tol=TOL_PCT,
                   kind="abs", fmt="f2"))
    out.append(row("Sec. 4.5", _w("q_max_phys"), _w("w_max_phys", amp=1e3 * phys[FREQS[0]]["protocol"][-1][
        "amplitude"]), [1e3 * phys[f]["protocol"][-1]["settlement"] for f in FREQS], MAX_SETTLEMENT_MM,
        MAX_SETTLEMENT_MM, fmt="f2"))
    out.append(row("Sec. 4.5", _w("q_max_comp"), _w("w_max_comp", f1=res["wheat_f1"], f1_meas=WHEAT_MEASURED[0],
                                                    quick=_quick(res)),
                   [1e3 * comp[f]["max_settlement"] for f in FREQS], MAX_SETTLEMENT_MM, MAX_SETTLEMENT_MM,
                   fmt="f1"))
    out.append(row("Sec. 4.5", _w("q_densest", mm=MAX_SETTLEMENT_MM), _w(
        "w_densest", rho_meas=MAX_BULK_DENSITY, limit=1e3 * c["limit_measured"],
        pct=100 * c["limit_measured"] / (1e-3 * FILL_MM), rho0=BULK_DENSITY_SEC_4_5, increase=c["increase"],
        printed=DENSITY_INCREASE_PCT, rho_twin=c["rho_twin"]), c["rho_for_30mm"], MAX_BULK_DENSITY, fmt="f1"))
    out.append(row("Fig. 4-8", _w("q_band", f=FIG_4_8_FREQ, a=1e3 * FIG_4_8_AMPLITUDE, band=1e3 * FIG_4_8_BAND),
                   _w("w_band", total=1e3 * res["band_total"]), res["band_ratio"], FIG_4_8_RATIO, fmt="f1"))

    pr = res["pressure"]
    h = pr["hao"]
    out.append(row("Sec. 5.3", _w("q_hao_janssen"), _w("w_hao_janssen", heights=Seq(h["heights"]), k=h["k"],
                                                       mu=h["wall_friction"]),
                   h["average"]["janssen"], HAO_JANSSEN, tol=JANSSEN_TOL, fmt="f1"))
    out.append(row("Sec. 5.3", _w("q_hao_total"), _w("w_hao_total", cons=HAO_CONSOLIDATION_MM, p2=pr["p2_mean"]),
                   h["average"]["total"], HAO_MODEL, HAO_MEASURED, fmt="f1"))
    out.append(row("Sec. 5.3", _w("q_hao_ratio"), _w("w_hao_ratio", y=pr["ratio_height"], window=h["window"]),
                   pr["ratio"], HAO_BOTTOM_FACTOR, fmt="f2"))
    out.append(row("Fig. 5-5", _w("q_full"), _w("w_full", f=pr["full_frequency"], fc=pr["full_cutoff"],
                                                dh=1e3 * pr["full_dh"]),
                   pr["full_ratio"], FULL_BOTTOM_RATIO, fmt="f3"))

    t = res["three_dof"]
    for j in range(3):
        out.append(row("Sec. 6.4", _w("q_3dof_num", mode=j + 1), _w(
            "w_3dof_num", tol=THESIS_TOL, solves=THESIS_MAX_ITER, exact=t["exact"][j]), t["port"][j],
            THREE_DOF_NUMERICAL[j], tol=TOL_3DOF, fmt="f5", dfmt="rel_e"))
    for j in range(3):
        out.append(row("Eq. 6-25", _w("q_3dof_ana", mode=j + 1), _w(
            "w_3dof_ana", coef=THREE_DOF_COEFFICIENTS[j], lam=t["omega2"][j], pi=APPENDIX_C_PI,
            rounded=t["rounded"][j]), t["exact"][j], THREE_DOF_ANALYTICAL[j], fmt="f4", dfmt="pct2"))
    for j in range(3):
        out.append(row("Table 6-1", _w("q_t61_num", mode=j + 1), _w("w_t61_num"), t["port_vectors"][j],
                       TABLE_6_1_NUMERICAL[j], tol=TOL_VECTOR, kind="abs", fmt="f3", dfmt="f4"))
    for j in range(3):
        out.append(row("Table 6-1", _w("q_t61_ana", mode=j + 1), _w("w_t61_ana"), t["exact_vectors"][j],
                       TABLE_6_1_ANALYTICAL[j], tol=TOL_VECTOR, kind="abs", fmt="f3", dfmt="f4"))

    wh = res["wheat"]
    for j in range(3):
        out.append(row("Sec. 6.5", _w("q_wheat", mode=j + 1), _w(
            "w_wheat", lapack=wh["lapack"][j], theta=wh["theta"], layers=wh["layers"],
            meas=WHEAT_MEASURED[j], stiff=(WHEAT_MEASURED[j] / wh["lapack"][j]) ** 2), wh["port"][j],
            WHEAT_PREDICTED[j], WHEAT_MEASURED[j], tol=TOL_WHEAT, kind="abs", fmt="f3", dfmt="f4"))

    t62 = res["table_6_2"]
    for (f, base, top, printed), ours in zip(TABLE_6_2, t62["viscous"]):
        out.append(row("Table 6-2", _w("q_t62", f=f, base=base, top=top), _w(
            "w_t62", xi=t62["xi"], printed=printed), ours, None, top / base, fmt="f2"))

    ar = res["arch"]
    crit = ar["out"]["criteria"]
    for k, f in enumerate(TABLE_7_2_F):
        out.append(row("Table 7-2", _w("q_t72_theory", f=f), _w(
            "w_t72_theory", h=ar["out"]["material_height"], rad=ar["radians"][k] / crit[k]["required_acceleration"] - 1),
            crit[k]["required_acceleration"], TABLE_7_2_THEORY[k], TABLE_7_2_EXPERIMENTAL[k], tol=TOL_TABLE_7_2,
            fmt="f2"))
    for k, f in enumerate(TABLE_7_2_F):
        misprint = f in TABLE_7_2_MISPRINTED
        out.append(row("Table 7-2", _w("q_t72_exp", f=f, a=TABLE_7_2_DISPLACEMENT[k]),
                       _w("w_t72_misprint" if misprint else "w_t72_exp"), ar["eq_7_32"][k],
                       TABLE_7_2_EXPERIMENTAL[k], tol=None if misprint else TOL_EQ_7_32, fmt="f2"))
    f722, top, bottom, xi = SEC_7_2_2
    out.append(row("Sec. 7.2.2", _w("q_xi", f=f722, top=top, bottom=bottom), _w("w_xi"), ar["xi"], xi,
                   tol=TOL_XI, kind="abs", fmt="f3"))

    out.append(row("Sec. 8.3.2", _w("q_unit_mass"), _w("w_unit_mass", thickness=1e3 * ar["thickness"]),
                   ar["unit_mass"], FEED_UNIT_MASS, tol=TOL_UNIT_MASS, kind="abs", fmt="f3"))
    out.append(row("Eq. 8-9", _w("q_kd"), _w("w_kd", k_scene=ar["k_scene"]), ar["kd"], EQ_8_9_KD, fmt="e3"))
    fr = ar["frequencies"]
    out.append(row("Sec. 8.3.2", _w("q_feed_f1"), _w("w_feed_f1", n=ar["layers"], mm=1e3 * ar["thickness"],
                                                     height=ar["height"]),
                   fr[0], FEED_F1, tol=TOL_FEED_F1, fmt="f3"))
    out.append(row("Sec. 8.3.2", _w("q_feed_last", n=FEED_COUNT), _w(
        "w_feed_last", n_in=int(np.sum(fr <= FEED_HIGHEST)), lo=FEED_F1, hi=FEED_HIGHEST,
        opt=Seq([o / fr[int(np.argmin(np.abs(fr - o)))] - 1 for o in FEED_OPTIMAL])), fr[FEED_COUNT - 1],
        FEED_HIGHEST, fmt="f1"))
    opt = np.array(ar["out"]["optimal_frequencies"])
    for f_thesis, f_meas in zip(FEED_OPTIMAL, FEED_MEASURED_BEST):
        ours = float(opt[int(np.argmin(np.abs(opt - f_thesis)))]) if opt.size else None
        out.append(row("Sec. 8.3.2", _w("q_optimal"), _w("w_optimal", tol_mm=1e3 * ar["tolerance"],
                                                         arch_mm=1e3 * ar["arch_height"],
                                                         all=Seq(opt)), ours, f_thesis, f_meas,
                       tol=TOL_OPTIMAL, fmt="f2"))
    out.append(row("Sec. 8.3.2", _w("q_n_optimal", f_max=ar["max_frequency"]), _w(
        "w_n_optimal", tol_mm=1e3 * ar["tolerance"]), len(opt), len(FEED_OPTIMAL), fmt="f0", dfmt="f0",
        kind="abs"))
    peaks = ar["peaks"][ar["j34"]][:len(FEED_PEAKS_MM)]
    out.append(row("Fig. 8-5", _w("q_peaks", f=fr[ar["j34"]]), _w("w_peaks"), [1e3 * p for p in peaks],
                   FEED_PEAKS_MM, tol=1e3 * ar["thickness"], kind="abs", fmt="f1"))
    return out


def _quick(res):
    return _w("quick_yes", hold=res["compaction"][0]["hold"]) if res["quick"] else _w("quick_no")


# ----------------------------------------------------------------------------- figures
FIGURE_NAMES = {
    "settlement": "thesis_settlement_amplitude.png",   # Figs. 4-5..4-7
    "depth": "thesis_settlement_depth.png",            # Figs. 4-8, 4-9
    "pressure": "thesis_lateral_pressure.png",         # Figs. 5-4, 5-5
    "transmissibility": "thesis_transmissibility.png",  # Table 6-2, Fig. 6-4
    "modes": "thesis_feed_modes.png",                  # Figs. 8-5, 8-6
}


def figures(res, out=FIGURES):
    """Our curves of the thesis' figures, with its stated values; -> {key: file name}."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    os.makedirs(out, exist_ok=True)
    comp = {r["frequency"]: r for r in res["compaction"]}

    fig, axes = plt.subplots(1, len(FREQS), figsize=(4.2 * len(FREQS), 3.8), sharey=True)
    for ax, f in zip(axes, FREQS):
        amps = 1e3 * res["curve_amplitudes"]
        ax.semilogx(amps, 1e3 * res["port_curves"][f], "-", color="C0", label="Appendix A port (steady, top)")
        for kind, style, label in (("-thesis", "o", "thesis twin, time domain (top)"),
                                   ("", "s--", "physical defaults (floor)")):
            prot = res["protocols"][protocol_report.PROTOCOL.format(f=f, kind=kind)]["protocol"]
            ax.semilogx([1e3 * p["amplitude"] for p in prot], [1e3 * p["settlement"] for p in prot], style,
                        ms=4, color="C0" if kind else "C1", mfc="none", label=label)
        p = comp[f]
        ax.semilogx(1e3 * p["amps"], 1e3 * p["at_end"], "^-", ms=4, color="C2",
                    label=f"compaction law (floor, {p['hold']:g} s holds)")
        ax.axvline(T42_PREDICTED[f], color="C0", lw=0.8, ls=":", label="Table 4-2 predicted")
        ax.axvline(T42_MEASURED[f], color="k", lw=0.8, ls="--", label="Table 4-2 measured")
        ax.axhline(MAX_SETTLEMENT_MM, color="0.5", lw=0.8, label="Sec. 4.5: 30 mm")
        ax.set_title(f"{f} Hz (cf. Fig. 4-{FREQS.index(f) + 5})")
        ax.set_xlabel("amplitude of the step (mm)")
    axes[0].set_ylabel("settlement (mm)")
    axes[0].legend(fontsize=6, loc="upper left")
    fig.tight_layout()
    fig.savefig(os.path.join(out, FIGURE_NAMES["settlement"]), dpi=100)
    plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(9, 4.2), sharey=True)
    for a, (y, s) in res["fig_4_8"].items():
        axes[0].plot(1e3 * s, 1e3 * y, label=f"{1e3 * a:.1f} mm (top)")
    axes[0].set_title(f"{FIG_4_8_FREQ} Hz (cf. Fig. 4-8)")
    for f, (y, s) in res["fig_4_9"].items():
        axes[1].plot(1e3 * s, 1e3 * y, label=f"{f} Hz")
    axes[1].set_title(f"{1e3 * FIG_4_9_AMPLITUDE:.1f} mm at the top (cf. Fig. 4-9)")
    for ax in axes:
        ax.set_xlabel("settlement of the layer (mm)")
        ax.legend(fontsize=8)
    axes[0].set_ylabel("height above the floor (mm)")
    fig.suptitle("Appendix A port (steady recurrence, thesis-compatible scenes)", fontsize=9)
    fig.tight_layout()
    fig.savefig(os.path.join(out, FIGURE_NAMES["depth"]), dpi=100)
    plt.close(fig)

    pr = res["pressure"]
    h, full = pr["hao"], pr["full"]
    fig, axes = plt.subplots(1, 2, figsize=(9.5, 4.5))
    ax = axes[0]
    w = h["windowed"]
    ax.plot(h["janssen"], h["height"], color="0.6", lw=0.8, label="Janssen (Eq. 5-1)")
    ax.plot(h["total"], h["height"], color="C0", lw=0.6, alpha=0.5, label="total per layer (Eq. 5-10)")
    ax.plot(w["total"], w["height"], "C0o-", ms=3, label=f"total, means over {h['window']} layers")
    pts = np.interp(h["heights"], w["height"][::-1], w["total"][::-1])
    ax.plot(pts, h["heights"], "kD", ms=5, mfc="none", label="our six assumed points")
    for value, color, ls, label in ((HAO_MEASURED, "k", "--", "measured average (Hao)"),
                                    (HAO_MODEL, "C3", ":", "thesis model average"),
                                    (HAO_JANSSEN, "C7", "-.", "thesis Janssen average")):
        ax.axvline(value, color=color, ls=ls, lw=0.9, label=label)
    ax.set_xlabel("lateral pressure (Pa)")
    ax.set_ylabel("height above the floor (m)")
    ax.set_title("Hao's bin, 30 Hz (cf. Fig. 5-4)")
    ax.legend(fontsize=6)
    ax = axes[1]
    ax.plot(full["janssen"], full["depth"], "o-", color="0.5", ms=3, label="Janssen")
    ax.plot(full["total"], full["depth"], "s-", color="C0", ms=3, label="total (ours)")
    ax.plot([FULL_BOTTOM_RATIO * full["janssen"][-1]], [full["depth"][-1]], "C3*", ms=10,
            label="thesis: about 1.5 x Janssen at the bottom")
    ax.invert_yaxis()
    ax.set_xlabel("lateral pressure (Pa)")
    ax.set_ylabel("depth (m)")
    ax.set_title("full-size bin, 4 m x 6 m (cf. Fig. 5-5)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(out, FIGURE_NAMES["pressure"]), dpi=100)
    plt.close(fig)

    t62 = res["table_6_2"]
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(T62_GRID, t62["curve"], "C0-", label=f"wheat column, viscous, ratio {t62['xi']:.3f} (Eq. 7-17)")
    ax.plot([r[0] for r in TABLE_6_2], t62["viscous"], "C0o", ms=4, mfc="none")
    ax.plot([r[0] for r in TABLE_6_2], [r[2] / r[1] for r in TABLE_6_2], "ks-", ms=5, label="Table 6-2, measured")
    for f in res["wheat"]["lapack"]:
        ax.axvline(f, color="C0", lw=0.6, ls=":")
    for f in WHEAT_MEASURED:
        ax.axvline(f, color="k", lw=0.6, ls="--")
    ax.set_xlabel("frequency (Hz); dotted: our natural frequencies, dashed: measured")
    ax.set_ylabel("top / base amplitude")
    ax.set_title("Table 6-2 (cf. Fig. 6-4)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(out, FIGURE_NAMES["transmissibility"]), dpi=100)
    plt.close(fig)

    ar = res["arch"]
    fig, axes = plt.subplots(1, 2, figsize=(9.5, 4.5))
    ax = axes[0]
    shape = ar["shape34"] / np.max(np.abs(ar["shape34"]))
    ax.plot(np.abs(shape), 1e3 * ar["faces"], "C0-")
    for p in ar["peaks"][ar["j34"]]:
        ax.axhline(1e3 * p, color="C0", lw=0.6, ls=":")
    for p in FEED_PEAKS_MM:
        ax.plot([1.02], [p], "C3<", ms=7)
    ax.axhline(1e3 * ar["arch_height"], color="k", lw=1.0, label="arch (Table 8-1)")
    ax.set_xlabel("|amplitude| (normalised); red: the thesis' peaks")
    ax.set_ylabel("height above the outlet (mm)")
    ax.set_title(f"mode at {ar['frequencies'][ar['j34']]:.2f} Hz (cf. Fig. 8-5, 34.4 Hz)")
    ax.legend(fontsize=7)
    ax = axes[1]
    fr = ar["frequencies"]
    sel = fr <= ar["max_frequency"]
    first = [1e3 * p[0] for p, s in zip(ar["peaks"], sel) if s]
    second = [1e3 * p[1] if len(p) > 1 else np.nan for p, s in zip(ar["peaks"], sel) if s]
    ax.plot(fr[sel], first, "C0o", ms=4, label="first peak")
    ax.plot(fr[sel], second, "C1s", ms=4, mfc="none", label="second peak")
    ax.axhspan(1e3 * (ar["arch_height"] - ar["tolerance"]), 1e3 * (ar["arch_height"] + ar["tolerance"]),
               color="0.85", label="arch +- tolerance")
    for f in FEED_OPTIMAL:
        ax.axvline(f, color="C3", lw=0.8, ls=":")
    for f in ar["out"]["optimal_frequencies"]:
        ax.axvline(f, color="C0", lw=0.8, ls="--")
    ax.set_xlabel("natural frequency (Hz); optimal: ours dashed, thesis dotted")
    ax.set_ylabel("peak height above the outlet (mm)")
    ax.set_title("first and second peaks (cf. Fig. 8-6)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(out, FIGURE_NAMES["modes"]), dpi=100)
    plt.close(fig)
    return dict(FIGURE_NAMES)


# ----------------------------------------------------------------------------- numbers
def verdicts(the_rows):
    """(reproduced, shown, outside) counts."""
    keys = [r["verdict_key"] for r in the_rows]
    return keys.count("ok"), keys.count("shown"), keys.count("out")


def numbers(res, figure_names=FIGURE_NAMES):
    """Every number (and choice of words) the page states."""
    N = provenance(COMMAND + (" --quick" if res["quick"] else ""))
    the_rows = rows(res)
    ok, shown, out = verdicts(the_rows)
    N["rows"] = each(the_rows, "row")
    N["n_rows"], N["n_ok"], N["n_shown"], N["n_out"] = len(the_rows), ok, shown, out
    N["quick"] = _quick(res)
    t62 = res["table_6_2"]
    N["t62_damping"], N["t62_reference"] = t62["damping"], t62["reference"]
    N["t62_xi"], N["t62_peak"] = t62["xi"], t62["peak"]
    N["t62_friction"], N["t62_friction_form"] = t62["friction_damping"], t62["friction_form"]
    N["t62_scene"] = WHEAT_COLUMN
    N["t62_rows"] = each(({"f": r[0], "base": r[1], "top": r[2], "printed": r[3], "ratio": r[2] / r[1],
                           "viscous": v, "friction": fr}
                          for r, v, fr in zip(TABLE_6_2, t62["viscous"], t62["friction"])), "t62_row")
    N["t62_model_f"] = Seq(res["wheat"]["lapack"], sep=" / ")
    N["t62_measured_f"] = Seq(WHEAT_MEASURED, sep=" / ")
    N["t62_friction_max"] = float(np.max(t62["friction"]))
    N["wall_compaction"], N["wall_rest"] = res["wall"]["compaction"], res["wall"]["rest"]
    N["processes"] = each([{"n": PROCESSES}], "pool") if not res["quick"] else each([{}], "one_process")
    N["figures"] = each(({"name": figure_names[k], "caption": each([{}], "cap_" + k)} for k in FIGURE_NAMES),
                        "figure", "\n\n")
    return N


# ----------------------------------------------------------------------------- templates
REPORT = [
    "# The thesis' numbers beside ours",
    HEADER,
    "Every number of the thesis that the package computes. *thesis*: the printed value; *measured*: the "
    "thesis' measurement where it has one; *difference*: ours against the thesis' value (relative as a "
    "percentage, or in the row's unit), against the measurement where the thesis has no value of its own. "
    "A row with a tolerance is a reproduction claim (*reproduced* when the difference is within it); a row "
    "marked *shown* is a known difference between the physical model and the thesis or the measurement, "
    "with its explanation. Where the thesis contradicts itself the choice follows THESIS_NOTES.md, as the "
    "row says.{quick}",
    "{n_rows:d} rows: {n_ok:d} reproduced within tolerance, {n_shown:d} shown with an explanation, {n_out:d} "
    "outside tolerance.",
    "| where | quantity | thesis | ours | measured | difference | tolerance | verdict | explanation |\n"
    "|---|---|---|---|---|---|---|---|---|\n{rows}",
    "## Table 6-2: the wheat column's transmissibility",
    "Scene `{t62_scene}`, driven at the floor with the measured base amplitude at each frequency, steady state "
    "by the banded solve (`sim steady --method banded`). Damping: `model.damping = \"{t62_damping}\"`, "
    "`model.damping_reference = \"{t62_reference}\"` (the thesis' diagonal damping matrix), "
    "`model.damping_ratio = {t62_xi:.4f}` of the fundamental, from Eq. 7-17 applied to the measured peak "
    "ratio of the fundamental ({t62_peak:.2f}), as Ch. 7 and Ch. 8 derive damping from a top/base amplitude "
    "ratio; a mass-proportional damper gives the higher modes less. Beside it the Ch. 4 friction "
    "(`model.damping = \"{t62_friction}\"`, `friction_form = \"{t62_friction_form}\"`, absolute, the "
    "physical scenes' damper) at the same base amplitudes: it holds the column still (largest ratio "
    "{t62_friction_max:.1e}), so Table 6-2's amplification cannot come from it. The gap: our resonances are "
    "at {t62_model_f:.2f} Hz, the measured ones at {t62_measured_f:.1f} Hz (the static k_A makes the column "
    "soft), so our peaks sit below the measured ones and the ratio at a measured peak is ours on a falling "
    "flank.",
    "| f (Hz) | base (mm) | top (mm) | measured ratio | printed ratio | ours, viscous | ours, Eq. 4-3 friction |\n"
    "|---|---|---|---|---|---|---|\n{t62_rows}",
    "## Figures",
    "{figures}",
    "## Cost",
    "The compaction protocol took {wall_compaction:.1f} s of wall time ({processes}), everything "
    "else {wall_rest:.1f} s.",
]

ITEMS = dict(HEADER_ITEMS, **{
    "row": "| {where} | {what} | {thesis} | {ours} | {measured} | {diff} | {tol} | {verdict} | {why} |",
    "cell_none": "-",
    "cell_never": "never",
    "cell_f1": "{v:.1f}", "cell_f2": "{v:.2f}", "cell_f3": "{v:.3f}", "cell_f4": "{v:.4f}", "cell_f5": "{v:.5f}",
    "cell_e3": "{v:.3e}", "cell_f0": "{v:.0f}", "d_f0": "{v:+.0f}",
    "d_pct": "{v:+.1%}", "d_pct2": "{v:+.2%}", "d_rel_e": "{v:+.1e}", "d_f1": "{v:+.1f}", "d_f2": "{v:+.2f}",
    "d_f3": "{v:+.3f}", "d_f4": "{v:+.4f}", "d_f5": "{v:+.5f}", "d_e3": "{v:+.3e}",
    "tol_shown": "shown", "tol_pct": "{v:.1%}", "tol_rel_e": "{v:.0e} rel.", "tol_abs": "{v:g}",
    "verdict_ok": "reproduced", "verdict_shown": "shown", "verdict_out": "**OUTSIDE tolerance**",
    "quick_yes": " **Quick run**: the compaction protocol held each step {hold:g} s, not the experiment's "
                 "quarter hour; its rows are not the full page's.",
    "quick_no": "",
    "pool": "a pool of {n:d} processes",
    "one_process": "in this process",
    # quantities
    "q_theta": "structure angle theta (deg) from rho_p / rho = {rho_p:g} / {rho:g} (Eq. 4-26)",
    "q_theta_65": "theta (deg) for the density ratio {ratio:.3f} as Sec. 6.5 states it",
    "q_ratio_60": "particle / bulk density ratio at the densest packing, theta = hexagonal (Eq. 4-25)",
    "q_t42_port": "amplitude of maximum settlement (mm) at {f:d} Hz, Appendix A port (steady)",
    "q_t42_twin": "the same at {f:d} Hz, time domain, thesis-compatible twin",
    "q_t42_phys": "the same at {f:d} Hz, time domain, physical defaults (floor drive)",
    "q_t42_comp": "the same at {f:d} Hz, time domain, compaction law (floor drive)",
    "q_max_twin": "maximum settlement (mm), twins at the three frequencies",
    "q_pct_twin": "maximum settlement (% of the fill), twins",
    "q_max_phys": "maximum settlement (mm), physical defaults, last step",
    "q_max_comp": "maximum settlement (mm), compaction law, last step",
    "q_densest": "densest bulk density (kg/m^3) for {mm:g} mm",
    "q_band": "settlement increase through the bottom over the top {band:g} mm, {f:d} Hz, {a:.1f} mm",
    "q_hao_janssen": "Hao's bin: Janssen, six-point average (Pa)",
    "q_hao_total": "Hao's bin: total (Eq. 5-10), six-point average (Pa)",
    "q_hao_ratio": "Hao's bin: largest total / static pressure",
    "q_full": "full-size bin: total / Janssen at the bottom",
    "q_3dof_num": "mode {mode:d} (Hz), numerical",
    "q_3dof_ana": "mode {mode:d} (Hz), analytical",
    "q_t61_num": "eigenvector {mode:d}, numerical",
    "q_t61_ana": "eigenvector {mode:d}, analytical",
    "q_wheat": "wheat column, mode {mode:d} (Hz)",
    "q_t62": "top / base at {f:g} Hz ({top:.2f} / {base:.2f} mm)",
    "q_t72_theory": "arch-breaking acceleration at {f:g} Hz (m/s^2), theoretical criterion",
    "q_t72_exp": "peak acceleration (m/s^2) from the measured {a:.2f} mm at {f:g} Hz",
    "q_xi": "damping ratio from {top:.2f} mm over {bottom:.3f} mm at {f:g} Hz",
    "q_unit_mass": "feed layer's unit mass (kg/m^2)",
    "q_kd": "dynamic stiffness k_D (N/m per m^2)",
    "q_feed_f1": "feed column's fundamental (Hz)",
    "q_feed_last": "the {n:d}th natural frequency (Hz), the range's top",
    "q_optimal": "optimal frequency for arch destruction (Hz)",
    "q_n_optimal": "number of optimal frequencies up to {f_max:g} Hz",
    "q_peaks": "amplitude peaks (mm above the outlet) of the mode at {f:.2f} Hz",
    # explanations
    "w_theta": "Eq. 4-26 on the branch where denser means theta nearer the hexagonal packing "
               "(sim.model.packing); the rounded ratio {rounded:.3f} gives {theta_rounded:.3f}",
    "w_theta_65": "the thesis contradicts Eq. 4-26: {thesis:g} deg belongs to a ratio of {ratio:.3f}. The "
                  "thesis-compatible scenes keep {thesis:g} deg (Sec. 6.5 and Appendices A, C compute with it; "
                  "THESIS_NOTES.md), the physical ones Eq. 4-26",
    "w_ratio_60": "Eq. 4-24 gives N_y = {ny:.2f}; Eq. 4-25 multiplies by {printed:.2f} instead, which gives "
                  "{with_printed:.4f}, the printed value (THESIS_NOTES.md)",
    "w_t42_port": "the recurrence of Appendix A ported faithfully (method `thesis`, top prescribed, cap on the "
                  "column total); THESIS_NOTES.md recomputed {notes:g}: the gap to the print is the listed "
                  "program's own",
    "w_t42_twin": "scene `{scene}`: the floor driven with the motion the recurrence gives for the top, "
                  "{vs_port:+.1%} from the steady port",
    "w_t42_phys": "floor drive, theta by Eq. 4-26, Eq. 4-3 friction on absolute velocities: the dampers hold "
                  "the upper layers, the wedge-in closure is {share:.2f} times the floor amplitude and reaches "
                  "only {last:.2f} mm at {amp:.2f} mm; the thesis' agreement rests on prescribing the top",
    "w_t42_comp": "first step whose end reaches {share:.0%} of the largest settlement ({max:.1f} mm, floor "
                  "Gamma {gamma:.1f}): the last one, still rising; the soft column is driven far above its "
                  "resonance (compaction.md){quick}",
    "w_max_twin": "the twins stop at the column limit, the fill packed to rho_max = {rho_max:.2f} kg/m^3 "
                  "(the thesis' maximum by mass conservation)",
    "w_pct_twin": "the same over the {fill:g} mm fill",
    "w_max_phys": "the physical defaults at the last step, {amp:.2f} mm at the floor (row above)",
    "w_max_comp": "the DEM-calibrated law in the soft column (fundamental {f1:.2f} Hz, measured {f1_meas:g} Hz): "
                  "the stress ratio that drives compaction stays below the floor's Gamma{quick}",
    "w_densest": "the thesis' three figures disagree: the measured {rho_meas:g} kg/m^3 gives {limit:.2f} mm "
                 "({pct:.2f} %) by mass conservation, and its ({rho_meas:g} - {rho0:g}) / {rho0:g} is "
                 "{increase:.1%}, not the printed {printed:g} %. The physical scenes take the measured "
                 "{rho_meas:g}, the thesis-compatible ones {rho_twin:.2f} (the printed settlement; THESIS_NOTES.md)",
    "w_band": "closures of the Appendix A port (total {total:.3f} mm) summed over the bottom and the top band; "
              "the wavy profile sets the ratio and the listed program does not give the figure's; not "
              "explained further",
    "w_hao_janssen": "Eq. 5-1 read at the assumed heights {heights:g} m (the text names only the lowest), "
                     "K = {k:.3f} (Appendix B), mu = {mu:.2f}",
    "w_hao_total": "Eq. 5-9 is linear in the consolidation: with Hao's measured {cons:g} mm its layer mean "
                   "alone adds {p2:.0f} Pa to Janssen whatever the profile; the printed average cannot carry "
                   "that total (pressure.md)",
    "w_hao_ratio": "largest ratio of the means over {window:d} layers, at {y:.3f} m above the floor",
    "w_full": "the thesis' model cannot run this chain at {f:g} Hz (cut-off {fc:.1f} Hz, the recurrence grows "
              "with depth): floor drive with hao-bin's floor amplitude and Eq. 4-3 friction; the bottom layer "
              "consolidates {dh:.4f} mm",
    "w_3dof_num": "inverse superposition with Appendix C's stop (relative change {tol:g}, at most {solves:d} "
                  "solves); exact {exact:.5f}",
    "w_3dof_ana": "ours exact (LAPACK); Eq. 6-23 rounds the eigenvalue {lam:.5f} to {coef:g}: with it and "
                  "pi = {pi:g} the formula gives {rounded:.4f}, the print",
    "w_t61_num": "the same inverse superposition, scaled to the bottom component",
    "w_t61_ana": "LAPACK, exact",
    "w_wheat": "inverse superposition as Appendix C; LAPACK {lapack:.4f}; theta {theta:g} deg, {layers:d} "
               "layers as Sec. 6.5. Against the measured {meas:g} Hz the static k_A is soft: this mode would "
               "need {stiff:.2f} times k_A",
    "w_t62": "transmissibility of Sec. 6.5's column, viscous damping ratio {xi:.3f} (section below); the "
             "printed ratio is {printed:.2f}",
    "w_t72_theory": "Eq. 7-27 with Table 7-1; H(alpha) with alpha in degrees and h = {h:.3f} m of material "
                    "above the arch (alpha in radians as the text says: {rad:+.0%}; THESIS_NOTES.md)",
    "w_t72_exp": "Eq. 7-32 from the table's own displacement",
    "w_t72_misprint": "Eq. 7-32 from the table's own displacement does not give the printed value "
                      "(THESIS_NOTES.md); a misprint of the table",
    "w_xi": "Eq. 7-17",
    "w_unit_mass": "bulk density times the {thickness:g} mm layer",
    "w_kd": "Eq. 8-9 evaluated with its printed inputs; the scene keeps the printed {k_scene:.3g}, whose "
            "frequencies reproduce Sec. 8.3.2",
    "w_feed_f1": "{n:d} layers of {mm:g} mm ({height:.3f} m), the spring k_D itself (Appendix D)",
    "w_feed_last": "ours are the exact eigenvalues (LAPACK; {n_in:d} of them lie in {lo:g}..{hi:g} Hz); the "
                   "thesis' inverse superposition stops early and runs high: the optimal modes by "
                   "{opt:+.1%}",
    "w_optimal": "modes whose first or second peak lies within {tol_mm:g} mm of the arch ({arch_mm:g} mm "
                 "above the outlet): {all:.2f} Hz; measured: the lowest arch-breaking force",
    "w_n_optimal": "every mode with its first or second peak within {tol_mm:g} mm of the arch (the scene's "
                   "`arch.peak_tolerance`: the arch located to a few millimetres, layers of one kernel) "
                   "qualifies; the thesis names two and not its tolerance",
    "w_peaks": "peaks at the layers' upper faces (Appendix D), within one layer",
    # Table 6-2 and figures
    "t62_row": "| {f:g} | {base:.2f} | {top:.2f} | {ratio:.2f} | {printed:.2f} | {viscous:.2f} | {friction:.1e} |",
    "figure": "![{name}](figures/{name})\n\n{caption}",
    "cap_settlement": "Figs. 4-5..4-7: settlement against the step amplitude at each frequency: the Appendix A "
                      "port (line, top amplitude), the thesis-compatible twins in the time domain (circles), "
                      "the physical defaults (squares) and the compaction law (triangles; floor amplitude); "
                      "Table 4-2's predicted and measured amplitudes and Sec. 4.5's maximum. The thesis' measured points "
                      "are only in its figures (not in the text), so its overall average differences cannot "
                      "be recomputed.",
    "cap_depth": "Fig. 4-8 and Fig. 4-9: settlement of each layer (the closures beneath it) against its height, "
                 "Appendix A port; left at Fig. 4-8's frequency for several top amplitudes, right at Fig. 4-9's "
                 "amplitude for the three frequencies.",
    "cap_pressure": "Fig. 5-4 and Fig. 5-5: Hao's bin (per layer, the means over the window, our six assumed points, "
                    "the thesis' three averages) and the full-size bin (Janssen and total per layer, the "
                    "thesis' ratio at the bottom).",
    "cap_transmissibility": "Table 6-2 and Fig. 6-4: measured top/base ratio against the wheat column's "
                            "transmissibility (viscous damping of the section above), our natural frequencies "
                            "and the measured ones.",
    "cap_modes": "Fig. 8-5 and Fig. 8-6: the shape of the mode nearest the thesis' optimal frequency with its peaks "
                 "(ours dotted, the thesis' marked), and the first and second peak of every mode up to the "
                 "vibrator's limit against the arch's height.",
})

#: digits that are names here: the protocol scenes' names, the 3-DOF example
TEMPLATES = Templates(REPORT, ITEMS, not_numbers(r"wheat-protocol-[\w{},-]*", r"\b3-DOF\b"))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help=f"hold each step of the compaction protocol {QUICK_HOLD:g} s (not 900 s)")
    args = ap.parse_args(argv)
    res = analyse(quick=args.quick)
    names = figures(res, FIGURES)
    N = numbers(res, names)
    text = TEMPLATES.render(N)
    write_page(PAGE, text)
    print(text)
    ok = N["n_out"] == 0
    print(summary_line("thesis.md", f"{N['n_rows']} rows: {N['n_ok']} reproduced within tolerance, {N['n_shown']} "
                                    f"shown with an explanation, {N['n_out']} outside tolerance", ok))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
