"""Fit scene keys to measured settlement histories (least squares on whole histories).

``sim fit SCENE HISTORY.h5... --params KEY,KEY... [--bounds KEY=LO:HI]... [--set k=v]...
[--no-match] [--max-runs N] [--json] [--quiet] [-o FIT.toml] [--force]``

For each history the model's ``settlement`` is interpolated at the history's record
times; residuals are ``(model - data) / scale``, scale = the history's largest
|settlement| (histories of different size weigh alike); trust-region reflective
least squares (scipy) within the bounds, in units of the start values. A ``*.csv``
file with header ``amplitude,settlement`` (m, m) is a table of protocol points
(Sec. 4.4) and needs a steps scene: the model settlement at the end of each
amplitude step is compared. A ``*.csv`` table of the column's dynamics, header
``mode,frequency`` (Hz) or ``frequency,base,top`` (Hz, m, m; Table 6-2), is compared
with ``sim modes`` or with the top / floor amplitude ratio of ``sim steady`` (no
time-domain run), in logarithms: residual ``ln(model / measured)``.

Conditions: each history gives the model its own conditions from its stored scene
(``/scene`` attr ``toml``, from ``sim run`` or the YADE scripts): the ``[excitation]``
keys it states (frequency, amplitude, or a YADE ``gamma`` as ``A = gamma g / (2 pi
f)^2``, ...) and ``run.duration`` replace the SCENE's; records after
``run.duration`` are not compared. A protocol table gives its amplitudes as the
steps. ``--no-match`` runs the SCENE as is.

Start: the SCENE's value of each key (after ``--set``). Bounds: the schema's range of
the key, narrowed by ``--bounds`` (either side may be empty). Output: estimates,
standard errors (``cov = inv(J^T J) 2 cost / (m - p)``, the keys' units), correlation,
the final residual (cost, rms, relative to each history's scale), model runs,
optimiser status. ``--json``: ``parameters`` {KEY: {``value``, ``stderr``, ...}},
``correlation``, ``residual`` {``cost``, ``rms``, ``points``}, ``runs``, ``success``,
``message``, ``histories``, ``warnings``, ``output``, ``wall_time``. ``-o FIT.toml``
writes the fitted values as nested TOML tables (refused if the file exists, unless
``--force``; never a file being read).

Exit codes: 0 converged; 2 bad input (unknown key, a key not holding one number, bounds
excluding the start, a missing or non-HDF5 file, a history without ``settlement``, no
data), before any model run; 3 no convergence within ``--max-runs`` or a model run
that failed numerically. On exit 3 ``--json`` still prints the object, at the best
point reached (``success`` false, standard errors null), and ``-o`` is not written.
"""

import os
import shlex
import sys
import time

from sim.cli import add_set_option, json_line
from sim.errors import InputError
from sim.fit import DEFAULT_MAX_RUNS, DYNAMICS_TABLES, FitError, fit, fragment_toml
from sim.scene.load import load_scene

#: seconds of wall time between progress lines on stderr (and before the first)
PROGRESS_EVERY = 2.0


EPILOG = ("Conditions: each history gives the model its own conditions, from its stored scene (/scene attr "
          "toml, written by `sim run` and the YADE scripts): the [excitation] keys it states (frequency, amplitude, "
          "or gamma as A = gamma g / (2 pi f)^2, ...) and run.duration replace the SCENE's; bin, material, layers "
          "and model stay the SCENE's; records after run.duration are not compared. A .csv protocol table "
          "(amplitude,settlement in m) needs a steps scene and gives its amplitudes as the steps; a .csv table of "
          "modes (mode,frequency in Hz) or of transmissibility (frequency,base,top in Hz, m, m) is compared with "
          "sim modes / sim steady in logarithms. --no-match runs "
          "the SCENE as is. Exit codes: 0 converged, 2 bad input (before any model run), 3 no convergence within "
          "--max-runs or a model run failed (--json still prints the best point; -o is not written).")


