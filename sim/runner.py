"""A run to a history file: stepping, flushing, checkpoints, signals, resume, summary.

``run_to_file(scene, path)`` steps a :class:`~sim.integrate.Simulation` in chunks,
appends the records to the history at least every ``run.flush_interval`` seconds
of wall time (default 2 s, at most 5 s), together with a checkpoint of the full
state, so that a killed run leaves a readable file holding every record up to the
last flush, and ``resume=True`` continues it bit-identically. SIGINT/SIGTERM
flush, mark the file ``interrupted`` and return 130/143. A write error (disk
full) stops the run, marks the file ``failed`` if it still can, and raises.
"""

import hashlib
import math
import os
import shutil
import signal
import sys
import time

import numpy as np

from sim.core.observables import LAYER_OBSERVABLES, N_SCALARS, SCALAR_OBSERVABLES
from sim.errors import HistoryError, NumericalError, SceneError
from sim.excitation import STEP_END_RTOL, step_ends
from sim.history.reader import MEASURED_AMPLITUDES
from sim.history.writer import HistoryWriter, check_output
from sim.integrate import Simulation

#: layer-steps per second assumed for the estimate printed before a run starts (the
#: compiled kernel does 0.5-1e8 with friction and wedge-in; the progress bar then
#: measures the real rate)
NOMINAL_RATE = {"numba": 5e7, "numpy": 5e5}
#: a run whose estimated wall time exceeds this (s) gets its estimate printed
LONG_RUN = 60.0
#: s, a run estimated to take longer is refused unless `run.wall_time_limit` is raised (24 h)
WALL_TIME_LIMIT = 86400.0
#: records held in memory between flushes are bounded to about this many bytes
RECORD_BUFFER_BYTES = 16e6


class SignalFlag:
    """Turn SIGINT/SIGTERM into a flag checked between chunks (a sweep's point holds one too, around its
    run: sim.sweep.task). A signal that comes after the last check
    (while the final records are flushed) is not acted on here: on leaving, it is handed to the handler
    that was there before, when that is a Python handler of the caller's (a sweep's point notes it and
    the sweep stops; the default handlers are not called: the run is complete and is finalized)."""

    def __init__(self):
        self.received = None
        self.handled = False
        self._old = {}

    def __enter__(self):
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                self._old[sig] = signal.signal(sig, self._handler)
            except ValueError:  # not the main thread
                pass
        return self

    def _handler(self, signum, frame):
        self.received = signum

    def __exit__(self, *exc):
        for sig, old in self._old.items():
            signal.signal(sig, old)
        old = self._old.get(self.received)
        if self.received is not None and not self.handled and callable(old) and old is not signal.default_int_handler:
            old(self.received, None)


class Progress:
    """A one-line progress bar on stderr (only on a terminal, only for long runs)."""

    def __init__(self, total_steps, enabled):
        self.total = max(total_steps, 1)
        self.enabled = enabled and sys.stderr.isatty()
        self.t0 = time.perf_counter()
        self.last = 0.0
        self.shown = False

    def update(self, step, note=""):
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self.t0 < 2.0 or now - self.last < 0.25:
            return
        self.last = now
        frac = step / self.total
        eta = (now - self.t0) * (1 - frac) / frac if frac > 0 else math.inf
        bar = "#" * int(30 * frac)
        sys.stderr.write(f"\r[{bar:<30}] {100 * frac:5.1f}%  eta {eta:6.1f} s {note}")
        sys.stderr.flush()
        self.shown = True

    def close(self):
        """Erase the bar (the summary line follows on stderr)."""
        if self.shown:
            sys.stderr.write(f"\r{' ' * 70}\r")


def scene_digest(text):
    return hashlib.sha256(text.encode()).hexdigest()


def _scalar_units(sim):
    """Units of the scalar observables this run writes, in record-column order."""
    return {name: SCALAR_OBSERVABLES[name] for name in sim.scalar_names}




