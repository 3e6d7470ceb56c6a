"""Load, override (``--set``), validate and resolve scenes.

``load_scene(ref, overrides)`` accepts a named scene (``sim scenes`` lists them) or a
path to a ``.toml`` file. Every value is checked against :data:`SCHEMA`; the result
is a :class:`Scene` holding the resolved dictionary (defaults filled in) and its
TOML text, which is what a history stores.
"""

import difflib
import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from sim.errors import SceneError, SceneNotFoundError, UnknownKeyError
from sim.scene.schema import ALL_KEYS, SCHEMA, SECTIONS, Key

_SCENE_PACKAGE = "sim.scene.scenes"


@dataclass
class Scene:
    """A validated scene.

    data : dict  the resolved scene (defaults filled in), nested by section
    source : str  named scene or file the scene came from
    overrides : list of str  the ``--set`` expressions applied
    """

    data: dict
    source: str
    overrides: tuple = ()

    @property
    def name(self):
        return self.data.get("name", "unnamed")

    def get(self, dotted, default=None):
        node = self.data
        for part in dotted.split("."):
            if not isinstance(node, dict) or part not in node:
                return default
            node = node[part]
        return node

    def section(self, name):
        return self.data.get(name, {})

    def to_toml(self):
        return dump_toml(self.data)


def named_scenes():
    """Names of the scenes shipped inside the package -> short description."""
    out = {}
    for entry in sorted(resources.files(_SCENE_PACKAGE).iterdir(), key=lambda p: p.name):
        if entry.name.endswith(".toml"):
            data = tomllib.loads(entry.read_text())
            out[entry.name[:-5]] = data.get("description", "")
    return out


def _read_source(ref):
    """Return (toml text, source label) for a scene name or path."""
    path = Path(ref)
    if ref.endswith(".toml") or path.exists():
        if path.is_dir():
            raise SceneError("is a directory, not a scene file", source=str(ref))
        try:
            data = path.read_bytes()
        except OSError as exc:
            kind = SceneNotFoundError if isinstance(exc, FileNotFoundError) else SceneError
            raise kind(f"cannot read scene file: {exc.strerror}", source=str(ref)) from None
        if data.startswith(b"\x89HDF"):
            raise SceneError("is an HDF5 history, not a scene (TOML); `sim info` reads it, "
                             "`sim run --resume` continues it", source=str(ref))
        try:
            return data.decode("utf-8"), str(ref)
        except UnicodeDecodeError as exc:
            raise SceneError(f"is not a text (TOML) scene file: byte {exc.start} is not UTF-8",
                             source=str(ref)) from None
    res = resources.files(_SCENE_PACKAGE) / f"{ref}.toml"
    if res.is_file():
        return res.read_text(), ref
    names = list(named_scenes())
    near = difflib.get_close_matches(ref, names, n=1)
    hint = f"; did you mean `{near[0]}`?" if near else f"; named scenes: {', '.join(names)}"
    raise SceneNotFoundError(f"no scene file or named scene `{ref}`{hint}")


def parse_override(expr):
    """Split ``dotted.key=value``; the value is TOML (a bare word is taken as a string)."""
    if "=" not in expr:
        raise SceneError(f"--set expects dotted.key=value, got `{expr}`")
    key, raw = expr.split("=", 1)
    key = key.strip()
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return key, value


def _nearest(name, candidates):
    near = difflib.get_close_matches(name, candidates, n=1, cutoff=0.5)
    return f"; did you mean `{near[0]}`?" if near else ""


def _set_dotted(data, key, value, source):
    parts = key.split(".")
    if key not in ALL_KEYS:
        raise UnknownKeyError(f"unknown key `{key}`{_nearest(key, list(ALL_KEYS))}", key=key, source=source)
    node = data
    for part in parts[:-1]:
        node = node.setdefault(part, {})
    node[parts[-1]] = value