def add_args(p):
    p.epilog = EPILOG
    p.add_argument("scene", help="named scene (see `sim scenes`) or path to a .toml file: the model")
    p.add_argument("data", nargs="*", metavar="HISTORY.h5",
                   help="settlement histories (HDF5), protocol tables (.csv, header amplitude,settlement in m), or "
                        "tables of modes (mode,frequency) or transmissibility (frequency,base,top)")
    p.add_argument("--params", action="append", metavar="KEY,KEY...",
                   help="dotted scene keys to fit, comma-separated (repeatable), e.g. "
                        "material.unit_area_rigidity,model.relaxation_time")
    p.add_argument("--bounds", action="append", metavar="KEY=LO:HI",
                   help="bounds of a fitted key (default: the schema's range; a side may be empty); repeatable")
    add_set_option(p, "material.friction_angle=28")
    p.add_argument("--no-match", dest="match", action="store_false",
                   help="run the scene as is; by default each history sets the model's [excitation] "
                        "(frequency, amplitude or gamma, ...) and run.duration from its stored scene")
    p.add_argument("--max-runs", type=int, default=DEFAULT_MAX_RUNS, metavar="N",
                   help=f"most model runs the fit may make (default {DEFAULT_MAX_RUNS}); beyond: exit 3")
    p.add_argument("-o", "--output", default=None, metavar="FIT.toml",
                   help="write the fitted values as a TOML fragment (nested tables); an existing file is "
                        "refused unless --force")
    p.add_argument("--force", action="store_true", help="replace an existing -o file (never one being read)")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object on stdout")
    p.add_argument("--quiet", action="store_true", help="no progress or summary on stderr")
    p.add_argument("--executor", choices=("serial", "local", "dask"), default="serial",
                   help="where the model runs of each finite-difference Jacobian go: in turn (serial), side by side "
                        "on a local process pool or a Dask cluster (pays when a model run takes seconds)")
    p.add_argument("--workers", type=int, help="workers of the local pool or of a started LocalCluster")
    p.add_argument("--scheduler", metavar="ADDR", help="address of a running Dask scheduler")


def _check_output(path, force, protect):
    """Refuse an output that would destroy something (exit 2), before any model run."""
    if not path.strip():
        raise InputError("`-o` must name a TOML file, got an empty name")
    if os.path.isdir(path):
        raise InputError(f"{path}: is a directory; give a file name for the fitted values (-o FIT.toml)")
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        raise InputError(f"{path}: directory {parent} does not exist")
    if not os.path.lexists(path):
        return
    for other in protect:
        if other and os.path.exists(other) and os.path.samefile(path, other):
            raise InputError(f"{path}: is a file being read (scene or data); write the fit to another file")
    if not force:
        raise InputError(f"{path}: exists; use --force to overwrite it, or choose another -o")


def _write(path, text):
    tmp = f"{path}.tmp{os.getpid()}"
    try:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except OSError as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise InputError(f"{path}: cannot write: {exc.strerror or exc}") from None


class _Progress:
    """A line on stderr every PROGRESS_EVERY s of a long fit: runs so far and the cost."""

    def __init__(self, enabled):
        self.enabled = enabled
        self.t0 = self.last = time.perf_counter()

    def __call__(self, runs, cost, best):
        now = time.perf_counter()
        if self.enabled and now - self.last >= PROGRESS_EVERY:
            self.last = now
            print(f"sim fit: {runs} model runs, {now - self.t0:.0f} s: cost {cost:.4g} (best {best:.4g})",
                  file=sys.stderr)


def _value(x):
    return "-" if x is None else f"{x:.6g}"


def _bound(x, side):
    return side if x is None else f"{x:.6g}"


def _condition(value):
    if isinstance(value, list):
        return f"({len(value)} values)"
    return _value(value) if isinstance(value, float) else str(value)


