"""The thesis' values the thesis page compares with, and the page's own choices (tolerances, scenes).

Each value is named after its table or section of the thesis; the tolerances say what a
reproduction claims. ``thesis_report`` re-exports them (the tests read them there).
"""

import numpy as np

COMMAND = "python3 validation/thesis_report.py"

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

__all__ = [name for name in dir() if name.isupper()]