def _fmt_range(spec):
    lo = "(" if spec.lo_open else "["
    hi = ")" if spec.hi_open else "]"
    a = "-inf" if spec.lo is None else f"{spec.lo:g}"
    b = "inf" if spec.hi is None else f"{spec.hi:g}"
    unit = f" {spec.unit}" if spec.unit and spec.unit not in ("periods",) else ""
    return f"{lo}{a}, {b}{hi}{unit}"


def _check_number(key, spec, value, source):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SceneError(f"`{key}` must be a number, got {value!r}", key=key, source=source)
    if spec.kind == "int" and not (isinstance(value, int) or float(value).is_integer()):
        raise SceneError(f"`{key}` must be an integer, got {value!r}", key=key, source=source)
    if not math.isfinite(value):
        raise SceneError(f"`{key}` must be finite, got {value}", key=key, source=source)
    bad = (
        (spec.lo is not None and (value < spec.lo or (spec.lo_open and value == spec.lo)))
        or (spec.hi is not None and (value > spec.hi or (spec.hi_open and value == spec.hi)))
    )
    if bad:
        raise SceneError(f"`{key}` must be in {_fmt_range(spec)}, got {value:g}", key=key, source=source)
    return int(value) if spec.kind == "int" else float(value)


def _check_value(key, spec: Key, value, source):
    kind = spec.kind
    if kind in ("float", "int"):
        return _check_number(key, spec, value, source)
    if kind == "dt":
        if value == "auto":
            return value
        if isinstance(value, str):
            raise SceneError(f'`{key}` must be "auto" or a number of seconds, got {value!r}', key=key, source=source)
        return _check_number(key, spec, value, source)
    if kind == "floats":
        values = value if isinstance(value, list) else [value]
        if len(values) < max(spec.min_len, 1):
            raise SceneError(f"`{key}` must hold at least {max(spec.min_len, 1)} value(s), got none",
                             key=key, source=source)
        checked = [_check_number(f"{key}[{i}]", spec, v, source) for i, v in enumerate(values)]
        return checked if isinstance(value, list) else checked[0]
    if kind == "bool":
        if not isinstance(value, bool):
            raise SceneError(f"`{key}` must be true or false, got {value!r}", key=key, source=source)
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise SceneError(f"`{key}` must be a string, got {value!r}", key=key, source=source)
        if spec.choices and value not in spec.choices:
            raise SceneError(f"`{key}` must be one of {', '.join(spec.choices)}; got `{value}`"
                             f"{_nearest(value, spec.choices)}", key=key, source=source)
        return value
    if kind == "strs":
        values = value if isinstance(value, list) else [value]
        for v in values:
            if not isinstance(v, str) or (spec.choices and v not in spec.choices):
                raise SceneError(f"`{key}` entries must be among {', '.join(spec.choices)}; got {v!r}"
                                 f"{_nearest(str(v), spec.choices)}", key=key, source=source)
        return list(dict.fromkeys(values))
    raise AssertionError(kind)  # schema bug, not user input


def validate(raw, source):
    """Check a raw scene dict; return the resolved dict (defaults filled in)."""
    out = {}
    ex = raw.get("excitation")
    if isinstance(ex, dict) and isinstance(ex.get("amplitude"), list) and len(ex["amplitude"]) == 1:
        ex = dict(ex, amplitude=ex["amplitude"][0])  # a YADE scene's one-step list of amplitudes
        raw = dict(raw, excitation=ex)
    for name, value in raw.items():
        spec = SCHEMA.get(name)
        if spec is None:
            cands = list(SCHEMA) + list(ALL_KEYS)
            raise UnknownKeyError(f"unknown key `{name}`{_nearest(name, cands)}", key=name, source=source)
        if isinstance(spec, dict):
            if not isinstance(value, dict):
                raise SceneError(f"`{name}` must be a table [{name}]", key=name, source=source)
            sect = out.setdefault(name, {})
            for key, v in value.items():
                dotted = f"{name}.{key}"
                if key not in spec:
                    raise UnknownKeyError(f"unknown key `{dotted}`{_nearest(key, list(spec))}", key=dotted,
                                          source=source)
                sect[key] = _check_value(dotted, spec[key], v, source)
        else:
            out[name] = _check_value(name, spec, value, source)
    # defaults, only for sections in use (plus the always-present model/run/excitation)
    for sect in ("excitation", "model", "run"):
        out.setdefault(sect, {})
    _implied(out, source)
    for dotted, spec in ALL_KEYS.items():
        sect, _, key = dotted.partition(".")
        if key and sect in out and key not in out[sect] and spec.default is not None:
            d = spec.default
            out[sect][key] = list(d) if isinstance(d, tuple) else d
    for dotted, spec in ALL_KEYS.items():
        if spec.required is not None and spec.required(out):
            sect, _, key = dotted.partition(".")
            present = (sect in out and key in out[sect]) if key else sect in out
            if not present:
                raise SceneError(f"missing required key `{dotted}` ({spec.doc})", key=dotted, source=source)
    _cross_checks(out, source)
    return out


