"""The compaction page's templates and figures: the prose, the row templates, the plots.

:data:`TEMPLATES` renders the numbers of ``compaction_numbers.numbers`` (no number is typed
into the prose: tests/test_reports.py and tests/test_compaction_report.py check it);
:func:`figures` draws ``figures/compaction_*.png`` from the analysis' rows and protocol.
"""

import os

from compaction_analysis import MEASURED_MAX
from report_template import COMMON_ITEMS, HEADER_ITEMS, Templates, not_numbers, pyplot, report_path, save_figure, table

FIGURES = report_path("figures")


REPORT = [
    "# The compaction law against DEM and against the measured wheat",
    "{header}",
    "The thesis' wedge-in rule, run on the same twins (contact dashpots, unilateral contact, its densest state "
    "from Eq. 4-26), misses the DEM's final settlement by {wedge_err:.0%} on average: its settlement is "
    "{wedge_span:.2f} times the DEM's "
    "(validation/report/yade.md: with the thesis' own options it settles far less than YADE in every run). "
    "`model.consolidation = \"compaction\"` (sim.model.compaction) replaces it by a rate law driven by each "
    "layer's cyclic stress ratio, computed by the chain itself, toward a densest solid fraction of the "
    "material. Each DEM run is predicted by its twin: the run's own scene file with `consolidation = "
    "\"compaction\"` and nothing else in `[model]` (a DEM twin with the law gets the calibration's wall, "
    "`model.wall = \"{twin_wall_kind}\"`: below), and the bed the DEM had (its sphere count and its measured "
    "fill, `dem.count` and `dem.measured_fill`). {n_cases:d} stored DEM runs: {n_materials:d} materials, "
    "{n_freqs:d} frequency bands, {n_bins:d} bins and depths, {n_holds:d} long holds.",
    "## Cross-validation by groups",
    "Each case is predicted by the law refitted without its group: leaving out each material, each frequency "
    "band, each bin and depth, and the long holds, in turn (validation/compaction_fit.py: the kinetics on a grid, "
    "the densest state by least squares, the cache of twin runs in validation/data/compaction_grid.npz). Over "
    "all {n_pred:d} predictions: final settlement mean |error| {cv_mean:.1%}, worst {cv_worst:.1%} "
    "({cv_worst_name}, its {cv_worst_kind} left out); the settlement curve (RMS over the run over the DEM's "
    "final) worst {curve_worst:.1%}, mean {curve_mean:.1%}. Each prediction carries a band of {band_z:g} times the "
    "RMS error of the cases its fold was fitted on (half-width {band_lo:.1%}-{band_hi:.1%}): {inside:d} of "
    "{n_pred:d} held-out DEM runs fall inside it. The acceptance asks {accept_cv_mean:.0%} and "
    "{accept_cv_worst:.0%} for the final settlement, {accept_curve:.0%} for the curve: {cv_ok:met|not met} for "
    "the final settlement, {curve_ok:met|not met} for the curve. The law gives one settlement per case, so a "
    "single packing's error holds the DEM's own scatter too: against each case's mean over its stored packings "
    "the {n_case_pred:d} held-out case predictions miss by {case_cv_mean:.1%} on average and {case_cv_worst:.1%} "
    "at worst. The DEM's own scatter over packings (standard deviation over mean of the final settlement) is "
    "{seed_scatter} on average over the {n_seed_cases:d} cases with several packings stored (the second table). "
    "{sens_text}{missing_text}",
    table(("left out", "cases", "mean error", "worst error", "worst curve RMS",
           "against the packings' mean (mean / worst)", "DEM scatter over packings (cases with several)",
           "kinetics node (kinetics, x0, B, x1, eps_ref, n, s_f)", "densest fraction, friction slope, restitution slope"),
          "{fold_table}"),
    table(("case", "f (Hz)", "Gamma", "packings", "DEM mean +- sd (mm)", "DEM scatter",
           "shipped law against the mean", "against each packing"), "{seed_table}"),
    "{wall_text}",
    "## Every case",
    "DEM against the shipped calibration (fitted on every case) and against the cross-validation's predictions "
    "(the error with the case's material, frequency band, bin left out).",
    table(("case", "f (Hz)", "Gamma", "A (mm)", "shaken (s)", "bin D (mm)", "d (mm)", "fill (mm)", "layers",
           "DEM (mm)", "layered (mm)", "error", "material out", "band out", "bin out", "DEM t1/2 (s)",
           "layered t1/2 (s)"), "{case_table}"),
    "![settlement against time](figures/compaction_time.png)\n\n"
    "![final settlement, layered against DEM](figures/compaction_parity.png)",
    "## Predicted before the run",
    "{predicted_text}",
    "## What drives it: cycles, time or stroke",
    "At the same Gamma the r27 bin was shaken at {evidence_freqs} Hz. If compaction went with the number of "
    "cycles, the three runs would agree after the same number of cycles; with time, at the same time; with the "
    "floor's travel (4 A per cycle, A falling as 1 / f^2), after the same travel. The DEM's settlement (per-cycle "
    "maximum) after {evidence_cycles:d} cycles, after {evidence_time:.2f} s and after the travel of {evidence_cycles:d} "
    "cycles at {evidence_fhi:g} Hz, and the spread of the three (standard deviation over mean):",
    "| Gamma | after the same cycles (mm) | spread | at the same time (mm) | spread | after the same travel (mm) | spread |",
    "|---|---|---|---|---|---|---|",
    "{evidence_table}",
    "{evidence_text}",
    "{above_text}",
    "## Long holds",
    "{hold_text}",
    "{hold_summary}",
    "## The DEM beds' own collapse",
    "{controls_text}",
    "{target_text}",
    "## Where the law fails",
    "{fails_text}",
    "{collapse_text}",
    "{braced_text}",
    "## Calibration",
    "{refit_text}",
    "The shipped values: {shipped}; densest fraction {dens_fraction:.4f} {dens_friction:+.4f} (tan phi - tan {ref_angle:g} "
    "deg) {dens_restitution:+.4f} (en - {ref_en:g}). Kinetics {kinetics}, tau0 {tau0:g} cycle, stress ratio against "
    "{reference}.",
    "## Depth profile",
    "The DEM's solid fraction in fixed height bands (central region) before and after shaking, as a "
    "volumetric strain, against the chain's per-layer compaction strain in the same bands: "
    "{profile_text}",
    "{profile_summary}",
    "![depth profile](figures/compaction_depth.png)",
    "## Structure angle",
    "{angle_text}",
    "## Stiffness of the twin",
    "{stiffness_text}",
    "## The Sec. 4.4 protocol with the calibrated law",
    "The scenes `wheat-protocol-{{23,30,48}}hz-compaction` take from the thesis the wheat (bulk and particle "
    "density, {wheat_layers:d} layers in the fill) and the measured densest state (max bulk density, a "
    "largest layer strain of {wheat_strain:.1%}); from the measured bin its dynamics (the stiffness and the wall "
    "fitted to Table 6-2's modes, validation/report/wheat_bin.md); from the DEM fit they take the law's rate "
    "parameters. Holds of {hold:g} s per step{quick: (quick run; the full page holds as the experiment)|}.",
    table(("f (Hz)", "amplitude at maximum, ours (mm)", "measured (mm)", "difference", "floor Gamma there",
           "maximum settlement (mm)", "thesis (mm)", "wall time (s)"), "{protocol_table}"),
    "{protocol_text}",
    "Why the protocol fails where the DEM runs agree: the protocol scenes carry the measured bin's dynamics "
    "(validation/report/wheat_bin.md: k_A and the wall spring fitted to Table 6-2's modes), whose fundamental is "
    "{wheat_f1:.2f} Hz (measured {wheat_f1_measured:g} Hz), so at {f_lo:d}-{f_hi:d} Hz the column is driven far above "
    "its resonance: the floor shakes under a column that barely moves, and the stress ratio that drives compaction "
    "stays below the floor's Gamma except near the floor. The DEM beds ring at {dem_f1:.0f} Hz and move with the "
    "floor, so X is close to Gamma there. The law, fitted where the two agree, then needs several times the "
    "measured amplitude in the soft wheat column, and its settlement is still rising at the last step. Most of "
    "the gap is the column, not the kinetics: validation/report/wheat_bin.md runs one hold at the measured "
    "amplitude of maximum with the column's k_A multiplied, and the settlement rises manyfold as the column "
    "stiffens toward the DEM's regime; a scene driven above the DEM's range of drive over fundamental is warned "
    "about (sim.model.compaction.CALIBRATED_DRIVE_RATIO). The measured compaction at a floor Gamma near {gamma_meas:.1f} says that "
    "the real bin did not behave as that soft column: what is missing is the way the bin's shaking reaches the "
    "grain (the walls that move with the floor and shear the grain beside them), not a retuned constant. The "
    "physical wheat bin (`wheat-model-bin`) keeps wedge-in until this is resolved.",
    "![protocol](figures/compaction_protocol.png)",
    "## Cost",
    "The twin runs took {twin_wall:.2f} s in all ({n_cases} runs); the DEM runs they reproduce took "
    "{dem_hours:.2f} CPU hours.",
]


