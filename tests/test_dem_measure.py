"""The DEM measurements (yade_scripts/dem_measure.py) against exact references, without YADE.

Lattices of equal spheres have known contact angles, fabric and coordination; a bed of
columns of known height has a known surface and settlement; a known set of wall forces
gives a known wall pressure; a loaded column a known vertical stress. The module needs
numpy only, so these run under the project's own Python.
"""

import math
import os
import sys

import numpy as np
import pytest

SCRIPTS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "yade_scripts")
sys.path.insert(0, SCRIPTS)
import dem_measure as dm  # noqa: E402
import dem_params as dp  # noqa: E402

G = dp.G
D = 0.005               # m, sphere diameter
R_SPHERE = D / 2
BIN_R = 0.0275          # m


# ----------------------------------------------------------------------------- helpers
def row(id1, id2, normal, point, fn=(0, 0, 0), fs=(0, 0, 0)):
    """One contact row; ``fn``, ``fs``: the forces body ``id2`` receives."""
    return (id1, id2, *normal, *point, *fn, *fs)


def touching(pos, ids, load=None):
    """Contact rows of the touching pairs (centre distance D) of equal spheres.

    The normal points from the lower id to the higher; ``load(i, j)`` (optional) is
    the force body j receives from body i.
    """
    rows = []
    for a in range(len(pos)):
        dist = np.linalg.norm(pos[a + 1:] - pos[a], axis=1)
        for b in a + 1 + np.nonzero(np.abs(dist - D) < 1e-9 * D)[0]:
            n = (pos[b] - pos[a]) / dist[b - a - 1]
            f = load(a, b) if load else (0.0, 0.0, 0.0)
            rows.append(row(ids[a], ids[b], n, 0.5 * (pos[a] + pos[b]), fn=f))
    return dm.contacts(rows)


def cubic_lattice(n):
    """n x n x n simple cubic lattice of touching spheres."""
    k = np.arange(n)
    return np.stack(np.meshgrid(k, k, k, indexing="ij"), -1).reshape(-1, 3) * D


def fcc_unique_contacts(count):
    """Contacts of an infinite face-centred cubic packing whose close-packed (111) planes
    are horizontal: per sphere its six contacts counted once, three in the plane (0 deg)
    and three with the plane above, at asin(sqrt(2/3)) = 54.74 deg."""
    in_plane = [(math.cos(a), math.sin(a), 0.0) for a in np.radians([0, 60, 120])]
    up = math.sqrt(2 / 3)
    above = [(math.cos(a) / math.sqrt(3), math.sin(a) / math.sqrt(3), up) for a in np.radians([30, 150, 270])]
    rows = [row(s, s + 1, n, (0, 0, 0), fn=tuple(np.multiply(n, 1.0)))
            for s in range(count) for n in in_plane + above]
    return dm.contacts(rows)


def column_bed(layers, floor_z=0.0):
    """Simple cubic bed of touching spheres filling the disc r < BIN_R - D/2, on a floor.

    Every sphere stands on the one below; each vertical contact carries the weight of
    the spheres above it and each bottom sphere pushes the floor with its column's
    weight. No wall contacts. Returns (p, Packing, weight).
    """
    k = np.arange(-10, 10)
    X, Y = np.meshgrid(k, k, indexing="ij")
    xy = np.stack([(X + 0.5) * D, (Y + 0.5) * D], -1).reshape(-1, 2)
    xy = xy[np.hypot(xy[:, 0], xy[:, 1]) < BIN_R - R_SPHERE]
    pos = np.array([(x, y, floor_z + (z + 0.5) * D) for z in range(layers) for x, y in xy])
    ids = np.arange(len(pos)) + 100            # body ids need not start at 0
    mass = np.full(len(pos), 1439.0 * math.pi / 6 * D ** 3)
    w = mass[0] * G
    layer_of = np.round((pos[:, 2] - floor_z) / D - 0.5).astype(int)

    def load(a, b):
        if pos[b, 2] > pos[a, 2] + 1e-12:      # b stands on a: pushed up by the weight above a
            return (0.0, 0.0, (layers - 1 - layer_of[a]) * w)
        return (0.0, 0.0, 0.0)

    ss = touching(pos, ids, load)
    floor = 7
    sw = dm.contacts([row(floor, i, (0, 0, 1), (p[0], p[1], floor_z), fn=(0, 0, layers * w))
                      for i, p in zip(ids, pos) if layer_of[i - 100] == 0])
    p = dp.resolve({"bin.diameter": 2 * BIN_R, "dem.particle_diameter": D})
    pk = dm.Packing(pos, np.full(len(pos), R_SPHERE), mass, ids, np.array([floor]), floor_z, ss, sw)
    return p, pk, float(mass.sum() * G)