def _implied(s, source):
    """Values that other keys imply, filled before the schema's defaults.

    * a YADE scene's sine: ``excitation.type`` defaults to "sine" when a frequency
      and an amplitude or gamma are given; gamma gives amplitude = gamma g / w^2;
    * ``model.consolidation = "compaction"``: the model options the calibration used
      (:data:`sim.model.compaction.IMPLIED_MODEL`, contact dashpots of restitution
      ``dem.en``, and for a DEM twin the wall :data:`sim.model.compaction.TWIN_WALL`) and the
      ``[compaction]`` table with its calibrated defaults;
    * a DEM twin (``[dem]``): YADE's defaults of the [dem] keys the chain uses, the
      bulk density from the poured solid fraction, one layer per particle diameter.
    """
    ex, m = s["excitation"], s["model"]
    if "dem" in s and "chain" not in s:
        _implied_yade_defaults(s)
    _implied_sine(ex, m, source)
    if m.get("consolidation") == "compaction":
        _implied_compaction(s, m)
    if "dem" in s and "chain" not in s:
        _implied_twin(s)


def _implied_yade_defaults(s):
    """A DEM twin's keys that the YADE scripts default (bin, material, frequency)."""
    from sim.model import twin

    for dotted, value in twin.YADE_DEFAULTS.items():
        sect, _, key = dotted.partition(".")
        s.setdefault(sect, {}).setdefault(key, value)


def _implied_sine(ex, m, source):
    """A YADE scene's sine: ``excitation.gamma`` -> amplitude = gamma g / w^2, the type "sine"."""
    if "gamma" in ex:
        if not isinstance(ex["gamma"], list):
            ex["gamma"] = [ex["gamma"]]
        if "amplitude" in ex:
            raise SceneError("give one of `excitation.amplitude` and `excitation.gamma`, not both",
                             key="excitation.gamma", source=source)
        if len(ex["gamma"]) != 1:
            raise SceneError(f"`excitation.gamma`: the layered model takes one value (a staircase is "
                             f'excitation.type = "steps" with amplitudes), got {len(ex["gamma"])}',
                             key="excitation.gamma", source=source)
        if "frequency" not in ex:
            raise SceneError("`excitation.gamma` needs `excitation.frequency`", key="excitation.frequency",
                             source=source)
        ex["amplitude"] = ex.pop("gamma")[0] * m.get("g", 9.81) / (2.0 * math.pi * ex["frequency"]) ** 2
    if "type" not in ex and "frequency" in ex and "amplitude" in ex:
        ex["type"] = "sine"


def _implied_compaction(s, m):
    """``consolidation = "compaction"``: the calibration's model options and ``[compaction]`` defaults."""
    from sim.model import compaction as cp
    from sim.model import twin

    for key, value in cp.IMPLIED_MODEL.items():
        m.setdefault(key, value)
    if "dem" in s and "chain" not in s and "diameter" in s.get("bin", {}):
        m.setdefault("wall", cp.TWIN_WALL)  # a DEM twin: the calibration's wall (sim.model.compaction.TWIN_WALL)
    if (m["damping"] == "viscous" and m["damping_reference"] == "relative"
            and not {"damping_ratio", "damping_coefficient", "restitution"} & set(m)):
        m["restitution"] = s.get("dem", {}).get("en", cp.DEFAULT_RESTITUTION)
    comp = s.setdefault("compaction", {})
    for key, value in cp.CALIBRATION.items():
        comp.setdefault(key, value)
    if "max_strain" not in comp and "max_bulk_density" not in s.get("material", {}):
        mat = s.get("material", {})
        comp.setdefault("densest_fraction", float(cp.densest_fraction(
            mat.get("friction_angle", twin.YADE_DEFAULTS["material.friction_angle"]),
            s.get("dem", {}).get("en", cp.DEFAULT_RESTITUTION))))


