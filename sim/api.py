"""The Python API: load a scene, run it, read its history (the CLI is built on the same calls).

>>> import sim                                                     # doctest: +SKIP
>>> scene = sim.load_scene("wheat-model-bin", run__duration=0.5)
>>> r = sim.run(scene)                       # history in memory
>>> r.time, r.values["settlement"]           # s, m (numpy arrays)
>>> r = sim.run(scene, "bin.h5")             # history on disk, read back lazily
>>> with sim.open_history("bin.h5") as h: ...

``sim.steady(...)`` and ``sim.modes(...)`` are the steady-state and modal solvers
(:mod:`sim.steady`, :mod:`sim.modes`). Everything is in SI units.
"""

from dataclasses import dataclass, field

from sim.errors import NumericalError
from sim.history.reader import History, open_history
from sim.scene.load import Scene, load_scene as _load, scene_from_dict, toml_value


def load_scene(scene=None, overrides=None, **keys):
    """A validated scene from a name, a ``.toml`` path, a dict or a Scene.

    Parameters
    ----------
    scene : str, dict, Scene or None
        Named scene (``sim scenes``), path to a TOML file, a scene as nested dicts,
        or an already loaded Scene; None is the default ``wheat-model-bin``.
    overrides : dict, optional
        ``{"dotted.key": value}`` with Python values, as ``--set`` on the CLI.
    **keys
        The same with ``__`` for the dots: ``run__duration=0.5``.

    Returns
    -------
    Scene
        ``.data`` (resolved dict), ``.get("a.b")``, ``.to_toml()``.

    Raises
    ------
    SceneError  naming the key, the allowed range and the value received
    """
    pairs = dict(overrides or {})
    pairs.update({k.replace("__", "."): v for k, v in keys.items()})
    sets = [f"{k}={toml_value(v)}" for k, v in pairs.items()]
    if isinstance(scene, Scene):
        return _load_text(scene.to_toml(), scene.source, sets) if sets else scene
    if isinstance(scene, dict):
        base = scene_from_dict(scene)
        return _load_text(base.to_toml(), base.source, sets) if sets else base
    return _load(scene, sets)


def _load_text(text, source, sets):
    from sim.scene.load import scene_from_text

    return scene_from_text(text, source, sets)


@dataclass
class RunResult:
    """What :func:`run` returns.

    Attributes
    ----------
    summary : dict  the ``sim run --json`` object (``settlement`` m, ``duration`` s, ``dt`` s, ...)
    path : str or None  the history file, None when kept in memory
    status : str  ``complete`` | ``interrupted`` | ``failed``
    time : ndarray, shape (T,)  s, record times
    values : dict name -> ndarray (T,) or (T, n_layers)  observables, units in ``units``
    units : dict name -> str
    model : dict name -> ndarray (n_layers,)  per-layer constants (``mass`` kg/m^2, ...)
    protocol : dict column -> ndarray or None  the amplitude-step table (steps excitation)
    """

    summary: dict
    path: str | None
    status: str
    time: object = None
    values: dict = field(default_factory=dict)
    units: dict = field(default_factory=dict)
    model: dict = field(default_factory=dict)
    protocol: dict | None = None

    @property
    def settlement(self):
        """Final settlement, m."""
        return self.summary["settlement"]


def _read_all(history):
    names = history.names
    values = {name: history.value(name) for name in names}
    time = history.time(names[0]) if names else None
    table = history.protocol
    protocol = None if table is None else dict(table.columns)
    return time, values, {n: history.unit(n) for n in names}, dict(history.model), protocol


def run(scene=None, path=None, *, force=False, backend="numba", quiet=True, allow_unstable=False, **keys):
    """Run a scene in the time domain (the ``sim run`` command).

    Parameters
    ----------
    scene : str, dict, Scene or None  as :func:`load_scene` (``**keys`` override it)
    path : str or None  history file to write (refused if it exists, unless ``force``);
        None keeps the history in memory
    force : bool  replace an existing file (never the scene, a held or a resumable one)
    backend : "numba" | "numpy"  compiled kernel or the numpy reference
    quiet : bool  no progress bar, warnings or estimate on stderr
    allow_unstable : bool  accept a ``run.dt`` above the stability limit

    Returns
    -------
    RunResult  with the records as numpy arrays (read from the file when ``path`` is given)

    Raises
    ------
    SceneError, HistoryError  bad scene or output (nothing written)
    NumericalError  the integration blew up; ``exc.result`` holds what was recorded
    """
    from sim.runner import run_to_file

    scene = load_scene(scene, **keys) if keys or not isinstance(scene, Scene) else scene
    summary = run_to_file(scene, path, quiet=quiet, backend=backend, force=force, allow_unstable=allow_unstable)
    writer = summary.pop("writer", None)
    code, message = summary.pop("exit_code"), summary.pop("message")
    if writer is not None:
        try:
            arrays = _read_all(History("<memory>", writer.f))
        finally:
            writer.close()
    else:
        with open_history(path) as h:
            arrays = _read_all(h)
    result = RunResult(summary, None if path is None else str(path), summary["status"], *arrays)
    if code == 3:
        where = f" (history kept in {path}, status failed)" if path else ""
        exc = NumericalError(message + where)
        exc.result = result
        raise exc
    return result


__all__ = ["RunResult", "load_scene", "open_history", "run"]
