"""Lateral wall pressure (Ch. 5, Appendix B) against the thesis: Hao's bin and the full-size bin.

    python3 validation/pressure_report.py     # writes validation/report/pressure.md

Janssen's limits, the calibration of scene ``hao-bin`` to Hao's measured 50 mm, its
windowed profile and six-point averages beside Sec. 5.3, and the full-size bin's ratio
of total to Janssen pressure at the bottom (Sec. 5.3, Fig. 5-5). Takes a few seconds.

The report is computed, then written: :func:`analyse` returns every number the report
states and :data:`TEMPLATES` renders them; no number is typed into the prose. The
thesis' values are the named constants below, each with its section.
"""

import math
import sys
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

from report_template import (HEADER, HEADER_ITEMS, Templates, each, not_numbers, provenance,  # noqa: E402
                             report_path, summary_line, table, write_page)

from sim.api import build_chain, cutoff_frequency, janssen, load_scene, pressure, steady  # noqa: E402

COMMAND = "python3 validation/pressure_report.py"
PAGE = report_path("pressure.md")

# --- the thesis' values (Sec. 5.3)
MEASURED_AVERAGE = 2541.7      # Pa, Hao et al., six points
THESIS_MODEL_AVERAGE = 2736.9  # Pa
THESIS_JANSSEN_AVERAGE = 1924.3  # Pa
HAO_CONSOLIDATION = 0.050      # m, measured total
THESIS_BOTTOM_FACTOR = 2.2     # total / static near the bin bottom, Hao's bin
THESIS_FULL_RATIO = 1.5        # total / Janssen at the bottom of the full-size bin ("about 50 % larger")
JANSSEN_TOL = 0.02             # the six-point Janssen average must come within 2 %


def _janssen_limits(scene):
    """Relative errors of Eq. (5-1) against its two limits for the scene's bin."""
    mat = scene.section("material")
    d, rho, k, mu = scene.get("bin.diameter"), mat["bulk_density"], scene.get("loads.lateral_ratio"), \
        mat["wall_friction"]
    r = d / 4.0
    decay = r / (k * mu)
    y_shallow = 1e-3
    shallow = janssen(np.array([y_shallow]), rho, d, k, mu)[0] / (rho * 9.81 * k * y_shallow) - 1.0
    deep = janssen(np.array([30.0 * decay]), rho, d, k, mu)[0] / (rho * 9.81 * r / mu) - 1.0
    return {"y_shallow_mm": y_shallow * 1e3, "shallow_err": abs(shallow), "shallow_bound": k * mu * y_shallow / (2 * r),
            "decay_m": decay, "deep_depths": 30.0, "deep_err": abs(deep), "deep_p": rho * 9.81 * r / mu}


def _calibrate(scene, target):
    """The prescribed amplitude (m) at which the steady solver's total consolidation is ``target``."""
    def excess(log_a):
        return steady(scene, amplitude=math.exp(log_a))["results"][0]["settlement"] - target
    return math.exp(brentq(excess, math.log(1e-7), math.log(5e-5), xtol=1e-10))


def _bottom_dh_for(ratio, out):
    """Consolidation of the bottom layer (m) that makes total / Janssen = ``ratio`` there (Eq. 5-6, 5-9)."""
    p0, h = out["janssen"][-1], out["thickness"]
    c = out["expansion_per_dh"]
    return brentq(lambda dh: dh * p0 / (h - dh) + c * dh - (ratio - 1.0) * p0, 0.0, 0.999 * h)


