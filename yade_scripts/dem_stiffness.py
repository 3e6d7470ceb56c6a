"""Vertical stiffness of a bed from a sudden gravity step: the analysis, on numpy arrays.

numpy only (no YADE, no scipy), so ``stiffness.py`` analyses its DEM record with it
inside YADE and ``tests/test_dem_stiffness.py`` checks it against exact solutions under
the project's own Python.

Model: a uniform bed of fill height H, bulk density rho and constrained (oedometric)
modulus M on a rigid floor, no wall friction. Raising gravity by dg adds the body force
rho dg per unit volume; the vertical stress at depth s below the surface grows by
rho dg s, the strain by rho dg s / M, so a point at height z above the floor goes down by

    u(z) = rho dg (H z - z^2 / 2) / M,        u(H) = rho dg H^2 / (2 M)      (1)

(:func:`compression_at`, :func:`uniform_compression`). With rho H = m / A (bed mass m
over the floor area A) the surface's compression delta gives the apparent modulus

    M = rho dg H^2 / (2 delta) = (m dg / A) H / (2 delta)                    (2)

(:func:`modulus_from_compression`): "apparent" because wall friction carries part of
the extra weight (the measured share is reported too), which makes M look stiffer than
the bed's own. The column's lowest vertical mode, fixed at the floor and free at the
top, has the frequency

    f1 = sqrt(M / rho) / (4 H)                                                (3)

(:func:`column_frequency`). A sudden step excites mostly that mode (the top's share of
mode n falls as 1/(2n-1)^3), so the surface rings about its new rest height as
u(t) - u_inf = -delta e^{-zeta w t} cos(w_d t): :func:`ringing` takes its frequency
from the zero crossings of the detrended signal (a crossing counts once the signal has
gone past a threshold on the other side, so noise near zero adds none), the damping
ratio from the decay of the half-cycle extremes, and an FFT peak as a check.
"""

import math

import numpy as np

import dem_measure as dm

#: a sphere stays in the frozen surface when its top is within this many cells of its
#: column's highest
FROZEN_DEPTH = 1.0
#: share of each phase, at its end, averaged for the rest values
TAIL = 1.0 / 3.0
#: crossing threshold: this many standard deviations of the noise of the rest signal ...
NOISE_SIGMAS = 3.0
#: ... and at least this share of the step's static change
REL_THRESHOLD = 0.02
#: a crossing is usable when the half cycles on both sides reach this many thresholds
MIN_EXTREME = 2.0
#: a half period outside this range of the median ends the usable ringing
HALF_PERIOD_RANGE = (0.6, 1.5)
#: zero padding of the FFT (times the record length)
FFT_PAD = 16
#: the FFT peak is sought above this many cycles per record (below: creep, not ringing)
FFT_MIN_CYCLES = 4.0


# --------------------------------------------------------------------------
# the uniform column, Eq. (1)-(3)
# --------------------------------------------------------------------------
def compression_at(rho, dg, H, M, z):
    """Downward displacement u(z) of the point at height ``z`` (m) above the floor, Eq. (1).

    rho : kg/m^3, dg : m/s^2, H : m, M : Pa.  Returns m.
    """
    return rho * dg * (H * z - 0.5 * z * z) / M


def uniform_compression(rho, dg, H, M):
    """Compression of the surface, rho dg H^2 / (2 M) (m), Eq. (1) at z = H."""
    return compression_at(rho, dg, H, M, H)


def modulus_from_compression(rho, dg, H, delta, z=None):
    """Apparent constrained modulus M (Pa) from the compression ``delta`` (m), Eq. (2).

    ``delta`` is the drop of the point at height ``z`` above the floor (default the
    surface, z = H). NaN unless delta > 0.
    """
    z = H if z is None else z
    if not (delta > 0 and math.isfinite(delta)):
        return float("nan")
    return rho * dg * (H * z - 0.5 * z * z) / delta


def column_frequency(M, rho, H):
    """Lowest vertical frequency of the uniform column on a rigid floor (Hz), Eq. (3)."""
    if not (M > 0 and math.isfinite(M)):
        return float("nan")
    return math.sqrt(M / rho) / (4.0 * H)


def modulus_from_frequency(f, rho, H):
    """The modulus M (Pa) whose uniform column has the lowest frequency ``f`` (Hz),
    rho (4 H f)^2 (Eq. 3 inverted)."""
    if not (f > 0 and math.isfinite(f)):
        return float("nan")
    return rho * (4.0 * H * f) ** 2