def _summary(result, args):
    n = len(result["histories"])
    lines = [f"sim fit: {result['scene']}, {len(result['parameters'])} parameter(s) against {n} file(s) "
             f"({result['residual']['points']} points): {result['runs']} model runs, "
             f"{result['wall_time']:.3g} s"]
    width = max(len(k) for k in result["parameters"])
    for key, e in result["parameters"].items():
        unit = f" {e['unit']}" if e["unit"] else ""
        lines.append(f"  {key:<{width}}  {_value(e['value'])} +- {_value(e['stderr'])}{unit}   "
                     f"(start {_value(e['start'])}, bounds {_bound(e['lo'], '-inf')}..{_bound(e['hi'], 'inf')})")
    keys = list(result["parameters"])
    if result["correlation"] is not None and len(keys) > 1:
        pairs = [f"{keys[i]} x {keys[j]} {result['correlation'][i][j]:+.3f}"
                 for i in range(len(keys)) for j in range(i + 1, len(keys))]
        lines.append("  correlation: " + "; ".join(pairs))
    res = result["residual"]
    lines.append(f"  residual: cost {res['cost']:.4g}, rms {res['rms']:.4g} (in units of each file's largest "
                 "settlement; ln(model / measured) for a table of modes or transmissibility)")
    for h in result["histories"]:
        cond = ", ".join(f"{k} {_condition(v)}" for k, v in h["conditions"].items())
        scale = "ln(model / measured)" if h["kind"] in DYNAMICS_TABLES else f"scale {h['scale'] * 1e3:.4g} mm"
        lines.append(f"  {h['path']}: {h['points']} points, rms {h['rms']:.4g}, {scale}"
                     + (f"; {cond}" if cond else ""))
    lines.append(f"  optimiser: {result['message']}")
    lines += [f"  warning: {w}" for w in result["warnings"]]
    fitted = result["parameters"]
    sets = [f"--set {shlex.quote(s)}" for s in args.overrides if s.partition("=")[0].strip() not in fitted]
    sets += [f"--set {k}={e['value']!r}" for k, e in result["parameters"].items()]
    lines.append(f"  use: sim run {args.scene} {' '.join(sets)}")
    if result.get("output"):
        lines.append(f"  wrote {result['output']}")
    print("\n".join(lines), file=sys.stderr)


def run(args):
    if not args.data:
        raise InputError("no data: give at least one HISTORY.h5 (or protocol table .csv) after the scene")
    if args.params is None:
        raise InputError("--params is required: the dotted scene keys to fit, e.g. --params "
                         "material.unit_area_rigidity,model.relaxation_time")
    from sim.fit.parameters import parse_bounds, parse_keys

    keys = parse_keys(args.params)
    bounds = parse_bounds(args.bounds, keys)
    scene = load_scene(args.scene, args.overrides)
    if args.output is not None:
        _check_output(args.output, args.force, [scene.source, *args.data])
    progress = _Progress(not (args.json or args.quiet))
    executor = None
    if args.executor != "serial" or args.scheduler:
        from sim.sweep.executors import make_executor

        executor = make_executor(args.executor, args.workers, args.scheduler)  # exit 2 if it cannot start
    try:
        result = fit(scene, args.data, keys, bounds=bounds, match=args.match, max_runs=args.max_runs,
                     progress=progress, executor=executor)
    except FitError as exc:
        if args.json and exc.result is not None:
            exc.result["output"] = None
            print(json_line(exc.result))
        raise
    finally:
        if executor is not None:
            executor.close()
    result["output"] = args.output
    text = json_line(result)  # a result strict JSON refuses (not finite) is exit 3 before anything is written
    if args.output is not None:
        data = ", ".join(os.path.basename(p) for p in args.data)
        header = [f"sim fit: {scene.name} ({scene.source}) against {data}",
                  f"{result['runs']} model runs, residual rms {result['residual']['rms']:.3g} "
                  "(of each file's largest settlement); +- one standard error",
                  "merge these tables into a scene, or give each value as --set KEY=VALUE"]
        _write(args.output, fragment_toml(result, header))
    if args.json:
        print(text)
    elif not args.quiet:
        _summary(result, args)
    return 0