ITEMS = dict(HEADER_ITEMS, **COMMON_ITEMS)

ITEMS.update({
    "case": "| {name} | {frequency:g} | {gamma:.3g} | {amp_mm:.3f} | {duration:.1f} | {bin_mm:.0f} | {d_mm:g} | "
            "{fill_mm:.1f} | {layers:d} | {dem_mm:.2f} | {lay_mm:.2f} | {rel_error:+.1%} | {cv_material} | "
            "{cv_frequency} | {cv_bin} | {dem_th} | {lay_th} |",
    "t_half": "{v:.2f}",
    "fold": "| {kind} {group} | {n:d} | {mean:.1%} | {worst:.1%} | {curve_rms_worst:.1%} | {case_mean:.1%} / "
            "{case_worst:.1%} | {scatter} ({n_multi:d} of {n_case:d}) | {kinetics}, {x0:g}, {shape:g}, "
            "{x1:g}, {strain_ref:g}, {strain_exponent:g}, {flight_ref:g} | {fr:.4f}, {fs:+.4f}, {rs:+.4f} |",
    "hold": "{name} ({frequency:g} Hz, Gamma {gamma:g}, {duration:.0f} s, {cycles:d} cycles), predicted with the long "
            "holds left out: at {points} % of the hold {e25:+.1%} / {e50:+.1%} / {e100:+.1%}; curve RMS "
            "{rms:.1%}.",
    "hold_summary": "Worst |error| at {points} % of the {n:d} long holds stored: {hold_worst:.1%} (acceptance "
                    "{hold_tol:.0%} on at least {holds_asked:d} holds: {hold_ok:met|not met}).",
    "no_hold": "No long hold is stored yet (validation/make_yade_runs.py general-holds).",
    "missing": " Not yet in the grid cache (run `python3 validation/compaction_fit.py --grid`): {names}.",
    "proto": "| {frequency:d} | {amp_mm:.3f} | {meas_mm:.2f} | {amp_diff:+.0%} | {gamma_at_max:.2f} | "
             "{max_mm:.1f} | {thesis_mm:.0f} | {wall:.1f} |",
    "stiff": "{name}: the affine estimate M = {m_affine:.3g} Pa; the twin's (corrected by "
             "TWIN_STIFFNESS_CORRECTION) M = {m_twin:.3g} Pa and fundamental f1 = {f1_twin:.0f} Hz; the DEM's "
             "gravity-step test (yade_scripts/stiffness.py): M = {m_dem:.3g} Pa unloading ({m_dem_loading:.3g} Pa "
             "loading, with contact slip), {m_dem_f:.3g} Pa from its ringing at f1 = {f1_dem:.0f} Hz; affine / DEM "
             "unloading modulus {ratio:.2f}, twin / DEM {twin_ratio:.2f}. The floor took {floor_share:.0%} of the extra weight, the walls the "
             "rest: the DEM bed is braced by wall friction, which the per-area twin can only carry as a stiffer "
             "spring; the twin's correction is the mean ratio of the two bins.",
    "angles": "Over {n:d} shaken DEM runs the load-weighted contact-normal angle (above the horizontal) goes from "
              "{lw_before:.1f} deg before to {lw_after:.1f} deg after shaking; it rises in {rising:d} of {n:d}, by "
              "{d_dem_mean:+.2f} deg on average (the mean angle of all contacts by {d_dem_mean_angle:+.2f} deg). For "
              "the same densification (the central solid fraction before and after), `theta_relation = \"density\"` "
              "(Eq. 4-26) predicts {d_density_mean:+.2f} deg and `\"contact\"` (Ch. 5, tan theta falls with the "
              "layer spacing) {d_contact_mean:+.2f} deg. The DEM supports {supported:`density`, the default of the physical scenes|`contact`, "
              "not the physical scenes' default `density`}. Eq. 4-26's own angle for the poured DEM beds is {theta_density_before:.1f} deg, above the "
              "DEM's load-weighted angle: the relation's change, not its level, is what the chain uses "
              "(stiffness_table adds the change to the scene's theta).",
    "no_stiff": "No stiffness measurement of the DEM is stored yet (validation/data/yade/stiffness/); "
                "the twin's affine moduli: {moduli}.",
    "refit": "The fit on all {cases:d} cases picks the kinetics node {kinetics}, x0 {x0:g}, B {shape:g}, x1 {x1:g}, "
             "eps_ref {strain_ref:g} (the strain amplitude's reference{strain_off:, off|}), n {strain_exponent:g} "
             "(its exponent), s_f {flight_ref:g} (the flight factor's reference{flight_off:, off|}) of "
             "the grid ({n_nodes:d} nodes of two kinetics: the drive on the time scale, knight, or on the rate, "
             "knight-rate; {n_strain:d} of them with the strain-amplitude factor, {n_flight:d} with the flight factor; {n_best:d} run on every case: the later runs only at the nodes within {prune:g} "
             "times the best cost on the runs before them) and "
             "the densest fraction {fr:.4f} {fs:+.4f} (tan phi - tan {ref_angle:g} deg) {rs:+.4f} (en - {ref_en:g}); cost {cost:.3g} "
             "(fit and folds from the cache in {wall:.1f} s). {ship_note:The shipped set is this fit.|The shipped set "
             "differs from this fit (regenerate the cache and update sim.model.compaction).}",
    "sens": "The twin's own sensitivity: moving the shipped densest fraction by +-{delta:.0e}, far below what the "
            "fit resolves, moves a twin's final settlement by {sens_mean:.2%} on average (half the range over the "
            "three) and by {sens_worst:.1%} at worst ({sens_name}, Gamma {sens_gamma:g}; {n_near:d} runs by more than "
            "{sens_tol:.0%}: {moved}): the chain's bouncing (layers that lift off and land) is not smooth in its "
            "parameters, but this scatter is small beside the errors above.",
    "seed_row": "| {case} | {frequency:g} | {gamma:g} | {n:d} | {mean_mm:.2f} +- {sd_mm:.2f} | {spread:.1%} | "
                "{err_mean:+.1%} | {err_lo:+.1%} to {err_hi:+.1%} |",
    "no_seeds": "| none stored | - | - | - | - | - | - | - |",
    "scatter_cell": "{v:.1%}",
    "profile": "{name}: bands at {heights} mm, DEM strain {dem}, layered {lay}.",
    "fails": "The stiffer beds. The chain sees stiffer contacts only through its dynamics, and at these drives "
             "every bed moves with the floor (the DEM beds ring far above the drive), so the stress ratio alone "
             "settles nearly the same whatever the stiffness. Near Gamma {liftoff:g}, where a bed no longer lifts off, the "
             "high-cycle accumulation models (Niemunis, Wichtmann & Triantafyllidis 2005) have compaction go with "
             "the cyclic strain amplitude (stress over stiffness), which the law's factor min(1, (eps / eps_ref)^n) "
             "on B carries. Above lift-off a landing strains every bed beyond eps_ref, yet the stiffer beds still settle "
             "less, at one Gamma alike at two frequencies (the table), and nearly as much as the base bed once they fly "
             "longer: with `flight_ref` the strain is the contact-held cycle's (the force span capped at the static "
             "stress), and B's factor is at least min(1, o / s_f), o the share of the cycle a spring carries no "
             "compression, a flight's rearrangement that the stiffness does not set. Each stiff run "
             "against the base bed ({young_base:g} Pa) at the same bin, drive and seed, the law without the factor "
             "(`strain_ref` off), the shipped law, and the law refitted with the run's material left out:\n\n"
             "| run | E (Pa) | f (Hz) | Gamma | seed | DEM (mm) | base bed, DEM (mm) | law without the factor (mm) | "
             "shipped law (mm) | error | material out |\n|---|---|---|---|---|---|---|---|---|---|---|\n{stiff_rows}\n\n"
             "{mono_text} {term_text} The fit is robust (Cauchy loss, scale {robust:.0%}) so that a case it cannot "
             "follow does not set the parameters of every other; every case is kept in every figure.",
    "stiff_row": "| {name} | {young:g} | {frequency:g} | {gamma:g} | {seed:d} | {dem:.2f} | {dem_base} | {lay_off:.2f} | "
                 "{lay:.2f} | {err:+.0%} | {err_cv} |",
    "mono": "At {f:g} Hz, Gamma {gamma:g}, r20, the DEM settles {by_young} (mean +- standard deviation over the "
            "packings stored): {verdict}",
    "mono_falling": "falling with the stiffness, as a factor of the strain amplitude has it.",
    "mono_rising": "not monotone in the stiffness, beyond the packings' scatter, which no factor of the strain "
                   "amplitude (monotone in the stiffness at one drive) can follow: at Gamma {liftoff:g} a bed is at "
                   "the edge of lift-off, where small differences decide whether its layers fly.",
    "mono_scatter": "the stiffer beds' means are not in the order of their stiffness, but they differ by less than "
                    "twice their standard error: one packing of a stiff bed settles up to {spread_hi:.1f} times "
                    "another's at this drive (standard deviation {cv_hi:.0%} of the mean), so at Gamma {liftoff:g}, "
                    "the edge of lift-off, the packing decides about as much as the stiffness. What the DEM does "
                    "show is that every stiffer bed settles less: {ratio_lo:.0%}-{ratio_hi:.0%} of the base bed's on "
                    "average. A law driven by the drive and the material predicts one value per bed, so its error on "
                    "a single packing there is at least that scatter.",
    "fails_term": "The shipped law scales B by that factor with eps_ref {eps_ref:g} and n {n_exp:g}, the flight's "
                  "with s_f {s_f:g}{flight_off: (off)|}: at its best node "
                  "of each exponent the fit on every case costs {exp_costs} (n = {exps}; HCA's square is "
                  "n = {n_hca:g}).",
    "fails_noterm": "The strain-amplitude factor (`compaction.strain_ref`) is in the law, but the fit does not choose it.",
    "collapse": "The slowest drive: {name} (Gamma {gamma:g}; {err:+.0%} with the shipped fit, {err_cv:+.0%} at worst "
                "held out). The DEM bed settles {dem_early:.2f} mm in its first {cycles:d} cycles and then no more "
                "({dem:.2f} mm at the end of {duration:g} s), while the same bed at Gamma {gamma_b:g} settles "
                "{dem_b_early:.2f} mm in those cycles and creeps on to {dem_b:.2f} mm.{other_seeds} {still} (the law: "
                "{lay_early:.2f} mm after those cycles, {lay:.2f} mm at the end).",
    "collapse_seed": " From the packing of seed {seed:d} the same drive settles {early:.2f} mm in those cycles and "
                     "{final:.2f} mm at the end ({err:+.0%} with the shipped fit): {again:the same collapse|no such "
                     "collapse}.",
    "collapse_still": "Held still, with no drive at all, the same packings settle {still:.2f} mm (seeds {seeds}; "
                      "the DEM beds' own collapse, above): the collapse is the poured bed's own, released when the shaking's protocol "
                      "removes the deposit's local damping, not the drive's, and a law driven by the drive cannot "
                      "give it",
    "collapse_nostill": "The first cycles of any drive collapse the loose poured structure, and at Gamma {gamma:g} "
                        "nothing follows: a one-time collapse, not a rate, which a law driven by the drive cannot give "
                        "at so weak a drive",
    "controls": "Each DEM bed is poured and settled with local damping {damping:g} (the deposit ends when its "
                "unbalanced force is small), then shaken with none (yade_scripts/README.md). Held still instead, the "
                "same protocol with no drive at all (`validation/data/yade/controls/`, `make_yade_runs.py controls`), "
                "{n_collapsed:d} of {n_still:d} beds settle by themselves, more than {share:.1%} of their fill: "
                "{still_span:.2f} mm, {pct_span:.1%} of the fill, half of it within {t_span:.2f} s of the start "
                "(the beds that stay: {quiet}). No deposit was at rest when it was declared settled: under the "
                "damping its surface was still falling, at {creep_med:.2f} mm/s (median; {creep_span:.2f} mm/s) over "
                "its last {window:g} s. Without the damping some beds collapse and some stay, and that rate does "
                "not tell which ({creep_collapsed:.2f} mm/s for the beds that collapse, {creep_quiet:.2f} mm/s for "
                "the others). What the stored runs count as settlement holds that collapse, which is the bed's own and "
                "not the drive's. Beside the same packing's slowest stored drive at the same frequency: {low}\n\n"
                + "| bin | seed | material | spheres | fill (mm) | held still (mm) | of the fill | still t1/2 (s) | "
                  "the packing's stored runs (Gamma: mm) |\n|---|---|---|---|---|---|---|---|---|\n{still_table}\n\n"
                "Relaxed first (`vibrate.py --relax`: the bed rests without local damping and the container still, "
                "and the settlement counts from the end of that rest), then shaken as the stored runs were; beside "
                "them the stored run of the same packing and drive, and the shipped law's twin of that run:\n\n"
                + "| run | Gamma | relaxed for (s) | drop while relaxing (mm) | settlement after it (mm) | "
                  "stored run (mm) | relaxed against stored | shipped law (mm) | law against relaxed |\n"
                  "|---|---|---|---|---|---|---|---|---|\n{relaxed_table}\n\n{additive}{stiff_text}\n\n"
                "{drive_text}",
    "controls_additive": "The drop while relaxing and the relaxed run's settlement add up to the stored run's "
                         "within {span:+.0%} ({n:d} runs of a packing that collapses): the bed ends in about the same "
                         "state whether it collapses before the drive or while it is driven. ",
    "controls_drive": "The law is fitted to the settlement as stored, the packings' own collapse in it. Over the "
                      "{n:d} stored runs of the {n_packings:d} packings that collapse held still, that collapse is "
                      "{share:.0%} of the stored settlement; the shipped law misses their stored settlement by "
                      "{err_stored:.1%} on average and their settlement less the collapse (the drive's part) by "
                      "{err_drive:.1%} (over the {n_pos:d} with a part left), above it in {over:d} of the {n:d}.",
    "controls_target": "Is the collapse a part apart from the drive's compaction, so that the law should be fitted to "
                       "the drive's part? Fitted instead to each run's drive's part (`compaction_fit.py --target "
                       "drive`: {n_less:d} runs less their packing's still bed and from the collapsed bed, "
                       "{n_relaxed:d} relaxed runs in place of the stored ones; left out, {n_out:d} runs whose "
                       "drive's part is under {share:.0%} of the fill, within the surface's noise: {out_names}), "
                       "the law predicts its held-out runs within {d_mean:.1%} on average and {d_worst:.1%} at worst "
                       "({d_n:d} predictions; its curve within {d_curve:.1%} on average), against the shipped fit's "
                       "{s_mean:.1%} and {s_worst:.1%} ({s_n:d} predictions; curve {s_curve:.1%}); its densest "
                       "fraction is {d_fraction:.4f}, its friction slope {d_friction:+.4f}. And the packings of one "
                       "case agree better on what they settle as stored than on their drive's parts: over the "
                       "{n_cases:d} cases with several packings whose collapse was taken off, their scatter (sd over "
                       "mean) is {sc_stored:.1%} as stored and {sc_drive:.1%} in the drive's parts, larger in "
                       "{n_larger:d} of them.{example} {kept:So the collapse is not a part apart: a packing that collapses by "
                       "itself has compacted what the drive would have, and it ends near the state its packings "
                       "reach either way. The law stays fitted to the settlement as stored, from the poured bed "
                       "(compaction_fit.TARGET), which is the state a twin starts from, and the slowest drive, whose "
                       "stored settlement is the collapse, stays a known miss.|The law is fitted to the {target} "
                       "target (compaction_fit.TARGET).}\n\n![each packing as stored and its drive's part](figures/compaction_targets.png)",
    "controls_target_case": " In {case}, whose packings both collapse and stay still: {packings}.",
    "controls_still": "| {bin} | {seed:d} | {material} | {count:d} | {fill_mm:.1f} | {still_mm:.2f} | {share:.1%} | "
                      "{t_half} | {stored} |",
    "controls_low": "{bin} seed {seed:d} held still settles {still:.2f} mm, its run at Gamma {gamma:g} ({name}) "
                    "{stored:.2f} mm ({ratio:.0%} of it without any drive).",
    "controls_relaxed": "| {name} | {gamma:g} | {relax:.3g} | {drop:.2f} | {final:.2f} | {stored} | {diff} | {lay} | "
                        "{lay_err} |",
    "controls_stiff": "The stiff bed {bin} at Gamma {gamma:g}, whose packings scatter most: as stored, its {n:d} "
                      "packings settle {stored_mean:.2f} +- {stored_sd:.2f} mm (scatter {stored_cv:.0%}); held "
                      "still, {n_still:d} of them settle {still:.2f} mm; relaxed for {relax:.3g} s first (they drop "
                      "{drops:.2f} mm while relaxing), they settle {rel_mean:.2f} +- {rel_sd:.2f} mm (scatter "
                      "{rel_cv:.0%}): {less:the relaxation narrows the packings' scatter, so much of it was their own "
                      "collapse|the relaxation leaves most of the packings' scatter, so most of it is not their own "
                      "collapse but each packing's own response to a drive near lift-off}.",
    "mm2": "{v:.2f}",
    "pct": "{v:+.0%}",
    "braced": "The bed braced by its walls: {name} ({err:+.0%} with the shipped twin and fit, {err_cv:+.0%} at worst "
              "held out; at Gamma {gamma_b:g} {err_b:+.0%}). Its DEM floor carries {ratio:.2f} of the weight at rest "
              "(the tall r27 bed's {ratio_tall:.2f}): the walls hold the rest by friction, and the column, {fill:.0f} mm "
              "of spheres in a {diameter:.0f} mm bin, compacts {dem_strain:.1%} of its fill at Gamma {gamma:g} "
              "({dem_strain_b:.1%} at Gamma {gamma_b:g}). The shipped twin settles {lay:.2f} mm ({lay_b:.2f} mm at "
              "Gamma {gamma_b:g}) against the DEM's {dem:.2f} mm; its drive X over the last drive cycle runs "
              "{x_lo:.1f}-{x_hi:.1f} through the upper {upper:.0%} of the column at Gamma {gamma:g} (a shallow bed's "
              "is Gamma). With the shipped law, the twin with a Jenkins wall (see the twin's wall above; its capacity sums to "
              "{cap_share:.0%} of the column's weight, the DEM's walls carry {dem_wall:.0%} at rest) settles "
              "{lay_jenkins:.2f} mm, without a wall {lay_nowall:.2f} mm ({of_room:.0%} of the room the law gives it, "
              "the sum of q_max), and with the thesis' friction dampers against the container in the wall's place "
              "{lay_frozen:.2f} mm (the column then moves with the bin).",
    "wall": "The twin's wall. The DEM's bin wall is frictional (its spheres' friction). A Jenkins wall "
            "(`model.wall = \"jenkins\"`, sim.model.wall) holds each layer to it: the DEM's wall contacts in shear, "
            "k_ws = N_A nu E r with N_A = {contacts:.2f} contacts per d^2 of wall (measured on the stored deposits; "
            "{k_lo:.3g}-{k_hi:.3g} Pa/m over these beds), in series with a slider that slips at Janssen's capacity "
            "4 le mu p_h / D. Each twin on its own grid, fit and folds (the other one's grid "
            "validation/data/{other_file}, {other_nodes:d} of its {n_nodes:d} nodes complete), with the Jenkins "
            "wall (without a wall in brackets): final settlement mean |error| {j_mean:.1%} ({n_mean:.1%}), worst "
            "{j_worst:.1%} ({n_worst:.1%}); curve mean {j_curve_mean:.1%} ({n_curve_mean:.1%}), worst "
            "{j_curve_worst:.1%} ({n_curve_worst:.1%}), over {j_n:d} ({n_n:d}) held-out predictions; the depth "
            "profile (each law fitted on every run) {j_within:d} ({n_within:d}) of {n_bands:d} bands within "
            "{tol:.2f}; the deep narrow bed {braced} {j_braced:+.0%} ({n_braced:+.0%}). The twin ships "
            "{shipped_jenkins:with the Jenkins wall|without a wall}: {better:the one of the smaller mean "
            "cross-validated error|not the one of the smaller mean cross-validated error}. Its slider starts unloaded (the chain's springs carry the "
            "whole static weight), where the DEM's wall contacts carry Janssen's share of it at rest; below its "
            "capacity it holds each layer to the container.",
    "predicted": "These DEM runs were predicted before they existed: each twin was run from the run's deposit alone "
                 "(its sphere count and settled fill) with the law as shipped at the commit named "
                 "(validation/predict_dem_runs.py; validation/data/yade/general/predictions.json), and "
                 "{same:each DEM run then had that count and fill|some DEM run's count or fill differs from its "
                 "deposit's}. {n:d} are stored: {within:d} within {tol:.0%} of the DEM's final settlement, mean "
                 "|error| {mean:.1%}, worst {worst:.1%}.{pending} The settlement at {points} % of the shaking (the DEM's "
                 "per-cycle maximum, its final at rest), the shipped law's now and the prediction with the run's "
                 "bin left out:\n\n"
                 "| run | predicted at | f (Hz) | Gamma | d (mm) | DEM (mm) | predicted (mm) | error at the end | "
                 "worst error | shipped law now (mm) | bin out |\n|---|---|---|---|---|---|---|---|---|---|---|\n{rows}",
    "predicted_row": "| {name} | {commit} | {frequency:g} | {gamma:g} | {d_mm:g} | {dem} | {pred} | {e_end:+.1%} | "
                     "{e_worst:+.1%} | {lay_mm:.2f} | {cv_bin} |",
    "no_predicted": "No DEM run predicted before it existed is stored yet (validation/predict_dem_runs.py).{pending}",
    "pending": " Predicted, their DEM runs not stored yet: {names}.",
    "no_fails": "Every material the DEM campaign holds is within the stiffness the law was fitted on.",
    "evidence": "| {gamma:g} | {cycles} | {sp_cycles:.0%} | {time} | {sp_time:.0%} | {travel} | {sp_travel:.0%} |",
    "above": "Above lift-off. The {bin} bed at {f:g} Hz from Gamma {g_lo:g} to {g_hi:g} (the DEM's mean over the packings "
             "stored, their range, and the twin with the shipped law):\n\n| Gamma | packings | DEM (mm) | DEM range (mm) | "
             "twin (mm) | twin against the DEM's mean |\n|---|---|---|---|---|---|\n{rows}\n\nFrom Gamma {g_lo:g} to "
             "{g_lift:g} the DEM settles {dem_jump:.0%} more, the twin {lay_jump:.0%} more; from there to Gamma {g_top:g} the "
             "DEM settles {dem_grow:.0%} more, while the twin stays within {lay_span:.0%} of one value up to Gamma "
             "{g_hi:g}. Once the bed flies its stress ratio is set by the landings' force peaks, which hardly change "
             "with the drive, so the twin's drive saturates at lift-off where the DEM's settlement still grows; the "
             "twin's error over the series is {err_lo:+.0%} to {err_hi:+.0%}, and the DEM's packings at one Gamma "
             "differ by up to {spread_hi:.0%} (largest over smallest; {n_multi:d} Gammas with more than one packing). "
             "The gap is {within:within|beyond} the acceptance's worst case ({tol:.0%}){within:, so the law keeps its "
             "drive|}: a drive that grew above lift-off would need a measure of "
             "the flight that grows with Gamma, and the chain's own measure, the share of the cycle its springs carry "
             "no compression, is {open_lo:.0%} at Gamma {g_lo:g} and already {open_lift:.0%} at {g_lift:g} (the twin's "
             "last cycles, mean over its springs): its layers rebound on landing with the contacts' restitution.",
    "above_row": "| {gamma:g} | {n:d} | {dem:.2f} | {dem_lo:.2f}-{dem_hi:.2f} | {lay:.2f} | {err:+.0%} |",
    "evidence_text": "The travel is refuted at every Gamma (spread {travel_lo:.0%}-{travel_hi:.0%}). Below Gamma "
                     "{gamma_split:g} the cycles collapse the runs better than time ({cycles_lo_mean:.0%} against "
                     "{time_lo_mean:.0%} on average); above it the runs near their plateau within tens of cycles, "
                     "and a plateau reached early agrees on any clock: cycles {cycles_hi_mean:.0%}, time "
                     "{time_hi_mean:.0%}. The law counts cycles (its time scale tau0 and its reduced age are in "
                     "cycles), as the slow drives, where the kinetics shows, ask.",
    "profile_summary": "Over all {n_bands:d} bands of {n_runs:d} runs (the shipped calibration), |layered - DEM| is "
                       "{dev_mean:.3f} strain on average and {dev_worst:.3f} at worst; {within:d} of {n_bands:d} bands "
                       "are within {tol:.2f} (acceptance: every band; {profile_ok:met|not met}). The DEM's own scatter "
                       "per band over its seeds ({seed_cases}) is {seed_sd:.3f} strain (standard deviation, mean over "
                       "bands; worst band {seed_sd_worst:.3f}): a band's tolerance is about {tol_in_sd:.1f} of the "
                       "DEM's own standard deviations, so that even an exact law would find about {noise_within:.0%} of the bands within "
                       "it ({noise_bands:.0f} of {n_bands:d}, each band scattering as the seeds' bands do). The bands are the central region below the surface layer: "
                       "their mean strain is {bias:+.3f} from the whole bed's (settlement over fill; mean over the "
                       "runs), which is what the chain's layers share out, so part of the gap is that difference. The "
                       "profile's shape (each run's bands about their own mean) differs by {shape_mean:.3f} on average "
                       "and {shape_worst:.3f} at worst; {shape_within:d} of {n_bands:d} bands within {tol:.2f}.",
    "proto_text": "The amplitude at maximum is the first step at whose end the settlement reaches {at_max:.0%} "
                  "of the protocol's largest. Amplitudes within {amp_tol:.0%} of the measured ones: {amp_ok:d} "
                  "of {n:d}; maximum settlement within {max_tol:.0%} of the thesis' value: {max_ok:d} of {n:d}.",
})


