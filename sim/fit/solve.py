"""The least-squares fit: residuals of whole settlement histories, trust-region reflective.

For parameter values ``p`` the model is run once per target (in memory, quiet,
:func:`sim.api.run`) and the residual vector is ``(model - data) / scale`` over all
targets, stacked: a history compares the model's ``settlement`` interpolated at the
history's record times (those within the model run, ``0 <= t <= run.duration``), a
protocol table the model's settlement at the end of each amplitude step.
``scipy.optimize.least_squares`` (``method="trf"``, bounds, 2-point Jacobian) works
in units of the start values (:class:`sim.fit.parameters.Parameter.scale`).

Statistics at the solution, in the keys' own units: ``cov = inv(J^T J) 2 cost / (m - p)``
(J the Jacobian of the residuals, m residuals, p parameters; cost = sum r^2 / 2), the
standard errors its root diagonal, the correlation matrix ``inv(J^T J)`` normalised.
A singular Jacobian (a key the data do not see, or two that change the residuals
alike) or ``m <= p`` leaves them None, with a warning.
"""

import math
import time

import numpy as np
from scipy.optimize import least_squares

from sim import api
from sim.errors import InputError, NumericalError, SceneError
from sim.excitation import build_excitation
from sim.fit.parameters import resolve
from sim.fit.targets import DYNAMICS_TABLES, G_DEFAULT, OBSERVABLE, conditions, read_target

#: model runs a fit may make unless told otherwise (``--max-runs``)
DEFAULT_MAX_RUNS = 200
#: a record time counts as within the model run up to this fraction of run.duration past its end
TIME_SLACK = 1e-9


def _check_mode_numbers(target, scene):
    """A table's mode numbers must be modes the scene's chain has (one per layer): before any model run."""
    from sim.model.chain import build_chain

    n = build_chain(scene).n
    for k, mode in enumerate(target.x):
        if mode > n:
            raise InputError(f"{target.path}: line {k + 2}: `mode` must be in [1, {n}] (the layers of "
                             f"{scene.source or 'the scene'}), got {int(mode)}")


class FitError(NumericalError):
    """No convergence within the run budget, or a model run failed numerically (exit 3).

    ``result`` is the fit's report at the best point reached (``success`` False,
    standard errors and correlation None), or None when no model run completed.
    """

    def __init__(self, message, result=None):
        super().__init__(message)
        self.result = result


class _Budget(Exception):
    """The next model run would exceed ``max_runs``."""


def _point(params, values):
    return ", ".join(f"{p.key}={v:.6g}" for p, v in zip(params, values))


def _steps_ends(scene):
    """(step amplitudes m, end of each step s) of a steps scene (ramp then hold per step)."""
    exc = build_excitation(scene, floor_for_top=lambda amplitude, frequency: complex(amplitude))
    return exc.prescribed, exc.starts + exc.ramp + exc.holds


def _protocol_duration(scene):
    """run.duration that takes a steps scene to the end of its last step (and one record past it)."""
    return float(_steps_ends(scene)[1][-1]) + scene.get("run.record_interval")


