"""A scene's chain, dampers and drive packed into what the time-stepping kernel takes.

:func:`assemble` turns the model (``sim.model``) into the kernel's
:class:`~sim.core.state.Variant` (the components the scene uses, compile-time
constants of its kernel) and the named bundles of :mod:`sim.core.state`. Only what
the variant uses is filled: a scene without wedge-in has no stiffness table, one
without modal damping no dense operators, and so on.
"""

import math
from dataclasses import dataclass

import numpy as np

from sim.core.friction import FORM_APPENDIX_A, FORM_EQ_4_3
from sim.core.observables import LAYER_OBSERVABLES
from sim.core.state import DAMPERS, Acc, Const, LawBundle, Params, State, Tables, Variant, packed, scratch
from sim.errors import SceneError
from sim.model.damping import modal_operators
from sim.model.laws import FillContext, law_for
from sim.model.laws.registry import updates_every
from sim.model.laws.compaction import compaction_strain  # noqa: F401  (its former home)
from sim.model.drive import is_quadrature, quadrature_table


@dataclass
class Assembly:
    """variant : Variant; const, state, acc : bundles with their packed blocks ``*_block``;
    params : Params; tables : Tables; scratch : Scratch; settlement_limit : m or None; notes : the law's
    warnings about the scene (sim.model.laws.Filled.notes);
    law : the consolidation law (sim.model.laws.Law); law_bundle : its LawBundle, whose
    state and acc are the packed blocks ``law_blocks``."""

    variant: Variant
    const: Const
    state: State
    state_block: np.ndarray
    acc: Acc
    acc_block: np.ndarray
    params: Params
    tables: Tables
    scratch: object
    settlement_limit: float | None
    notes: list
    law: object
    law_bundle: LawBundle
    law_blocks: tuple


def _variant(scene, chain, damping, quadrature, law):
    m = scene.section("model")
    friction_abs = damping.kind == "friction" and not damping.relative
    transient = quadrature and scene.get("excitation.type") != "none" and m["transient_damping"] > 0.0
    return Variant(
        unilateral=m["contact"] == "unilateral",
        damping=DAMPERS.index(damping.kind),
        relative=damping.relative,
        quadrature=quadrature,
        dashpot=transient,
        est_abs=law.amplitude or friction_abs or quadrature,
        est_rel=damping.kind == "friction" and damping.relative,
        energy=scene.get("run.energy", True),
        container=damping.container and damping.kind != "none",
        wall=chain.ground is not None,
        slip=chain.wall_capacity is not None,
        law=law.name,
    )


#: largest static compression of a spring, in thicknesses of its layer, of a chain in its physical
#: range (:func:`check_static_compression`): at 1 the overburden would squeeze a layer to nothing;
#: the shipped scenes reach 0.2-0.5 (hao-bin, 300 layers of 5 mm under 1.5 m of grain: 2.6)
STATIC_STRAIN_MAX = 10.0
#: a layer thinner than this (m) is not a layer of grains (the finest powders' particles are about 1e-6 m):
#: a static compression out of range is then blamed on the layering, not on the stiffness
THIN_LAYER = 1e-6


