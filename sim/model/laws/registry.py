"""The registry of consolidation laws (``model.consolidation``): one module per law, one entry here.

A law is a :class:`Law`: everything about it in one place, handed to the kernel
factory (``sim.core.kernel.kernel_for``) and to the numpy reference
(``sim.core.reference.reference_for``), which compose its phases with the
contact and the damper of a scene. A law declares

* its per-layer state, scalar state, constants, parameters and tables, each a
  namedtuple class defined once at the top of its module (``State``, ``Acc``,
  ``Const``, ``Params``, ``Tables``): the kernel takes them as ``b.law``, a
  :class:`~sim.core.state.LawBundle`; its state and scalar state are packed
  blocks that checkpoints save;
* ``fill(ctx)``: those values from a scene (:class:`FillContext`), returned as a
  :class:`Filled`;
* its kernel phases, jitted and inlined into the kernel (numba closes over them), each
  a loop over the springs of its own; any may be left out (``None``): the kernel then
  compiles without it. The per-step ones take the law's packed rows, not the bundles
  (an inlined helper pays reference counting on every array it is handed, at every
  call): ``rows`` (its ``State`` block, ``rows[k, i]`` the k-th field of spring i),
  ``crows`` (its ``Const`` block), ``lp`` (its ``Params``):

  - ``pre(rows, crows, lp, closure, dn)`` before the springs' forces: the step's closure
    increments, applied to ``closure`` (``dn``: drive cycles in the step);
  - ``post(rows, crows, lp, fs, stiff)`` after them (``fs``: the springs' forces);
  - optionally their per-spring forms ``pre_at(rows, crows, lp, closure, dn, i)`` and
    ``post_at(rows, crows, lp, f, stiffness, i)`` (spring i, its force ``f``), which the
    kernel of the absolute dampers calls inside its loop over the springs (one pass over
    the layers instead of three); a law that has them has the loops too (the other kernel
    calls those), and the two must do the same arithmetic;
  - ``update(b, cycles, unilateral)`` when due, with the bundles: every ``lp.every``
    steps (``UPDATE_EVERY = "steps"``) or once per drive cycle (``"cycle"``);
  - ``fold(rows, cons)`` before every record and at the end of a chunk (``cons``: the
    running total of the energy the consolidation released, a 1-element array);
* their numpy twins for the reference, with the bundles: ``ref_pre(b, dn)``,
  ``ref_post(b, f)``, ``ref_update(b, cycles, unilateral, z_next)`` (``z_next``: the floor
  at the new positions), ``ref_fold(b)``;
* ``closes``: the springs subtract ``state.closure`` (else it stays 0 and is not
  read); ``amplitude``: the law reads each layer's lock-in amplitude
  ``state.amp`` (the kernel then runs that estimator);
* ``keys``: scene keys it adds to the schema, ``{section: {name: Key}}`` in sections the
  schema has (the built-in laws' keys are in :mod:`sim.scene.schema` already).

:func:`register` adds a law (and its keys) to the scene schema; a new law is one
new module and one call (the built-in ones: :mod:`sim.model.laws`).
"""

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Callable

#: name -> Law
LAWS = {}
#: name -> (the consolidation key before the law was registered, the keys it added per section)
_ADDED = {}


@dataclass
class FillContext:
    """What a law's ``fill`` may read: the scene, the chain, the step and the drive."""

    scene: Any
    chain: Any
    dt: float
    f_drive: float
    n: int


@dataclass
class Filled:
    """A law's values for one scene (see :class:`Law`); ``state`` and ``acc`` give initial
    values of named rows (the rest start at 0); ``settlement_limit``: m, the largest
    total closure (None: none); ``notes``: what the user should know about the law on this
    scene (added to the Simulation's warnings)."""

    const: dict = field(default_factory=dict)
    params: dict = field(default_factory=dict)
    tables: dict = field(default_factory=dict)
    state: dict = field(default_factory=dict)
    acc: dict = field(default_factory=dict)
    settlement_limit: float | None = None
    notes: list = field(default_factory=list)