def _implied_twin(s):
    """A DEM twin: the [dem] defaults, the bulk density of the poured bed, one layer per diameter."""
    from sim.model import twin

    dem = s["dem"]
    for key, value in twin.DEM_DEFAULTS.items():
        dem.setdefault(key, value)
    mat = s.setdefault("material", {})
    if "bulk_density" not in mat and "particle_density" in mat:
        phi = mat.get("solid_fraction", twin.TWIN_SOLID_FRACTION)
        if "diameter" in s.get("bin", {}) and "height" in s.get("bin", {}):
            phi = twin.twin_fill(s)[1]  # the poured bed's overall fraction: it carries the true weight
        mat["bulk_density"] = mat["particle_density"] * phi
    if "layers" not in s:
        s["layers"] = {"thickness": dem["particle_diameter"]}


def _check_measured_fill(s, source):
    """A twin's measured fill must agree with its sphere count (sim.model.twin.twin_fill)."""
    from sim.model import twin

    dem = s.get("dem", {})
    if "measured_fill" not in dem or "diameter" not in s.get("bin", {}):
        return
    lo, hi = twin.MEASURED_FRACTION_RANGE
    fill, phi = twin.twin_fill(s)
    if not lo <= phi <= hi:
        solid = phi * fill
        raise SceneError(f"`dem.measured_fill` must be in [{solid / hi * 1e3:.4g}, {solid / lo * 1e3:.4g}] mm for "
                         f"{twin.twin_count(s)} spheres in this bin (an overall solid fraction of {lo:g}-{hi:g}), got "
                         f"{fill * 1e3:.4g} mm (fraction {phi:.3f})", key="dem.measured_fill", source=source)


def _cross_checks(s, source):
    """Constraints between keys (in this order: the first broken one is the error)."""
    _check_measured_fill(s, source)
    _check_bed(s, source)
    _check_chain(s, source)
    _check_model(s, source)
    _check_drive(s, source)


def _check_bed(s, source):
    """[chain] or [material]/[layers]; the densities in order; one of the layers' count and thickness."""
    if "chain" in s and ("material" in s or "layers" in s):
        raise SceneError("a scene has either [chain] (raw masses and stiffnesses) or [material]/[layers], not both",
                         key="chain", source=source)
    mat = s.get("material", {})
    if "bulk_density" in mat and "particle_density" in mat and mat["bulk_density"] >= mat["particle_density"]:
        raise SceneError(f"`material.bulk_density` must be below `material.particle_density` "
                         f"({mat['particle_density']:g} kg/m^3), got {mat['bulk_density']:g}",
                         key="material.bulk_density", source=source)
    if "max_bulk_density" in mat:
        lo, hi = mat.get("bulk_density", 0.0), mat.get("particle_density", math.inf)
        if not lo < mat["max_bulk_density"] < hi:
            raise SceneError(f"`material.max_bulk_density` must be in ({lo:g}, {hi:g}) kg/m^3, "
                             f"got {mat['max_bulk_density']:g}", key="material.max_bulk_density", source=source)
    lay = s.get("layers", {})
    if "material" in s or "layers" in s:
        if ("count" in lay) == ("thickness" in lay):
            raise SceneError("give exactly one of `layers.count` and `layers.thickness`", key="layers.count",
                             source=source)
        if "thickness" in lay and lay["thickness"] > s["bin"]["height"]:
            raise SceneError(f"`layers.thickness` must be at most `bin.height` ({s['bin']['height']:g} m), "
                             f"got {lay['thickness']:g}", key="layers.thickness", source=source)


