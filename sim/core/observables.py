"""What the time-stepping kernels record: the registries of observables, and the two functions
that compute a record's values from a kernel's quantities (the one record phase both kernels,
central difference and Runge-Kutta, share).

A per-layer observable is one entry of :data:`LAYER_OBSERVABLES` (name -> unit, in record
order) and one value in :func:`layer_values`; a scalar one is one entry of
:data:`SCALAR_OBSERVABLES` and one value in :func:`scalar_values`. The scene schema
(``run.record``), the history writer and the reader take names and units from here; a scene
records only the per-layer observables it asks for (``params.record`` flags them, in registry
order). This module is a leaf: names, units and two inlined functions, no physics.
"""

from sim.core.jit import jit

#: per-layer observables the kernel can record: name -> unit, in record order
LAYER_OBSERVABLES = {
    "displacement": "m",
    "velocity": "m/s",
    "contact_force": "Pa",
    "consolidation": "m",
    "structure_angle": "deg",
}

#: scalar record columns, in order: name -> unit
SCALAR_OBSERVABLES = {
    "settlement": "m",
    "floor_displacement": "m",
    "top_displacement": "m",
    "energy_kinetic": "J/m^2",
    "energy_elastic": "J/m^2",
    "energy_dissipated": "J/m^2",
    "work_input": "J/m^2",
}
#: the energy columns, left out of a history whose scene switches the bookkeeping off
ENERGY_OBSERVABLES = ("energy_kinetic", "energy_elastic", "energy_dissipated", "work_input")
N_SCALARS = len(SCALAR_OBSERVABLES)


@jit(inline="always")
def layer_values(x, vbar, f, closure, theta):
    """Element i's per-layer observables, in :data:`LAYER_OBSERVABLES` order: displacement,
    time-centred velocity, the force of the spring below, its closure, the structure angle."""
    return (x, vbar, f, closure, theta)


@jit(inline="always")
def scalar_values(settle, zk, top, ke, el, lost, work):
    """One scalar record, in :data:`SCALAR_OBSERVABLES` order: settlement, floor and top
    displacement, kinetic and elastic energy, energy lost (dissipated and released by
    consolidation), work of the floor."""
    return (settle, zk, top, ke, el, lost, work)


@jit(inline="always")
def record_layers(kinds, layer, row, i, x, vbar, f, closure, theta):
    """Element i's per-layer values into record ``row``: ``kinds`` flags, in registry order,
    which are recorded; the recorded ones fill the rows of ``layer`` in that order."""
    values = layer_values(x, vbar, f, closure, theta)
    j = 0
    for m in range(len(values)):
        if kinds[m]:
            layer[j, row, i] = values[m]
            j += 1


@jit(inline="always")
def record_scalars(r, settle, zk, top, ke, el, lost, work):
    """One scalar record into the row ``r``."""
    values = scalar_values(settle, zk, top, ke, el, lost, work)
    for m in range(len(values)):
        r[m] = values[m]
