"""Reference of every scene key, generated from :data:`sim.scene.schema.SCHEMA` (docs/keys.md).

``python3 -m sim.scene.reference`` prints the Markdown; ``--write [PATH]`` writes it
(default ``docs/keys.md``, run from the repository root). A test compares the
committed file with :func:`key_reference_markdown`, so a key added to the schema
without regenerating the file fails the suite. The notes at the top are fixed prose
about the model (per-unit-area chain, Sec. 4.2 and 4.5; what one layer is, Ch. 4);
the tables come from the schema alone.
"""

import argparse
import sys
from dataclasses import replace
from pathlib import Path

from sim.scene.load import _fmt_range, dump_toml
from sim.scene.schema import SCHEMA, Key

DEFAULT_PATH = Path("docs") / "keys.md"
COLUMNS = ("key", "kind", "unit", "default", "allowed", "needed when", "meaning")

TITLE = """\
# Scene keys

<!-- Generated from sim/scene/schema.py by `python3 -m sim.scene.reference --write`.
     Edit the schema (its `doc` and `needs` strings), not this file. -->

A scene is a TOML file in SI units. Start from a shipped one and edit it:

```
sim scenes                                   # the named scenes and what they are
sim scenes --show wheat-model-bin > my.toml  # the file exactly as shipped
sim scenes --show wheat-model-bin --resolved # the same with every default filled in
sim run my.toml --set layers.count=58        # any key can be overridden (TOML value)
```

Reading the tables: *kind* `float`, `int`, `str`, `bool`; `floats` is one number or a
list of numbers, `strs` a list of names, `dt` a number of seconds or `"auto"`. *allowed*:
`[a, b]` includes the end, `(a, b)` excludes it; every number must be finite. *needed
when*: the loader asks for a key only when the components the scene chooses use it;
"optional" keys may be left out (their default, if any, in the *default* column; a
default worked out from other keys is given in the *meaning*). Unknown keys are refused
with the nearest valid name.
"""

