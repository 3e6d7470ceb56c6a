"""Row indices of the packed arrays shared by the kernel, the oracle and the driver.

The kernel takes a handful of 2-D float64 arrays whose rows are per-layer vectors,
plus small parameter/flag vectors, so that its signature stays stable while
components are added. Nothing here is computed; it is only the map.

numba compiles these values into the cached kernel, and its cache is keyed on
``kernel.py`` only: after changing a value here, change ``kernel.py`` too (or
delete ``sim/core/__pycache__``) so that the kernel is compiled again.
"""

# --- flags (int64 vector) -------------------------------------------------------
F_CONTACT = 0  # 0 linear (bilateral), 1 unilateral (compression only)
F_DAMPING = 1  # see DAMP_* below
F_REFERENCE = 2  # 0 absolute, 1 relative
F_FORM = 3  # friction form: 0 eq-4-3, 1 appendix-a
F_CONSOLIDATION = 4  # 0 none, 1 wedge-in
F_THETA = 5  # 0 stiffness follows density (table), 1 fixed
F_ESTIMATE = 6  # amplitude estimators: bit 1 absolute (layers), bit 2 relative (springs)
F_REC_X = 7  # per-layer records, 1 = on
F_REC_V = 8
F_REC_F = 9
F_REC_CONS = 10
F_REC_THETA = 11
F_QUADRATURE = 12  # 1: Appendix A friction as the code does it (phase-locked quadrature force)
F_COLUMN_CAP = 13  # closure cap: 0 per layer (densest packing of each layer), 1 on the column total
N_FLAGS = 14

DAMP_NONE = 0
DAMP_VISCOUS = 1
DAMP_FRICTION = 2
DAMP_COULOMB = 3
DAMP_MODAL = 4

EST_ABS = 1
EST_REL = 2

# --- float parameters ------------------------------------------------------------
P_DT = 0
P_WINDOW = 1  # amplitude-estimate window, in drive periods
P_RELAX = 2  # relaxation rate h / tau of the closure (1 = instantaneous)
P_TABLE_STEP = 3  # closure fraction step of the stiffness table
P_COLUMN_LIMIT = 4  # total closure allowed with the column cap (m)
P_CONS_EVERY = 5  # steps between wedge-in closure updates
P_STEP0 = 6  # global index of the chunk's first step (set by the driver before each call)
P_EST_EVERY = 7  # steps between amplitude-estimate (and friction coefficient) updates
N_PARAMS = 8

# --- constant per-layer rows ------------------------------------------------------
C_MASS = 0
C_WEIGHT = 1  # gravity force per layer (preload differences)
C_PRELOAD = 2  # static compressive force of spring i
C_VISC = 3  # viscous coefficient (or friction capacity for friction/coulomb)
C_CAP = 4  # upper bound of the equivalent friction coefficient
C_CLOSURE_MAX = 5  # densest-packing cap of each closure (m)
C_THICKNESS = 6  # initial layer thickness (m)
N_CONST = 7

# --- state per-layer rows ------------------------------------------------------------
S_X = 0  # displacement at step n (m, up, from static equilibrium)
S_V = 1  # velocity at step n - 1/2 (m/s)
S_STIFF = 2  # current stiffness of spring i
S_COEF = 3  # current equivalent damping coefficient of element i
S_MEAN1 = 4  # amplitude estimator, absolute (layers): running mean of the residual
S_RMEAN1 = 5  # amplitude estimator, relative (springs): running mean
S_CLOSURE = 6  # irreversible wedge-in closure of spring i (m)
S_THETA = 7  # current structure angle (deg)
S_FD = 8  # damper/friction force on each layer at the previous step (energy bookkeeping)
S_RE = 9  # lock-in (in-phase, quadrature) parts of each layer's amplitude at the drive frequency
S_IM = 10
S_RRE = 11  # the same for the relative motion across each spring
S_RIM = 12
S_AMP = 13  # amplitude at the drive frequency, sqrt(re^2 + im^2) (absolute estimator)
S_RAMP = 14  # the same, relative estimator
N_STATE = 15

# --- scalar accumulators -------------------------------------------------------------
A_WORK = 0  # work done by the floor on the chain
A_DISS = 1  # energy dissipated by dampers / friction
A_CONS = 2  # energy released by wedge-in closure and stiffening
A_MAXE = 3  # largest mechanical energy seen (runaway check)
A_FFL = 4  # floor spring force at the previous step
A_FDFL = 5  # floor damper force on the bottom layer at the previous step (relative dampers)
A_ZPREV = 6  # floor displacement at the previous step
A_STARTED = 7  # 1 once a step has been taken
N_ACC = 8

# --- scalar record columns --------------------------------------------------------------
R_SETTLEMENT = 0
R_FLOOR = 1
R_TOP = 2
R_KINETIC = 3
R_ELASTIC = 4
R_DISSIPATED = 5
R_WORK = 6
N_REC = 7

SCALAR_OBSERVABLES = {
    "settlement": (R_SETTLEMENT, "m"),
    "floor_displacement": (R_FLOOR, "m"),
    "top_displacement": (R_TOP, "m"),
    "energy_kinetic": (R_KINETIC, "J/m^2"),
    "energy_elastic": (R_ELASTIC, "J/m^2"),
    "energy_dissipated": (R_DISSIPATED, "J/m^2"),
    "work_input": (R_WORK, "J/m^2"),
}
LAYER_OBSERVABLES = {
    "displacement": (F_REC_X, "m"),
    "velocity": (F_REC_V, "m/s"),
    "contact_force": (F_REC_F, "Pa"),
    "consolidation": (F_REC_CONS, "m"),
    "structure_angle": (F_REC_THETA, "deg"),
}
