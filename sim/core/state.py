"""The named bundles the time-stepping kernels take, and the scene-dependent kernel variant.

Every per-layer quantity of the chain has a name here, once. A bundle is a
namedtuple of array views: :func:`packed` allocates one contiguous block (what a
checkpoint stores) and returns the namedtuple of its rows, so the kernel reads
``state.x[i]`` and a new field is one more name in one tuple. numba compiles a
namedtuple of arrays to the same code as separate arguments; its type (field
names included) is part of the compiled signature, so a change of layout can
never be served a stale cached kernel.

Bundles (shapes: n layers; all float64 unless said):

* :class:`Const` (n,) rows fixed for a run: masses, weights, preloads, friction
  capacities.
* :class:`State` (n,) rows the kernel advances; saved by checkpoints.
* :class:`Acc` (1,) rows: scalar running sums of the energy bookkeeping and the
  floor's previous-step values (1-element views, so the kernel can update them).
* :class:`Params` Python scalars fixed for a run.
* :class:`Tables`, :class:`Drive`, :class:`Scratch`: lookup tables, the drive
  samples of one chunk, and work arrays, each with one meaning.
* :class:`LawBundle` the consolidation law's own state, scalar state, constants,
  parameters and tables, each a namedtuple of the law's module (``sim.model.laws``).
* :class:`Variant` the components a scene uses that shape the inner loop (contact,
  damper, consolidation, estimators, energy bookkeeping); the kernel factory
  compiles one kernel per variant and leaves out everything else. Choices that
  only steer a rarely taken branch (which per-layer observables are recorded, the
  closure cap, the friction form) are run-time values in :class:`Params`, so that
  they do not multiply the compiled variants.
"""

from collections import namedtuple

import numpy as np

# the registries of what the kernels record live in sim.core.observables (re-exported here)
from sim.core.observables import ENERGY_OBSERVABLES, LAYER_OBSERVABLES, N_SCALARS, SCALAR_OBSERVABLES  # noqa: F401

Const = namedtuple("Const", [
    "mass",         # kg/m^2 (raw chain: kg)
    "invm",         # 1 / mass
    "weight",       # Pa, gravity force on each layer (differences of the preloads)
    "preload",      # Pa, static compressive force of the spring below each layer
    "capacity",     # Pa, friction capacity (friction/coulomb dampers), else 0
    "cap",          # N s/m per m^2, upper bound of the equivalent friction coefficient
    "ground",       # N/m per m^2, each layer's spring to the container (the wall, sim.model.wall), else 0
    "wcap",         # Pa, friction capacity of each layer's slider on the wall (a Jenkins wall), else 0
])

State = namedtuple("State", [
    "x",        # m, displacement at step n (up, from static equilibrium)
    "v",        # m/s, velocity at step n - 1/2
    "stiff",    # N/m per m^2, stiffness of the spring below each layer
    "coef",     # N s/m per m^2, viscous or equivalent friction coefficient (quadrature: free-vibration dashpot)
    "closure",  # m, irreversible closure of each spring (the consolidation law's)
    "theta",    # deg, structure angle
    "fd",       # Pa, damper force on each layer at the previous step (energy bookkeeping)
    "mean",     # m, lock-in estimator of each layer's motion: running mean of the residual
    "re",       # m, in-phase part at the drive frequency
    "im",       # m, quadrature part
    "amp",      # m, amplitude at the drive frequency, sqrt(re^2 + im^2)
    "rmean",    # the same four for the relative motion across each spring
    "rre",
    "rim",
    "ramp",
    "wslip",    # m, each layer's slip on the wall, down positive (a Jenkins wall, sim.model.wall)
    "wforce",   # Pa, each layer's Jenkins wall force at the previous step (its work and loss, trapezoidal)
])

Acc = namedtuple("Acc", [
    "work",     # J/m^2, work done by the floor on the chain
    "diss",     # J/m^2, energy dissipated by the dampers
    "cons",     # J/m^2, energy released by the consolidation law's closure and stiffening
    "maxe",     # J/m^2, largest mechanical energy recorded (runaway check)
    "ffl",      # Pa, floor spring force at the previous step
    "fdfl",     # Pa, force of a relative floor damper on the bottom layer at the previous step
    "zprev",    # m, floor displacement at the previous step
    "started",  # 1 once a step has been taken
    "ncyc",     # drive cycles since the consolidation law's last update (laws updated once per cycle)
    "zmean",    # the floor's own lock-in estimator (mean, re, im): with container-referenced dampers the
    "zre",      # layers' estimators run on the motion relative to the container, and a layer's absolute
    "zim",      # amplitude (the wedge-in law's) is theirs plus the floor's (the lock-in is linear)
])