class Problem:
    """The targets, each with its own scene (its conditions applied), and the residual function.

    Parameters
    ----------
    scene : Scene  the model (after --set); its values of the fitted keys are the start
    targets : list of Target
    params : list of Parameter
    match : bool  each history gives the model its conditions (:func:`sim.fit.targets.conditions`);
        a protocol table its amplitudes (and the duration they need); False runs the scene as is
    max_runs : int  model runs allowed
    progress : callable (runs, cost, best cost) or None  called after each evaluation
    """

    def __init__(self, scene, targets, params, match=True, max_runs=DEFAULT_MAX_RUNS, progress=None):
        self.scene, self.targets, self.params, self.match = scene, targets, params, match
        self.max_runs, self.progress = max_runs, progress
        self.runs = 0
        self.best = None  # (cost, values, residuals) of the best complete evaluation
        self.bases, self.select = [], []
        for target in targets:
            base, select = self._prepare(target)
            self.bases.append(base)
            self.select.append(select)
        self.sizes = [int(np.count_nonzero(s)) for s in self.select]

    # -- set-up: every check before any model run ----------------------------------

    def _load(self, target, overrides):
        try:
            return api.load_scene(self.scene, overrides=overrides)
        except SceneError as exc:
            raise InputError(f"{target.path}: the conditions it gives the scene are refused: {exc}") from None

    def _conflicts(self, target, overrides):
        for p in self.params:
            if p.key in overrides:
                raise InputError(f"{target.path}: `{p.key}` is set from this file's conditions "
                                 f"({overrides[p.key]!r}), so it cannot be fitted; use --no-match to fit it")

    def _prepare(self, target):
        """(scene of this target, mask of the data points compared)."""
        scene = self.scene
        if target.kind in DYNAMICS_TABLES:  # the frequency-domain model at the table's own points
            if target.kind == "modes":
                _check_mode_numbers(target, scene)
            return scene, np.ones(target.x.size, bool)
        if target.kind == "protocol":
            kind = scene.get("excitation.type")
            if kind != "steps":
                raise InputError(f"{target.path}: a table of protocol points needs a steps scene "
                                 f'(excitation.type = "steps"), but {scene.source} has excitation.type = "{kind}"')
            if self.match:
                over = {"excitation.amplitudes": [float(a) for a in target.x]}
                over["run.duration"] = _protocol_duration(self._load(target, over))
                self._conflicts(target, over)
                target.conditions = over
                return self._load(target, over), np.ones(target.x.size, bool)
            amps, ends = _steps_ends(scene)
            reached = amps[ends <= scene.get("run.duration") * (1 + TIME_SLACK)]
            if reached.size == 0 or np.unique(reached).size != reached.size:
                raise InputError(f"{target.path}: with --no-match the scene's steps must reach distinct amplitudes "
                                 f"within run.duration to interpolate in, got {reached.tolist()}")
            lo, hi = float(reached.min()), float(reached.max())
            outside = target.x[(target.x < lo * (1 - 1e-9)) | (target.x > hi * (1 + 1e-9))]
            if outside.size:
                raise InputError(f"{target.path}: amplitude {outside[0]:g} m lies outside the scene's step amplitudes "
                                 f"[{lo:g}, {hi:g}] m (with --no-match the model is interpolated between its steps)")
            return scene, np.ones(target.x.size, bool)
        if self.match:
            if target.scene_toml is None:
                raise InputError(f"{target.path}: stores no scene (/scene attr toml), so its conditions are unknown; "
                                 "use --no-match to run the scene as is")
            over = conditions(target.scene_toml, target.path, scene.get("model.g", G_DEFAULT))
            self._conflicts(target, over)
            target.conditions = over
            scene = self._load(target, over)
        duration = scene.get("run.duration")
        select = (target.x >= 0.0) & (target.x <= duration * (1 + TIME_SLACK))
        if not select.any():
            raise InputError(f"{target.path}: no record lies within the model run (0 to {duration:g} s, "
                             "run.duration)")
        return scene, select

    # -- evaluation ------------------------------------------------------------------

    def _scene_at(self, target, base, values):
        over = {p.key: float(v) for p, v in zip(self.params, values)}
        try:
            scene = api.load_scene(base, overrides=over)
            if target.kind == "protocol" and self.match:
                # a fitted key may move the steps (frequency, ramp, hold): the run ends with the last one
                duration = _protocol_duration(scene)
                if duration != scene.get("run.duration"):
                    scene = api.load_scene(base, overrides={**over, "run.duration": duration})
            return scene
        except SceneError as exc:
            raise SceneError(f"at {_point(self.params, values)}: {exc}; narrow --bounds") from None

    def _run(self, target, scene, values):
        if self.runs >= self.max_runs:
            raise _Budget()
        self.runs += 1
        if target.kind in DYNAMICS_TABLES:
            try:
                return dynamics(target, scene)
            except (NumericalError, InputError) as exc:
                raise FitError(f"model {self.runs} for {target.path} at {_point(self.params, values)} "
                               f"failed: {exc}") from None
        try:
            result = api.run(scene, quiet=True)
        except NumericalError as exc:
            raise FitError(f"model run {self.runs} for {target.path} at {_point(self.params, values)} "
                           f"failed: {exc}") from None
        if result.status != "complete":  # stopped by SIGINT/SIGTERM
            raise KeyboardInterrupt
        return result

    def _model(self, k, result):
        """The model's settlement at target ``k``'s points (m)."""
        target = self.targets[k]
        if target.kind in DYNAMICS_TABLES:
            return np.log(result)
        if target.kind == "history":
            return np.interp(target.x[self.select[k]], result.time, result.values[OBSERVABLE])
        table = result.protocol
        amps, settlement = np.asarray(table["amplitude"]), np.asarray(table["settlement"])
        if self.match:
            return settlement
        order = np.argsort(amps)
        return np.interp(target.x, amps[order], settlement[order])

    def scenes(self, values):
        """The model scenes at ``values``, one per target: [(target, scene, its TOML)]."""
        out = []
        for target, base in zip(self.targets, self.bases):
            scene = self._scene_at(target, base, values)
            out.append((target, scene, scene.to_toml()))
        return out

    def residuals(self, values, runs=None):
        """(model - data) / scale over all targets, stacked; values in the keys' units.

        ``runs``: {scene TOML: result} of model runs already made elsewhere (a parallel
        Jacobian); the others are run here.
        """
        runs = {} if runs is None else dict(runs)  # targets with the same scene share one run
        parts = []
        for k, (target, scene, text) in enumerate(self.scenes(values)):
            key = (target.path, text) if target.kind in DYNAMICS_TABLES else text
            if key not in runs:
                runs[key] = self._run(target, scene, values)
            parts.append((self._model(k, runs[key]) - target.data[self.select[k]]) / target.scale)
        r = np.concatenate(parts)
        if not np.all(np.isfinite(r)):
            raise FitError(f"the model's settlement is not finite at {_point(self.params, values)}")
        cost = 0.5 * float(r @ r)
        if self.best is None or cost < self.best[0]:
            self.best = (cost, np.array(values, float), r)
        if self.progress is not None:
            self.progress(self.runs, cost, self.best[0])
        return r

    # -- report ----------------------------------------------------------------------

    def report(self, values, r, jac=None, active=None, success=False, status=None, message=""):
        """The fit's result dict (the ``sim fit --json`` object) at ``values``."""
        scales = np.array([p.scale for p in self.params])
        stderr, corr, warnings = _statistics(jac, r, scales, [p.key for p in self.params])
        params = {}
        for i, p in enumerate(self.params):
            at_bound = bool(active is not None and active[i] != 0)
            if at_bound:
                warnings.append(f"`{p.key}` ended at its {'lower' if active[i] < 0 else 'upper'} bound; "
                                "its standard error assumes it is free")
            params[p.key] = {"value": float(values[i]), "stderr": None if stderr is None else float(stderr[i]),
                             "start": p.start, "lo": _finite(p.lo), "hi": _finite(p.hi), "unit": p.unit,
                             "at_bound": at_bound}
        histories, offset = [], 0
        for target, size in zip(self.targets, self.sizes):
            part = r[offset:offset + size]
            offset += size
            histories.append({"path": target.path, "kind": target.kind, "points": size,
                              "scale": target.scale, "conditions": dict(target.conditions),
                              "cost": 0.5 * float(part @ part), "rms": _rms(part)})
        cov = None if stderr is None or corr is None else (corr * np.outer(stderr, stderr)).tolist()
        return {"scene": self.scene.name, "parameters": params,
                "correlation": None if corr is None else corr.tolist(), "covariance": cov,
                "residual": {"cost": 0.5 * float(r @ r), "rms": _rms(r), "points": int(r.size)},
                "runs": self.runs, "success": bool(success), "status": status, "message": message,
                "histories": histories, "warnings": warnings}


