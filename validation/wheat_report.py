"""The measured wheat bin beside the physical model: modes, Table 6-2, Table 4-2, Hao's bin.

    python3 validation/wheat_report.py [--quick]    # writes validation/report/wheat_bin.md + a figure

The physical wheat scenes (``wheat-model-bin``, ``wheat-protocol-{23,30,48}hz-compaction``,
``hao-bin-physical``) hold the wheat column to its bin wall (``model.wall = "elastic"``,
sim.model.wall) with the stiffness and wall stiffness fitted to the measured modes, and the
model bin's damping (a dashpot on the velocity relative to the container, the wall's loss)
fitted to Table 6-2. This page refits them with ``sim fit`` (the calibration is reproduced,
not copied), compares each measured table with the shipped scenes (Table 6-2 also with the damping placed
elsewhere, in the time domain: :data:`ALTERNATIVES`), runs the three Sec. 4.4
protocols (cycle-jumped, ``run.cycle_jumping``) for Table 4-2, with the evidence of why they fall short (one
hold at the measured amplitude of maximum with the column's k_A multiplied, beside the drive-to-fundamental
ratio of the DEM runs the law was fitted on), and Hao's bin (Sec. 5.3) for its consolidation and wall pressure. Every number of the prose is a field of
:func:`numbers`; the thesis' values are the named constants below and in thesis_values.py.
"""

import math
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

from report_template import (HEADER, HEADER_ITEMS, Pick, Seq, Templates, each, not_numbers, provenance, pyplot,  # noqa: E402
                             report_path, save_figure, summary_line, table, write_page)
from thesis_values import TABLE_6_2, WHEAT_MEASURED, WHEAT_PREDICTED  # noqa: E402

from sim.api import (build_chain, damping_from_amplitude_ratio, fit, load_scene, modes, open_history, pressure,  # noqa: E402
                     run_to_file, simulate, steady)

COMMAND = "python3 validation/wheat_report.py"
PAGE = report_path("wheat_bin.md")
DATA = os.path.join(HERE, "data", "wheat")
MODES_TABLE = os.path.join(DATA, "table_6_2_modes.csv")
T62_TABLE = os.path.join(DATA, "table_6_2_transmissibility.csv")

# --- the thesis' values
MEASURED_AMPLITUDE = {23: 0.78, 30: 0.44, 48: 0.39}   # mm, Table 4-2 (floor amplitudes, Sec. 4.4)
MEASURED_MAX_MM = 30.0                                # mm, Sec. 4.5
STATIC_RIGIDITY = 6.63e5                              # N/m per m^2, k_A of Sec. 4.5 (Table 4-1)
HAO_CONSOLIDATION_MM = 50.0                           # mm, Sec. 5.3 (20 min at 30 Hz)
HAO_PRESSURE = 2541.7                                 # Pa, measured average over 6 points, Sec. 5.3
HAO_THESIS = 2736.9                                   # Pa, the thesis model's average, Sec. 5.3

# --- the goals and this page's choices
MODE_TOL = 0.05            # relative, each mode
T62_TOL = 0.25             # relative, each of Table 6-2's nine ratios
T42_AMP_TOL = 0.25         # relative, amplitude of maximum settlement
T42_MAX_TOL = 0.15         # relative, maximum settlement
#: the stiffness exponent of sands and grains measured in resonant columns (Hardin & Richart 1963;
#: Hardin & Drnevich 1972; sim.model.stiffness), beside the Hertz-Mindlin contacts' 1/3 the scenes take
RESONANT_COLUMN_EXPONENTS = (0.4, 0.6)
AT_MAXIMUM = 0.95          # the settlement counts as at its maximum from this fraction of the protocol's last
SCENE = "wheat-model-bin"
PROTOCOL = "wheat-protocol-{f}hz-compaction"
HAO = "hao-bin-physical"
FREQS = (23, 30, 48)
FIT_START = {"material.wall_stiffness": 5e3, "model.damping_ratio": 0.1}  # the fit's start besides the static k_A
#: the column's k_A times these in the regime evidence (the measured modes' column, then ever stiffer columns,
#: up to one whose fundamental is where the DEM beds the law was fitted on are)
REGIME_FACTORS = (1.0, 10.0, 100.0, 1000.0)


