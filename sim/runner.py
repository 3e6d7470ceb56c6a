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
import signal
import sys
import time

import numpy as np

from sim.core import layout as L
from sim.errors import HistoryError, NumericalError, SceneError
from sim.history.writer import HistoryWriter
from sim.integrate import Simulation


class _Signals:
    """Turn SIGINT/SIGTERM into a flag checked between chunks."""

    def __init__(self):
        self.received = None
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


def _scalar_units():
    return {name: unit for name, (_col, unit) in L.SCALAR_OBSERVABLES.items()}


def protocol_table(exc, times, top, floor, settlement):
    """One row per amplitude step: prescribed amplitude, measured floor and top amplitude, settlement.

    Measured amplitudes are half the peak-to-peak of the last drive period of the step.
    """
    rows = {"amplitude": [], "floor_amplitude": [], "top_amplitude": [], "settlement": [], "t_end": []}
    period = 1.0 / exc.frequency
    for k, amp in enumerate(exc.prescribed):
        t_end = exc.starts[k] + exc.ramp + exc.holds[k]
        sel = (times > t_end - period - 1e-12) & (times <= t_end + 1e-12)
        if not sel.any():
            break
        last = np.nonzero(times <= t_end + 1e-12)[0][-1]
        rows["amplitude"].append(float(amp))
        rows["floor_amplitude"].append(float(np.ptp(floor[sel]) / 2))
        rows["top_amplitude"].append(float(np.ptp(top[sel]) / 2))
        rows["settlement"].append(float(settlement[last]))
        rows["t_end"].append(float(t_end))
    return rows


def max_settlement_amplitude(amplitudes, settlements, limit, rtol=1e-3):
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