# --------------------------------------------------------------------------
# the surface, with its columns frozen
# --------------------------------------------------------------------------
class FrozenSurface:
    """dem_measure's surface height with the columns' spheres fixed at a reference state.

    The median of the column maxima (``dem_measure.surface_height``) jumps when a sphere's
    centre crosses a column's edge, by up to a diameter in that column: far more than the
    micrometres of a gravity step. Here each column keeps the spheres it held at the
    reference whose top was within :data:`FROZEN_DEPTH` cells of its highest, so the
    height is continuous, equal to ``surface_height`` at the reference, and needs only
    those spheres' heights.

    Parameters
    ----------
    pos : ndarray, shape (n, 3)  m, sphere centres at the reference
    radius : ndarray, shape (n,)  m
    disc_radius, cell : float  m, as for ``dem_measure.surface_height``
    """

    def __init__(self, pos, radius, disc_radius, cell):
        column, self.n_columns = dm.surface_columns(pos, disc_radius, cell)
        top = pos[:, 2] + radius
        best = dm.column_maxima(top, column, self.n_columns)
        kept = np.nonzero(column >= 0)[0]
        #: indices (into the spheres) of the spheres that carry the surface
        self.members = kept[top[kept] > best[column[kept]] - FROZEN_DEPTH * cell]
        self.column = column[self.members]
        self.radius = np.asarray(radius, dtype=float)[self.members]

    def height(self, z, floor_z):
        """Surface height above the floor (m) from the centre heights ``z`` (m, shape
        (len(members),)) of :attr:`members`; NaN when the disc held no sphere."""
        if self.n_columns == 0:
            return float("nan")
        return float(np.median(dm.column_maxima(z + self.radius, self.column, self.n_columns))
                     - floor_z)


# --------------------------------------------------------------------------
# signals
# --------------------------------------------------------------------------
def window(t, t0, t1):
    """Mask of the samples with t0 <= t < t1."""
    t = np.asarray(t, dtype=float)
    return (t >= t0) & (t < t1)


def tail_mean(t, y, t0, t1, tail=TAIL):
    """Mean and standard deviation of ``y`` over the last ``tail`` of [t0, t1)."""
    sel = window(t, t1 - tail * (t1 - t0), t1)
    y = np.asarray(y, dtype=float)[sel]
    if len(y) == 0:
        return float("nan"), float("nan")
    return float(y.mean()), float(y.std())