def _check_chain(s, source):
    """A raw [chain]: its lists of one length, its count."""
    ch = s.get("chain", {})
    if ch:
        lens = {len(v) for v in (ch["mass"], ch["stiffness"]) if isinstance(v, list)}
        if len(lens) > 1:
            raise SceneError("`chain.mass` and `chain.stiffness` lists must have the same length",
                             key="chain.mass", source=source)
        if lens and "count" in ch and ch["count"] not in lens:
            raise SceneError(f"`chain.count` must match the list length {lens.pop()}, got {ch['count']}",
                             key="chain.count", source=source)
        if not lens and "count" not in ch:
            raise SceneError("`chain.count` is required when mass and stiffness are single values",
                             key="chain.count", source=source)


def _check_wall(s, source):
    """The wall spring (sim.model.wall) needs the bin's diameter and the leapfrog kernels."""
    m = s["model"]
    if m.get("wall", "none") == "none":
        return
    wall = m["wall"]
    if "chain" in s:
        raise SceneError(f'`model.wall` = "{wall}" needs [material] and [bin] (the wall area per layer), not a raw '
                         "[chain]", key="model.wall", source=source)
    if "diameter" not in s.get("bin", {}):
        raise SceneError(f'`model.wall` = "{wall}" needs `bin.diameter` (each layer\'s wall area is pi D le)',
                         key="bin.diameter", source=source)
    if s["run"]["integrator"] != "central-difference":
        raise SceneError(f'`model.wall` = "{wall}" is stepped by run.integrator = "central-difference" only, got '
                         f'"{s["run"]["integrator"]}"', key="run.integrator", source=source)


def _check_model(s, source):
    """The [model] options that need or exclude each other (dampers, integrator, consolidation)."""
    m = s["model"]
    if m["damping"] == "viscous" and sum(k in m for k in ("damping_ratio", "damping_coefficient",
                                                           "restitution")) != 1:
        raise SceneError("damping = \"viscous\" needs exactly one of `model.damping_ratio`, "
                         "`model.damping_coefficient` and `model.restitution`", key="model.damping_ratio",
                         source=source)
    if "restitution" in m and m["damping_reference"] != "relative":
        raise SceneError('`model.restitution` sets contact dashpots between layers: it needs damping_reference = '
                         f'"relative", got "{m["damping_reference"]}"', key="model.restitution", source=source)
    if m["damping_reference"] == "container" and m["damping"] not in ("none", "viscous", "friction"):
        raise SceneError(f'damping_reference = "container" applies to viscous and friction dampers, got damping = '
                         f'"{m["damping"]}"', key="model.damping_reference", source=source)
    _check_wall(s, source)
    integrator = s["run"]["integrator"]
    if integrator != "central-difference":
        rough = [f"{k} = \"{m[k]}\"" for k, smooth in (("contact", ("linear",)), ("damping", ("none", "viscous")),
                                                      ("consolidation", ("none",))) if m[k] not in smooth]
        if rough:
            raise SceneError(f'run.integrator = "{integrator}" needs a smooth scene (contact = "linear", damping '
                             f'"none" or "viscous", consolidation = "none"), got {", ".join(rough)}: a '
                             "high-order scheme is no better than first or second order across the kinks of "
                             'contact, friction and closure; use integrator = "central-difference"',
                             key="run.integrator", source=source)
    if m["consolidation"] == "compaction" and not m["gravity"]:
        raise SceneError("compaction needs gravity (its stress ratio is taken against the static stress)",
                         key="model.gravity", source=source)
    if m["damping"] == "modal" and "damping_ratio" not in m:
        raise SceneError('damping = "modal" needs `model.damping_ratio`', key="model.damping_ratio", source=source)
    if m["damping"] in ("friction", "coulomb") and "chain" in s:
        raise SceneError(f'damping = "{m["damping"]}" needs [material] (friction capacity from the overburden); '
                         "a raw [chain] has none", key="model.damping", source=source)
    if m["damping"] == "friction" and m["friction_form"] == "appendix-a" and m["damping_reference"] == "relative":
        raise SceneError('friction_form = "appendix-a" is the thesis code\'s diagonal (absolute) damper; '
                         'use damping_reference = "absolute" or friction_form = "eq-4-3"',
                         key="model.friction_form", source=source)
    if m["consolidation"] != "none":
        if "chain" in s:
            raise SceneError("consolidation needs [material] and [layers], not a raw [chain]",
                             key="model.consolidation", source=source)
        if s["excitation"]["type"] == "none":
            raise SceneError("consolidation needs an excitation (its closure follows the vibration amplitude)",
                             key="model.consolidation", source=source)