def run_to_file(scene, path, quiet=False, allow_unstable=False, resume=False, backend="numba", stop_after=None):
    """Run a scene into an HDF5 history; return the summary dict (CLI JSON).

    stop_after : float or None  wall seconds after which to stop as if interrupted (tests)
    """
    sim = Simulation(scene, backend=backend, allow_unstable=allow_unstable)
    scene_text = scene.to_toml()
    writer = HistoryWriter(path, _scalar_units(),
                           {k: L.LAYER_OBSERVABLES[k][1] for k in sim.layer_names}, sim.chain.n)
    wall_before = 0.0
    if resume:
        _check_resume(path, scene_text)
        arrays, attrs = writer.reopen()
        sim.restore(arrays, attrs["step"])
        wall_before = float(attrs.get("wall_time", 0.0))
    else:
        sim.set_initial()
        model = sim.chain.model_arrays()
        if sim.damping.capacity is not None:
            model["friction_capacity"] = (sim.damping.capacity, sim.chain.force_unit)
        writer.create(scene_text, scene.source, model,
                      attrs={"scene_sha256": scene_digest(scene_text), "dt": sim.dt, "record_every": sim.rec_every})
    compile_time = sim.warm_up()
    if compile_time > 1.0 and not quiet:
        print(f"sim run: compiled the time-stepping kernel in {compile_time:.1f} s (cached for later runs)",
              file=sys.stderr)
    flush_every = scene.get("run.flush_interval")
    status, code, message = "complete", 0, ""
    t_start = time.perf_counter()
    steps_start = sim.step
    progress = Progress(sim.n_steps, not quiet)

    def sink(steps, times, scal, lay):
        writer.append(steps, times, scal, lay)

    rec = sim.make_recorder(capacity=max(64, min(8192, 250_000 // max(1, sim.chain.n * max(1, len(sim.layer_names))))),
                            sink=sink)

    def flush():
        rec.drain()
        writer.checkpoint(sim.checkpoint_arrays(), {"step": sim.step, "dt": sim.dt,
                                                    "wall_time": wall_before + time.perf_counter() - t_start})
        writer.flush()

    chunk = max(1, int(2e6 // sim.chain.n))  # about 20 ms of kernel time per call
    last_flush = time.perf_counter()
    try:
        with _Signals() as sigs:
            while sim.step < sim.n_steps:
                n = min(chunk, sim.n_steps - sim.step)
                sim.advance(n, rec)
                now = time.perf_counter()
                if now - last_flush >= flush_every:
                    flush()
                    last_flush = now
                progress.update(sim.step)
                if sigs.received is not None or (stop_after is not None and now - t_start > stop_after):
                    signum = sigs.received or signal.SIGINT
                    status = "interrupted"
                    code = 130 if signum == signal.SIGINT else 143
                    message = f"interrupted by {signal.Signals(signum).name} at t = {sim.step * sim.dt:.4g} s"
                    break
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
        raise HistoryError(f"write error, run stopped at t = {sim.step * sim.dt:.4g} s: {exc}", path=path) from None
    wall = wall_before + time.perf_counter() - t_start
    layer_steps = (sim.step - steps_start) * sim.chain.n
    rate = layer_steps / max(time.perf_counter() - t_start, 1e-9)
    summary = {
        "output": str(path),
        "complete": status == "complete",
        "status": status,
        "settlement": float(np.sum(sim.state[L.S_CLOSURE])),
        "duration": sim.step * sim.dt,
        "steps": sim.step,
        "dt": sim.dt,
        "dt_limit": sim.dt_limit,
        "wall_time": wall,
        "layer_steps_per_s": rate,
        "compile_time": compile_time,
    }
    if status == "complete" and sim.excitation.kind == "steps":
        summary["protocol"] = _write_protocol(writer, sim)
        summary["max_settlement_amplitude"] = sim.max_settlement_amplitude
    stats = {k: v for k, v in summary.items()
             if k not in ("output", "protocol", "complete", "status") and v is not None}
    stats["n_layers"] = sim.chain.n
    stats["integrator"] = sim.integrator.name
    if message:
        stats["message"] = message
    progress.close()
    writer.finalize(status, stats)
    summary["message"] = message
    summary["exit_code"] = code
    return summary


def _write_protocol(writer, sim):
    obs = writer.f["observables"]
    times = obs["settlement"]["time"][...]
    rows = protocol_table(sim.excitation, times, obs["top_displacement"]["value"][...],
                          obs["floor_displacement"]["value"][...], obs["settlement"]["value"][...])
    limit = sim.settlement_limit
    a_max = max_settlement_amplitude(rows["amplitude"], rows["settlement"], limit) if limit else None
    attrs = {"applied_at": sim.excitation.applied_at, "frequency": sim.excitation.frequency,
             "settlement_limit": limit or 0.0}
    if a_max is not None:
        attrs["max_settlement_amplitude"] = a_max
    writer.write_group("protocol", rows, {"amplitude": "m", "floor_amplitude": "m", "top_amplitude": "m",
                                          "settlement": "m", "t_end": "s"}, attrs=attrs)
    sim.max_settlement_amplitude = a_max
    return [{"amplitude": a, "settlement": s} for a, s in zip(rows["amplitude"], rows["settlement"])]


def _stored(path):
    """(scene toml, scene source, status, has checkpoint) of a history, via the reader."""
    from sim.history.reader import open_history

    with open_history(path) as h:
        if h.scene_toml is None:
            raise HistoryError("cannot resume: the history stores no scene", path=path)
        return h.scene_toml, h.scene_source, h.status, "checkpoint" in h.groups


def _check_resume(path, scene_text):
    stored, _source, status, has_cp = _stored(path)
    if not has_cp:
        raise HistoryError("cannot resume: the history holds no checkpoint", path=path)
    if status == "complete":
        raise HistoryError("cannot resume: the run is already complete", path=path)
    if stored != scene_text:
        raise SceneError(f"cannot resume {path}: the scene differs from the one the history was started with "
                         "(resume with the same scene and --set values, or start a new run)")


def stored_scene_text(path):
    """The resolved scene TOML and its source stored in a history (for --resume without a scene)."""
    return _stored(path)[:2]