def protocol_table(exc, times, top, floor, settlement):
    """One row per amplitude step: prescribed amplitude, measured floor and top amplitude, settlement.

    Every step that the records reach (to :data:`STEP_END_RTOL` of its end time) has a
    row. Measured amplitudes are half the peak-to-peak of the records in the last drive
    period of the step: NaN when fewer than two records fall in it (a record interval
    longer than half the period); :func:`amplitude_note` then says why.
    """
    rows = {"amplitude": [], "floor_amplitude": [], "top_amplitude": [], "settlement": [], "t_end": []}
    period = 1.0 / exc.frequency
    for k, (amp, t_end) in enumerate(zip(exc.prescribed, step_ends(exc))):
        slack = STEP_END_RTOL * max(abs(t_end), period)
        if times.size == 0 or times[-1] < t_end - slack:
            break
        sel = (times > t_end - period - slack) & (times <= t_end + slack)
        last = np.nonzero(times <= t_end + slack)[0][-1]
        rows["amplitude"].append(float(amp))
        rows["floor_amplitude"].append(float(np.ptp(floor[sel]) / 2) if sel.sum() > 1 else math.nan)
        rows["top_amplitude"].append(float(np.ptp(top[sel]) / 2) if sel.sum() > 1 else math.nan)
        rows["settlement"].append(float(settlement[last]))
        rows["t_end"].append(float(t_end))
    return rows


def amplitude_note(rows, record_interval, frequency):
    """Why measured amplitudes of a :func:`protocol_table` are NaN (text), or None when none is."""
    missing = sum(math.isnan(v) for v in rows["floor_amplitude"])
    if not missing:
        return None
    period = 1.0 / frequency
    total = len(rows["floor_amplitude"])
    steps = "every step" if missing == total else f"{missing} of {total} steps"
    return (f"{', '.join(MEASURED_AMPLITUDES)} not measured for {steps}: fewer than 2 records (every "
            f"{record_interval:.6g} s) fall in the last drive period ({period:.6g} s) of a step; "
            f"run.record_interval <= {period / 2:.6g} s measures them")


def amplitude_at_limit(amplitudes, settlements, limit, rtol=1e-3):
    """Amplitude at which the settlement reaches its densest-packing limit (m), or None.

    Settlement grows about linearly with amplitude until the cap (Sec. 4.5, Figs.
    4-5..4-7), so the amplitude is extrapolated by a secant through the last two steps
    below the cap (through the origin if only one is below). A step counts as capped
    when its settlement is within ``rtol`` of ``limit``.
    """
    a = np.asarray(amplitudes, float)
    s = np.asarray(settlements, float)
    capped = np.nonzero(s >= (1.0 - rtol) * limit)[0]
    if capped.size == 0:
        return None
    k = capped[0]
    if k == 0:
        return float(a[0])
    a1, s1 = a[k - 1], s[k - 1]
    a0, s0 = (a[k - 2], s[k - 2]) if k >= 2 else (0.0, 0.0)
    if s1 <= s0:
        return float(a[k])
    return float(min(a1 + (limit - s1) * (a1 - a0) / (s1 - s0), a[k]))


def _gb(nbytes):
    return f"{nbytes / 1e9:.3g} GB" if nbytes >= 1e8 else f"{nbytes / 1e6:.3g} MB"