def calibrate():
    """The dynamics refitted as the scenes were: (k_A, k_ws) on the modes, then the damping ratio on Table 6-2."""
    start = load_scene(SCENE, [f"material.unit_area_rigidity={STATIC_RIGIDITY!r}",
                               *(f"{k}={v!r}" for k, v in FIT_START.items())])
    stiff = fit(start, [MODES_TABLE], ["material.unit_area_rigidity", "material.wall_stiffness"])
    fitted = {k: v["value"] for k, v in stiff["parameters"].items()}
    damp = fit(load_scene(SCENE, [f"{k}={v!r}" for k, v in fitted.items()] + ["model.damping_ratio=0.1"]),
               [T62_TABLE], ["model.damping_ratio"])
    # the checks of the stiffness law: its exponent fitted too (three modes, three parameters); the uniform
    # chain of the previous calibration; the stress-power column without its wall, the exponent free
    free = fit(start, [MODES_TABLE], ["material.unit_area_rigidity", "material.wall_stiffness",
                                      "material.stiffness_exponent"])
    uniform = fit(load_scene(start, ['material.stiffness_law="uniform"']), [MODES_TABLE],
                  ["material.unit_area_rigidity", "material.wall_stiffness"])
    nowall = fit(load_scene(start, ['model.wall="none"']), [MODES_TABLE],
                 ["material.unit_area_rigidity", "material.stiffness_exponent"])
    return {"stiffness": stiff, "damping": damp, "free": free, "uniform": uniform, "nowall": nowall}


def transmissibility(scene):
    return np.array([steady(scene, frequency=f, amplitude=1e-3 * base, method="banded")["results"][0]["top_amplitude"]
                     / (1e-3 * base) for f, base, _top, _r in TABLE_6_2])


#: where else the column's damping could act (label, scene sets), each run in the time domain at Table 6-2's
#: measured base amplitudes: the shipped model first (the time domain against the steady solve)
ALTERNATIVES = (
    ("the shipped model (dashpot on the velocity relative to the container, elastic wall)", []),
    ("the wall's friction: a Jenkins wall (a slider at Janssen's capacity) and the dashpot", ['model.wall="jenkins"']),
    ("a Jenkins wall alone (no dashpot)", ['model.wall="jenkins"', 'model.damping="none"']),
    ("the thesis' friction dampers (Eq. 4-3) against the container", ['model.damping="friction"',
                                                                     'model.damping_reference="container"']),
    ("the thesis' friction dampers between the layers", ['model.damping="friction"',
                                                         'model.damping_reference="relative"']),
)
#: the time-domain runs: the drive ramped over RAMP_S, the amplitudes measured over the last periods after
#: at least SETTLE_S (and SETTLE_PERIODS periods) of shaking, consolidation off (the dynamics only)
RAMP_S, SETTLE_S, SETTLE_PERIODS, PERIODS, QUICK_PERIODS = 0.5, 2.0, 8, 12, 4


def time_domain_ratio(sets, f, base, periods=PERIODS):
    """Top / floor amplitude of ``wheat-model-bin`` with ``sets`` driven at ``f`` Hz and ``base`` mm."""
    settle = max(SETTLE_S, SETTLE_PERIODS / f)
    sc = load_scene(SCENE, list(sets) + [
        f"excitation.frequency={f!r}", f"excitation.amplitude={1e-3 * base!r}", f"excitation.ramp_time={RAMP_S!r}",
        'model.consolidation="none"', f"run.duration={settle + periods / f!r}",
        f"run.record_interval={1.0 / (40.0 * f)!r}"])
    _, out = simulate(sc)
    late = out["time"] >= settle
    return float(np.ptp(out["top_displacement"][late]) / np.ptp(out["floor_displacement"][late]))


def alternatives(quick=False):
    """Table 6-2's ratios with the damping placed elsewhere (:data:`ALTERNATIVES`), in the time domain."""
    periods = QUICK_PERIODS if quick else PERIODS
    return [{"label": label, "ratios": [time_domain_ratio(sets, f, base, periods) for f, base, _t, _r in TABLE_6_2]}
            for label, sets in ALTERNATIVES]


def sdof_evidence():
    """One resonance at the measured fundamental with the damping its measured peak implies (Eq. 7-17):
    its transmissibility at the table's neighbours of the peak."""
    peak = max(TABLE_6_2, key=lambda r: r[3] if r[0] < 5.0 else 0.0)
    xi = damping_from_amplitude_ratio(peak[3])
    out = []
    for f, base, top, _r in TABLE_6_2:
        if abs(f - peak[0]) < 0.75 and f != peak[0]:
            r = f / peak[0]
            t = math.sqrt((1 + (2 * xi * r) ** 2) / ((1 - r * r) ** 2 + (2 * xi * r) ** 2))
            out.append({"f": f, "measured": top / base, "sdof": t})
    return {"xi": xi, "f": peak[0], "peak": peak[3], "rows": out}


