"""The Python API: load a scene, run it, read its history (the CLI is built on the same calls).

>>> import sim                                                     # doctest: +SKIP
>>> scene = sim.load_scene("wheat-model-bin", run__duration=0.5)
>>> r = sim.run(scene)                       # history in memory
>>> r.time, r.values["settlement"]           # s, m (numpy arrays)
>>> r = sim.run(scene, "bin.h5")             # history on disk, read back lazily
>>> with sim.open_history("bin.h5") as h: ...

``sim.steady(...)`` and ``sim.modes(...)`` are the steady-state and modal solvers
(:mod:`sim.steady`, :mod:`sim.modes`). Everything is in SI units.

Beyond these, :data:`SURFACE` names what scripts outside the package (the validation
pages and benchmarks in ``validation/``) may use: ``from sim.api import natural_modes``.
Each name is imported from the module that defines it on first use, so that ``import sim``
stays light (scipy and numba load only when a name needs them); ``docs/api.md`` lists them
by topic. A script reaches into the package through these names only
(``tests/test_public_surface.py`` checks ``validation/`` and ``yade_scripts/``).
"""

import importlib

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
    overrides : dict or sequence of str, optional
        ``{"dotted.key": value}`` with Python values, or ``["dotted.key=toml"]`` as
        ``--set`` takes them on the CLI.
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
    listed = isinstance(overrides, (list, tuple))
    pairs = {} if listed else dict(overrides or {})
    pairs.update({k.replace("__", "."): v for k, v in keys.items()})
    sets = (list(overrides) if listed else []) + [f"{k}={toml_value(v)}" for k, v in pairs.items()]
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