# ----------------------------------------------------------------------------- contact angles
def test_simple_cubic_lattice():
    """n^3 spheres: n^2 (n-1) contacts per axis; a third vertical (90 deg), the rest
    horizontal (0 deg): mean 30, median 0 deg, fabric I/3, coordination 6 (n-1)/n."""
    n = 4
    pos = cubic_lattice(n)
    # horizontal contacts pushed with 1 N, vertical ones with 3 N
    ss = touching(pos, np.arange(len(pos)),
                  lambda a, b: tuple(np.multiply((pos[b] - pos[a]) / D, 3.0 if pos[b, 2] > pos[a, 2] else 1.0)))
    st = dm.angle_stats(ss)
    assert st["count"] == 3 * n * n * (n - 1)
    assert st["mean"] == pytest.approx(30.0, abs=1e-12)
    assert st["median"] == pytest.approx(0.0, abs=1e-12)
    # force-weighted: 90 deg x 3 N over (3 N + 2 x 1 N); load-weighted: only the vertical ones
    assert st["force_weighted"] == pytest.approx(90.0 * 3 / 5, abs=1e-12)
    assert st["load_weighted"] == pytest.approx(90.0, abs=1e-12)
    np.testing.assert_allclose(st["fabric"], np.eye(3) / 3, atol=1e-15)
    assert st["histogram"][0] == 2 * n * n * (n - 1) and st["histogram"][-1] == n * n * (n - 1)
    assert st["histogram"].sum() == st["count"]
    assert dm.coordination_number(st["count"], len(pos)) == pytest.approx(6 * (n - 1) / n)


def test_close_packed_layers():
    """FCC with horizontal close-packed planes: inter-plane contacts at 54.74 deg, half of
    all; mean = median = 27.37 deg; fabric isotropic (cubic symmetry); coordination 12."""
    spheres = 50
    ss = fcc_unique_contacts(spheres)
    theta = math.degrees(math.asin(math.sqrt(2 / 3)))
    st = dm.angle_stats(ss)
    assert st["mean"] == pytest.approx(theta / 2, abs=1e-9)
    assert st["median"] == pytest.approx(theta / 2, abs=1e-9)
    assert st["load_weighted"] == pytest.approx(theta, abs=1e-9)
    np.testing.assert_allclose(st["fabric"], np.eye(3) / 3, atol=1e-12)
    bins = np.nonzero(st["histogram"])[0]
    assert list(dm.ANGLE_EDGES[bins]) == [0.0, 50.0]
    assert dm.coordination_number(st["count"], spheres) == pytest.approx(12.0)


def test_isotropic_normals():
    """Uniformly random normals: the angle above horizontal has sin uniform in [0, 1],
    so mean 90 - 180/pi = 32.70 deg and median 30 deg (the report's random reference)."""
    rng = np.random.default_rng(7)
    n = rng.normal(size=(200_000, 3))
    n /= np.linalg.norm(n, axis=1)[:, None]
    ss = dm.contacts(np.column_stack([np.zeros((len(n), 2)), n, np.zeros((len(n), 9))]))
    st = dm.angle_stats(ss)
    assert st["mean"] == pytest.approx(90.0 - math.degrees(1.0), abs=0.1)
    assert st["median"] == pytest.approx(30.0, abs=0.15)
    np.testing.assert_allclose(st["fabric"], np.eye(3) / 3, atol=3e-3)


def test_no_contacts():
    st = dm.angle_stats(dm.contacts([]))
    assert st["count"] == 0 and st["histogram"].sum() == 0
    assert all(math.isnan(st[k]) for k in dm.ANGLE_STATS)