def detrended_std(t, y):
    """Standard deviation of ``y`` about its least-squares line (NaN below 3 samples)."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if len(t) < 3:
        return float("nan")
    tc = t - t.mean()
    return float(np.std(y - np.polyval(np.polyfit(tc, y, 1), tc)))


def drift(t, y):
    """Slope of the least-squares line through (t, y) (unit of y per s); NaN below 2 samples."""
    t = np.asarray(t, dtype=float)
    if len(t) < 2:
        return float("nan")
    return float(np.polyfit(t - t.mean(), np.asarray(y, dtype=float), 1)[0])


def _crossings(t, d, thr):
    """Zero crossings of ``d`` with hysteresis ``thr``.

    The signal is "above" once d > thr and "below" once d < -thr; each change counts one
    crossing, at the zero of the least-squares line through the samples of the transit
    (from the last sample beyond the threshold on the old side to the first on the new),
    which noise near zero does not bias. Returns the crossing times and, per half cycle
    between two crossings and after the last, the extreme |d| and its time (the first
    half cycle starts at the first sample).
    """
    state = 0
    last_out = 0            # last sample beyond the threshold on the current side
    cross = []
    ext, ext_t = [], []
    cur, cur_t = 0.0, t[0]
    for i in range(len(d)):
        s = 1 if d[i] > thr else (-1 if d[i] < -thr else 0)
        if s != 0 and s != state:
            if state != 0:
                tt, dd = t[last_out:i + 1], d[last_out:i + 1]
                slope, icpt = np.polyfit(tt - tt[0], dd, 1)
                tc = tt[0] - icpt / slope if slope != 0 else 0.5 * (tt[0] + tt[-1])
                tc = min(max(tc, tt[0]), tt[-1])
                cross.append(tc)
                ext.append(cur)
                ext_t.append(cur_t)
                cur, cur_t = 0.0, tc
            state = s
        if s != 0 and s == state:
            last_out = i
        if abs(d[i]) > cur:
            cur, cur_t = abs(d[i]), t[i]
    ext.append(cur)
    ext_t.append(cur_t)
    return np.array(cross), np.array(ext), np.array(ext_t)


def fft_peak(t, d, f_min=0.0):
    """Frequency (Hz) of the largest peak of |FFT| of ``d`` (uniform samples), above f_min.

    The least-squares line is removed first (a slow creep would otherwise give the
    largest peak); Hann window, zero padding :data:`FFT_PAD`, parabolic interpolation
    of the peak.
    """
    t = np.asarray(t, dtype=float)
    if len(t) < 8:
        return float("nan")
    dt = (t[-1] - t[0]) / (len(t) - 1)
    n = FFT_PAD * len(t)
    d = np.asarray(d, dtype=float)
    x = (d - np.polyval(np.polyfit(t - t[0], d, 1), t - t[0])) * np.hanning(len(t))
    a = np.abs(np.fft.rfft(x, n))
    f = np.fft.rfftfreq(n, dt)
    a[f <= f_min] = 0.0
    k = int(np.argmax(a))
    if 0 < k < len(a) - 1 and a[k] > 0:
        y0, y1, y2 = np.log(a[k - 1] + 1e-300), np.log(a[k]), np.log(a[k + 1] + 1e-300)
        den = y0 - 2 * y1 + y2
        shift = 0.5 * (y0 - y2) / den if den != 0 else 0.0
        return float(f[k] + shift * (f[1] - f[0]))
    return float(f[k])


def ringing(t, y, rest, noise, step):
    """Frequency and damping ratio of the ringing of ``y`` about its new rest value.

    Parameters
    ----------
    t : ndarray, shape (n,)  s, from the step (uniform samples)
    y : ndarray, shape (n,)  the signal (any unit)
    rest : float  its rest value after the step (the tail mean)
    noise : float  standard deviation of the signal at rest (same unit)
    step : float  the static change of the signal (same unit; its size sets the threshold)

    Returns
    -------
    dict with ``frequency`` (Hz, from the zero crossings: (n - 1) / (2 (t_n - t_1)) over
    the n usable crossings), ``frequency_fft`` (Hz), ``damping_ratio`` (from the
    least-squares slope -sigma of ln(extreme) against time over the usable half cycles:
    zeta = sigma / sqrt(sigma^2 + w_d^2)), ``crossings`` (the number used), ``threshold``,
    ``half_cycles`` (used for the damping), ``ringing_end`` (s, last usable crossing),
    ``overshoot`` (the first swing past the rest value over the step, |extreme| of the
    second half cycle / of the first) and ``damping_ratio_overshoot`` (the damping ratio
    of a single mode with that overshoot, -ln(os) / sqrt(pi^2 + ln(os)^2): the first
    swing's, where the later ringing may decay more slowly),
    ``extremes``, ``extreme_times``. NaN where fewer than 3 crossings (frequency) or 3
    half cycles (damping) are usable.
    """
    t = np.asarray(t, dtype=float)
    d = np.asarray(y, dtype=float) - rest
    thr = max(NOISE_SIGMAS * (noise if math.isfinite(noise) else 0.0),
              REL_THRESHOLD * abs(step))
    out = {"frequency": float("nan"), "frequency_fft": float("nan"),
           "damping_ratio": float("nan"), "crossings": 0, "threshold": float(thr),
           "half_cycles": 0, "ringing_end": float("nan"), "overshoot": float("nan"),
           "damping_ratio_overshoot": float("nan"),
           "extremes": np.zeros(0), "extreme_times": np.zeros(0)}
    if len(t) < 8 or not thr > 0:
        return out
    cross, ext, ext_t = _crossings(t, d, thr)
    # the usable ringing: crossings between half cycles that reach MIN_EXTREME thresholds,
    # with half periods near their median, from the first crossing on
    big = np.nonzero(ext < MIN_EXTREME * thr)[0]
    n = min(len(cross), max(0, int(big[0]) - 1) if len(big) else len(cross))
    if n >= 2:
        half = np.diff(cross[:n])
        med = np.median(half)
        ok = (half > HALF_PERIOD_RANGE[0] * med) & (half < HALF_PERIOD_RANGE[1] * med)
        bad = np.nonzero(~ok)[0]
        n = int(bad[0]) + 1 if len(bad) else n
    if n >= 3:
        out["frequency"] = float((n - 1) / (2.0 * (cross[n - 1] - cross[0])))
        out["crossings"] = n
        out["ringing_end"] = float(cross[n - 1])
    out["frequency_fft"] = fft_peak(t, d, FFT_MIN_CYCLES / (t[-1] - t[0]))
    # the first swing past the rest value over the step: a step response's overshoot
    if n >= 1 and ext[0] > 0:
        os_ = min(ext[1] / ext[0], 1.0) if len(ext) > 1 else float("nan")
        lo = math.log(os_) if os_ > 0 else float("-inf")
        out["overshoot"] = float(os_)
        out["damping_ratio_overshoot"] = (float(-lo / math.sqrt(math.pi ** 2 + lo * lo))
                                          if math.isfinite(lo) else 1.0)
    # half cycles wholly between usable crossings (not the first, which starts at the step)
    e, et = ext[1:n], ext_t[1:n]
    out["extremes"], out["extreme_times"] = e, et
    if len(e) >= 3 and (e > 0).all() and math.isfinite(out["frequency"]):
        sigma = -float(np.polyfit(et, np.log(e), 1)[0])
        wd = 2 * math.pi * out["frequency"]
        out["damping_ratio"] = sigma / math.sqrt(sigma * sigma + wd * wd)
        out["half_cycles"] = int(len(e))
    return out


# --------------------------------------------------------------------------
# the whole record
# --------------------------------------------------------------------------
def settled(t, series, window, tol):
    """Whether the bed is at rest at the end of the record: for every signal of
    ``series`` the mean over the last ``window`` (s) and over the window before differ
    by less than ``tol`` (same unit). False while the record is shorter than 2 windows.

    t : ndarray, shape (n,)  s, increasing
    series : sequence of ndarray, shape (n,)
    """
    t = np.asarray(t, dtype=float)
    if len(t) < 4 or t[-1] - t[0] < 2 * window:
        return False
    last = t > t[-1] - window
    prev = (t > t[-1] - 2 * window) & ~last
    if not last.any() or not prev.any():
        return False
    for y in series:
        y = np.asarray(y, dtype=float)
        if not abs(y[last].mean() - y[prev].mean()) < tol:
            return False
    return True


def analyse(rec, t_up, t_down, t_end, dg, mass, area, tail=TAIL, before=None):
    """Every number of a gravity-step record.

    Parameters
    ----------
    rec : dict of ndarray, shape (n,)  ``time`` (s, from the start of the record),
        ``surface_height`` and ``top_layer_height`` (m above the floor), ``floor_force``
        and ``wall_vertical_force`` (N; the floor's downward push, the walls' upward
        friction on the bed)
    t_up, t_down, t_end : float  s, the gravity step up (end of the settle), the step
        back down (end of the loaded phase), the end of the record
    dg : float  m/s^2, the gravity increase
    mass : float  kg, the bed's mass
    area : float  m^2, the floor area
    tail : float  share of each phase (at its end) averaged for its rest values
    before : float or None  s, length of the end of the settle averaged for the rest
        values before the step (None: its last ``tail``, as the other phases)

    Returns
    -------
    dict of floats (m, Pa, Hz, N, 1): the rest values of each phase (``*_before``,
    ``*_loaded``, ``*_after``), ``compression`` (surface, before - loaded),
    ``compression_top_layer``, ``recovery`` (after - loaded), ``residual`` (before -
    after, > 0: the bed stayed lower), ``fill_height`` (H, the surface before),
    ``bulk_density_fill`` (m / (A H), the rho of Eq. 2), ``modulus`` (Eq. 2 from the
    surface compression), ``modulus_top_layer`` (Eq. 1 at the top layer's height),
    ``modulus_unloading`` (from the recovery), ``frequency_from_modulus`` (Eq. 3),
    ``modulus_from_frequency`` (Eq. 3 inverted, from the surface's ringing),
    ``floor_share`` (floor-force change / extra weight, loading), the ringing of the
    surface after each step (``fundamental_frequency``: from the zero crossings, or the
    FFT peak when fewer than 3 are usable, ``fundamental_frequency_method`` saying which;
    ``fundamental_frequency_crossings``, ``fundamental_frequency_fft``, ``damping_ratio``,
    ``damping_ratio_overshoot``, ``*_unloading``), of the top layer and of the floor force
    (``..._top_layer``, ``..._floor_force``), the noise and drift of the surface at
    rest before the step (``surface_noise``, m, the standard deviation about the
    least-squares line over the rest window; ``surface_drift_settle``, m/s, its slope).
    """
    t = np.asarray(rec["time"], dtype=float)
    phases = {"before": (t[0], t_up), "loaded": (t_up, t_down), "after": (t_down, t_end + 1e-12)}
    tails = {ph: tail for ph in phases}
    if before is not None:
        tails["before"] = min(1.0, before / (t_up - t[0]))
    out = {}
    rest = {}
    for key in ("surface_height", "top_layer_height", "floor_force", "wall_vertical_force"):
        y = np.asarray(rec[key], dtype=float)
        for ph, (a, b) in phases.items():
            m, s = tail_mean(t, y, a, b, tails[ph])
            out["%s_%s" % (key, ph)] = m
            rest[key, ph] = (m, s)
    h_b, h_l, h_a = (rest["surface_height", ph][0] for ph in ("before", "loaded", "after"))
    z_b, z_l = rest["top_layer_height", "before"][0], rest["top_layer_height", "loaded"][0]
    H = h_b
    rho = mass / (area * H)
    out["fill_height"] = H
    out["bulk_density_fill"] = rho
    out["gravity_increase"] = dg
    out["compression"] = h_b - h_l
    out["compression_top_layer"] = z_b - z_l
    out["recovery"] = h_a - h_l
    out["residual"] = h_b - h_a
    out["residual_top_layer"] = z_b - rest["top_layer_height", "after"][0]
    out["modulus"] = modulus_from_compression(rho, dg, H, out["compression"])
    out["modulus_top_layer"] = modulus_from_compression(rho, dg, H, out["compression_top_layer"],
                                                        z=z_b)
    out["modulus_unloading"] = modulus_from_compression(rho, dg, H, out["recovery"])
    out["frequency_from_modulus"] = column_frequency(out["modulus"], rho, H)
    dw = mass * dg
    out["floor_share"] = (rest["floor_force", "loaded"][0] - rest["floor_force", "before"][0]) / dw
    out["wall_share"] = ((rest["wall_vertical_force", "loaded"][0]
                          - rest["wall_vertical_force", "before"][0]) / dw)
    # the noise at rest before the step: the scatter about the drift
    sel = window(t, t[0] + (1 - tails["before"]) * (t_up - t[0]), t_up)
    noise = {key: detrended_std(t[sel], np.asarray(rec[key], dtype=float)[sel])
             for key in ("surface_height", "top_layer_height", "floor_force")}
    out["surface_noise"] = noise["surface_height"]
    out["surface_drift_settle"] = drift(t[sel], np.asarray(rec["surface_height"])[sel])

    def ring(key, ph_rest, a, b, suffix):
        y = np.asarray(rec[key], dtype=float)
        sel = window(t, a, b)
        previous = "before" if ph_rest == "loaded" else "loaded"
        r = ringing(t[sel] - a, y[sel], rest[key, ph_rest][0], noise[key],
                    rest[key, ph_rest][0] - rest[key, previous][0])
        # the zero crossings' frequency, else (too few crossings) the FFT peak's
        use = "zero_crossings" if math.isfinite(r["frequency"]) else (
            "fft" if math.isfinite(r["frequency_fft"]) else "none")
        out["fundamental_frequency" + suffix] = (r["frequency"] if use == "zero_crossings"
                                                 else r["frequency_fft"])
        out["fundamental_frequency_method" + suffix] = use
        out["fundamental_frequency_crossings" + suffix] = r["frequency"]
        out["fundamental_frequency_fft" + suffix] = r["frequency_fft"]
        out["damping_ratio" + suffix] = r["damping_ratio"]
        out["damping_ratio_overshoot" + suffix] = r["damping_ratio_overshoot"]
        out["overshoot" + suffix] = r["overshoot"]
        out["crossings" + suffix] = r["crossings"]
        out["half_cycles" + suffix] = r["half_cycles"]
        out["ringing_end" + suffix] = r["ringing_end"]
        return r

    ring("surface_height", "loaded", t_up, t_down, "")
    out["modulus_from_frequency"] = modulus_from_frequency(out["fundamental_frequency"], rho, H)
    ring("surface_height", "after", t_down, t_end + 1e-12, "_unloading")
    ring("top_layer_height", "loaded", t_up, t_down, "_top_layer")
    ring("floor_force", "loaded", t_up, t_down, "_floor_force")
    return out


#: units of the numbers of :func:`analyse` (everything else is 1)
UNITS = {"fill_height": "m", "bulk_density_fill": "kg/m^3", "gravity_increase": "m/s^2",
         "compression": "m", "compression_top_layer": "m", "recovery": "m", "residual": "m",
         "residual_top_layer": "m", "modulus": "Pa", "modulus_top_layer": "Pa",
         "modulus_unloading": "Pa", "modulus_from_frequency": "Pa",
         "frequency_from_modulus": "Hz", "surface_noise": "m",
         "surface_drift_settle": "m/s"}
for _ph in ("before", "loaded", "after"):
    UNITS["surface_height_" + _ph] = UNITS["top_layer_height_" + _ph] = "m"
    UNITS["floor_force_" + _ph] = UNITS["wall_vertical_force_" + _ph] = "N"
for _sfx in ("", "_unloading", "_top_layer", "_floor_force"):
    for _k in ("", "_crossings", "_fft"):
        UNITS["fundamental_frequency" + _k + _sfx] = "Hz"
    UNITS["ringing_end" + _sfx] = "s"
del _ph, _sfx, _k