class _Result:
    """What :meth:`Problem._model` reads of a model run made in a worker."""

    def __init__(self, time, settlement, protocol):
        self.time, self.values, self.protocol = time, {OBSERVABLE: settlement}, protocol
        self.status = "complete"


def dynamics(target, scene):
    """The frequency-domain model at a dynamics table's points (sim.fit.targets): the natural
    frequencies (Hz) of its modes, or the top / floor amplitude ratio at each frequency and floor
    amplitude (``sim steady``, method banded, the floor driven)."""
    if target.kind == "modes":
        count = int(target.x.max())
        return np.asarray(api.modes(scene, count=count)["frequencies"])[target.x.astype(int) - 1]
    out = []
    for f, base in zip(target.x, target.base):
        r = api.steady(scene, frequency=float(f), amplitude=float(base), method="banded")["results"][0]
        out.append(r["top_amplitude"] / r["floor_amplitude"])
    return np.asarray(out)


def run_models(batch):
    """A worker's task of a parallel Jacobian: run each (index, scene TOML, source); return rows."""
    from sim.scene.load import scene_from_text

    rows = []
    for index, text, source in batch:
        try:
            result = api.run(scene_from_text(text, source), quiet=True)
            protocol = None if result.protocol is None else {k: np.asarray(result.protocol[k])
                                                              for k in ("amplitude", "settlement")}
            rows.append({"index": index, "status": result.status, "text": text, "time": np.asarray(result.time),
                         "settlement": np.asarray(result.values[OBSERVABLE]), "protocol": protocol})
        except NumericalError as exc:
            rows.append({"index": index, "status": "failed", "error": str(exc), "text": text})
    return rows


