"""Python API of ``sim pressure``: lateral wall pressure of a scene or of a history (Ch. 5).

Consolidation dh of each layer (m), the input of Eq. (5-6) and (5-9):

* a scene: the steady-state solver (:func:`sim.steady.api.steady`, Sec. 4.3) at the
  scene's frequency and amplitude (for an amplitude staircase, its last step);
  ``results[i]["pairs"]`` are the closures of the n-1 pairs of adjacent layers, top
  first;
* a history: the last record of the per-layer ``consolidation`` observable (the
  closure of the spring below each layer, top first; the last spring joins the
  bottom layer to the floor).

Fig. 5-1 reads a pair's closure as the shortened spacing h - dh between layer i+1
and the layer i beneath it, and the pressure it changes as that of the lower
particle i. So the closure between layer j and layer j+1 (top first) loads layer
j+1; the top layer, with no layer above it, gets dh = 0, and a history's floor
spring (no particle layer beneath) is left out.

``loads.consolidation_total`` (m), when set, scales the profile so that its sum is
that total: the calibration of a scene to a measured settlement (hao-bin: Hao's
50 mm). Eq. (5-9) is linear in dh, so the layer mean of p_h2 depends only on this
total: ``k_A D sin(theta) cos(theta) sum(dh) / (4 H)``.

Averages. ``windowed`` holds the means over consecutive windows of ``loads.window``
layers (10 in Sec. 5.3), top first. ``average`` is the mean of the windowed profile
at the heights ``loads.heights`` (m above the floor, linear interpolation between
window centres) when the scene gives them (a set of measurement points), else the
mean over all layers.
"""

import math

import h5py
import numpy as np

from sim.errors import HistoryError, InputError, SceneError
from sim.history.reader import open_history
from sim.loads.pressure import contact_change, expansion, janssen, lateral_ratio, window_average
from sim.model.chain import build_chain
from sim.modes.checks import as_scene
from sim.scene.load import scene_from_text

#: /pressure datasets written into a history: name -> unit
DATASETS = {"height": "m", "depth": "m", "consolidation": "m", "janssen": "Pa", "contact_change": "Pa",
            "expansion": "Pa", "total": "Pa"}


def is_history(ref):
    """Whether ``ref`` names an HDF5 history (by its extension) rather than a scene."""
    return isinstance(ref, str) and ref.lower().endswith((".h5", ".hdf5"))


def _history_input(path, overrides):
    with open_history(path) as h:
        if h.scene_toml is None:
            raise HistoryError("has no /scene toml to take the bin and material from", path=path)
        if "consolidation" not in h.names:
            raise HistoryError("records no per-layer `consolidation` (run the scene with "
                               "run.record = [\"consolidation\"])", path=path)
        value = h.value("consolidation")
        if value.ndim != 2 or value.shape[0] == 0:
            raise HistoryError("observables/consolidation is not a non-empty (T, n_layers) record", path=path)
        cons = np.asarray(value[-1], dtype=float)
        scene = scene_from_text(h.scene_toml, path, overrides)
    return scene, cons[:-1], "history"


def _steady_input(scene):
    from sim.steady.api import steady

    res = steady(scene)["results"][-1]
    return np.asarray(res["pairs"], dtype=float), res


