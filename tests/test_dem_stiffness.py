"""The gravity-step analysis (yade_scripts/dem_stiffness.py) against exact solutions, without YADE.

The uniform column's static compression and lowest frequency are exact (Eq. 1-3 of the
module); a damped single mode has a known frequency and decay; a chain of equal masses
and springs on a rigid floor, stepped in gravity, has an exact response by modal
superposition (every mode, each with its damping ratio), so the whole analysis of a
record can be checked against its exact static compression and lowest frequency.
"""

import glob
import math
import os
import sys

import numpy as np
import pytest

SCRIPTS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "yade_scripts")
sys.path.insert(0, SCRIPTS)
import dem_measure as dm  # noqa: E402
import dem_stiffness as ds  # noqa: E402

G = 9.81
RHO = 760.0      # kg/m^3
H = 0.097        # m
M = 5.0e6        # Pa
DT = 7.2e-5      # s, the sampling of a record (5 DEM steps)


# ----------------------------------------------------------------------------- exact pairs
def f_chain_top_static(n, k, m, dg):
    """Top drop of n equal masses m on n springs k (the lowest on the floor) when gravity
    grows by dg: spring j carries the extra weight of the n - j + 1 masses above it."""
    return m * dg * n * (n + 1) / (2.0 * k)


def chain_modes(n, k, m):
    """Angular frequencies (rad/s, ascending) and mass-normalised mode shapes (n, n) of
    the chain fixed at the floor, free at the top."""
    K = 2 * k * np.eye(n) - k * np.eye(n, k=1) - k * np.eye(n, k=-1)
    K[-1, -1] = k
    w2, phi = np.linalg.eigh(K / m)
    return np.sqrt(w2), phi / math.sqrt(m)


def exact_chain_step(t, n, k, m, dg, zeta):
    """Downward displacement of the chain's top mass (m) after a gravity step dg at t = 0,
    each mode with damping ratio ``zeta`` (exact modal superposition)."""
    w, phi = chain_modes(n, k, m)
    force = m * dg * np.ones(n)
    u = np.zeros_like(t)
    for j in range(n):
        q_static = phi[:, j] @ force / w[j] ** 2
        wd = w[j] * math.sqrt(1 - zeta ** 2)
        env = np.exp(-zeta * w[j] * t)
        c = zeta / math.sqrt(1 - zeta ** 2)
        q = q_static * (1 - env * (np.cos(wd * t) + c * np.sin(wd * t)))
        u += phi[-1, j] * q
    return u


def damped_mode(t, rest, delta, f, zeta):
    """rest + delta e^{-zeta w t} cos(w_d t + phase) starting at rest + delta, at rest."""
    w = 2 * math.pi * f / math.sqrt(1 - zeta ** 2)
    wd = 2 * math.pi * f
    env = np.exp(-zeta * w * t)
    return rest + delta * env * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta ** 2) * np.sin(wd * t))


# ----------------------------------------------------------------------------- the column
def test_uniform_compression_and_modulus_invert():
    dg = 0.05 * G
    delta = ds.uniform_compression(RHO, dg, H, M)
    assert delta == pytest.approx(RHO * dg * H ** 2 / (2 * M), rel=1e-15)
    assert ds.modulus_from_compression(RHO, dg, H, delta) == pytest.approx(M, rel=1e-12)
    z = 0.6 * H
    dz = ds.compression_at(RHO, dg, H, M, z)
    assert ds.modulus_from_compression(RHO, dg, H, dz, z=z) == pytest.approx(M, rel=1e-12)


def test_compression_is_the_integral_of_the_strain():
    """u(z) = integral from 0 to z of rho dg (H - s) / M ds (strain of the extra stress)."""
    dg = 0.3
    s = np.linspace(0.0, H, 20001)
    strain = RHO * dg * (H - s) / M
    u = np.concatenate([[0.0], np.cumsum(0.5 * (strain[1:] + strain[:-1]) * np.diff(s))])
    for z in (0.25 * H, 0.5 * H, H):
        assert ds.compression_at(RHO, dg, H, M, z) == pytest.approx(np.interp(z, s, u), rel=1e-8)


