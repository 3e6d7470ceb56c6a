"""What the time-stepping kernels record: the registries of observables (names and units).

A per-layer observable is one entry of :data:`LAYER_OBSERVABLES` (name -> unit, in record
order) and one value in :func:`sim.core.record.layer_values`; a scalar one is one entry of
:data:`SCALAR_OBSERVABLES` and one value in :func:`sim.core.record.scalar_values` (the one
record phase both kernels, central difference and Runge-Kutta, share). The scene schema
(``run.record``), the history writer, reader and plots take names and units from here; a
scene records only the per-layer observables it asks for (``params.record`` flags them, in
registry order). This module is a leaf: names and units, no physics, nothing compiled.
"""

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