def check_static_compression(scene, chain):
    """SceneError naming the stiffness key when the overburden would compress a spring far beyond its layer.

    The chain vibrates about its static state, in which each spring carries its preload P
    with a compression P / s. A stiffness for which that compression exceeds
    :data:`STATIC_STRAIN_MAX` layer thicknesses is outside any physical range (the
    layers would pass through each other many times over), and the round-off of the
    preloaded springs would then swamp any drive (``check_resolution``, which would
    blame the amplitude): k_A = 1e-30 compresses the model bin's bottom spring by 1e33 m.
    Raw [chain] scenes have no layer thickness and are not checked.
    """
    if chain.thickness is None or not np.any(chain.preload > 0.0):
        return
    strain = chain.preload / (chain.stiffness * chain.thickness)
    i = int(np.argmax(strain))
    if strain[i] <= STATIC_STRAIN_MAX:
        return
    h = float(chain.thickness[i])
    if h < THIN_LAYER and scene.get("layers.count") is not None:
        # the layering, not the stiffness, is what is out of range: the strain goes as 1 / h
        count = int(scene.get("layers.count"))
        fewest = max(1, int(count * STATIC_STRAIN_MAX / strain[i]))
        raise SceneError(f"`layers.count` = {count} over the fill of `bin.height` = {scene.get('bin.height'):g} m makes "
                         f"layers of {h:.3g} m, thinner than any layer of grains: the overburden "
                         f"({chain.preload[i]:.4g} {chain.force_unit}) would compress the spring below layer {i} "
                         f"(top = 0) {strain[i]:.3g} times its layer's thickness, where at most "
                         f"{STATIC_STRAIN_MAX:g} is meaningful; use at most {fewest} layers (a layer is about a "
                         "grain diameter: wheat 5 mm)", key="layers.count", source=scene.source)
    k_a = scene.get("material.unit_area_rigidity")
    key = "material.unit_area_rigidity" if k_a is not None else "dem.young"
    given = f"{k_a:g} N/m per m^2" if k_a is not None else f"{scene.get('dem.young'):g} Pa"
    need = (f"; give at least {k_a * strain[i] / STATIC_STRAIN_MAX:.2g} N/m per m^2 (wheat: 6.63e5)"
            if k_a is not None else "")
    raise SceneError(f"`{key}` = {given} is outside its physical range: the overburden ({chain.preload[i]:.4g} "
                     f"{chain.force_unit}) would compress the spring below layer {i} (top = 0) by "
                     f"{chain.preload[i] / chain.stiffness[i]:.3g} m, {strain[i]:.3g} times its layer's thickness "
                     f"({chain.thickness[i]:.3g} m), where at most {STATIC_STRAIN_MAX:g} is meaningful{need}",
                     key=key, source=scene.source)


#: largest relative error of the response that the round-off of the spring forces may cause
#: (:func:`check_resolution`)
RESOLUTION_RTOL = 1e-2


def check_resolution(scene, chain, excitation):
    """SceneError for a drive too small for the spring forces to resolve.

    Each spring force is ``preload + s (gap - closure)``: with gravity it carries the
    static preload P to float64 precision, so a motion below ``eps P / s`` (5.6e-19 m
    at the floor of the model bin) is lost in the round-off and the layers do not move
    at all (a floor amplitude of 1e-30 m gave exactly zero response, the steady state
    5.5e-31 m). The relative error of the response is about ``eps max(P / s) / A``
    for the smallest nonzero floor amplitude A; above :data:`RESOLUTION_RTOL` the run is
    refused. An amplitude of exactly zero is exact (nothing moves); without gravity
    there is no preload.
    """
    levels = np.abs(excitation.levels)
    levels = levels[levels > 0.0]
    if levels.size == 0 or not np.any(chain.preload > 0.0):
        return
    a = float(np.min(levels))
    i = int(np.argmax(chain.preload / chain.stiffness))
    grain = float(np.finfo(float).eps * chain.preload[i] / chain.stiffness[i])
    if grain / a <= RESOLUTION_RTOL:
        return
    ex = scene.section("excitation")
    key = next((f"excitation.{k}" for k in ("amplitudes", "gamma", "amplitude") if k in ex), "excitation.amplitude")
    raise SceneError(f"`{key}` gives a floor amplitude of {a:.3g} m, below what the spring forces resolve: they "
                     f"carry the static preload (up to {chain.preload[i]:.4g} {chain.force_unit}) to float64 "
                     f"precision, a displacement of {grain:.2g} m (eps P / s), so the response would be off by "
                     f"about {grain / a:.2g} of itself (more than {RESOLUTION_RTOL:g}); use a floor amplitude of "
                     f"at least {grain / RESOLUTION_RTOL:.2g} m, or `model.gravity = false` (no preload: the "
                     "response of a linear chain is then proportional to the amplitude)", key=key,
                     source=scene.source)