def _check_drive(s, source):
    """The excitation's steps and boundary, the recording against the run."""
    m = s["model"]
    ex = s["excitation"]
    if ex["type"] == "steps" and isinstance(ex["hold"], list) and len(ex["hold"]) not in (1, len(ex["amplitudes"])):
        raise SceneError(f"`excitation.hold` must hold one value or one per amplitude ({len(ex['amplitudes'])}), "
                         f"got {len(ex['hold'])}", key="excitation.hold", source=source)
    if ex["type"] == "none" and ex["applied_at"] == "top":
        raise SceneError('`excitation.applied_at = "top"` needs an excitation type', key="excitation.applied_at",
                         source=source)
    run = s["run"]
    if run["record_interval"] > run["duration"]:
        raise SceneError(f"`run.record_interval` must be at most `run.duration` ({run['duration']:g} s), "
                         f"got {run['record_interval']:g}", key="run.record_interval", source=source)
    for name in run["record"]:
        if name in ("consolidation", "structure_angle") and m["consolidation"] == "none":
            raise SceneError(f'`run.record` asks for `{name}` but `model.consolidation` is "none"',
                             key="run.record", source=source)


def load_scene(ref=None, overrides=()):
    """Load a scene by name or path, apply ``--set`` overrides, validate.

    Parameters
    ----------
    ref : str or None  named scene or path to a .toml file (None: ``wheat-model-bin``)
    overrides : sequence of str  ``dotted.key=value`` (value in TOML syntax)

    Raises
    ------
    SceneError  with the file, the key, the allowed range and the value received
    """
    text, source = read_scene_text(ref)
    return scene_from_text(text, source, overrides)


def read_scene_text(ref=None):
    """(TOML text, source) of a named scene or a file, named after it when it has no ``name``."""
    ref = ref or "wheat-model-bin"
    text, source = _read_source(ref)
    if "name" not in tomllib.loads(text) if _valid_toml(text) else False:
        text = f'name = "{Path(source).stem if source.endswith(".toml") else source}"\n' + text
    return text, source


def _valid_toml(text):
    try:
        tomllib.loads(text)
        return True
    except tomllib.TOMLDecodeError:
        return False


def scene_from_text(text, source, overrides=()):
    """Validate a scene given as TOML text (e.g. the copy stored in a history)."""
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"not valid TOML: {exc}", source=source) from None
    for expr in overrides:
        key, value = parse_override(expr)
        _set_dotted(raw, key, value, source)
    raw.setdefault("name", "unnamed")
    return Scene(validate(raw, source), source, tuple(overrides))


def scene_from_dict(raw, source="<dict>"):
    """Validate a scene given as a dictionary (tests, scripts)."""
    raw = dict(raw)
    raw.setdefault("name", "unnamed")
    return Scene(validate(raw, source), source)


def toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("nan" if math.isnan(v) else ("inf" if v > 0 else "-inf"))
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise TypeError(type(v))


_toml_value = toml_value  # the former private name


def dump_toml(data):
    """Write a resolved scene dict as TOML text (round-trips through tomllib exactly)."""
    lines = [f"{k} = {toml_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for sect in SECTIONS:
        if sect in data:
            lines.append(f"\n[{sect}]")
            lines.extend(f"{k} = {toml_value(v)}" for k, v in data[sect].items())
    return "\n".join(lines) + "\n"