def protocol(f, tmp):
    path = os.path.join(tmp, f"p{f}.h5")
    s = run_to_file(load_scene(PROTOCOL.format(f=f)), path, quiet=True)
    amps = np.array([p["amplitude"] for p in s["protocol"]])
    settle = np.array([p["settlement"] for p in s["protocol"]])
    k = int(np.argmax(settle >= AT_MAXIMUM * settle[-1]))
    return {"amplitudes": amps, "settlement": settle, "at_max": amps[k], "max": settle[-1],
            "wall": s["wall_time"], "cycles_jumped": s.get("cycles_jumped", 0), "cycles": s.get("cycles", 0.0)}


def regime_hold(f, factor, tmp):
    """One hold of the protocol's length at the measured amplitude of maximum (Table 4-2), from the poured
    bed, with the column's k_A times ``factor`` (the wall and everything else as the protocol scene)."""
    base = load_scene(PROTOCOL.format(f=f))
    step = base.get("run.duration") / len(base.get("excitation.amplitudes"))  # a step: its ramp and its hold
    sc = load_scene(base, [f"material.unit_area_rigidity={factor * base.get('material.unit_area_rigidity')!r}",
                           f"excitation.amplitudes=[{1e-3 * MEASURED_AMPLITUDE[f]!r}]", f"run.duration={step!r}"])
    s = run_to_file(sc, os.path.join(tmp, f"regime{f}_{factor:g}.h5"), quiet=True)
    return {"f": f, "factor": factor, "f1": modes(sc, count=1)["frequencies"][0], "settlement": s["settlement"],
            "hold": sc.get("excitation.hold"), "wall": s["wall_time"]}


def dem_regime():
    """The drive against its bed's fundamental (the twin's) over the stored DEM runs the law was fitted on."""
    import compaction_analysis

    ratios = [run["frequency"] / modes(compaction_analysis.twin_scene(run), count=1)["frequencies"][0]
              for run in compaction_analysis.dem_runs().values()]
    return {"n": len(ratios), "lo": min(ratios), "hi": max(ratios)}


def hao(tmp, duration=None):
    path = os.path.join(tmp, "hao.h5")
    sets = [f"run.duration={duration!r}"] if duration else []
    sc = load_scene(HAO, sets)
    s = run_to_file(sc, path, quiet=True)
    p = pressure(path)
    with open_history(path) as h:
        cons = np.asarray(h.value("consolidation")[-1], float)  # per spring, top first
    # the shortest band, from the floor or from the surface, that holds nine tenths of it
    bands = {}
    for where, c in (("floor", cons[::-1]), ("surface", cons)):
        acc = np.cumsum(c)
        bands[where] = (int(np.argmax(acc >= 0.9 * acc[-1])) if acc[-1] > 0 else len(cons) - 1) + 1
    where = min(bands, key=bands.get)
    uniform = run_to_file(load_scene(sc, ['material.stiffness_law="uniform"']), os.path.join(tmp, "hao_uniform.h5"),
                          quiet=True)
    ch = build_chain(sc)
    wave = ch.thickness[0] * math.sqrt(np.median(ch.stiffness) / ch.mass[0]) / sc.get("excitation.frequency")
    return {"consolidation": s["settlement"], "f1": modes(sc, count=1)["frequencies"][0], "band_90": bands[where] * sc.get("layers.thickness"),
            "near_surface": where == "surface", "uniform": uniform["settlement"], "wavelength": wave,
            "height": sc.get("bin.height"), "diameter": sc.get("bin.diameter"), "average": p["average"]["total"], "janssen": p["average"]["janssen"],
            "duration": sc.get("run.duration"), "amplitude": sc.get("excitation.amplitude"),
            "frequency": sc.get("excitation.frequency"), "wall": s["wall_time"]}


def analyse(quick=False):
    import tempfile

    cal = calibrate()
    shipped = load_scene(SCENE)
    with tempfile.TemporaryDirectory() as tmp:
        prot = {f: protocol(f, tmp) for f in (FREQS[1:2] if quick else FREQS)}
        hao_run = hao(tmp, 60.0 if quick else None)
        regime = [regime_hold(f, k, tmp) for f in (FREQS[1:2] if quick else FREQS)
                  for k in (REGIME_FACTORS[:2] if quick else REGIME_FACTORS)]
    return {"calibration": cal, "quick": quick, "modes": modes(shipped, count=3)["frequencies"],
            "thesis_modes": modes(load_scene(SCENE, ['model.wall="none"', 'material.stiffness_law="uniform"',
                                                     f"material.unit_area_rigidity={STATIC_RIGIDITY!r}"]),
                                  count=3)["frequencies"],
            "t62": transmissibility(shipped), "sdof": sdof_evidence(), "protocols": prot, "hao": hao_run,
            "regime": regime, "dem_regime": dem_regime(), "alternatives": alternatives(quick),
            "shipped": {k: shipped.get(k) for k in ("material.unit_area_rigidity", "material.wall_stiffness",
                                                   "model.damping_ratio")}}