#: the package's names for scripts: public name -> (module, name there, what it is); imported
#: on first use (:func:`__getattr__`). The modules are the packages' own where they re-export a
#: name (``sim.steady``, ``sim.modes``, ``sim.loads``), so that a module may move below them
SURFACE = {
    # the package
    "__version__": ("sim", "__version__", "the package's version (str)"),
    # scenes
    "Scene": ("sim.scene.load", "Scene", "a validated scene: .get('a.b'), .section('a'), .name, .to_toml()"),
    "scene_from_text": ("sim.scene.load", "scene_from_text",
                        "scene_from_text(toml, source, sets=()): a Scene from TOML text (e.g. a history's copy)"),
    "scene_from_dict": ("sim.scene.load", "scene_from_dict", "scene_from_dict(data, source): a Scene from nested dicts"),
    "dump_toml": ("sim.scene.load", "dump_toml", "dump_toml(data): a scene dict as TOML text (round-trips exactly)"),
    "ALL_KEYS": ("sim.scene.schema", "ALL_KEYS", "the key reference: dotted key -> Key (default, unit, range, doc)"),
    # running
    "simulate": ("sim.integrate", "simulate", "simulate(scene, x0=None, v0=None) -> (Simulation, records dict): a run in memory"),
    "Simulation": ("sim.integrate", "Simulation",
                   "a scene assembled for the kernel: .dt, .dt_limit, .chain, .damping, .advance(), .wall_time"),
    "INTEGRATORS": ("sim.integrate", "INTEGRATORS", "the time integrators of ``run.integrator``: name -> scheme (.order)"),
    "Drive": ("sim.core.state", "Drive", "the kernel's drive samples (z, zd, omega, sin, cos, ...), one per step"),
    "run_to_file": ("sim.runner", "run_to_file", "run_to_file(scene, path, quiet=...) -> summary dict: ``sim run``'s run"),
    "cli_main": ("sim.cli.main", "main", "cli_main(argv) -> exit code: the ``sim`` command in this process"),
    # the model
    "build_chain": ("sim.model.chain", "build_chain", "build_chain(scene) -> Chain: masses, stiffnesses, heights, preload"),
    "gershgorin_omega_max": ("sim.model.chain", "gershgorin_omega_max",
                             "gershgorin_omega_max(mass, stiffness): upper bound of the highest natural frequency, rad/s"),
    "laplacian_dense": ("sim.model.chain", "laplacian_dense", "laplacian_dense(s): the fixed-free chain's stiffness matrix"),
    "build_damping": ("sim.model.damping", "build_damping", "build_damping(scene, chain): the scene's damper"),
    "omega_first": ("sim.model.damping", "omega_first", "omega_first(chain): the chain's fundamental, rad/s"),
    "structure_angle_from_ratio": ("sim.model.packing", "structure_angle_from_ratio",
                                   "theta (deg) of a particle-to-bulk density ratio, Eq. (4-26)"),
    "density_ratio": ("sim.model.packing", "density_ratio", "particle-to-bulk density ratio at theta (deg), Eq. (4-25)"),
    "densest_bulk_density": ("sim.model.packing", "densest_bulk_density",
                             "bulk density (kg/m^3) of the densest packing, theta = 60 deg"),
    "RATIO_DENSEST": ("sim.model.packing", "RATIO_DENSEST", "density ratio of the densest packing (theta 60 deg)"),
    "RATIO_LOOSEST": ("sim.model.packing", "RATIO_LOOSEST", "density ratio of the loosest packing Eq. (4-26) allows"),
    "THETA_DENSEST": ("sim.model.packing", "THETA_DENSEST", "structure angle of the densest packing, deg"),
    # the compaction law and its DEM twins
    "CALIBRATION": ("sim.model.compaction", "CALIBRATION", "the compaction law's shipped kinetics (kinetics, tau0, x0, ...)"),
    "DENSEST": ("sim.model.compaction", "DENSEST", "the law's shipped densest state (fraction, slopes, references)"),
    "FRICTION_REF": ("sim.model.compaction", "FRICTION_REF", "tan of the densest state's reference friction angle"),
    "KINETICS": ("sim.model.compaction", "KINETICS", "the law's kinetics: name -> kernel code"),
    "densest_fraction": ("sim.model.compaction", "densest_fraction",
                         "densest_fraction(friction_deg, en, densest): phi_inf of a material"),
    "twin_fill": ("sim.model.compaction", "twin_fill", "twin_fill(scene_dict) -> (fill height m, solid fraction) of a DEM bed"),
    "twin_modulus": ("sim.model.compaction", "twin_modulus", "twin_modulus(dem, phi, z, correction=...): a DEM packing's modulus, Pa"),
    "TWIN_WALL": ("sim.model.compaction", "TWIN_WALL", "the wall a DEM twin with the compaction law gets (the calibration's)"),
    "TWIN_WALL_CONTACTS": ("sim.model.twin", "TWIN_WALL_CONTACTS", "the DEM's wall contacts per d^2 of wall (measured)"),
    "twin_wall_stiffness": ("sim.model.twin", "twin_wall_stiffness", "twin_wall_stiffness(dem): the DEM bed's wall shear stiffness, Pa/m"),
    "TWIN_SOLID_FRACTION": ("sim.model.compaction", "TWIN_SOLID_FRACTION", "a twin's solid fraction where the scene gives none"),
    "TWIN_COORDINATION": ("sim.model.compaction", "TWIN_COORDINATION", "a twin's coordination number where the scene gives none"),
    # steady state and modes
    "steady": ("sim.steady", "steady", "steady(scene, frequency=, amplitude=, method=) -> dict: ``sim steady``"),
    "banded_solve": ("sim.steady", "solve", "banded_solve(chain, damping, omega, amplitude): steady amplitudes of every layer"),
    "recurrence": ("sim.steady", "recurrence", "recurrence(...): Appendix A's march down from the top, Eq. (4-20, 4-22)"),
    "cutoff_frequency": ("sim.steady", "cutoff_frequency", "cutoff_frequency(chain): the chain's cut-off, Hz"),
    "column_limit": ("sim.steady", "column_limit", "column_limit(chain): the densest-packing settlement of the column, m"),
    "settlement": ("sim.steady", "settlement", "settlement(chain, x, ...): the settlement of complex layer amplitudes"),
    "max_settlement_amplitude": ("sim.steady", "max_settlement_amplitude",
                                 "the smallest amplitude whose settlement reaches a target (bisection)"),
    "modes": ("sim.modes", "modes", "modes(scene, count=, method=) -> dict: ``sim modes``"),
    "natural_modes": ("sim.modes", "natural_modes", "natural_modes(mass, stiffness, count) -> Modes (LAPACK)"),
    "inverse_superposition": ("sim.modes", "inverse_superposition", "the thesis' modes by inverse superposition (Sec. 6.3)"),
    "thesis_normalised": ("sim.modes", "thesis_normalised", "mode shapes scaled to 1 at the bottom layer (Table 6-1)"),
    "peak_heights": ("sim.modes", "peak_heights", "peak_heights(chain, shapes): heights of each mode's amplitude peaks, m"),
    "face_heights": ("sim.modes.shapes", "face_heights", "face_heights(chain): height of each layer's upper face, m"),
    "THESIS_TOL": ("sim.modes.inverse", "THESIS_TOL", "Appendix C's stopping tolerance of inverse superposition"),
    "THESIS_MAX_ITER": ("sim.modes.inverse", "THESIS_MAX_ITER", "Appendix C's largest number of solves per mode"),
    # wall pressure and arches
    "pressure": ("sim.loads.api", "pressure", "pressure(scene or history) -> dict: ``sim pressure``, Ch. 5"),
    "janssen": ("sim.loads", "janssen", "janssen(depth, rho, diameter, K, mu, g=...): Janssen's wall pressure, Eq. (5-1), Pa"),
    "contact_change": ("sim.loads", "contact_change", "the pressure rise from the change of contact direction, Eq. (5-6)"),
    "expansion": ("sim.loads", "expansion", "the pressure rise from the resisted lateral expansion, Eq. (5-9)"),
    "arch": ("sim.arch", "arch", "arch(scene) -> dict: ``sim arch``, Ch. 7-8"),
    "damping_from_amplitude_ratio": ("sim.arch", "damping_from_amplitude_ratio",
                                     "the damping ratio of a top/bottom amplitude ratio at resonance, Eq. (7-17)"),
    "required_acceleration": ("sim.arch", "required_acceleration", "the acceleration that breaks an arch, Eq. (7-26, 7-27)"),
    # sweeps and fits
    "sweep": ("sim.sweep", "sweep", "sweep(scene, out, grids=, samples=, ...) -> dict: ``sim sweep``"),
    "plot_sweep": ("sim.sweep.plot", "plot_sweep", "plot_sweep(index) -> (Figure, layout): ``sim plot`` of a sweep"),
    "points_per_task": ("sim.sweep", "points_per_task", "points_per_task(seconds): the sweep's batch of points per task"),
    "TASK_SECONDS": ("sim.sweep", "TASK_SECONDS", "the work a sweep task is batched to, s"),
    "EXECUTORS": ("sim.sweep.executors", "EXECUTORS", "the names of ``--executor``"),
    "make_executor": ("sim.sweep.executors", "make_executor", "make_executor(name, ...): an executor of ``--executor``"),
    "run_commands": ("sim.sweep.task", "run_commands", "run_commands(batch): a task of external programs for an executor"),
    "fit": ("sim.fit", "fit", "fit(...) -> dict: ``sim fit``, scene keys fitted to histories"),
    # errors
    "SimError": ("sim.errors", "SimError", "base class of the package's errors (.exit_code)"),
    "SceneError": ("sim.errors", "SceneError", "a bad scene or ``--set`` (exit 2)"),
    "NumericalError": ("sim.errors", "NumericalError", "the integration blew up (exit 3)"),
    # benchmarks and other Pythons
    "bench": ("sim.bench", "bench", "bench(scene, ...) -> dict: kernel and reference layer-steps/s (``sim bench``)"),
    # sim.bench's own helper, public here under this name
    "stepping_rate": ("sim.bench", "stepping_rate",
                      "stepping_rate(scene, n_steps, repeats): layer-steps/s of Simulation.advance, best of repeats"),
    "system_python_env": ("sim.system_python", "system_python_env",
                          "system_python_env(**extra): an environment for Debian's Python (YADE) without the venv"),
}


def __getattr__(name):
    """A name of :data:`SURFACE`, imported from its module on first use."""
    try:
        module, attr, _doc = SURFACE[name]
    except KeyError:
        raise AttributeError(f"module 'sim.api' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module), attr)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(SURFACE))


__all__ = ["RunResult", "load_scene", "open_history", "run", *sorted(SURFACE)]