@pytest.mark.parametrize("delta", [0.0, -1e-6, float("nan")])
def test_modulus_needs_a_compression(delta):
    assert math.isnan(ds.modulus_from_compression(RHO, 0.5, H, delta))


def f_chain_lowest(n, k, m):
    """Lowest frequency (Hz) of the chain: w = 2 sqrt(k/m) sin(pi / (2 (2n + 1)))."""
    return math.sqrt(k / m) * math.sin(math.pi / (2 * (2 * n + 1))) / math.pi


def test_column_frequency_is_the_chain_limit():
    """The chain's lowest mode (eigenvalues of its matrices against the closed form)
    tends to sqrt(M/rho)/(4H) as n grows: f_n / f = (2n / (2n + 1)) (1 + O(1/n^2)),
    the top mass being a whole layer's (lumped masses)."""
    f_exact = ds.column_frequency(M, RHO, H)
    assert f_exact == pytest.approx(math.sqrt(M / RHO) / (4 * H), rel=1e-15)
    for n in (10, 40, 160):
        m = RHO * H / n
        k = M * n / H
        f = chain_modes(n, k, m)[0][0] / (2 * math.pi)
        assert f == pytest.approx(f_chain_lowest(n, k, m), rel=1e-10)
        assert f / f_exact == pytest.approx(2 * n / (2 * n + 1), rel=2.0 / n ** 2)


# ----------------------------------------------------------------------------- the frozen surface
D = 0.005        # m, sphere diameter
DISC = 0.7 * 0.0275


def random_bed(n=1500, seed=4):
    rng = np.random.default_rng(seed)
    r = 0.5 * D * rng.uniform(0.93, 1.07, n)
    rad = np.sqrt(rng.uniform(0, 0.0275 ** 2, n))
    phi = rng.uniform(0, 2 * math.pi, n)
    pos = np.column_stack([rad * np.cos(phi), rad * np.sin(phi), rng.uniform(0.003, 0.095, n)])
    return pos, r


def test_frozen_surface_is_the_surface_at_the_reference():
    pos, r = random_bed()
    surf = ds.FrozenSurface(pos, r, DISC, D)
    assert surf.n_columns == dm.surface_columns(pos, DISC, D)[1]
    assert surf.n_columns <= len(surf.members) < len(pos) // 4
    h = surf.height(pos[surf.members, 2], 0.001)
    assert h == dm.surface_height(pos, r, 0.001, DISC, D)


def test_frozen_surface_follows_a_vertical_shift():
    pos, r = random_bed()
    surf = ds.FrozenSurface(pos, r, DISC, D)
    h0 = surf.height(pos[surf.members, 2], 0.0)
    dz = -3.2e-7
    assert surf.height(pos[surf.members, 2] + dz, 0.0) == pytest.approx(h0 + dz, abs=1e-15)