FIGURE = "wheat_protocol_settlement.png"


def figure(res):
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for f, p in res["protocols"].items():
        ax.plot(1e3 * p["amplitudes"], 1e3 * p["settlement"], "o-", ms=3, label=f"{f} Hz, physical model")
        ax.plot([MEASURED_AMPLITUDE[f]], [MEASURED_MAX_MM], "s", ms=7, mfc="none", label=f"{f} Hz, measured maximum")
    ax.set_xscale("log")
    ax.set_xlabel("floor amplitude of the step (mm)")
    ax.set_ylabel("settlement at the end of the step (mm)")
    ax.set_title("Sec. 4.4 protocols with the physical model (cf. Figs. 4-5..4-7)", fontsize=9)
    ax.legend(fontsize=7)
    save_figure(fig, report_path(os.path.join("figures", FIGURE)), 100)
    return FIGURE


def t62_errors(ratios):
    """Per cent errors of top / floor ratios against Table 6-2's measured ones, row by row."""
    return [100 * (m / (r[2] / r[1]) - 1) for m, r in zip(ratios, TABLE_6_2)]


def within(errs):
    """How many per cent errors are within Table 6-2's tolerance."""
    return sum(abs(e) <= 100 * T62_TOL for e in errs)


def numbers(res, figure_name=FIGURE):
    N = provenance(COMMAND)
    cal = res["calibration"]
    sp, dp = cal["stiffness"]["parameters"], cal["damping"]["parameters"]
    N["k_a"], N["k_a_se"] = sp["material.unit_area_rigidity"]["value"], sp["material.unit_area_rigidity"]["stderr"]
    N["k_ws"], N["k_ws_se"] = sp["material.wall_stiffness"]["value"], sp["material.wall_stiffness"]["stderr"]
    N["xi"], N["xi_se"] = dp["model.damping_ratio"]["value"], dp["model.damping_ratio"]["stderr"]
    N["k_a_ratio"] = N["k_a"] / STATIC_RIGIDITY
    N["static"] = STATIC_RIGIDITY
    N["corr"] = cal["stiffness"]["correlation"][0][1]
    N["fit_rms"] = 100 * cal["damping"]["residual"]["rms"]
    N["modes_rms"] = 100 * cal["stiffness"]["residual"]["rms"]
    shipped_scene = load_scene(SCENE)
    N["n_shipped"] = shipped_scene.get("material.stiffness_exponent")
    N["sigma_ref"] = shipped_scene.get("material.stiffness_reference_stress")
    N["n_free"] = cal["free"]["parameters"]["material.stiffness_exponent"]["value"]
    N["uniform_rms"] = 100 * cal["uniform"]["residual"]["rms"]
    N["nowall_n"] = cal["nowall"]["parameters"]["material.stiffness_exponent"]["value"]
    N["nowall_rms"] = 100 * cal["nowall"]["residual"]["rms"]
    nw = cal["nowall"]["parameters"]["material.stiffness_exponent"]
    N["nowall_at_bound"] = Pick(nw["hi"] is not None and nw["value"] > 0.99 * nw["hi"])
    shipped = res["shipped"]
    N["shipped_dev"] = 100 * max(abs(shipped["material.unit_area_rigidity"] / N["k_a"] - 1),
                                 abs(shipped["material.wall_stiffness"] / N["k_ws"] - 1),
                                 abs(shipped["model.damping_ratio"] / N["xi"] - 1))
    N["mode_rows"] = each(({"j": j + 1, "measured": WHEAT_MEASURED[j], "thesis": WHEAT_PREDICTED[j],
                            "chain": res["thesis_modes"][j], "model": res["modes"][j],
                            "err": 100 * (res["modes"][j] / WHEAT_MEASURED[j] - 1)} for j in range(3)), "mode_row")
    N["mode_worst"] = 100 * max(abs(res["modes"][j] / WHEAT_MEASURED[j] - 1) for j in range(3))
    N["mode_tol"] = 100 * MODE_TOL
    N["uniform_ratios"] = Seq((m / res["thesis_modes"][0] for m in res["thesis_modes"][:3]), sep=" : ")
    N["column_lo"], N["column_hi"] = RESONANT_COLUMN_EXPONENTS
    N["protocol_freqs"] = Seq(sorted(MEASURED_AMPLITUDE), sep=",")
    t = res["t62"]
    errs = t62_errors(t)
    N["t62_rows"] = each(({"f": r[0], "base": r[1], "measured": r[2] / r[1], "model": t[i], "err": errs[i]}
                          for i, r in enumerate(TABLE_6_2)), "t62_row")
    N["t62_tol"] = 100 * T62_TOL
    N["t62_within"] = within(errs)
    N["t62_n"] = len(errs)
    N["t62_worst"] = max(abs(e) for e in errs)
    alt = res["alternatives"]
    rows = [{"label": a["label"], "ratios": Seq(a["ratios"], sep=" | "), "within": within(t62_errors(a["ratios"])),
             "n": len(a["ratios"])} for a in alt]
    N["alt_freqs"] = Seq((r[0] for r in TABLE_6_2), sep=" Hz | ")
    N["alt_rule"] = "|---" * (len(TABLE_6_2) + 2) + "|"
    N["alt_measured"] = Seq((r[2] / r[1] for r in TABLE_6_2), sep=" | ")
    N["alt_rows"] = each(rows, "alt_row")
    N["alt_settle"], N["alt_periods"] = SETTLE_S, QUICK_PERIODS if res["quick"] else PERIODS
    N["td_dev"] = 100 * max(abs(m / x - 1) for m, x in zip(alt[0]["ratios"], res["t62"]))
    N["jenkins_change"] = 100 * max(abs(m / x - 1) for m, x in zip(alt[1]["ratios"], alt[0]["ratios"]))
    N["nodamp_max"] = max(alt[2]["ratios"])
    N["fc_lo"], N["fc_hi"] = min(alt[3]["ratios"]), max(alt[3]["ratios"])
    N["fr_max"] = max(alt[4]["ratios"])
    N["alt_best"] = max(r["within"] for r in rows[1:])
    N["alt_none"] = Pick(N["alt_best"] < len(rows[0]["ratios"]))
    sd = res["sdof"]
    N["sd_xi"], N["sd_f"], N["sd_peak"] = sd["xi"], sd["f"], sd["peak"]
    N["sd_rows"] = each(({"f": r["f"], "measured": r["measured"], "sdof": r["sdof"]} for r in sd["rows"]), "sd_row",
                        "; ")
    prot = res["protocols"]
    N["t42_rows"] = each(({"f": f, "measured": MEASURED_AMPLITUDE[f], "model": 1e3 * p["at_max"],
                           "amp_err": 100 * (1e3 * p["at_max"] / MEASURED_AMPLITUDE[f] - 1),
                           "max_measured": MEASURED_MAX_MM, "max": 1e3 * p["max"],
                           "max_err": 100 * (1e3 * p["max"] / MEASURED_MAX_MM - 1)} for f, p in prot.items()),
                         "t42_row")
    N["at_maximum"] = 100 * AT_MAXIMUM
    N["amp_tol"], N["max_tol"] = 100 * T42_AMP_TOL, 100 * T42_MAX_TOL
    N["max_share"] = Seq((100 * p["max"] / (1e-3 * MEASURED_MAX_MM) for p in prot.values()), sep=" / ")
    N["prot_wall"] = Seq((p["wall"] for p in prot.values()), sep=" / ")
    N["prot_jumped"] = Seq((100 * p["cycles_jumped"] / max(p["cycles"], 1.0) for p in prot.values()), sep=" / ")
    reg = res["regime"]
    N["hold_s"] = reg[0]["hold"]
    N["n_steps"] = len(next(iter(prot.values()))["amplitudes"])
    N["prot_shaking"] = N["n_steps"] * N["hold_s"]
    N["max_measured"] = MEASURED_MAX_MM
    N["strain_measured"] = 100 * MEASURED_MAX_MM / (1e3 * load_scene(SCENE).get("bin.height"))
    N["dem_n"], N["dem_lo"], N["dem_hi"] = res["dem_regime"]["n"], res["dem_regime"]["lo"], res["dem_regime"]["hi"]
    soft = [r for r in reg if r["factor"] == REGIME_FACTORS[0]]
    stiff = [r for r in reg if r["factor"] == max(q["factor"] for q in reg)]
    N["f1"] = soft[0]["f1"]
    N["prot_ratio"] = Seq((r["f"] / r["f1"] for r in soft), sep=" / ")
    N["regime_rows"] = each(({"f": r["f"], "amp": MEASURED_AMPLITUDE[r["f"]], "factor": r["factor"], "f1": r["f1"],
                              "ratio": r["f"] / r["f1"], "s": 1e3 * r["settlement"],
                              "share": 100 * r["settlement"] / (1e-3 * MEASURED_MAX_MM), "wall": r["wall"]}
                             for r in reg), "regime_row")
    N["stiff_factor"] = stiff[0]["factor"]
    N["stiff_ratio"] = Seq((r["f"] / r["f1"] for r in stiff), sep=" / ")
    N["regime_soft"] = Seq((1e3 * r["settlement"] for r in soft), sep=" / ")
    N["regime_stiff"] = Seq((1e3 * r["settlement"] for r in stiff), sep=" / ")
    N["regime_share"] = Seq((100 * r["settlement"] / (1e-3 * MEASURED_MAX_MM) for r in stiff), sep=" / ")
    height = load_scene(SCENE).get("bin.height")
    N["stiff_strain"] = Seq((100 * r["settlement"] / height for r in stiff), sep=" / ")
    # "most of the gap": the stiff column closes more of it than the measured modes' column leaves open
    N["most"] = Pick(all(r["settlement"] > 0.5e-3 * MEASURED_MAX_MM for r in stiff))
    h = res["hao"]
    N["hao_f1"], N["hao_ratio"] = h["f1"], h["frequency"] / h["f1"]
    N["hao_duration"], N["hao_amp"], N["hao_f"] = h["duration"], 1e3 * h["amplitude"], h["frequency"]
    N["hao_cons"], N["hao_measured"] = 1e3 * h["consolidation"], HAO_CONSOLIDATION_MM
    N["hao_band"], N["hao_height"], N["hao_diameter"] = 1e3 * h["band_90"], h["height"], h["diameter"]
    N["hao_surface"] = Pick(h["near_surface"])
    N["hao_uniform"] = 1e3 * h["uniform"]
    N["hao_wave"] = 1e3 * h["wavelength"]
    N["hao_p"], N["hao_p_measured"], N["hao_p_thesis"] = h["average"], HAO_PRESSURE, HAO_THESIS
    N["hao_janssen"] = h["janssen"]
    N["hao_p_err"] = 100 * (h["average"] / HAO_PRESSURE - 1)
    N["hao_wall"] = h["wall"]
    N["figure"] = figure_name
    return N