@dataclass(eq=False)
class Law:
    """One consolidation law (module doc)."""

    name: str
    module: Any
    fill: Callable
    pre: Any = None
    post: Any = None
    pre_at: Any = None
    post_at: Any = None
    update: Any = None
    fold: Any = None
    ref_pre: Callable | None = None
    ref_post: Callable | None = None
    ref_update: Callable | None = None
    ref_fold: Callable | None = None
    update_every: str | None = None
    closes: bool = True
    amplitude: bool = False
    keys: dict = field(default_factory=dict)

    @property
    def key(self):
        """What the compiled kernel depends on: the law's name and module."""
        return (self.name, self.module.__name__)

    def classes(self):
        """The law's namedtuple classes (State, Acc, Const, Params, Tables)."""
        return tuple(getattr(self.module, c) for c in ("State", "Acc", "Const", "Params", "Tables"))


def updates_every(f_drive, dt, per_period):
    """Steps between updates made ``per_period`` times per drive period (1 without a drive)."""
    return max(1, int(1.0 / (per_period * f_drive * dt))) if f_drive > 0 else 1


def law_from_module(module, **flags):
    """A :class:`Law` from a module that defines the names of the module doc (``NAME``, ``fill``;
    any of the phases and their twins; ``UPDATE_EVERY`` with ``update``; ``KEYS``)."""
    names = ("pre", "post", "pre_at", "post_at", "update", "fold", "ref_pre", "ref_post", "ref_update", "ref_fold")
    law = Law(name=module.NAME, module=module, fill=module.fill, **{n: getattr(module, n, None) for n in names},
              update_every=getattr(module, "UPDATE_EVERY", None), keys=getattr(module, "KEYS", {}), **flags)
    for phase in ("pre", "post", "update", "fold"):
        if (getattr(law, phase) is None) != (getattr(law, "ref_" + phase) is None):
            raise ValueError(f"law {law.name!r}: `{phase}` and `ref_{phase}` go together (the kernel and its twin)")
    for phase in ("pre", "post"):
        if getattr(law, phase + "_at") is not None and getattr(law, phase) is None:
            raise ValueError(f"law {law.name!r}: `{phase}_at` (one spring) needs `{phase}` (the loop over them)")
    if (law.update is None) != (law.update_every is None):
        raise ValueError(f"law {law.name!r}: `update` needs UPDATE_EVERY (\"steps\" or \"cycle\") and back")
    return law


def register(law):
    """Add ``law`` to :data:`LAWS` and its name and keys to the scene schema; returns it."""
    from sim.scene import schema

    new = sorted(set(law.keys) - set(schema.SECTIONS))
    if new:
        raise ValueError(f"law {law.name!r}: its keys must go in sections of the scene schema "
                         f"({', '.join(schema.SECTIONS)}); got {', '.join(new)}")
    LAWS[law.name] = law
    model = schema.SCHEMA["model"]
    key = model["consolidation"]
    _ADDED[law.name] = (key, {section: [k for k in keys if k not in schema.SCHEMA[section]]
                              for section, keys in law.keys.items()})
    if law.name not in key.choices:
        model["consolidation"] = dataclasses.replace(key, choices=key.choices + (law.name,))
    for section, keys in law.keys.items():
        schema.SCHEMA[section].update(keys)
    _refresh_key_index(schema)
    return law


def unregister(name):
    """Take the law ``name`` out of :data:`LAWS` and the schema as :func:`register` found it."""
    from sim.scene import schema

    key, added = _ADDED.pop(name)
    LAWS.pop(name)
    schema.SCHEMA["model"]["consolidation"] = key
    for section, names in added.items():
        for k in names:
            schema.SCHEMA[section].pop(k, None)
    _refresh_key_index(schema)


def _refresh_key_index(schema):
    """Keep the schema's flat index of dotted keys in step with SCHEMA."""
    schema.ALL_KEYS.clear()
    schema.ALL_KEYS.update(schema.iter_keys(schema.SCHEMA))


def law_for(name):
    """The registered law ``name`` (``model.consolidation``)."""
    return LAWS[name]