def fd_step(x, lb, ub, diff_step):
    """scipy's 2-point step: diff_step * sign(x) * max(1, |x|), reversed where it would leave the bounds."""
    sign = np.where(x >= 0, 1.0, -1.0)
    h = diff_step * sign * np.maximum(1.0, np.abs(x))
    out = (x + h < lb) | (x + h > ub)
    h = np.where(out, -h, h)
    return (x + h) - x  # the step the arithmetic takes


class ParallelJacobian:
    """2-point finite-difference Jacobian whose columns' model runs go to an executor at once.

    Columns and targets are independent runs: with p fitted keys and t target scenes, the
    p t runs of a Jacobian run side by side, and so do the t runs of each residual
    evaluation (:meth:`residuals`). It pays when a model run takes long against the
    executor's dispatch and start-up (about a second for a local pool).
    """

    def __init__(self, problem, scales, lb, ub, executor, diff_step):
        self.problem, self.scales, self.lb, self.ub = problem, scales, lb, ub
        self.executor, self.diff_step = executor, diff_step
        self.last = None  # (values, residuals) of the last :meth:`residuals`: the Jacobian's f(x)

    def _run_all(self, texts):
        """Run the scenes ``texts`` (TOML) on the executor; {text: result}."""
        p = self.problem
        if p.runs + len(texts) > p.max_runs:
            raise _Budget()
        rows = {}
        tasks = [((n,), ([(n, text, p.scene.source)],)) for n, text in enumerate(texts)]
        self.executor.run(run_models, tasks, lambda i: None, lambda row: rows.__setitem__(row["index"], row))
        p.runs += len(texts)
        out = {}
        for n, text in enumerate(texts):
            row = rows[n]
            if row["status"] != "complete":
                raise FitError(f"a model run failed: {row.get('error', row['status'])}")
            out[text] = _Result(row["time"], row["settlement"], row["protocol"])
        return out

    def residuals(self, values):
        """The residuals at ``values`` with the targets' model runs side by side (kept as f(x)
        for the Jacobian the optimiser asks for next, at the same point)."""
        p = self.problem
        texts = list(dict.fromkeys(text for t, _s, text in p.scenes(values) if t.kind not in DYNAMICS_TABLES))
        r = p.residuals(values, self._run_all(texts) if len(texts) > 1 else None)
        self.last = (np.array(values, float), r)
        return r

    def __call__(self, x, *args):
        p = self.problem
        values = x * self.scales
        same = self.last is not None and np.array_equal(self.last[0], values)
        f0 = self.last[1] if same else self.residuals(values)
        h = fd_step(x, self.lb, self.ub, self.diff_step)
        points = []
        for j in range(x.size):
            xj = x.copy()
            xj[j] += h[j]
            values = xj * self.scales
            points.append((values, list(dict.fromkeys(text for t, _s, text in p.scenes(values)
                                                      if t.kind not in DYNAMICS_TABLES))))
        results = self._run_all(list(dict.fromkeys(t for _v, texts in points for t in texts)))
        jac = np.empty((f0.size, x.size))
        for j, (values, texts) in enumerate(points):
            jac[:, j] = (p.residuals(values, {t: results[t] for t in texts}) - f0) / h[j]
        return jac


#: finite differences of 1 % of each (scaled) parameter (see :func:`fit`)
DIFF_STEP = 1e-2


def _finite(x):
    return x if math.isfinite(x) else None


def _rms(r):
    return float(np.sqrt(np.mean(r * r))) if r.size else 0.0


def _statistics(jac, r, scales, keys):
    """(standard errors in the keys' units or None, correlation or None, warnings)."""
    if jac is None:
        return None, None, []
    m, p = jac.shape
    _, sv, vt = np.linalg.svd(jac, full_matrices=False)
    if sv[0] == 0.0 or sv[-1] <= np.finfo(float).eps * max(m, p) * sv[0]:
        return None, None, [f"the Jacobian at the solution is singular: the data do not determine "
                            f"{', '.join(keys)} separately (no standard errors)"]
    inv = (vt.T / sv**2) @ vt  # inv(J^T J), in the optimiser's units
    d = np.sqrt(np.diag(inv))
    corr = inv / np.outer(d, d)
    if m <= p:
        return None, corr, [f"{m} residuals for {p} parameters: no standard errors"]
    return np.sqrt(np.diag(inv) * float(r @ r) / (m - p)) * scales, corr, []