NOT_NUMBERS = not_numbers(r"min\(1, \(eps / eps_ref\)\^n\)", r"min\(1, o / s_f\)", r"Triantafyllidis 2005", r"4 A per cycle", r"1 / f\^2", r"\bx[01]\b", r"\br\d\d\w*", r"\bt1/2\b", r"\bf1\b", r"\d+hz", r"wedge-in", r"tau0", r"X0", r"X1",
                          r"23,30,48", r"Sec\. \d\.\d", r"compaction_\w+", r"4 le mu p_h / D", r"per d\^2")
TEMPLATES = Templates(REPORT, ITEMS, NOT_NUMBERS)
#: the bin whose packings the targets' figure shows, at its frequency and run length (s)
TARGET_FIGURE = ("r20", 30.0, 3.0)


def _target_figure(plt, drive):
    """Each packing of TARGET_FIGURE's bin against Gamma: its settlement as stored and its drive's part."""
    bin_, f, duration = TARGET_FIGURE
    runs = [r for n, r in drive.items() if n.split("_")[0] == bin_ and r["frequency"] == f
            and abs(r["duration"] - duration) < 0.05]
    if not runs:
        return
    fig, ax = plt.subplots(figsize=(5.5, 4))
    for i, seed in enumerate(sorted({r["seed"] for r in runs})):
        mine = sorted((r for r in runs if r["seed"] == seed), key=lambda r: r["gamma"])
        g = [r["gamma"] for r in mine]
        ax.plot(g, [1e3 * r["stored_final"] for r in mine], "o-", color=f"C{i}", label=f"seed {seed}: as stored")
        ax.plot(g, [1e3 * r["final"] for r in mine], "s--", mfc="none", color=f"C{i}",
                label=f"seed {seed}: drive's part" + (f" (still bed {1e3 * mine[0]['collapse']:.2f} mm)"
                                                       if mine[0]["collapse"] is not None else ""))
    ax.set_xlabel("Gamma")
    ax.set_ylabel("settlement (mm)")
    ax.set_title(f"{bin_} bin, {f:g} Hz, {duration:g} s: each packing", fontsize=9)
    ax.legend(fontsize=6)
    fig.tight_layout()
    save_figure(fig, os.path.join(FIGURES, "compaction_targets.png"), 90)