def test_frozen_surface_does_not_jump_when_a_sphere_crosses_a_column_edge():
    """One sphere per column, at distinct heights. The median column's sphere sits at the
    edge towards the taller neighbour column and moves 2 nm across it: dem_measure's
    surface jumps (that column empties: the median of the others is another height), the
    frozen one does not move."""
    centres = [((i + 0.5) * D, (j + 0.5) * D) for i in range(-5, 5) for j in range(-5, 5)]
    inner = [c for c in centres if c[0] ** 2 + c[1] ** 2 < DISC * DISC]
    if len(inner) % 2 == 0:
        inner = inner[1:]
    m = inner.index((1.5 * D, 0.5 * D))           # the mover, its neighbour at x = 0.5 D
    nb = inner.index((0.5 * D, 0.5 * D))
    others = [k for k in range(len(inner)) if k != m]
    z = np.zeros(len(inner))
    z[others] = 0.05 + 1e-3 * np.random.default_rng(5).permutation(len(others)) / len(others)
    z[nb] = 0.06                                    # the tallest column
    zs = np.sort(z[others])
    half = len(others) // 2
    z[m] = zs[half - 1] + 0.1 * (zs[half] - zs[half - 1])   # the median, off the midpoint
    pos = np.array([(cx, cy, zk) for (cx, cy), zk in zip(inner, z)])
    pos[m, 0] = D + 1e-9                            # at the edge x = D, inside its column
    r = np.full(len(pos), 0.5 * D)
    surf = ds.FrozenSurface(pos, r, DISC, D)
    h0 = surf.height(pos[surf.members, 2], 0.0)
    assert h0 == dm.surface_height(pos, r, 0.0, DISC, D) == pytest.approx(z[m] + 0.5 * D)
    moved = pos.copy()
    moved[m, 0] -= 2e-9
    assert abs(dm.surface_height(moved, r, 0.0, DISC, D) - h0) > 1e-6
    assert surf.height(moved[surf.members, 2], 0.0) == h0


# ----------------------------------------------------------------------------- ringing
@pytest.mark.parametrize("f,zeta", [(210.0, 0.03), (120.0, 0.08), (400.0, 0.01)])
def test_ringing_of_a_damped_mode(f, zeta):
    t = np.arange(0.0, 0.15, DT)
    delta = 0.35e-6
    noise = 0.01 * delta
    rng = np.random.default_rng(1)
    y = damped_mode(t, 0.0965, delta, f, zeta) + noise * rng.standard_normal(len(t))
    r = ds.ringing(t, y, 0.0965, noise, delta)
    assert r["crossings"] >= 6
    assert r["frequency"] == pytest.approx(f, rel=2e-3)
    assert r["frequency_fft"] == pytest.approx(f, rel=1e-2)
    assert r["damping_ratio"] == pytest.approx(zeta, rel=0.1)
    # a single mode's first swing past the rest value has the same damping ratio
    assert r["overshoot"] == pytest.approx(math.exp(-zeta * math.pi / math.sqrt(1 - zeta ** 2)),
                                           rel=0.02)
    assert r["damping_ratio_overshoot"] == pytest.approx(zeta, rel=0.1)


def test_ringing_of_noise_alone_finds_no_frequency():
    t = np.arange(0.0, 0.15, DT)
    noise = 1e-8
    y = noise * np.random.default_rng(2).standard_normal(len(t))
    r = ds.ringing(t, y, 0.0, noise, 1e-8)
    assert r["crossings"] < 3 and math.isnan(r["frequency"]) and math.isnan(r["damping_ratio"])


def test_fft_peak_of_a_sine():
    t = np.arange(0.0, 0.1, DT)
    assert ds.fft_peak(t, np.sin(2 * math.pi * 237.0 * t)) == pytest.approx(237.0, rel=2e-3)


def test_settled_when_two_windows_agree():
    t = np.arange(0.0, 0.2, 7e-4)
    creep = 1e-4 * np.minimum(t, 0.1)                       # creeps until 0.1 s, then rests
    ring = 2e-8 * np.sin(2 * math.pi * 250 * t)
    assert not ds.settled(t[t < 0.09], [creep[t < 0.09]], 0.025, 1e-8)
    assert ds.settled(t, [creep + ring], 0.025, 1e-8)
    assert not ds.settled(t, [creep, 1e-6 * t], 0.025, 1e-8)  # every signal must rest
    assert not ds.settled(t[:40], [creep[:40]], 0.025, 1.0)   # shorter than two windows


def test_tail_mean_and_drift():
    t = np.arange(0.0, 1.0, 0.01)
    y = 2.0 + 0.5 * t
    m, s = ds.tail_mean(t, y, 0.0, 1.0, tail=0.5)
    assert m == pytest.approx(y[t >= 0.5].mean()) and s > 0
    assert ds.drift(t, y) == pytest.approx(0.5, rel=1e-12)