NOTES = """\
## Before you edit a scene

### Everything is per square metre of bin cross-section

The chain is the thesis' per-unit-area model (Appendix A and D): a layer's mass is
`bulk_density x layer thickness` (kg/m^2), the spring between two layers is
`2 k_A sin^2(theta)` (N/m per m^2, Eq. 4-5 and 4-14, with `k_A` =
`material.unit_area_rigidity`), the friction capacity comes from the overburden
pressure (Pa). The thesis' model neglects wall friction and moves every particle of a layer
together (Sec. 4.2, assumptions 3 and 4), so mass and stiffness both scale with the
floor area and the bin's width cancels out: natural frequencies, amplitudes and
settlement are the same for any diameter (unless `model.wall` holds the layers to the
bin's wall, whose area per layer is `pi D le`). Whole-bin values are the per-area ones times
the floor area (Sec. 4.5: `k = k_A x pi (0.15 m / 2)^2 = 11716 N/m` for the model bin).

### `bin.diameter`: where it matters and where it does not

- The thesis' layered chain (`model.wall = "none"`) does not read it: `sim run`, `sim
  steady` and `sim modes` give the same results for any diameter, and the chain's
  masses, springs and preloads do not change with it (a test checks this). A wall
  (`model.wall = "elastic"` or `"jenkins"`, sim.model.wall) reads it: each layer's wall
  spring is `4 le k_ws / D` per m^2, and the Jenkins wall's friction capacity
  `4 le mu p_h / D` with Janssen's `p_h`; the compaction law's Janssen reference stress
  reads it too.
- It matters for the DEM cross-check: the YADE scripts read `bin.diameter` from their
  own scenes (`yade_scripts/scenes/*.toml`, schema in `yade_scripts/dem_params.py`) as
  the cylinder the particles are poured into (wall radius `D / 2`), and
  `validation/yade_crosscheck.py` takes the DEM run's diameter for Janssen's wall
  pressure (hydraulic radius `R = D / 4`, Eq. 5-1).
- It matters for lateral wall pressure in general (Ch. 5: Janssen, Eq. 5-1, and the
  vibration-induced increase), where the wall carries part of the weight.

### `layers.count`: one layer is one kernel, not a mesh

In the thesis a layer is one layer of particles, one kernel diameter thick: Sec. 4.2
views the bulk "as being layers of particles" and represents two adjacent layers by
three particles (Fig. 4-1b); Sec. 4.5 measures the rigidity on a 10 mm wheat column
that, "for an equivalent kernel diameter of 5 mm", "represented approximately two
(adjacent) vibration layers"; Table 4-1 gives the 5.0 mm kernel diameter and the
292 mm depth, and Sec. 6.5 divides that depth into 60 layers. Sec. 5.3 (Hao's 1.5 m
bin) says it outright: "The grain bulk was divided into 300 layers, with each layer
having a thickness of 5 mm (assumed diameter of grain kernel)." (Ch. 8, Sec. 8.3.2,
cuts feed into 2.5 mm layers, with a stiffness calibrated for it, Eq. 8-4..8-7.)

So `layers.count` is part of the material description, not a resolution setting:
`k_A` is the rigidity of ONE contact between adjacent layers and the spring does not
depend on the layer thickness, so more layers make a softer column. For a uniform
chain the fundamental frequency is about `f1 = (1/4) sqrt(s / (bulk_density x Y0 x n))`
with `s = 2 k_A sin^2(theta)`: the model bin gives 2.0 Hz with 60 layers and 1.4 Hz
with 120; settlement changes too. Set `layers.count = fill depth / kernel diameter`
(or `layers.thickness` = the kernel diameter) and keep `k_A` measured for that
thickness; a 6 m wheat bin is about 1200 layers.

### The drive (`[excitation]`)

- `amplitude` is a displacement amplitude (half the peak-to-peak stroke). The floor
  acceleration is `amplitude x (2 pi f)^2`: 0.44 mm at 30 Hz is 15.6 m/s^2, 1.59 g.
- `applied_at = "floor"` moves the floor (a shaker table, as in the Sec. 4.4 tests);
  `"top"` prescribes the amplitude of the grain surface (Eq. 4-15, the thesis' model)
  and drives the floor with whatever motion gives it in steady state. For the same
  number the two differ about ten-fold in floor amplitude (see the README's table of
  the thesis' choices).
- `type = "steps"`: the test protocol of Sec. 4.4, a staircase of `amplitudes`, each
  held `hold` seconds after a smooth `ramp_time`, at one `frequency`.
- `type = "sweep"`: the frequency moves from `f_start` to `f_end` in `sweep_time`
  (default: the whole run) at a constant `amplitude`, then stays at `f_end`; `sweep =
  "linear"` changes it by the same number of Hz every second, `"log"` by the same ratio
  (equal time per octave, so low resonances get as much time as high ones). Use it to
  find the bin's natural frequencies: the top amplitude peaks at each of them (how
  Sec. 6.5 measured 3.5, 7 and 11 Hz). Sweep slowly compared with the damping, or the
  peaks lag and shrink.

### Damping (`model.damping` and its options)

- `"viscous"`: a dashpot per layer. Give `damping_ratio` (fraction of critical, of the
  lowest mode: 0.05 = 5 %) or `damping_coefficient` (N s/m per m^2, every layer
  alike), not both. `"modal"`: every natural mode gets `damping_ratio`.
- `"friction"` (the thesis): a dry-friction damper whose capacity is the overburden
  times `tan(friction_angle) sin(theta)` (Eq. 4-1, 4-2), turned into an equivalent
  dashpot `c = 4 C / (pi w X)` that dissipates per cycle what the slider would
  (Eq. 4-3): large when a layer barely moves, small when it vibrates strongly.
  `friction_form = "appendix-a"` uses the thesis program's force instead (top-prescribed
  sine or steps only); its `transient_damping` lets start-up and step transients die
  out without changing the steady state. `"coulomb"`: a true stick-slip element of the
  same capacity.
- `damping_reference`: `"absolute"` dampers resist each layer's own velocity (the
  thesis' diagonal matrix, Eq. 4-13); `"relative"` ones the velocity between a layer
  and the one below.
- `amplitude_window`: friction and wedge-in need each layer's vibration amplitude X;
  the simulation estimates it continuously, averaging over this many drive periods.
  Longer is smoother; shorter follows amplitude steps and sweeps more closely.

### Settlement (`model.consolidation = "wedge-in"`)

Each pair of adjacent layers closes by the difference of their vibration amplitudes
(Sec. 4.3: "compression (consolidation) between the two adjacent layers is determined
as the difference in the amplitudes of the two layers"), irreversibly: a later, weaker
vibration does not undo it. `relaxation_time` is how fast the closure approaches that
level. `closure_cap` says where the densest packing (`material.max_bulk_density`)
limits it: `"layer"`, every pair of layers separately (physical); `"column"`, only the
total settlement, as the thesis reads Figs. 4-5..4-7 (30 mm for the model bin).
`theta_relation` says how the structure angle, and with it the stiffness, follows the
settlement: `"density"` (Ch. 4: denser packing, theta toward 60 deg, stiffer),
`"contact"` (Ch. 5: the contact angle falls, softer) or `"fixed"` (the thesis program).
"""