def pressure(source, overrides=()):
    """Lateral wall pressure per layer: Janssen, contact change, expansion and their sum.

    Parameters
    ----------
    source : str, dict or Scene  a scene (named, .toml path, dict, Scene) or a history path (.h5)
    overrides : sequence of str  ``dotted.key=value`` (TOML values), as ``--set``

    Returns
    -------
    dict
        ``scene`` (name), ``source`` ("steady" | "history"), ``k``, ``k_method`` (or "given":
        ``loads.lateral_ratio``),
        ``wall_friction``, ``window``, ``consolidation_total`` (m, sum used),
        ``consolidation_scale`` (factor applied to the computed profile, 1 without
        ``loads.consolidation_total``), per layer top first (ndarray, shape (n,)):
        ``height`` (m, layer centre above the floor), ``depth`` (m below the surface),
        ``consolidation`` (m), ``janssen``, ``contact_change``, ``expansion``, ``total``
        (Pa); ``windowed`` {``height``, ``janssen``, ``total``}; ``average``
        {``janssen``, ``total``} (Pa; module doc) and ``heights`` (the points averaged
        over, or None).

    Raises
    ------
    SceneError  an invalid scene or override (wall friction < 0, ...); HistoryError  an
    unreadable history or one without consolidation; InputError  a raw [chain] scene,
    a layer consolidated by its whole thickness, nothing to scale
    """
    steady_result = None
    if is_history(source):
        scene, pairs, kind = _history_input(source, list(overrides))
    else:
        scene = as_scene(source) if not overrides else _with_overrides(source, overrides)
        pairs, kind = None, "steady"
    if "chain" in scene.data:
        raise InputError("`sim pressure` needs a material scene ([bin], [material], [layers]), not a raw [chain]")
    chain = build_chain(scene)
    _check_heights(scene, chain)
    if pairs is None:
        pairs, steady_result = _steady_input(scene)
    dh, scale = _consolidation(scene, chain, pairs)
    mat = scene.section("material")
    diameter, k, k_method, mu = _wall(scene, mat)
    depth = scene.get("bin.height") - chain.height
    h = chain.thickness
    p0 = janssen(depth, mat["bulk_density"], diameter, k, mu)
    p1 = contact_change(p0, h, dh)
    p2 = expansion(dh, h, diameter, mat["unit_area_rigidity"], chain.theta)
    total = p0 + p1 + p2
    window, windowed, heights, average = _averages(scene, chain, p0, total)
    out = {"scene": scene.get("name"), "source": kind, "k": k, "k_method": k_method, "wall_friction": mu,
           "window": window, "consolidation_total": float(dh.sum()), "consolidation_scale": scale,
           "height": chain.height, "depth": depth, "consolidation": dh, "janssen": p0,
           "contact_change": p1, "expansion": p2, "total": total, "windowed": windowed, "average": average,
           "heights": heights}
    if steady_result is not None:
        out["steady"] = {key: steady_result[key] for key in ("frequency", "amplitude", "settlement")}
    return out


def _consolidation(scene, chain, pairs):
    """(dh (n,) m per layer, top first, the top 0; the scale ``loads.consolidation_total`` applied)."""
    n = chain.n
    if pairs.size != n - 1:
        raise InputError(f"the consolidation has {pairs.size + 1} layers, the scene {n}")
    dh = np.concatenate([[0.0], pairs])
    computed_total = float(dh.sum())
    target = scene.get("loads.consolidation_total")
    scale = 1.0
    if target is not None:
        if not computed_total > 0.0:
            raise InputError("`loads.consolidation_total` is set but the computed consolidation is zero, "
                             "nothing to scale")
        scale = target / computed_total
        dh = dh * scale
    h = chain.thickness
    worst = int(np.argmax(dh / h))
    if dh[worst] >= h[worst]:
        raise InputError(f"layer {worst} (top first) consolidates by {dh[worst]:.4g} m, not less than its "
                         f"thickness {h[worst]:.4g} m: Eq. (5-6) needs dh < h")
    return dh, scale


def _wall(scene, mat):
    """(bin diameter m, K, how K was found, wall friction mu) of a scene, each required one checked."""
    diameter = scene.get("bin.diameter")
    if diameter is None:
        raise InputError("`sim pressure` needs `bin.diameter` (m), the hydraulic radius is D / 4")
    phi = mat.get("friction_angle")
    if phi is None and (scene.get("loads.lateral_ratio") is None or mat.get("wall_friction") is None):
        raise InputError("`sim pressure` needs `material.friction_angle` (deg), or both `loads.lateral_ratio` "
                         "and `material.wall_friction`")
    k_method = scene.get("loads.k_method", "rankine")
    k = scene.get("loads.lateral_ratio")
    if k is None:
        k = lateral_ratio(phi, k_method)
    else:
        k, k_method = float(k), "given"
    mu = mat.get("wall_friction")
    mu = math.tan(math.radians(phi)) if mu is None else float(mu)
    return diameter, k, k_method, mu