def _available_memory():
    """Bytes of memory available to a new allocation (MemAvailable), or None."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def record_capacity(sim):
    """Records buffered in memory between sinks: at most :data:`RECORD_BUFFER_BYTES`, 1..8192."""
    row = 8 * (N_SCALARS + 1 + len(sim.layer_names) * sim.chain.n)
    return int(max(1, min(8192, RECORD_BUFFER_BYTES // row)))


def estimate(sim, writer_rows):
    """What a run will cost, before it steps: dict of steps, records, seconds and bytes.

    ``memory`` counts the packed state and tables already built, the record buffer,
    the drive samples of one kernel call and the HDF5 chunk buffers (about three
    chunks per per-layer dataset: data, compressed copy, checkpoint tail). ``file``
    is the uncompressed size of every record (step, time, scalars, per-layer values),
    of the model arrays and of the two checkpoint slots (each the packed state and
    accumulators plus an uncompressed tail of one chunk of records, see
    :mod:`sim.history.writer`): an upper bound, gzip usually writes 2-5x less
    of the records. ``checkpoint`` is the slots' part of ``file``.
    """
    n, kinds = sim.chain.n, len(sim.layer_names)
    steps = sim.n_steps - sim.step
    records = steps // sim.rec_every + 2
    row = 8 * (2 + len(sim.scalar_names) + kinds * n)
    b = sim.bundles
    arrays = sum(a.nbytes for bundle in (b.const, b.state, b.tables, b.scratch) for a in bundle)
    buffers = record_capacity(sim) * row + 5 * 8 * sim.integrator.max_chunk
    chunks = 3 * kinds * 8 * writer_rows * n
    checkpoint = 2 * (sum(a.nbytes for a in sim.checkpoint_arrays().values()) + writer_rows * row)
    return {"steps": steps, "records": records, "layer_steps": steps * n,
            "wall_time": steps * n / NOMINAL_RATE.get(sim.backend, NOMINAL_RATE["numpy"]),
            "memory": arrays + buffers + chunks, "file": records * row + 8 * n * 8 + checkpoint,
            "checkpoint": checkpoint}


def check_resources(sim, est, path):
    """Refuse (SceneError, exit 2) a run whose estimate exceeds the memory, disk or wall-time limit."""
    _check_space(sim, est, path)
    _check_wall_time(sim, est)


def _check_wall_time(sim, est):
    limit = sim.scene.section("run").get("wall_time_limit", WALL_TIME_LIMIT)
    if est["wall_time"] > limit:
        rate = NOMINAL_RATE.get(sim.backend, NOMINAL_RATE["numpy"])
        raise SceneError(f"the run would take about {_duration_text(est['wall_time'])} of wall time "
                         f"({est['steps']:.3g} steps of {sim.dt:.3g} s x {sim.chain.n} layers at {rate:.0e} "
                         f"layer-steps/s), above `run.wall_time_limit` = {limit:g} s ({limit / 3600:.3g} h): shorten "
                         "`run.duration`, use fewer layers (`layers.count`), check the stiffness that sets the "
                         "step, or raise `run.wall_time_limit` (s)", key="run.wall_time_limit",
                         source=sim.scene.source)


def _check_space(sim, est, path):
    run = sim.scene.section("run")
    kinds = len(sim.layer_names)
    what = (f"{est['records']} records x {sim.chain.n} layers x {kinds} per-layer observable(s)" if kinds
            else f"{est['records']} records")
    avail = _available_memory()
    limit = run.get("memory_limit")
    mem_limit = limit * 1e9 if limit is not None else (0.8 * avail if avail else None)
    if mem_limit is not None and est["memory"] > mem_limit:
        source = "`run.memory_limit`" if limit is not None else "80 % of the available memory"
        raise SceneError(f"the run needs about {_gb(est['memory'])} of memory ({sim.chain.n} layers), above "
                         f"{source} ({_gb(mem_limit)}): use fewer layers (`layers.count`), record fewer per-layer "
                         "observables (`run.record`), or raise `run.memory_limit` (GB)", key="run.memory_limit",
                         source=sim.scene.source)
    if path is None:
        if mem_limit is not None and est["memory"] + est["file"] > mem_limit:
            raise SceneError(f"a history kept in memory would need about {_gb(est['file'])} ({what}), above "
                             f"the memory limit ({_gb(mem_limit)}): write it to a file, record less "
                             "(`run.record`, `run.record_interval`) or raise `run.memory_limit` (GB)",
                             key="run.memory_limit", source=sim.scene.source)
        return
    limit = run.get("disk_limit")
    free = shutil.disk_usage(os.path.dirname(os.path.abspath(path))).free
    disk_limit = limit * 1e9 if limit is not None else 0.95 * free
    if est["file"] > disk_limit:
        source = "`run.disk_limit`" if limit is not None else f"the free space ({_gb(free)}, less 5 %)"
        what += f", and {_gb(est['checkpoint'])} of checkpoints"
        raise SceneError(f"the history would need up to {_gb(est['file'])} on disk ({what}, uncompressed), above "
                         f"{source}: record fewer per-layer observables (`run.record`), a longer "
                         "`run.record_interval`, a shorter `run.duration`, or raise `run.disk_limit` (GB; the "
                         "compressed file is usually 2-5x smaller)", key="run.disk_limit", source=sim.scene.source)


def _duration_text(seconds):
    for unit, size in (("days", 86400.0), ("h", 3600.0), ("min", 60.0)):
        if seconds >= size:
            return f"{seconds / size:.3g} {unit}"
    return f"{seconds:.3g} s"


def estimate_text(sim, est):
    """One line: steps, dt, records, wall time, memory and file size of a run."""
    return (f"{est['steps']:.4g} steps of {sim.dt:.4g} s x {sim.chain.n} layers, {est['records']:.4g} records: "
            f"about {_duration_text(est['wall_time'])} of wall time (at {NOMINAL_RATE.get(sim.backend, 0):.0e} "
            f"layer-steps/s), {_gb(est['memory'])} of memory, up to {_gb(est['file'])} on disk")


def _say(quiet, text):
    if not quiet:
        print(f"sim run: {text}", file=sys.stderr)


def _prepare(scene, path, quiet, allow_unstable, resume, backend, force):
    """Checks, the Simulation, its compiled kernel and its history (created, or reopened at its checkpoint).

    The kernel is compiled (or loaded from the cache) before a new history is created,
    so that an interrupt during a first compile leaves no file behind. Returns (sim,
    writer, wall seconds of the run before a resume, seconds spent compiling).
    """
    if path is not None and not resume:
        protect = [scene.source] if scene.source and os.path.exists(scene.source) else []
        check_output(path, force=force, protect=protect)
    try:
        sim = Simulation(scene, backend=backend, allow_unstable=allow_unstable)
    except MemoryError:
        raise SceneError("the scene's arrays do not fit in memory: use fewer layers (`layers.count`)",
                         key="layers.count", source=scene.source) from None
    scene_text = scene.to_toml()
    writer = HistoryWriter(path, _scalar_units(sim), {k: LAYER_OBSERVABLES[k] for k in sim.layer_names},
                           sim.chain.n, force=force)
    for note in sim.warnings:
        _say(quiet, f"warning: {note}")
    attrs = {}
    if resume:
        stored_status = _check_resume(path, scene_text)
        arrays, attrs = writer.reopen()
    try:
        if resume:
            sim.restore(arrays, attrs["step"], attrs)
        est = estimate(sim, writer.rows)
        check_resources(sim, est, path)
        if est["wall_time"] > LONG_RUN:
            _say(quiet, estimate_text(sim, est))
        compile_time = _compile(sim, quiet)
    except BaseException:
        if resume:  # refused or interrupted before a step: the history stays as it was
            writer.f.attrs["status"] = stored_status
            writer.close()
        raise
    if not resume:
        sim.set_initial()
        model = sim.chain.model_arrays()
        if sim.damping.capacity is not None:
            model["friction_capacity"] = (sim.damping.capacity, sim.chain.force_unit)
        writer.create(scene_text, scene.source, model,
                      attrs={"scene_sha256": scene_digest(scene_text), "dt": sim.dt, "record_every": sim.rec_every})
    return sim, writer, float(attrs.get("wall_time", 0.0)), compile_time


def _compile(sim, quiet):
    """Compile (or load from the cache) the kernel, saying so first when it compiles; return seconds."""
    fresh = not sim.kernel_ready()
    if fresh:
        _say(quiet, "compiling the time-stepping kernel for this set of components (the first run only, "
                    "later runs load it from the cache)")
    compile_time = sim.warm_up()
    if fresh or compile_time > 1.0:
        _say(quiet, f"compiled the time-stepping kernel in {compile_time:.1f} s (cached for later runs)")
    return compile_time


def _step_to_end(sim, writer, quiet, wall_before, t_start):
    """Step in chunks, flushing records and a checkpoint every ``run.flush_interval`` s of wall time.

    Returns (status, exit code, message). SIGINT/SIGTERM stop it (interrupted); a
    blow-up is ``failed`` with what was recorded kept; a write error marks the file
    failed if it can and raises HistoryError.
    """
    flush_every = sim.scene.get("run.flush_interval")
    progress = Progress(sim.n_steps, not quiet)
    columns = [list(SCALAR_OBSERVABLES).index(name) for name in sim.scalar_names]
    rec = sim.make_recorder(capacity=record_capacity(sim),
                            sink=lambda steps, times, scal, lay: writer.append(steps, times, scal[:, columns], lay))

    def flush():
        rec.drain()
        writer.checkpoint(sim.checkpoint_arrays(), {"step": sim.step, "dt": sim.dt, **sim.checkpoint_attrs(),
                                                    "wall_time": wall_before + time.perf_counter() - t_start})
        writer.flush()

    chunk = max(1, int(2e6 // sim.chain.n))  # about 20 ms of kernel time per call
    last_flush = time.perf_counter()
    status, code, message = "complete", 0, ""
    try:
        with SignalFlag() as sigs:
            while sim.step < sim.n_steps and sigs.received is None:
                sim.advance(min(chunk, sim.n_steps - sim.step), rec)
                if time.perf_counter() - last_flush >= flush_every:
                    flush()
                    last_flush = time.perf_counter()
                progress.update(sim.step)
            if sigs.received is not None:
                sigs.handled = True
                status, code = "interrupted", (130 if sigs.received == signal.SIGINT else 143)
                message = f"interrupted by {signal.Signals(sigs.received).name} at t = {sim.step * sim.dt:.4g} s"
            else:
                sim.record_final(rec)
            flush()
    except NumericalError as exc:
        status, code, message = "failed", 3, str(exc)
        try:
            rec.drain()
            writer.flush()
        except OSError:
            pass
    except OSError as exc:
        progress.close()
        try:
            writer.finalize("failed", {"error": f"write error: {exc}"})
        except Exception:  # the file may be unwritable now; what was flushed stays readable
            writer.close()
        raise HistoryError(f"write error, run stopped at t = {sim.step * sim.dt:.4g} s: {exc}",
                           path=writer.path) from None
    progress.close()
    return status, code, message


def _jumped_steps(sim):
    """Steps the cycle-jumper extrapolated over in this process (0 without one)."""
    return 0 if sim.jumper is None else sim.jumper.cycles * sim.jumper.p


def _statistics(summary, sim, message):
    """The ``/run`` attributes: the summary's numbers and what else a reader wants to know."""
    stats = {k: v for k, v in summary.items()
             if k not in ("output", "protocol", "complete", "status", "warnings", "cycle_jumps", "cycles_jumped",
                          "cycles") and v is not None}
    stats.update(record_interval=sim.rec_every * sim.dt, n_layers=sim.chain.n, integrator=sim.integrator.name)
    if sim.jumper is not None:  # cycle-jumping (sim.cycles): what was extrapolated rather than stepped
        j = sim.jumper
        stats.update(cycle_jumps=j.jumps, cycles_jumped=j.cycles, cycle_jumps_rejected=j.rejected,
                     cycle_jumping_tol=j.rtol)
    if sim.warnings:
        stats["warnings"] = "; ".join(sim.warnings)
    if sim.record_phase_warning:  # apart, for `sim plot` to repeat beside the floor motion
        stats["record_phase_warning"] = sim.record_phase_warning
    if message:
        stats["message"] = message
    return stats


