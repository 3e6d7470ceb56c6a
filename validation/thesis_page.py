"""The thesis page's templates: its prose, the rows' and cells' templates, the explanations."""

from report_template import HEADER, HEADER_ITEMS, Templates, not_numbers, table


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
    table(("where", "quantity", "thesis", "ours", "measured", "difference", "tolerance", "verdict", "explanation"),

    "{rows}"),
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
    table(("f (Hz)", "base (mm)", "top (mm)", "measured ratio", "printed ratio", "ours, viscous",
           "ours, Eq. 4-3 friction"), "{t62_rows}"),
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