REPORT = [
    "# The measured wheat bin beside the physical model",
    HEADER,
    "The physical wheat scenes (`wheat-model-bin`, `wheat-protocol-{{{protocol_freqs:d}}}hz-compaction`, `hao-bin-physical`) "
    "hold the column to its bin wall (`model.wall = \"elastic\"`: each layer on a spring to the container, the "
    "grain's elastic contact with the wall, sim.model.wall). The thesis' own scenes (`wheat-column`, the "
    "`-thesis` protocols, `hao-bin`) keep the thesis' values.",
    "## Calibration (what was fitted to what)",
    "Each layer spring stiffens with the static stress it carries (`material.stiffness_law = \"stress-power\"`, "
    "sim.model.stiffness): 2 k_A sin^2(theta) (sigma / sigma_ref)^n with Janssen's vertical stress sigma, "
    "sigma_ref = {sigma_ref:g} Pa, and n = {n_shipped:.3f}, the exponent of Hertz-Mindlin contacts (not fitted; "
    "grains and sands measured in resonant columns give {column_lo:g}-{column_hi:g}, Hardin & Richart 1963). `sim fit` on the measured modes "
    "(validation/data/wheat/table_6_2_modes.csv) from the static k_A "
    "{static:.4g} N/m per m^2: k_A = {k_a:.4g} +- {k_a_se:.2g} N/m per m^2 at sigma_ref ({k_a_ratio:.3f} times the "
    "static value) and the wall's shear stiffness k_ws = {k_ws:.4g} +- {k_ws_se:.2g} Pa/m (correlation "
    "{corr:+.2f}), residual rms {modes_rms:.2g} % over the three modes. Checks of that choice: fitted with the "
    "exponent free, the three modes give n = {n_free:.2f} (three parameters, three modes), close to the "
    "contact law's; the uniform chain on the same wall fits them to {uniform_rms:.2g} % rms; without the wall, "
    "the stress-dependent column needs n = {nowall_n:.2f}{nowall_at_bound: (at the largest the key allows)|} and still misses them by {nowall_rms:.1f} % rms, so "
    "the measured ratios need the wall, not only a stiffness that grows with depth. "
    "Then, with these fixed, the damping ratio of the dashpot on the velocity relative to the container (the "
    "wall's loss, linearised) on Table 6-2's nine ratios (table_6_2_transmissibility.csv): {xi:.3f} +- "
    "{xi_se:.2g}, residual rms {fit_rms:.0f} % (of ln ratio). The shipped scenes hold these values to "
    "{shipped_dev:.2g} %. Fitting targets: the three modes (k_A, k_ws) and Table 6-2 (the damping ratio); "
    "nothing else below was fitted.",
    "## Natural frequencies (Table 6-2's resonances)",
    table(("mode", "measured (Hz)", "thesis (Sec. 6.5)", "thesis chain, static k_A", "physical model",
           "error"), "{mode_rows}"),
    "Worst mode error {mode_worst:.2f} % (goal {mode_tol:g} %). A uniform fixed-free chain has its modes at "
    "{uniform_ratios:.2f} (the thesis chain's, above); a uniform spring to the wall raises every eigenvalue by the same amount, and a stiffness that "
    "grows with the stress brings the higher modes closer to the first: together they bring the ratios to the "
    "measured ones.",
    "## Table 6-2: top / base amplitude ratio at the measured base amplitudes",
    table(("f (Hz)", "base (mm)", "measured", "physical model", "error"), "{t62_rows}"),
    "{t62_within:d} of {t62_n:d} within {t62_tol:g} % (worst {t62_worst:.0f} %): not met. Why no setting of this "
    "model gets there: the measured ratios around the fundamental cannot come from one resonance. The peak of "
    "{sd_peak:.2f} at {sd_f:g} Hz needs a damping ratio of {sd_xi:.2f} (Eq. 7-17), and a single resonance "
    "so damped gives at its neighbours: {sd_rows}. The measured column falls from its peak faster than any "
    "damped resonance can, and is below 1 between resonances, where a column driven at its base and held to "
    "a wall that moves with the base stays above 1 unless it is heavily damped; the amplitudes differ from "
    "point to point (the table's base amplitudes span a factor of ten), so part of this is amplitude "
    "dependence that a linear dashpot does not have.",
    "Where else the damping could act, in the time domain (`sim run` at each measured base amplitude, consolidation "
    "off; the top's amplitude over the floor's over {alt_periods:d} periods after at least {alt_settle:g} s of "
    "shaking):",
    "| damping and wall | {alt_freqs:g} Hz | within {t62_tol:g} % |\n{alt_rule}\n| measured | {alt_measured:.2f} | |\n"
    "{alt_rows}",
    "The shipped model in the time domain gives the steady solve's ratios within {td_dev:.1f} %. The Jenkins wall's "
    "slider changes them by at most {jenkins_change:.1f} %: at these amplitudes it adds next to no loss, and without "
    "the dashpot the column rings (ratios up to {nodamp_max:.1f}). The "
    "thesis' friction dampers against the container hold the column to the bin (ratios {fc_lo:.2f}-{fc_hi:.2f}); "
    "between the layers they leave its resonances nearly undamped (up to {fr_max:.1f}). {alt_none:None of these "
    "follows|One of these follows} the measured pattern: {alt_best:d} of {t62_n:d} within {t62_tol:g} % at best.",
    "## Table 4-2 from the physics: the three protocols ({n_steps:d} holds of {hold_s:g} s)",
    table(("f (Hz)", "measured amplitude of max. (mm)", "model (mm)", "error", "measured max. (mm)",
           "model max. (mm)", "error"), "{t42_rows}"),
    "The amplitude of maximum settlement is where the settlement first reaches {at_maximum:g} % of the "
    "protocol's last (goals: {amp_tol:g} % and {max_tol:g} %): not met. The DEM-calibrated compaction law "
    "(validation/report/compaction.md), run with the wheat's measured densest state and the calibrated "
    "dynamics, reaches {max_share:.0f} % of the measured {max_measured:g} mm and still grows at the largest "
    "amplitude. Why: the law was fitted on DEM beds driven below their fundamental (drive frequency over the "
    "twin's fundamental {dem_lo:.2f}-{dem_hi:.2f} over the {dem_n:d} stored runs), where the bed moves with the "
    "floor and each layer's stress ratio is near the floor's Gamma. The measured modes put the column's "
    "fundamental at {f1:.2f} Hz, so the protocols drive it at {prot_ratio:.1f} times its fundamental, and "
    "above its lowest layers the column barely moves. The table below is one hold of {hold_s:g} s at the "
    "measured amplitude of maximum, from the poured bed, with the column's k_A multiplied (nothing else "
    "changed: the wall, the law, the densest state):",
    table(("f (Hz)", "floor amplitude (mm)", "k_A times", "fundamental (Hz)", "drive / fundamental",
           "settlement in one hold (mm)", "of the measured maximum", "wall time (s)"), "{regime_rows}"),
    "With the measured modes' column the law settles {regime_soft:.2f} mm in that hold; with a column "
    "{stiff_factor:g} times stiffer (driven at {stiff_ratio:.2f} of its fundamental; the DEM runs: at most "
    "{dem_hi:.2f}) it settles {regime_stiff:.1f} mm, {regime_share:.0f} % of the "
    "measured maximum. {most:Most|Part} of the gap is therefore the column's dynamics, not the law's kinetics: "
    "the measured modes and the measured settlement cannot both come from this column, since a column as soft "
    "as the modes say does not carry the floor's shaking to the grain that settled. The rest (the stiff "
    "column's {stiff_strain:.1f} % strain in one hold against the wheat's {strain_measured:.1f} % after the "
    "whole protocol) is the law's slow creep toward the densest state, fitted on spheres shaken for seconds. "
    "Nothing was retuned here to close the gap: the scenes keep the measured modes. DEM beds soft enough to be "
    "driven above their own fundamental (validation/report/above.md, not in the law's fit) show the same regime: "
    "at one Gamma such a bed settles the less the further above its fundamental it is driven; that page measures "
    "how far below those beds the law falls there, and what its miss would add to these protocols.",
    "Each protocol ({prot_shaking:,.0f} s of shaking) took {prot_wall:.1f} s of wall time, cycle-jumped "
    "(`run.cycle_jumping`: {prot_jumped:.1f} % of the cycles extrapolated; validation/bench_cycles.py "
    "measures the error against full stepping).",
    "![{figure}](figures/{figure})",
    "## Hao's bin (Sec. 5.3) with the same physics",
    "`hao-bin-physical`: the {hao_diameter:.1f} m x {hao_height:.1f} m bin, the calibrated k_A and wall, the compaction law, {hao_duration:g} "
    "s at {hao_f:g} Hz. Hao et al. give the consolidation, not the amplitude; the scene assumes the floor "
    "amplitude of the model bin's measured maximum at that frequency ({hao_amp:.2f} mm). Predicted "
    "consolidation {hao_cons:.2g} mm (measured {hao_measured:g} mm), nine tenths of it within {hao_band:.0f} mm "
    "of the {hao_surface:surface|floor} of the {hao_height:g} m column: the column the measured modes give is soft "
    "(its fundamental {hao_f1:.2f} Hz, {hao_ratio:.0f} times below the drive; a wave at the drive frequency is "
    "{hao_wave:.0f} mm long), and the drive does not reach the bulk of it, where the overburden is large against "
    "the cyclic stress and the law's stress ratio stays below its activation. {hao_surface:Near the surface the "
    "springs carry the least static stress and, by the stiffness law, are the softest: there the stress ratio is "
    "the largest.|Its contact dashpots damp the drive within the lowest layers.} With a uniform stiffness (the same "
    "k_A at every depth) the same bin settles {hao_uniform:.2g} mm. Wall pressure averaged over the six "
    "points {hao_p:.0f} Pa (measured {hao_p_measured:g} Pa, {hao_p_err:+.0f} %; the thesis' model "
    "{hao_p_thesis:g} Pa; Janssen alone {hao_janssen:.0f} Pa). Wall time {hao_wall:.1f} s.",
]