def run_to_file(scene, path, quiet=False, allow_unstable=False, resume=False, backend="numba", force=False,
                keep_open=False):
    """Run a scene into an HDF5 history; return the summary dict (CLI JSON).

    path : str or None  the history; None keeps it in memory (``keep_open`` implied)
    force : bool  replace an existing file (never the scene, a held or a resumable one)
    keep_open : bool  return the open writer as ``summary["writer"]`` (its ``f`` is the file)

    Before anything is built the output is checked (:func:`sim.history.writer.check_output`);
    before stepping the run's cost is estimated and refused when it exceeds the wall-time,
    memory or disk limit (:func:`check_resources`), and printed when it is long; the
    kernel is compiled before the history is created (a first compile says so first).
    """
    sim, writer, wall_before, compile_time = _prepare(scene, path, quiet, allow_unstable, resume, backend, force)
    t_start = time.perf_counter()
    steps_start = sim.step
    status, code, message = _step_to_end(sim, writer, quiet, wall_before, t_start)
    elapsed = time.perf_counter() - t_start
    summary = {
        "output": None if path is None else str(path),
        "complete": status == "complete",
        "status": status,
        # summed left to right over the springs, as the kernels record it (np.sum's pairwise
        # order can differ in the last bit from the history's final value)
        "settlement": float(sum(sim.state.closure.tolist())),
        "duration": sim.step * sim.dt,
        "steps": sim.step,
        "dt": sim.dt,
        "dt_limit": sim.dt_limit,
        "integrator": sim.integrator.name,
        "wall_time": wall_before + elapsed,
        # steps computed, not those a cycle-jump extrapolated over
        "layer_steps_per_s": (sim.step - steps_start - _jumped_steps(sim)) * sim.chain.n / max(elapsed, 1e-9),
        "compile_time": compile_time,
        "warnings": list(sim.warnings),
    }
    if sim.jumper is not None:
        summary.update(cycle_jumps=sim.jumper.jumps, cycles_jumped=sim.jumper.cycles,
                       cycles=sim.step * sim.dt * sim.excitation.frequency)
    if status == "complete" and sim.excitation.kind == "steps":
        summary["protocol"], summary["max_settlement_amplitude"] = _write_protocol(writer, sim)
    writer.keep_open = writer.keep_open or keep_open
    writer.finalize(status, _statistics(summary, sim, message))
    summary["message"] = message
    summary["exit_code"] = code
    if writer.keep_open:
        summary["writer"] = writer
    return summary