Params = namedtuple("Params", [
    "dt",            # s
    "rec_every",     # int, steps between records (a record at every step index divisible by it)
    "window",        # drive periods, averaging window of the amplitude estimate
    "est_every",     # int, steps between amplitude-estimate (and friction) updates
    "friction_form",  # int, 0 eq-4-3, 1 appendix-a (see sim.core.friction)
    "record",         # tuple of bools: which LAYER_OBSERVABLES are recorded, in its order
])

Tables = namedtuple("Tables", [
    "modal_a",     # (n, n) modal damping: v+ = A v- + B F  (else (0, 0))
    "modal_b",     # (n, n)
    "quad_force",  # (L + 1, n) Appendix A friction force amplitude per drive level (row 0: at rest)
    "quad_re",     # (L + 1, n) the recurrence's steady amplitudes Re X, Im X per level
    "quad_im",
])

Drive = namedtuple("Drive", [
    "z",       # (k + 1,) m, floor displacement at each step of the chunk
    "zd",      # (k + 1,) m/s, floor velocity
    "omega",   # (k + 1,) rad/s, instantaneous drive angular frequency
    "sin",     # (k + 1,) sine and cosine of the drive phase (the prescribed boundary moves as sin)
    "cos",
    "qrow",    # (k + 1,) Appendix A friction: table row of the previous drive level (float)
    "qblend",  # (k + 1,) blend 0..1 toward the next row
])

Scratch = namedtuple("Scratch", [
    "fs",       # Pa, spring forces at step n (valid after every step)
    "vnew",     # m/s, velocities at step n + 1/2 before the drift
    "fa",       # implicit diagonal damper factors: v+ = fa v- + fb F
    "fb",
    "net",      # Pa, net elastic + gravity force on each layer (modal damping)
    "rhs",      # Thomas sweep: right-hand sides, then time-centred velocities (relative dampers)
    "upper",    # Thomas sweep: modified upper coefficients
    "impulse",  # N s/m^2, Coulomb impulses of the relative elements in this step
    "fw",       # Pa, each layer's wall spring force at step n (general kernel with a wall)
    "wrest",    # m, each layer's settlement by the closures of the springs below it: its wall
                #   spring's rest position sits that far below the start (a wall and a law that closes)
    "dsum",     # J/m^2, each layer's damper dissipation since the last record (diagonal dampers)
    "wsum",     # J/m^2, each layer's damper work on the chain from the container since then
    "vbar",     # m/s, time-centred velocities at a recorded step
    "ekin",     # J/m^2, each layer's kinetic energy at a recorded step
    "epot",     # J/m^2, each spring's elastic and each layer's gravity energy at a recorded step
])

Records = namedtuple("Records", [
    "scalar",  # (R, N_SCALARS) record rows, columns in SCALAR_OBSERVABLES order
    "layer",   # (len(variant.record), R, n) per-layer records
])

#: the consolidation law's own values (sim.model.laws): each a namedtuple the law defines
#: (``rows``, ``crows``: the packed blocks of ``state`` and ``const``, which its per-step phases take)
LawBundle = namedtuple("LawBundle", ["state", "acc", "const", "params", "tables", "rows", "crows"])

#: everything a kernel call takes besides the step counters and the drive samples
Bundles = namedtuple("Bundles", ["const", "state", "acc", "params", "tables", "records", "scratch", "law"])

Variant = namedtuple("Variant", [
    "unilateral",     # springs carry compression only
    "damping",        # index in DAMPERS
    "relative",       # dampers on the relative velocity across each spring
    "quadrature",     # Appendix A friction as the thesis code does it (open-loop force table)
    "dashpot",        # quadrature: a free-vibration dashpot is present
    "est_abs",        # lock-in estimator of each layer's amplitude
    "est_rel",        # lock-in estimator of each spring's relative amplitude
    "energy",         # energy bookkeeping (work, dissipation, kinetic and elastic energy)
    "container",      # absolute dampers act on the velocity relative to the container (floor and walls)
    "wall",           # each layer held to the container by a spring (sim.model.wall)
    "slip",           # the wall's spring in series with a slider that slips at its capacity (a Jenkins wall)
    "law",            # str, the consolidation law (its phases: the Law handed to the kernel factory)
])

#: damper kinds; the kernel compares ``variant.damping`` with these indices
DAMPERS = ("none", "viscous", "friction", "coulomb", "modal")
NONE, VISCOUS, FRICTION, COULOMB, MODAL = range(len(DAMPERS))




def packed(cls, n):
    """One contiguous zero block of shape (len(fields), n) and the ``cls`` of its row views."""
    block = np.zeros((len(cls._fields), n))
    return block, cls(*block)


def scratch(n):
    """Work arrays for a chain of n layers."""
    return Scratch(*np.zeros((len(Scratch._fields), n)))