ITEMS = dict(HEADER_ITEMS, **{
    "mode_row": "| {j:d} | {measured:.1f} | {thesis:.3f} | {chain:.3f} | {model:.3f} | {err:+.2f} % |",
    "t62_row": "| {f:g} | {base:.2f} | {measured:.2f} | {model:.2f} | {err:+.0f} % |",
    "sd_row": "{sdof:.2f} at {f:g} Hz (measured {measured:.2f})",
    "alt_row": "| {label} | {ratios:.2f} | {within:d} of {n:d} |",
    "regime_row": "| {f:d} | {amp:.2f} | {factor:g} | {f1:.2f} | {ratio:.2f} | {s:.2f} | {share:.0f} % | {wall:.1f} |",
    "t42_row": "| {f:d} | {measured:.2f} | {model:.3f} | {amp_err:+.0f} % | {max_measured:g} | {max:.2f} | "
               "{max_err:+.0f} % |",
})

TEMPLATES = Templates(REPORT, ITEMS, not_numbers(r"Hardin & Richart 1963", r"2 k_A sin\^2\(theta\)", r"table_6_2_\w+\.csv", r"\b(?:below|above) 1\b"))


def main(argv=None):
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one protocol, a one-minute Hao run")
    args = ap.parse_args(argv)
    res = analyse(args.quick)
    N = numbers(res, figure(res))
    text = TEMPLATES.render(N)
    write_page(PAGE, text)
    print(text)
    ok = N["mode_worst"] <= 100 * MODE_TOL
    print(summary_line("wheat_bin.md", f"modes within {N['mode_worst']:.2g} % of Table 6-2's; Table 6-2 "
                       f"{N['t62_within']}/{N['t62_n']} within {T62_TOL:.0%}; Table 4-2 and Hao's bin reported", ok))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
