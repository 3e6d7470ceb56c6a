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
* its kernel phases, jitted and inlined into the kernel (numba closes over them):
  ``pre(b, i, dn) -> dq`` before spring i's force (a closure increment it has
  applied to ``b.state.closure[i]``), ``post(b, i, dq, f)`` after it, ``after(b,
  step, dn, V)`` once per step after the drift (``step``: the global step index),
  ``fold(b)`` before every record and at the end of a chunk;
* their numpy twins for the reference: ``ref_pre(b, dn) -> dq`` (array),
  ``ref_post(b, dq, f)``, ``ref_after(b, step, dn, V, z_next)``, ``ref_fold(b)``;
* ``closes``: the springs subtract ``state.closure`` (else it stays 0 and is not
  read); ``amplitude``: the law reads each layer's lock-in amplitude
  ``state.amp`` (the kernel then runs that estimator);
* ``keys``: scene keys it adds to the schema, ``{section: {name: Key}}`` (the
  built-in laws' keys are in :mod:`sim.scene.schema` already).

:func:`register` adds a law (and its keys) to the scene schema; a new law is one
new module and one call (the built-in ones: :mod:`sim.model.laws`).
"""

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Callable

#: name -> Law
LAWS = {}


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
    total closure (None: none)."""

    const: dict = field(default_factory=dict)
    params: dict = field(default_factory=dict)
    tables: dict = field(default_factory=dict)
    state: dict = field(default_factory=dict)
    acc: dict = field(default_factory=dict)
    settlement_limit: float | None = None


@dataclass(eq=False)
class Law:
    """One consolidation law (module doc)."""

    name: str
    module: Any
    fill: Callable
    pre: Any
    post: Any
    after: Any
    fold: Any
    ref_pre: Callable
    ref_post: Callable
    ref_after: Callable
    ref_fold: Callable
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
    """A :class:`Law` from a module that defines the names of the module doc."""
    names = ("fill", "pre", "post", "after", "fold", "ref_pre", "ref_post", "ref_after", "ref_fold")
    return Law(name=module.NAME, module=module, **{n: getattr(module, n) for n in names},
               keys=getattr(module, "KEYS", {}), **flags)


def register(law):
    """Add ``law`` to :data:`LAWS` and its name and keys to the scene schema; returns it."""
    from sim.scene import schema

    LAWS[law.name] = law
    model = schema.SCHEMA["model"]
    key = model["consolidation"]
    if law.name not in key.choices:
        model["consolidation"] = dataclasses.replace(key, choices=key.choices + (law.name,))
    for section, keys in law.keys.items():
        schema.SCHEMA.setdefault(section, {}).update(keys)
    _refresh_key_index(schema)
    return law


def _refresh_key_index(schema):
    """Keep the schema's flat index of dotted keys in step with SCHEMA."""
    schema.ALL_KEYS.clear()
    schema.ALL_KEYS.update(schema.iter_keys(schema.SCHEMA))


def law_for(name):
    """The registered law ``name`` (``model.consolidation``)."""
    return LAWS[name]
