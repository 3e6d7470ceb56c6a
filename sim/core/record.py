"""The record phase both kernels (central difference and Runge-Kutta) share: a record's values
in the order of the registries of :mod:`sim.core.observables`, and the writes into the record rows."""

from sim.core.jit import jit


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


@jit(inline="always")
def record_rows(kinds, layer, row, x, vbar, f, closure, theta):
    """Every element's per-layer values into record ``row`` at once, from arrays over the
    elements (the values of :func:`layer_values` taken on arrays): one contiguous copy per
    recorded observable."""
    values = layer_values(x, vbar, f, closure, theta)
    j = 0
    for m in range(len(values)):
        if kinds[m]:
            layer[j, row, :] = values[m]
            j += 1
