"""The points of a sweep: a full grid, zipped lists or random samples over dotted scene keys.

* ``--grid KEY=V1,V2,...`` (repeatable): every combination, the last key varying fastest;
* ``--zip``: the grid lists are taken side by side instead (they must be equally long);
* ``--samples N --dist KEY=normal:MEAN,SD`` (or ``uniform:LO,HI``, ``lognormal:MEDIAN,SIGMA``):
  N random draws of each distributed key (seeded by ``--seed``), crossed with the grid.

Values are TOML (a bare word is a string), as with ``--set``. Every point's scene is
loaded and validated before anything runs (:func:`resolve`), so a key that does not
exist, a value of the wrong type or out of range stops the sweep with one line naming
the point, the key and the value (exit 2).
"""

import itertools
import tomllib

import numpy as np

from sim.errors import InputError, SceneError
from sim.scene.load import load_scene, toml_value

DISTRIBUTIONS = {"normal": ("MEAN", "SD"), "uniform": ("LO", "HI"), "lognormal": ("MEDIAN", "SIGMA")}


def _value(text, where):
    text = text.strip()
    if not text:
        raise InputError(f"{where}: an empty value")
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def parse_grid(spec):
    """``KEY=V1,V2,...`` -> (key, [values]); InputError on an empty key or list."""
    if "=" not in spec:
        raise InputError(f"--grid expects KEY=V1,V2,..., got `{spec}`")
    key, raw = spec.split("=", 1)
    key = key.strip()
    if not key:
        raise InputError(f"--grid `{spec}`: no key before '='")
    if not raw.strip():
        raise InputError(f"--grid {key}: the list of values is empty")
    return key, [_value(v, f"--grid {key}") for v in raw.split(",")]


def parse_dist(spec):
    """``KEY=normal:MEAN,SD`` (uniform:LO,HI, lognormal:MEDIAN,SIGMA) -> (key, kind, a, b)."""
    if "=" not in spec or ":" not in spec.split("=", 1)[1]:
        raise InputError(f"--dist expects KEY=KIND:A,B (KIND one of {', '.join(DISTRIBUTIONS)}), got `{spec}`")
    key, raw = spec.split("=", 1)
    kind, _, args = raw.partition(":")
    kind = kind.strip()
    if kind not in DISTRIBUTIONS:
        raise InputError(f"--dist {key.strip()}: distribution must be one of {', '.join(DISTRIBUTIONS)}, got `{kind}`")
    parts = [p for p in args.split(",")]
    names = DISTRIBUTIONS[kind]
    if len(parts) != 2:
        raise InputError(f"--dist {key.strip()}: {kind} takes {names[0]},{names[1]}, got `{args}`")
    a, b = (_value(p, f"--dist {key.strip()}") for p in parts)
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (a, b)):
        raise InputError(f"--dist {key.strip()}: {names[0]} and {names[1]} must be numbers, got `{args}`")
    if kind in ("normal", "lognormal") and b < 0:
        raise InputError(f"--dist {key.strip()}: {names[1]} must be >= 0, got {b:g}")
    if kind == "uniform" and not a < b:
        raise InputError(f"--dist {key.strip()}: uniform needs LO < HI, got {a:g}, {b:g}")
    if kind == "lognormal" and not a > 0:
        raise InputError(f"--dist {key.strip()}: the lognormal MEDIAN must be > 0, got {a:g}")
    return key.strip(), kind, float(a), float(b)


def build_points(grids=(), zipped=False, samples=0, dists=(), seed=0):
    """The list of points, each a dict {dotted key: value} (JSON-able Python values).

    grids : list of (key, values);  dists : list of (key, kind, a, b);  samples : int
    """
    keys = [k for k, _ in grids] + [d[0] for d in dists]
    dup = {k for k in keys if keys.count(k) > 1}
    if dup:
        raise InputError(f"key `{sorted(dup)[0]}` is swept twice")
    if samples and not dists:
        raise InputError("--samples needs at least one --dist KEY=KIND:A,B")
    if dists and not samples:
        raise InputError("--dist needs --samples N (the number of random draws)")
    if samples < 0:
        raise InputError(f"--samples must be >= 1, got {samples}")
    if not grids and not dists:
        raise InputError("nothing to sweep: give --grid KEY=V1,V2,... or --samples N with --dist")
    if zipped:
        lengths = {len(v) for _, v in grids}
        if len(lengths) > 1:
            raise InputError("--zip needs grid lists of one length, got " + ", ".join(
                f"{k} ({len(v)})" for k, v in grids))
        grid_points = [dict(zip([k for k, _ in grids], row)) for row in zip(*[v for _, v in grids])]
    else:
        grid_points = [dict(zip([k for k, _ in grids], row)) for row in itertools.product(*[v for _, v in grids])]
    if not dists:
        return grid_points
    rng = np.random.default_rng(seed)
    draws = {}
    for key, kind, a, b in dists:
        if kind == "normal":
            draws[key] = rng.normal(a, b, samples)
        elif kind == "uniform":
            draws[key] = rng.uniform(a, b, samples)
        else:
            draws[key] = a * np.exp(rng.normal(0.0, b, samples))
    sampled = [{k: float(v[j]) for k, v in draws.items()} for j in range(samples)]
    return [dict(g, **s) for g in grid_points for s in sampled]


def point_sets(point):
    """A point as ``--set`` expressions."""
    return [f"{k}={toml_value(v)}" for k, v in point.items()]


def resolve(scene_ref, base_sets, points):
    """Validate every point's scene before any run; return (base scene, [resolved TOML per point]).

    A bad point raises SceneError naming the point, the key and the value.
    """
    from sim.scene.load import read_scene_text, scene_from_text

    base = load_scene(scene_ref, list(base_sets))
    raw, source = read_scene_text(scene_ref)  # once: each point overrides the file as written
    texts = []
    for i, point in enumerate(points):
        try:
            texts.append(scene_from_text(raw, source, list(base_sets) + point_sets(point)).to_toml())
        except SceneError as exc:
            shown = ", ".join(f"{k}={toml_value(v)}" for k, v in point.items())
            raise SceneError(f"point {i} ({shown}): {exc}", key=exc.key) from None
    return base, texts