def assemble(scene, chain, damping, excitation, dt, rec_every):
    """The kernel's variant and bundles for a scene (see the module doc)."""
    check_static_compression(scene, chain)
    check_resolution(scene, chain, excitation)
    m = scene.section("model")
    n = chain.n
    quadrature = is_quadrature(damping)
    law = law_for(m["consolidation"])
    variant = _variant(scene, chain, damping, quadrature, law)
    const_block, const = packed(Const, n)
    const.mass[:] = chain.mass
    const.invm[:] = 1.0 / chain.mass
    const.weight[:] = chain.weight
    const.preload[:] = chain.preload
    if chain.ground is not None:
        const.ground[:] = chain.ground
    if chain.wall_capacity is not None:
        const.wcap[:] = chain.wall_capacity
    if damping.kind in ("friction", "coulomb"):
        const.capacity[:] = damping.capacity
        const.cap[:] = damping.cap
    state_block, state = packed(State, n)
    state.stiff[:] = chain.stiffness
    f_drive = excitation.max_frequency
    if damping.kind == "friction" and not quadrature:
        # at rest (zero amplitude) until the first estimate: the capped coefficient
        state.coef[:] = damping.equivalent(np.zeros(n), 2.0 * math.pi * max(f_drive, 1e-9))
    if damping.kind == "viscous":
        state.coef[:] = damping.coefficient
    if variant.dashpot:
        # free-vibration dashpot of the quadrature model (sim.model.drive.quadrature_table)
        state.coef[:] = 2.0 * m["transient_damping"] * 2.0 * math.pi * excitation.frequency * chain.mass
    if chain.theta is not None:
        state.theta[:] = chain.theta
    none2 = np.zeros((0, 0))
    modal_a = modal_b = none2
    if damping.kind == "modal":
        modal_a, modal_b = (np.ascontiguousarray(a) for a in modal_operators(chain, damping.ratio, dt))
    quad = (none2, none2, none2)
    if quadrature:
        quad = quadrature_table(chain, damping, excitation, scene.source)
    params = Params(dt=float(dt), rec_every=int(rec_every), window=float(m["amplitude_window"]),
                    est_every=updates_every(f_drive, dt, 25.0),
                    friction_form=FORM_APPENDIX_A if damping.form == "appendix-a" else FORM_EQ_4_3,
                    record=tuple(name in scene.get("run.record", ()) for name in LAYER_OBSERVABLES))
    tables = Tables(modal_a, modal_b, *quad)
    acc_block, acc = packed(Acc, 1)
    filled = law.fill(FillContext(scene, chain, float(dt), f_drive, n))
    bundle, blocks = law_bundle(law, filled, n)
    return Assembly(variant, const, state, state_block, acc, acc_block, params, tables, scratch(n),
                    filled.settlement_limit, list(filled.notes), law, bundle, blocks)


def law_bundle(law, filled, n):
    """The law's :class:`LawBundle` from its ``fill`` (state, acc and constants packed), and the
    state and acc blocks (what checkpoints save)."""
    state_cls, acc_cls, const_cls, params_cls, tables_cls = law.classes()
    state_block, state = packed(state_cls, n)
    acc_block, acc = packed(acc_cls, 1)
    const_block, const = packed(const_cls, n)
    for rows, values in ((state, filled.state), (acc, filled.acc), (const, filled.const)):
        for name, value in values.items():
            getattr(rows, name)[:] = value
    tables = tables_cls(**{k: np.ascontiguousarray(v, dtype=float) for k, v in filled.tables.items()})
    bundle = LawBundle(state, acc, const, params_cls(**filled.params), tables, state_block, const_block)
    return bundle, (state_block, acc_block)