def _check_heights(scene, chain):
    """``loads.heights`` must lie in the fill (a point above it has no grain against the wall: it was
    read as the top window's pressure, a point below the floor as the bottom's)."""
    heights = scene.get("loads.heights")
    if heights is None:
        return
    fill = float(np.sum(chain.thickness))
    bad = [float(v) for v in np.atleast_1d(heights) if not 0.0 <= float(v) <= fill * (1 + 1e-12)]
    if bad:
        raise SceneError(f"`loads.heights` must lie in the fill, [0, {fill:.6g}] m above the floor, got "
                         f"{', '.join(f'{v:g}' for v in bad)} m", key="loads.heights", source=scene.source)


def _averages(scene, chain, p0, total):
    """(window, windowed profiles, heights averaged over or None, averages) of the Janssen and total pressure."""
    window = int(scene.get("loads.window", 10))
    windowed = {"height": window_average(chain.height, window), "janssen": window_average(p0, window),
                "total": window_average(total, window)}
    heights = scene.get("loads.heights")
    if heights is None:
        average = {"janssen": float(p0.mean()), "total": float(total.mean())}
    else:
        heights = [float(v) for v in np.atleast_1d(heights)]
        xs = windowed["height"][::-1]
        average = {name: float(np.mean(np.interp(heights, xs, windowed[name][::-1])))
                   for name in ("janssen", "total")}
    return window, windowed, heights, average


def _with_overrides(source, overrides):
    from sim.scene.load import load_scene

    if isinstance(source, str):
        return load_scene(source, list(overrides))
    base = as_scene(source)
    return scene_from_text(base.to_toml(), base.source, list(overrides))


def write_pressure(path, out, force=False, protect=()):
    """Write ``out`` (from :func:`pressure`) to a new HDF5 file ``path``, group ``/pressure``.

    A history read by :func:`pressure` is never written: the result goes to a file of its
    own (``sim pressure ... -o OUT.h5``). The root carries ``format="sim-pressure"``,
    ``creator``, ``created``, ``scene`` and ``source``; ``/pressure`` one dataset per
    profile (:data:`DATASETS`, attr ``unit``) and the averages, ``k``, ``k_method``,
    ``wall_friction`` and ``window`` as attributes.

    Parameters
    ----------
    path : str or os.PathLike  the file to write
    out : dict  a :func:`pressure` result
    force : bool  replace an existing file (never one of ``protect`` nor one a run holds)
    protect : sequence of str  files that must not be written (the history or scene read)

    Raises
    ------
    HistoryError  ``path`` is one of ``protect``, exists (without ``force``), is held
        by a running writer, or cannot be written (a ``FileExistsError``,
        ``PermissionError`` ... as well, by the exception classes)
    """
    import datetime
    import os

    from sim import __version__
    from sim.history.writer import check_output

    path = os.fspath(path)
    for other in protect:
        if other and os.path.exists(path) and os.path.exists(other) and os.path.samefile(path, other):
            raise HistoryError("is the input being read; write the pressure to another file", path=path)
    check_output(path, force=force)
    try:
        f = h5py.File(path, "w")
    except OSError as exc:
        raise HistoryError(f"cannot write: {exc.strerror or str(exc).splitlines()[0]}", path=path) from None
    try:
        with f:
            f.attrs.update({"format": "sim-pressure", "creator": f"sim {__version__}",
                            "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
                            "scene": out["scene"] or "", "source": out["source"]})
            g = f.create_group("pressure")
            for name, unit in DATASETS.items():
                g.create_dataset(name, data=np.asarray(out[name], dtype=float)).attrs["unit"] = unit
            for name in ("janssen", "total"):
                g.attrs[f"average_{name}"] = out["average"][name]
            g.attrs["average_unit"] = "Pa"
            g.attrs["k"] = out["k"]
            g.attrs["k_method"] = out["k_method"]
            g.attrs["wall_friction"] = out["wall_friction"]
            g.attrs["window"] = out["window"]
    except BaseException as exc:
        os.remove(path)  # no half-written result
        if isinstance(exc, OSError):
            raise HistoryError(f"cannot write: {exc.strerror or str(exc).splitlines()[0]}", path=path) from None
        raise
    return path