# ----------------------------------------------------------------------------- a whole record
def chain_record(n=40, zeta=0.04, step=0.05, settle=0.05, duration=0.15, floor_share=0.8):
    """The record of a chain of n layers (the bed, area 1 m^2) stepped up and back,
    with its exact static top drop and lowest frequency."""
    area = 1.0
    m = RHO * area * H / n
    k = M * area * n / H
    dg = step * G
    t = np.arange(0.0, settle + 2 * duration + 0.5 * DT, DT)
    t_up, t_down = settle, settle + duration
    u = np.zeros_like(t)
    up = t >= t_up
    u[up] = exact_chain_step(t[up] - t_up, n, k, m, dg, zeta)
    down = t >= t_down
    u[down] -= exact_chain_step(t[down] - t_down, n, k, m, dg, zeta)
    mass = n * m
    weight = mass * G
    extra = np.where(up & ~down, mass * dg, 0.0)
    rec = {"time": t, "surface_height": H - u, "top_layer_height": H - 0.5 * H / n - u,
           "floor_force": floor_share * (weight + extra),
           "wall_vertical_force": (1 - floor_share) * (weight + extra)}
    f1 = chain_modes(n, k, m)[0][0] / (2 * math.pi)
    return rec, (t_up, t_down, t[-1], dg, mass, area), f_chain_top_static(n, k, m, dg), f1


def test_modulus_from_frequency_inverts_the_column_frequency():
    f = ds.column_frequency(M, RHO, H)
    assert ds.modulus_from_frequency(f, RHO, H) == pytest.approx(M, rel=1e-12)
    assert math.isnan(ds.modulus_from_frequency(float("nan"), RHO, H))


def test_analyse_a_chain_record():
    n, zeta = 40, 0.04
    rec, args, delta, f1 = chain_record(n=n, zeta=zeta)
    out = ds.analyse(rec, *args)
    assert out["fill_height"] == pytest.approx(H, rel=1e-12)
    assert out["bulk_density_fill"] == pytest.approx(RHO, rel=1e-12)
    # the tail means hold what is left of the ringing: e^{-zeta w t} over the last third
    assert out["compression"] == pytest.approx(delta, rel=2e-3)
    assert out["recovery"] == pytest.approx(delta, rel=2e-3)
    assert abs(out["residual"]) < 2e-3 * delta
    # the continuum formula over the chain's exact drop: M n / (n + 1)
    assert out["modulus"] == pytest.approx(M * n / (n + 1), rel=2e-3)
    assert out["modulus_unloading"] == pytest.approx(M * n / (n + 1), rel=2e-3)
    assert out["fundamental_frequency"] == pytest.approx(f1, rel=5e-3)
    assert out["fundamental_frequency_unloading"] == pytest.approx(f1, rel=5e-3)
    assert out["fundamental_frequency_fft"] == pytest.approx(f1, rel=1e-2)
    assert out["fundamental_frequency_method"] == "zero_crossings"
    assert out["fundamental_frequency_crossings"] == out["fundamental_frequency"]
    assert out["damping_ratio"] == pytest.approx(zeta, rel=0.1)
    assert out["frequency_from_modulus"] == pytest.approx(ds.column_frequency(M, RHO, H), rel=0.02)
    assert out["floor_share"] == pytest.approx(0.8, rel=1e-12)
    assert out["wall_share"] == pytest.approx(0.2, rel=1e-12)
    assert out["surface_noise"] < 1e-15 and abs(out["surface_drift_settle"]) < 1e-12
    for key, unit in ds.UNITS.items():
        assert key in out, key
    # the rest before the step from the settle's last 0.02 s: the same (it is at rest)
    short = ds.analyse(rec, *args, before=0.02)
    assert short["compression"] == pytest.approx(out["compression"], rel=1e-12)