def figures(rows, proto, cv=None):
    """The page's figures, into :data:`FIGURES` (with ``cv``'s drive's parts, the two targets of the fit)."""
    plt = pyplot()
    other = (cv or {}).get("other_target")
    if other:
        _target_figure(plt, other["runs"])
    n = len(rows)
    cols = 5
    fig, axes = plt.subplots((n + cols - 1) // cols, cols, figsize=(3.2 * cols, 2.4 * ((n + cols - 1) // cols)),
                             squeeze=False)
    for ax, r in zip(axes.flat, rows):
        ax.plot(r["dem_curve"][0], 1e3 * r["dem_curve"][1], "k-", lw=1, label="DEM (per-cycle max)")
        ax.plot(r["model_curve"][0], 1e3 * r["model_curve"][1], "C0-", lw=1.2, label="layered")
        ax.set_title(r["name"], fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    axes[0, 0].legend(fontsize=6)
    fig.supxlabel("time (s)")
    fig.supylabel("settlement (mm)")
    fig.tight_layout()
    save_figure(fig, os.path.join(FIGURES, "compaction_time.png"), 90)

    fig, ax = plt.subplots(figsize=(4.5, 4.5))
    ax.plot([1e3 * r["dem_settlement"] for r in rows], [1e3 * r["layered_settlement"] for r in rows], "o",
            mfc="none", label="shipped calibration (fitted on all)")
    for kind, mk in (("bin", "s"), ("material", "^"), ("frequency", "v")):
        sel = [r for r in rows if kind in r["cv"]]
        ax.plot([1e3 * r["dem_settlement"] for r in sel], [1e3 * r["cv"][kind]["model"] for r in sel], mk,
                ms=4, label=f"predicted, its {kind} left out")
    top = 1.1e3 * max(max(r["dem_settlement"], r["layered_settlement"]) for r in rows)
    ax.plot([0, top], [0, top], "k-", lw=0.8)
    ax.fill_between([0, top], [0, 0.8 * top], [0, 1.2 * top], color="0.9")
    ax.set_xlabel("DEM settlement (mm)")
    ax.set_ylabel("layered twin (mm)")
    ax.legend()
    fig.tight_layout()
    save_figure(fig, os.path.join(FIGURES, "compaction_parity.png"), 90)

    fig, ax = plt.subplots(figsize=(5, 4))
    for i, r in enumerate(r for r in rows if r["profile"]):
        h = [1e3 * p[0] for p in r["profile"]]
        ax.plot([p[1] for p in r["profile"]], h, "o-", color=f"C{i % 10}", lw=0.8, label=f"{r['name']} DEM")
        ax.plot([p[2] for p in r["profile"]], h, "x--", color=f"C{i % 10}", lw=0.8)
        if i >= 5:
            break
    ax.set_xlabel("volumetric strain (o DEM bands, x layered)")
    ax.set_ylabel("height above floor (mm)")
    ax.legend(fontsize=6)
    fig.tight_layout()
    save_figure(fig, os.path.join(FIGURES, "compaction_depth.png"), 90)

    if proto:
        fig, ax = plt.subplots(figsize=(5, 4))
        for p in proto:
            ax.semilogx(1e3 * p["amps"], 1e3 * p["at_end"], "o-", label=f"{p['frequency']} Hz")
            ax.axvline(1e3 * p["measured_amplitude"], ls=":", color=ax.lines[-1].get_color())
        ax.axhline(1e3 * MEASURED_MAX, color="k", lw=0.8)
        ax.set_xlabel("floor amplitude of the step (mm); dotted: measured amplitude of maximum settlement")
        ax.set_ylabel("settlement at the end of the step (mm)")
        ax.legend()
        fig.tight_layout()
        save_figure(fig, os.path.join(FIGURES, "compaction_protocol.png"), 90)

