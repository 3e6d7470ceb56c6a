"""Base excitation: sine, amplitude steps, frequency sweeps; floor or top prescribed.

Every drive is written as a slowly varying complex amplitude ``a(t)`` (a phasor, m)
times a fast phase ``phi(t)``::

    z(t)  = Im(a(t) e^{i phi(t)})
    z'(t) = Im((a'(t) + i phi'(t) a(t)) e^{i phi(t)})

* ``sine``: ``phi = w t``, ``a`` ramps from 0 to the amplitude with a cosine ramp
  of ``ramp_time`` (default 3 periods) so that the floor starts at rest;
* ``steps``: the amplitude moves through ``amplitudes``; each step begins with a
  cosine ramp of ``ramp_time`` from the previous level and then holds for its
  ``hold`` time (step k occupies ramp_time + hold_k);
* ``sweep``: ``phi = 2 pi int f dt`` with f linear or logarithmic in time from
  ``f_start`` to ``f_end`` over ``sweep_time`` (then held at ``f_end``).

``applied_at = "floor"``: ``a`` is the floor amplitude (real). ``"top"``: the scene
gives the amplitude of the TOP layer (thesis Eq. 4-15); the floor is driven with
the complex amplitude that produces it in steady state, ``Z = floor_for_top(A)``,
from the chain's (self-consistent, for friction) transfer function. Times are
``step * dt`` (never accumulated) so that a resumed run sees the same samples.
"""

import math
from dataclasses import dataclass, field

import numpy as np


def cosine_ramp(tau):
    """Smooth 0 -> 1 blend on tau in [0, 1] and its derivative d/dtau."""
    tau = np.clip(tau, 0.0, 1.0)
    return 0.5 * (1.0 - np.cos(np.pi * tau)), 0.5 * np.pi * np.sin(np.pi * tau)


@dataclass
class Excitation:
    """A drive, sampled by :meth:`sample`.

    kind : "none" | "sine" | "steps" | "sweep"
    levels : complex ndarray (K,)  floor phasor of each level (steps: one per step)
    prescribed : ndarray (K,)  the amplitudes as the scene gives them (floor or top)
    starts : ndarray (K,)  s, start of each level's ramp
    ramp : float  s
    """

    kind: str
    frequency: float = 0.0
    levels: np.ndarray = field(default_factory=lambda: np.zeros(0, complex))
    prescribed: np.ndarray = field(default_factory=lambda: np.zeros(0))
    starts: np.ndarray = field(default_factory=lambda: np.zeros(0))
    holds: np.ndarray = field(default_factory=lambda: np.zeros(0))
    ramp: float = 0.0
    applied_at: str = "floor"
    f_start: float = 0.0
    f_end: float = 0.0
    sweep_time: float = 1.0
    sweep_law: str = "linear"
    sweep_table: tuple | None = None  # (freqs, complex floor phasor per unit prescribed amplitude)

    @property
    def max_frequency(self):
        if self.kind == "sweep":
            return max(self.f_start, self.f_end)
        return self.frequency

    def frequency_at(self, t):
        if self.kind != "sweep":
            return np.full_like(t, self.frequency)
        tau = np.clip(t / self.sweep_time, 0.0, 1.0)
        if self.sweep_law == "log":
            return self.f_start * (self.f_end / self.f_start) ** tau
        return self.f_start + (self.f_end - self.f_start) * tau

    def _phase(self, t):
        if self.kind != "sweep":
            return 2.0 * math.pi * self.frequency * t
        f0, f1, big_t = self.f_start, self.f_end, self.sweep_time
        tc = np.minimum(t, big_t)
        if self.sweep_law == "log" and f1 != f0:
            r = math.log(f1 / f0)
            ph = 2.0 * math.pi * f0 * big_t / r * (np.exp(r * tc / big_t) - 1.0)
        else:
            ph = 2.0 * math.pi * (f0 * tc + 0.5 * (f1 - f0) * tc * tc / big_t)
        return ph + 2.0 * math.pi * f1 * np.maximum(t - big_t, 0.0)

    def phasor(self, t):
        """Slow complex amplitude a(t) and its time derivative, floor side."""
        a = np.zeros(t.shape, complex)
        da = np.zeros(t.shape, complex)
        if self.kind == "none":
            return a, da
        prev = 0.0 + 0.0j
        for k, level in enumerate(self.levels):
            start = self.starts[k]
            if start > t[-1]:
                break
            if start + self.ramp < t[0] and (k + 1 == len(self.levels) or self.starts[k + 1] > t[-1]):
                a[:] = level  # holding the last level reached: no ramp inside this window
                da[:] = 0.0
                prev = level
                continue
            blend, dblend = cosine_ramp((t - start) / self.ramp) if self.ramp > 0 else (
                (t >= start).astype(float), np.zeros_like(t))
            active = t >= start
            a = np.where(active, prev + (level - prev) * blend, a)
            if self.ramp > 0:
                da = np.where(active, (level - prev) * dblend / self.ramp, da)
            prev = level
        if self.kind == "sweep" and self.sweep_table is not None:
            freqs, unit = self.sweep_table
            f = self.frequency_at(t)
            g = np.interp(f, freqs, unit.real) + 1j * np.interp(f, freqs, unit.imag)
            dg = np.interp(f, freqs, np.gradient(unit.real, freqs)) + 1j * np.interp(
                f, freqs, np.gradient(unit.imag, freqs))
            dfdt = np.gradient(f, t) if t.size > 1 else np.zeros_like(t)
            da = da * g + a * dg * dfdt
            a = a * g
        return a, da

    def blend(self, t):
        """Row of the level table in force at t and the blend 0..1 toward the next row.

        With rows ``0`` (rest) and ``k + 1`` (level k): at t the value is
        ``row[j] + beta (row[j + 1] - row[j])``, the same cosine ramps as the drive.
        """
        j = np.zeros(t.shape)
        beta = np.zeros(t.shape)
        if self.kind == "none":
            return j, beta
        for k, start in enumerate(self.starts):
            active = t >= start
            if self.ramp > 0:
                b = cosine_ramp((t - start) / self.ramp)[0]
            else:
                b = np.ones_like(t)
            j = np.where(active, float(k), j)
            beta = np.where(active, b, beta)
        return j, beta

    def sample(self, t):
        """Floor displacement (m), velocity (m/s), drive angular frequency (rad/s) and
        the phase rows (sin, cos of the drive phase, level row, level blend), shape (4, T).

        The prescribed boundary (floor, or top for ``applied_at = "top"``) moves as
        ``sin(phase)`` in steady state.
        """
        t = np.asarray(t, float)
        omega = 2.0 * math.pi * self.frequency_at(t) if self.kind != "none" else np.full_like(t, 1.0)
        if self.kind == "none":
            zero = np.zeros_like(t)
            return zero, zero, omega, np.vstack([zero, np.ones_like(t), zero, zero])
        a, da = self.phasor(t)
        ph = self._phase(t)
        s, c = np.sin(ph), np.cos(ph)
        # Im(a e^{i phi}) and Im((a' + i w a) e^{i phi}) in real arithmetic
        z = a.real * s + a.imag * c
        zd = (da.real - omega * a.imag) * s + (da.imag + omega * a.real) * c
        j, beta = self.blend(t)
        return z, zd, omega, np.vstack([s, c, j, beta])