def analyse():
    hao_scene = load_scene("hao-bin")
    hao = pressure(hao_scene)
    amp = _calibrate(hao_scene, HAO_CONSOLIDATION)
    at = steady(hao_scene, amplitude=amp)["results"][0]
    mat = hao_scene.section("material")
    sc = math.sin(math.radians(mat["structure_angle"])) * math.cos(math.radians(mat["structure_angle"]))
    mean_p2 = mat["unit_area_rigidity"] * hao_scene.get("bin.diameter") * sc * HAO_CONSOLIDATION / (
        4 * hao_scene.get("bin.height"))
    w = hao["windowed"]
    ratio = w["total"] / w["janssen"]
    i_max = int(np.argmax(ratio))
    heights = hao["heights"]
    at_points = {name: np.interp(heights, w["height"][::-1], w[name][::-1]) for name in ("janssen", "total")}

    full_scene = load_scene("full-size-bin")
    full = pressure(full_scene)
    chain = build_chain(full_scene)
    fmat = full_scene.section("material")
    fsc = math.sin(math.radians(fmat["structure_angle"])) * math.cos(math.radians(fmat["structure_angle"]))
    h_full = float(chain.thickness[-1])
    full_out = {"janssen": full["janssen"], "thickness": h_full,
                "expansion_per_dh": fmat["unit_area_rigidity"] * full_scene.get("bin.diameter") * fsc / (4 * h_full)}
    dh_needed = _bottom_dh_for(THESIS_FULL_RATIO, full_out)

    rows = [{"height": y, "janssen": p0, "total": p, "ratio": p / p0} for y, p0, p in zip(
        w["height"], w["janssen"], w["total"])]
    points = [{"height": y, "janssen": p0, "total": p} for y, p0, p in zip(heights, at_points["janssen"],
                                                                          at_points["total"])]
    j_dev = hao["average"]["janssen"] / THESIS_JANSSEN_AVERAGE - 1.0
    return dict(
        provenance(COMMAND), **_janssen_limits(hao_scene),
        n_layers=len(hao["height"]), thickness_mm=float(build_chain(hao_scene).thickness[0]) * 1e3,
        frequency=at["frequency"], k=hao["k"], mu=hao["wall_friction"], window=hao["window"],
        scene_amplitude_mm=hao_scene.get("excitation.amplitude") * 1e3, calibrated_amplitude_mm=amp * 1e3,
        floor_amplitude_mm=at["floor_amplitude"] * 1e3, hao_total_mm=HAO_CONSOLIDATION * 1e3,
        unscaled_total_mm=hao["consolidation_total"] / hao["consolidation_scale"] * 1e3,
        scale=hao["consolidation_scale"],
        heights=each([{"y": y} for y in heights], "height_item", ", "),
        janssen_avg=hao["average"]["janssen"], thesis_janssen=THESIS_JANSSEN_AVERAGE, janssen_dev=j_dev,
        janssen_tol=JANSSEN_TOL, janssen_ok=each([{}], "within" if abs(j_dev) <= JANSSEN_TOL else "outside"),
        total_avg=hao["average"]["total"], thesis_model=THESIS_MODEL_AVERAGE, measured=MEASURED_AVERAGE,
        total_vs_measured=hao["average"]["total"] / MEASURED_AVERAGE - 1.0,
        thesis_vs_measured=THESIS_MODEL_AVERAGE / MEASURED_AVERAGE - 1.0,
        thesis_increment=THESIS_MODEL_AVERAGE - THESIS_JANSSEN_AVERAGE,
        increment=hao["average"]["total"] - hao["average"]["janssen"],
        mean_p2=mean_p2, mean_p2_check=float(np.mean(hao["expansion"])), mean_p1=float(np.mean(hao["contact_change"])),
        max_ratio=float(ratio[i_max]), max_ratio_height=float(w["height"][i_max]),
        thesis_bottom_factor=THESIS_BOTTOM_FACTOR,
        profile_rows=each(rows, "profile_row"), point_rows=each(points, "point_row"),
        full_layers=len(full["height"]), full_h=h_full, full_amplitude_mm=full_scene.get("excitation.amplitude") * 1e3,
        full_cutoff=cutoff_frequency(chain), full_total_mm=full["consolidation_total"] * 1e3,
        full_dh_bottom_mm=float(full["consolidation"][-1]) * 1e3,
        full_janssen=float(full["janssen"][-1]), full_pressure=float(full["total"][-1]),
        full_ratio=float(full["total"][-1] / full["janssen"][-1]), thesis_full_ratio=THESIS_FULL_RATIO,
        dh_needed_mm=dh_needed * 1e3,
    )