#: one line under each section heading; a section added to the schema without an
#: entry here simply has none
SECTION_INTRO = {
    "": "Keys outside any table.",
    "bin": "The container. Only the fill depth enters the layered model (see the notes).",
    "material": "The bulk solid, per unit cross-sectional area (the material form; "
                "alternative to `[chain]`).",
    "layers": "How the fill depth is cut into layers: give exactly one of the two keys.",
    "chain": "A raw chain of masses and springs (kg, N/m) instead of `[material]`/`[layers]`, "
             "for verification problems.",
    "excitation": "The vibration applied to the bin.",
    "model": "Which physics the chain uses: contact, gravity, damping, settlement.",
    "run": "Duration, time step, what is written and how often.",
}


def _cell(text):
    return str(text).replace("|", "\\|")


def _allowed(spec: Key):
    numeric = _fmt_range(replace(spec, unit=""))
    if spec.kind in ("float", "int"):
        return numeric
    if spec.kind == "floats":
        many = f"a list of at least {spec.min_len}" if spec.min_len > 1 else "a list"
        return f"{numeric}; one value or {many}"
    if spec.kind == "dt":
        return f'`"auto"` or {numeric}'
    if spec.kind == "bool":
        return "`true`, `false`"
    names = ", ".join(f"`{c}`" for c in spec.choices)
    if spec.kind == "strs":
        return f"a list of {names}" if names else "a list of names"
    return names or "text"


def _toml(value):
    """``value`` as a scene file writes it (the loader's own TOML writer)."""
    return dump_toml({"v": value}).split(" = ", 1)[1].strip()


def _default(spec: Key):
    return "(none)" if spec.default is None else f"`{_toml(spec.default)}`"


def _needed(spec: Key):
    if spec.needs:
        return spec.needs
    return "optional" if spec.required is None else "when the chosen components use it"


def _row(dotted, spec: Key):
    cells = (f"`{dotted}`", spec.kind, spec.unit or "-", _default(spec), _allowed(spec), _needed(spec), spec.doc)
    return "| " + " | ".join(_cell(c) for c in cells) + " |"


def _table(prefix, keys):
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    lines += [_row(prefix + name, spec) for name, spec in keys]
    return lines


def key_reference_markdown(schema=SCHEMA) -> str:
    """The key reference (docs/keys.md) of ``schema``: notes, then one table per section."""
    out = [TITLE, NOTES, "## Keys\n"]
    top = [(name, spec) for name, spec in schema.items() if not isinstance(spec, dict)]
    groups = [("", top)] + [(name, list(spec.items())) for name, spec in schema.items() if isinstance(spec, dict)]
    for section, keys in groups:
        out.append(f"### {'Top level' if not section else f'[{section}]'}\n")
        if SECTION_INTRO.get(section):
            out.append(SECTION_INTRO[section] + "\n")
        out.append("\n".join(_table(f"{section}." if section else "", keys)) + "\n")
    return "\n".join(out)


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python3 -m sim.scene.reference",
                                     description="Print (or write) the scene key reference generated from the schema.")
    parser.add_argument("--write", nargs="?", const=str(DEFAULT_PATH), metavar="PATH",
                        help=f"write the reference to PATH (default {DEFAULT_PATH}) instead of printing it")
    args = parser.parse_args(argv)
    text = key_reference_markdown()
    if args.write is None:
        sys.stdout.write(text)
        return 0
    path = Path(args.write)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    print(f"wrote {path}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