#: relative slack of a step's end against the record times: the ends are sums of ramps and
#: holds (13501.500000000004 s after 15 steps, against the last record at 13501.5 s)
STEP_END_RTOL = 1e-9


def step_ends(exc):
    """End time (s) of each amplitude step of a ``steps`` excitation: its start, ramp and hold."""
    return exc.starts + exc.ramp + exc.holds


def protocol_span_warning(exc, end, record_interval):
    """The warning of a steps protocol whose run does not span it (None when it does).

    ``end`` (s) is the run's last step, where its last record falls. A run that ends before the last
    step does (to :data:`STEP_END_RTOL`, the rule of the protocol table, sim.runner.protocol_table)
    leaves that table with the steps it finished; one that goes on at the last amplitude for more than
    a record interval after it (the protocol scenes run one record past the end) includes that
    shaking in its final settlement.
    """
    if exc.kind != "steps" or not len(exc.starts):
        return None
    ends = step_ends(exc)
    total, n = float(ends[-1]), len(ends)
    slack = STEP_END_RTOL * max(total, 1.0 / exc.frequency)
    if end < total - slack:
        done = int(np.sum(ends <= end + slack))
        return (f"`run.duration` = {end:.6g} s ends before the protocol does ({n} steps of `excitation.amplitudes`, "
                f"{total:.6g} s): {done} of its {n} steps are finished, and the protocol table holds only those; "
                f"set `run.duration` = {total:.6g} to run them all")
    if end > total + record_interval * (1 + 1e-6) + slack:
        return (f"`run.duration` = {end:.6g} s goes on after the protocol's {n} steps end ({total:.6g} s): the "
                f"last amplitude is held {end - total:.6g} s longer, and the final settlement includes that "
                f"shaking (the protocol table's last step ends at {total:.6g} s); set `run.duration` = {total:.6g} "
                "to end with the protocol")
    return None


def build_excitation(scene, floor_for_top=None):
    """Excitation of a validated scene.

    floor_for_top : callable (top_amplitude m, frequency Hz) -> complex floor phasor,
        needed when ``applied_at = "top"``.
    """
    ex = scene.section("excitation")
    kind = ex["type"]
    if kind == "none":
        return Excitation("none")
    top = ex["applied_at"] == "top"
    f_ref = ex["frequency"] if kind != "sweep" else ex["f_start"]
    ramp = ex.get("ramp_time")
    ramp = 3.0 / f_ref if ramp is None else ramp
    if kind == "steps":
        amps = np.asarray(ex["amplitudes"] if isinstance(ex["amplitudes"], list) else [ex["amplitudes"]], float)
        holds = np.broadcast_to(np.asarray(ex["hold"], float), amps.shape).copy()
        starts = np.concatenate(([0.0], np.cumsum(ramp + holds)[:-1]))
    else:
        amps = np.asarray([ex["amplitude"]], float)
        holds = np.asarray([math.inf])
        starts = np.zeros(1)
    exc = Excitation(kind, frequency=ex.get("frequency", 0.0), prescribed=amps, starts=starts, holds=holds,
                     ramp=ramp, applied_at=ex["applied_at"])
    if kind == "sweep":
        exc.f_start, exc.f_end = ex["f_start"], ex["f_end"]
        exc.sweep_time = ex.get("sweep_time") or scene.get("run.duration")
        exc.sweep_law = ex["sweep"]
    if not top:
        exc.levels = amps.astype(complex)
    elif kind == "sweep":
        lo, hi = sorted((exc.f_start, exc.f_end))
        freqs = np.geomspace(lo, hi, 200) if hi > lo else np.array([lo, lo * (1 + 1e-9)])
        unit = np.array([floor_for_top(amps[0], f) for f in freqs]) / (amps[0] if amps[0] > 0 else 1.0)
        exc.sweep_table = (freqs, unit)
        exc.levels = amps.astype(complex)
    else:
        exc.levels = np.array([floor_for_top(a, exc.frequency) if a > 0 else 0.0 for a in amps], complex)
    return exc