REPORT = [
    "# Lateral wall pressure (Ch. 5, Appendix B)",
    HEADER,
    "`sim pressure SCENE|HISTORY.h5` adds to Janssen's static pressure (Eq. 5-1, R = D/4) the "
    "contact-change part p_h1 (Eq. 5-6) and the lateral-expansion part p_h2 (Eq. 5-9) of each layer's "
    "consolidation, and sums them (Eq. 5-10). Appendix B's program adds only p_h0 and p_h2; here p_h1 is "
    "included as the text says, and reported apart.",
    "## Janssen's limits",
    "Scene `hao-bin` (K = {k:.3f}, mu = {mu:.2f}): at {y_shallow_mm:g} mm depth Eq. (5-1) is within "
    "{shallow_err:.1e} of rho g K y (first-order bound K mu y / 2R = {shallow_bound:.1e}); at {deep_depths:.0f} "
    "decay lengths (R / K mu = {decay_m:.3f} m) within {deep_err:.1e} of rho g R / mu = {deep_p:.1f} Pa.",
    "## Hao's bin (Sec. 5.3): calibration",
    "Scene `hao-bin`: {n_layers:d} layers of {thickness_mm:g} mm, {frequency:g} Hz, the thesis' own model "
    "(top amplitude prescribed, Appendix A friction, recurrence). Hao et al. report the total consolidation "
    "({hao_total_mm:g} mm), not the amplitude, so the profile is calibrated to that total: the top amplitude "
    "at which the steady solver's total consolidation is {hao_total_mm:g} mm is {calibrated_amplitude_mm:.5f} mm "
    "(bisection; the scene carries {scene_amplitude_mm:.5f} mm, floor amplitude {floor_amplitude_mm:.3f} mm); "
    "at the scene's amplitude the solver gives {unscaled_total_mm:.4f} mm and `loads.consolidation_total` "
    "rescales it by {scale:.7f} to the measured total. The shape is the model's own.",
    "## Hao's bin: averages beside the thesis",
    "The six measurement heights are not given (THESIS_NOTES.md). Assumed: {heights} m above the floor "
    "(the one height the text names, 0.15 m, and every 0.2 m above it), read from the profile averaged over "
    "{window:d} layers as in Sec. 5.3, with Appendix B's K.",
    table(("average over the six points", "this model (Pa)", "thesis (Pa)"),

    "| Janssen | {janssen_avg:.1f} | {thesis_janssen:.1f} |\n| total (Eq. 5-10) | {total_avg:.1f} | {thesis_model:.1f} |\n| measured (Hao et al.) | | {measured:.1f} |"),
    "Janssen's average is {janssen_dev:+.2%} from the thesis' ({janssen_ok} the {janssen_tol:.0%} asked for). "
    "The total is {total_vs_measured:+.1%} from the measured average (the thesis' model: "
    "{thesis_vs_measured:+.1%}). The reason is Eq. (5-9) itself: it is linear in the consolidation, so with "
    "the total fixed at {hao_total_mm:g} mm the layer mean of p_h2 is k_A D sin(theta) cos(theta) sum(dh) / (4 H) "
    "= {mean_p2:.1f} Pa (computed profile: {mean_p2_check:.1f} Pa) whatever its shape; p_h1 adds "
    "{mean_p1:.1f} Pa on average. The thesis' six-point increment over Janssen is {thesis_increment:.1f} Pa, "
    "this model's {increment:.1f} Pa: the thesis' printed average cannot have carried the measured "
    "{hao_total_mm:g} mm through Eq. (5-9) with Table 5-1's k_A unless its six points sat where its profile was "
    "far below its mean (the thesis prints neither its consolidation profile nor its points). The largest windowed ratio of total to static pressure is {max_ratio:.2f} at {max_ratio_height:.3f} m "
    "(thesis: {thesis_bottom_factor:g} near the bottom).",
    table(("point height (m)", "Janssen (Pa)", "total (Pa)"), "{point_rows}"),
    "Profile, means over {window:d} layers, top first:",
    table(("height (m)", "Janssen (Pa)", "total (Pa)", "total / Janssen"), "{profile_rows}"),
    "## Full-size bin (Sec. 5.3, Fig. 5-5)",
    "Scene `full-size-bin`: {full_layers:d} layers of {full_h:g} m as Appendix B. The thesis' model cannot be "
    "run on this chain at {frequency:g} Hz: its cut-off frequency is {full_cutoff:.2f} Hz, above which the "
    "top-down recurrence grows geometrically and `sim steady` refuses it. So the floor is driven with "
    "`hao-bin`'s floor amplitude, {full_amplitude_mm:.3f} mm (Eq. 4-3 friction, banded solve). The response "
    "decays upward from the floor: total consolidation {full_total_mm:.4f} mm, {full_dh_bottom_mm:.4f} mm at the "
    "bottom layer, where Janssen gives {full_janssen:.1f} Pa and the total {full_pressure:.1f} Pa: a ratio of "
    "{full_ratio:.4f}, against the thesis' about {thesis_full_ratio:g}. The thesis' ratio needs a bottom-layer "
    "consolidation of {dh_needed_mm:.2f} mm (Eq. 5-6 with Eq. 5-9).",
]

ITEMS = dict(HEADER_ITEMS, **{
    "height_item": "{y:g}",
    "within": "within",
    "outside": "outside",
    "point_row": "| {height:.2f} | {janssen:.1f} | {total:.1f} |",
    "profile_row": "| {height:.4f} | {janssen:.1f} | {total:.1f} | {ratio:.3f} |",
})

#: names with digits in this report's words: the components p_h0/p_h1/p_h2, R = D/4, the height 0.15 m
#: and step 0.2 m of the stated assumption (they define the scene's `loads.heights`)
TEMPLATES = Templates(REPORT, ITEMS, not_numbers(r"p_h[012]", r"D/4", r"\b0\.15 m\b", r"\b0\.2 m\b",
                                                  r"/ \(4 H\)", r"/ 2R", r"k_A", r"\.h5\b"))


def main():
    N = analyse()
    text = TEMPLATES.render(N)
    write_page(str(PAGE), text)
    print(text)
    ok = abs(N["janssen_dev"]) <= JANSSEN_TOL
    print(summary_line("pressure.md", f"Hao bin's six-point Janssen average {100 * N['janssen_dev']:+.1f} % from the "
                       f"thesis' (tolerance {100 * JANSSEN_TOL:g} %)", ok))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