# ----------------------------------------------------------------------------- surface and settlement
@pytest.mark.parametrize("floor_z", [0.0, 0.3, -0.02])
def test_surface_of_columns(floor_z):
    """Columns one diameter wide: the surface is the median of the column tops inside the
    disc; columns whose centre is outside it (even with spheres inside it) do not count.
    Just over half the columns inside are 4 diameters high, the others 6."""
    disc = 0.7 * BIN_R
    centres = [((i + 0.5) * D, (j + 0.5) * D) for i in range(-8, 8) for j in range(-8, 8)]
    inner = [c for c in centres if c[0] ** 2 + c[1] ** 2 < disc * disc]
    spheres = []
    for k, (cx, cy) in enumerate(inner):
        spheres += [(cx, cy, floor_z + (z + 0.5) * D) for z in range(4 if k <= len(inner) // 2 else 6)]
    edge = 0
    for cx, cy in set(centres) - set(inner):   # tall, with the spheres at the inner corner
        cx, cy = cx - 0.45 * D * np.sign(cx), cy - 0.45 * D * np.sign(cy)
        edge += cx * cx + cy * cy < disc * disc
        spheres += [(cx, cy, floor_z + (z + 0.5) * D) for z in range(20)]
    assert edge >= 2                           # counted, they would move the median
    pos = np.array(spheres)
    h = dm.surface_height(pos, np.full(len(pos), R_SPHERE), floor_z, disc, D)
    assert h == pytest.approx(4 * D, abs=1e-12)


def test_settlement_of_a_column_bed():
    """Removing the top layer of a bed of columns settles it by one diameter."""
    p, pk, _w = column_bed(8)
    h0 = dm.surface_of(p, pk)
    assert h0 == pytest.approx(8 * D, abs=1e-12)
    _p, lower, _w = column_bed(7)
    q = dm.quick_measure(p, lower, h0)
    assert q["settlement"] == pytest.approx(D, abs=1e-12)
    assert q["surface_height"] == pytest.approx(7 * D, abs=1e-12)
    assert dm.quick_measure(p, lower, None)["settlement"] == 0.0


# ----------------------------------------------------------------------------- solid fraction
def fcc_bed(layers):
    a = D * math.sqrt(2)                      # cubic cell of touching spheres
    k = np.arange(-12, 12)
    cells = np.stack(np.meshgrid(k, k, np.arange(layers), indexing="ij"), -1).reshape(-1, 3)
    basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    pos = ((cells[:, None, :] + basis[None]) * a).reshape(-1, 3) + R_SPHERE
    return pos[np.hypot(pos[:, 0], pos[:, 1]) < BIN_R - R_SPHERE]


@pytest.mark.parametrize("step", [0.1 * D, 0.2 * D])   # the state and the per-sample grids
def test_solid_fraction_of_close_packing(step):
    """Face-centred cubic packing: solid fraction pi / (3 sqrt 2) = 0.7405."""
    pos = fcc_bed(8)
    region = (BIN_R - 2 * D, 2 * D, 6 * D)
    phi = dm.solid_fraction(pos, np.full(len(pos), R_SPHERE), 0.0, region, step)
    assert phi == pytest.approx(math.pi / (3 * math.sqrt(2)), abs=3e-3)


def test_solid_fraction_of_one_sphere():
    """One sphere in a region of known volume; and nothing (0) or no region (NaN)."""
    r = 0.004
    region = (0.01, 0.0, 0.02)                       # cylinder r < 1 cm, 0 < z < 2 cm
    phi = dm.solid_fraction(np.array([[0.001, -0.002, 0.01]]), np.array([r]), 0.0, region, 2e-4)
    assert phi == pytest.approx((4 / 3 * math.pi * r ** 3) / (math.pi * 0.01 ** 2 * 0.02), rel=5e-3)
    assert dm.solid_fraction(np.array([[0.0, 0.0, 0.05]]), np.array([r]), 0.0, region, 5e-4) == 0.0
    assert math.isnan(dm.solid_fraction(np.array([[0.0, 0.0, 0.0]]), np.array([r]), 0.0,
                                        (0.01, 0.02, 0.01), 5e-4))


# ----------------------------------------------------------------------------- wall and floor forces
def test_wall_pressure_of_known_forces():
    """Contacts pressing the side wall with known forces give pressure = sum of the
    horizontal forces / (2 pi R dz) per band (the top band cut at the surface), however
    the pair is ordered and however the force is split between normal and shear."""
    h, band, R = 0.05, 0.02, BIN_R
    side, floor = 3, 4
    counts, push, lift = (6, 10, 4), 0.5, 0.1      # contacts per band, N radial, N upwards on the bed
    rows = []
    sid = 100
    for k, m in enumerate(counts):
        for c in range(m):
            a = 2 * math.pi * c / m
            radial = np.array([math.cos(a), math.sin(a), 0.0])
            point = (R * radial[0], R * radial[1], (k + 0.25 + 0.5 * c / m) * band)
            on_wall = push * radial - (0, 0, lift)   # the bed pushes out and hangs on the wall
            if c % 2:   # sphere first: the row holds the force on the wall (body 2)
                rows.append(row(sid, side, radial, point, fn=tuple(push * radial), fs=(0, 0, -lift)))
            else:       # wall first: the row holds the force on the sphere
                rows.append(row(side, sid, -radial, point, fn=tuple(-push * radial), fs=(0, 0, lift)))
            assert np.allclose(on_wall, np.add(rows[-1][8:11], rows[-1][11:14]) * (1 if c % 2 else -1))
            sid += 1
    rows.append(row(floor, sid, (0, 0, 1), (0.0, 0.0, 0.0), fn=(0, 0, 2.5)))   # on the sphere: up
    sw = dm.contacts(rows)
    wb = dm.wall_bands(sw, np.arange(100, sid + 1), np.array([floor]), 0.0, h, band, R)
    dz = np.array([band, band, h - 2 * band])
    np.testing.assert_allclose(wb["wall_pressure"], np.multiply(counts, push) / (2 * math.pi * R * dz), rtol=1e-12)
    np.testing.assert_array_equal(wb["wall_contacts"], counts)
    np.testing.assert_allclose(wb["wall_force_vertical"], np.multiply(counts, lift), rtol=1e-12)
    np.testing.assert_allclose(wb["band_top"], [0.02, 0.04, 0.05])
    assert wb["wall_vertical_force"] == pytest.approx(sum(counts) * lift, rel=1e-12)
    assert wb["floor_force"] == pytest.approx(2.5, rel=1e-12)


def test_vertical_stress_of_a_loaded_column():
    """A column of n spheres on the floor: across a plane between sphere k and k+1 the
    weight of the n-1-k spheres above, over pi R^2; the pair order does not matter."""
    n, w = 6, 0.01
    pos = np.array([(0.0, 0.0, 0.1 + (k + 0.5) * D) for k in range(n)])
    ids = np.array([5, 9, 11, 12, 20, 21])
    rows = []
    for k in range(n - 1):
        up = (n - 1 - k) * w                       # force on the upper sphere, upwards
        if k % 2:
            rows.append(row(ids[k], ids[k + 1], (0, 0, 1), (0, 0, 0), fn=(0, 0, up)))
        else:
            rows.append(row(ids[k + 1], ids[k], (0, 0, -1), (0, 0, 0), fn=(0, 0, -up)))
    planes = (np.arange(n - 1) + 1.0) * D          # between the centres, above the floor at 0.1
    sig = dm.vertical_stress(dm.contacts(rows), pos, ids, 0.1, planes, BIN_R)
    np.testing.assert_allclose(sig, (n - 1 - np.arange(n - 1)) * w / (math.pi * BIN_R ** 2), rtol=1e-12)


def test_apparent_k():
    pressure = np.array([30.0, 20.0, 10.0, 5.0])
    sigv = np.array([60.0, 25.0, 0.0, 10.0])
    centers = np.array([0.01, 0.03, 0.05, 0.07])
    kapp, k_lower = dm.apparent_k(pressure, sigv, centers, 0.08)
    np.testing.assert_allclose(kapp, [0.5, 0.8, np.nan, 0.5])
    assert k_lower == pytest.approx((30 + 20) / (60 + 25))   # centres below h/2 = 0.04


def test_full_measure_of_a_column_bed():
    """A bed standing on its floor, no wall contacts: the floor carries the whole weight,
    the wall nothing; the surface is the top of the columns; simple cubic contacts."""
    p, pk, weight = column_bed(8, floor_z=0.2)
    sc, arrays = dm.full_measure(p, pk, weight)
    assert sc["surface_height"] == pytest.approx(8 * D, abs=1e-12)
    assert sc["floor_force_ratio"] == pytest.approx(1.0, rel=1e-12)
    assert sc["container_force_ratio"] == pytest.approx(1.0, rel=1e-12)
    assert sc["wall_vertical_force"] == 0.0 and sc["wall_pressure_mean"] == 0.0
    assert sc["apparent_K_lower"] == 0.0
    # only the vertical contacts carry load
    assert sc["structure_angle_load_weighted"] == pytest.approx(90.0, abs=1e-9)
    assert sc["structure_angle_median"] == 0.0     # two horizontal contacts per vertical one, or more
    assert sc["bulk_density_overall"] == pytest.approx(pk.mass.sum() / (math.pi * BIN_R ** 2 * 8 * D))
    assert sc["bulk_density"] == pytest.approx(sc["solid_fraction"] * 1439.0)
    # the weight above each band centre, over the section
    centers = arrays["band_center"][0]
    above = np.array([(8 - np.ceil(c / D - 0.5)) for c in centers])
    np.testing.assert_allclose(arrays["vertical_stress"][0],
                               above * weight / 8 / (math.pi * BIN_R ** 2), rtol=1e-12)
    assert set(sc) <= set(dm.STATE_UNITS)
    assert np.trace(arrays["fabric_tensor"][0]) == pytest.approx(1.0)