def test_analyse_falls_back_to_the_fft_for_a_strongly_damped_bed():
    """The first swing damped away at once, then a faint ringing (1.5 % of the step, too
    small for the crossings' thresholds): the fundamental frequency is the FFT peak's,
    and says so."""
    rec, args, delta, _ = chain_record()
    t_up, t_down = args[0], args[1]
    t = rec["time"]
    f, zeta = 277.0, 0.01

    def response(tau):
        on = tau >= 0
        u = np.zeros_like(tau)
        s = tau[on]
        u[on] = delta * (1 - np.exp(-s / 1e-3)) - 0.015 * delta * damped_mode(s, 0.0, 1.0, f, zeta)
        return u

    u = response(t - t_up) - response(t - t_down)
    rec = dict(rec, surface_height=H - u)
    out = ds.analyse(rec, *args)
    assert out["crossings"] < 3 and math.isnan(out["fundamental_frequency_crossings"])
    assert out["fundamental_frequency_method"] == "fft"
    assert out["fundamental_frequency"] == out["fundamental_frequency_fft"]
    assert out["fundamental_frequency"] == pytest.approx(f, rel=0.01)
    assert out["compression"] == pytest.approx(delta, rel=0.01)


def test_analyse_reports_creep_as_residual():
    """A bed that crept down by c while loaded and stayed: compression and residual grow
    by c, the recovery (elastic) does not."""
    rec, args, delta, _ = chain_record()
    t_up = args[0]
    c = 0.4 * delta
    t = rec["time"]
    creep = np.where(t >= t_up, c * np.minimum(1.0, (t - t_up) / 0.01), 0.0)
    rec = dict(rec, surface_height=rec["surface_height"] - creep)
    out = ds.analyse(rec, *args)
    assert out["compression"] == pytest.approx(delta + c, rel=3e-3)
    assert out["recovery"] == pytest.approx(delta, rel=3e-3)
    assert out["residual"] == pytest.approx(c, rel=1e-2)


# ----------------------------------------------------------------------------- the stored runs
ROOT = os.path.dirname(SCRIPTS)
STORED = sorted(glob.glob(os.path.join(ROOT, "validation", "data", "yade", "stiffness", "*.h5")))


@pytest.mark.skipif(not STORED, reason="no stored stiffness runs")
@pytest.mark.parametrize("path", STORED, ids=os.path.basename)
def test_stored_run_is_its_record_analysed(path):
    """A stored stiffness history: the project's layout, and its /yade results are what
    the analysis of its own record gives."""
    h5py = pytest.importorskip("h5py")
    from sim.history import format as fmt
    with h5py.File(path, "r") as f:
        assert f.attrs["format"] == fmt.FORMAT and f.attrs["status"] == "complete"
        obs = f[fmt.OBSERVABLES_GROUP]
        assert set(obs) <= set(fmt.YADE_OBSERVABLES)
        owner = obs[fmt.SHARED_OWNER]
        for name, g in obs.items():
            assert g["value"].attrs[fmt.UNIT_ATTR] == fmt.YADE_OBSERVABLES[name]
            assert g["time"] == owner["time"] and g["step"] == owner["step"]
        rec = f["yade/stiffness_record"]
        assert rec["time"] == owner["time"]
        y = dict(f["yade"].attrs)
        t = owner["time"][()]
        data = {"time": t, "surface_height": obs["surface_height"]["value"][()]}
        for key in ("top_layer_height", "floor_force", "wall_vertical_force"):
            data[key] = rec[key][()]
    assert y["settled"] and y["surface_definition_gap"] == 0.0
    out = ds.analyse(data, y["step_up_time"], y["step_down_time"],
                     y["step_down_time"] + y["step_duration"], y["gravity_increase"],
                     y["total_mass"], math.pi * (y["bin_diameter"] / 2) ** 2,
                     before=2 * y["settle_window"])
    for key, value in out.items():
        if isinstance(value, str):
            assert y[key] == value, key
        elif math.isnan(value):
            assert math.isnan(y[key]), key
        else:
            assert y[key] == pytest.approx(value, rel=1e-9, abs=1e-15), key
    assert out["compression"] > 0 and out["modulus"] > 0