def _partial(problem, t0, message):
    """The report at the best point so far (None before any), for a FitError's ``.result``."""
    if problem.best is None:
        return None
    cost, values, r = problem.best
    out = problem.report(values, r, message=message)
    out["wall_time"] = time.perf_counter() - t0
    return out


def _least_squares(problem, params, max_runs, executor, t0):
    """(scipy's least_squares result, the parameters' scales): the fit in scaled units.

    FitError, carrying the best point so far, when the budget runs out or a model run blows up.
    """
    scales = np.array([p.scale for p in params])
    x0 = np.array([p.start for p in params]) / scales
    lb = np.array([p.lo for p in params]) / scales
    ub = np.array([p.hi for p in params]) / scales
    try:
        # finite differences of 1 % of each (scaled) parameter: a contact that opens one step
        # earlier or later makes the model's response rough at round-off scale (scipy's default
        # step of 1.5e-8), where the Jacobian of a unilateral or compaction model is noise
        jac, fun = "2-point", problem.residuals
        if executor is not None:
            jac = ParallelJacobian(problem, scales, lb, ub, executor, DIFF_STEP)
            fun = jac.residuals
        res = least_squares(lambda x: fun(x * scales), x0, jac=jac, bounds=(lb, ub), method="trf", x_scale=1.0,
                            max_nfev=max_runs, diff_step=DIFF_STEP)
    except _Budget:
        best = problem.best
        where = f"best cost {best[0]:.3g} at {_point(params, best[1])}" if best else "no evaluation completed"
        message = (f"no convergence within {max_runs} model runs ({where}); raise --max-runs or start nearer "
                   "the solution")
        raise FitError(message, _partial(problem, t0, message)) from None
    except FitError as exc:
        exc.result = _partial(problem, t0, str(exc))
        raise
    return res, scales


def fit(scene, data, keys, bounds=None, match=True, max_runs=DEFAULT_MAX_RUNS, progress=None, executor=None):
    """Fit scene keys to settlement histories and/or protocol tables (``sim fit``).

    Parameters
    ----------
    scene : Scene  the model (after --set); its values of ``keys`` are the start
    data : list of str  HDF5 histories and/or ``*.csv`` protocol tables
    keys : list of str  dotted scene keys to fit
    bounds : dict key -> (lo or None, hi or None), optional  narrower than the schema's range
    match : bool  each history gives the model its own excitation and run.duration (default)
    max_runs : int  model runs allowed
    progress : callable (runs, cost, best cost), optional
    executor : a :mod:`sim.sweep.executors` executor, optional  runs the model runs of each
        finite-difference Jacobian in parallel (:class:`ParallelJacobian`); None: in turn

    Returns
    -------
    dict  ``parameters`` {key: {value, stderr, start, lo, hi, unit, at_bound}}, ``correlation``, ``covariance``,
        ``residual`` {cost, rms, points}, ``runs``, ``success``, ``status``, ``message``,
        ``histories`` (per file: path, kind, points, scale m, conditions, cost, rms),
        ``warnings``, ``wall_time`` s

    Raises
    ------
    SceneError, HistoryError, InputError  bad input, before any model run (exit 2)
    FitError  no convergence within ``max_runs``, or a model run blew up (exit 3); ``.result``
    """
    t0 = time.perf_counter()
    if not data:
        raise InputError("no data: give at least one HISTORY.h5 (or protocol table .csv) after the scene")
    if isinstance(max_runs, bool) or not isinstance(max_runs, int) or max_runs < 1:
        raise InputError(f"--max-runs must be a whole number >= 1, got {max_runs!r}")
    params = resolve(scene, keys, bounds)
    targets = [read_target(path) for path in data]
    problem = Problem(scene, targets, params, match=match, max_runs=max_runs, progress=progress)
    res, scales = _least_squares(problem, params, max_runs, executor, t0)
    out = problem.report(res.x * scales, res.fun, res.jac, res.active_mask, res.success, int(res.status),
                         res.message)
    out["wall_time"] = time.perf_counter() - t0
    if not res.success:
        message = f"the optimiser stopped without converging after {problem.runs} model runs: {res.message}"
        out["message"] = message
        raise FitError(message, out)
    return out