def _write_protocol(writer, sim):
    """Write /protocol; return (rows for the summary, amplitude of maximum settlement m or None)."""
    times, settlement = writer.series("settlement")
    rows = protocol_table(sim.excitation, times, writer.series("top_displacement")[1],
                          writer.series("floor_displacement")[1], settlement)
    limit = sim.settlement_limit
    a_max = amplitude_at_limit(rows["amplitude"], rows["settlement"], limit) if limit else None
    attrs = {"applied_at": sim.excitation.applied_at, "frequency": sim.excitation.frequency,
             "settlement_limit": limit or 0.0}
    note = amplitude_note(rows, sim.rec_every * sim.dt, sim.excitation.frequency)
    if note:
        attrs["amplitude_note"] = note
    if a_max is not None:
        attrs["max_settlement_amplitude"] = a_max
    writer.write_group("protocol", rows, {"amplitude": "m", "floor_amplitude": "m", "top_amplitude": "m",
                                          "settlement": "m", "t_end": "s"}, attrs=attrs)
    return [{"amplitude": a, "settlement": s} for a, s in zip(rows["amplitude"], rows["settlement"])], a_max


def _stored(path):
    """(scene toml, scene source, status, has checkpoint) of a history, via the reader."""
    from sim.history.reader import open_history

    with open_history(path) as h:
        if h.scene_toml is None:
            raise HistoryError("cannot resume: the history stores no scene", path=path)
        return h.scene_toml, h.scene_source, h.status, "checkpoint" in h.groups


def _check_resume(path, scene_text):
    """Refuse a history that cannot be resumed with this scene; return its status."""
    stored, _source, status, has_cp = _stored(path)
    if not has_cp:
        raise HistoryError("cannot resume: the history holds no checkpoint", path=path)
    if status == "complete":
        raise HistoryError("cannot resume: the run is already complete", path=path)
    if stored != scene_text:
        raise SceneError(f"cannot resume {path}: the scene differs from the one the history was started with "
                         "(resume with the same scene and --set values, or start a new run)")
    return status


def stored_scene_text(path):
    """The resolved scene TOML and its source stored in a history (for --resume without a scene)."""
    return _stored(path)[:2]
