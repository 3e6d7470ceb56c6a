"""Measurements of a sphere packing in a cylindrical bin, on plain numpy arrays.

numpy only (no YADE, no scipy), so the same code measures the DEM inside YADE
(``dem_bed.py`` reads the scene into a :class:`Packing`) and is tested under the
project's own Python (``tests/test_dem_measure.py``). The definitions are those of
``yade_scripts/README.md`` ("Definitions of the measurements"); heights are above the
container floor, forces in N, angles in deg.

Contacts are rows of :data:`CONTACT_COLUMNS` floats, one per real interaction: the
body ids, the unit normal (from body 1 towards body 2), the contact point, and the
normal and shear force that body 2 receives (body 1 receives minus that; YADE's
ViscEl law).
"""

import math
from collections import namedtuple

import numpy as np

#: edges of the contact-angle histogram, deg (5-degree bins)
ANGLE_EDGES = np.arange(0.0, 90.0 + 1e-9, 5.0)

# columns of a contact row
C_ID1, C_ID2 = 0, 1
C_NORMAL = slice(2, 5)
C_POINT = slice(5, 8)
C_FN = slice(8, 11)
C_FS = slice(11, 14)
CONTACT_COLUMNS = 14

#: the angle statistics of :func:`angle_stats` that become scalars
ANGLE_STATS = ("mean", "median", "force_weighted", "load_weighted")

Packing = namedtuple("Packing", "pos radius mass ids floor_ids floor_z ss sw")
Packing.__doc__ = """One state of the bed, as arrays.

pos : ndarray, shape (n, 3)  m, sphere centres
radius, mass : ndarray, shape (n,)  m, kg
ids : ndarray of int, shape (n,)  body ids of the spheres
floor_ids : ndarray of int  body ids of the floor facets (every other wall is side wall)
floor_z : float  m, height of the floor plane
ss, sw : ndarray, shape (k, CONTACT_COLUMNS)  sphere-sphere and sphere-wall contacts
"""

#: units of the scalars of a measured state (``/yade/<state>`` attrs); the YADE-only
#: ones (``kinetic_energy``, ``unbalanced_force``, ``floor_z``, ``time``, ``iter``) are
#: added by ``dem_bed.full_measure``
STATE_UNITS = {
    "surface_height": "m", "solid_fraction": "1", "bulk_density": "kg/m^3",
    "bulk_density_overall": "kg/m^3", "floor_force": "N", "wall_vertical_force": "N",
    "weight": "N", "floor_force_ratio": "1", "container_force_ratio": "1",
    "apparent_K_lower": "1", "wall_pressure_mean": "Pa", "kinetic_energy": "J",
    "unbalanced_force": "1", "floor_z": "m", "time": "s", "iter": "1",
    "contacts_sphere_sphere": "1", "contacts_central": "1", "coordination_number": "1",
}
for _k in ANGLE_STATS:
    STATE_UNITS["structure_angle_" + _k] = "deg"
    STATE_UNITS["structure_angle_central_" + _k] = "deg"
del _k


def contacts(rows):
    """A list of contact rows (tuples) as an array of shape (k, CONTACT_COLUMNS)."""
    return np.array(rows, dtype=float).reshape(-1, CONTACT_COLUMNS)


# --------------------------------------------------------------------------
# free surface and central region
# --------------------------------------------------------------------------
def surface_columns(pos, disc_radius, cell):
    """The columns of :func:`surface_height`: (column of each sphere, number of columns).

    The disc r < ``disc_radius`` is cut into square columns ``cell`` wide; a sphere counts
    when its centre and its column's centre lie in the disc. ``column`` : ndarray of int,
    shape (n,), the column's index in [0, number of columns), -1 for a sphere not counted.
    """
    x, y = pos[:, 0], pos[:, 1]
    ix = np.floor(x / cell).astype(np.int64)
    iy = np.floor(y / cell).astype(np.int64)
    cx, cy = (ix + 0.5) * cell, (iy + 0.5) * cell
    n = int(math.ceil(disc_radius / cell))
    rc2 = disc_radius * disc_radius
    keep = ((x * x + y * y < rc2) & (cx * cx + cy * cy < rc2)
            & (np.abs(ix) <= n) & (np.abs(iy) <= n))
    column = np.full(len(pos), -1, dtype=np.int64)
    if not keep.any():
        return column, 0
    _, inverse = np.unique(np.stack([ix[keep], iy[keep]], axis=1), axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    column[keep] = inverse
    return column, int(inverse.max() + 1)


def column_maxima(top, column, n_columns):
    """Per column the highest of ``top`` among its spheres (``column`` as from
    :func:`surface_columns`; -inf for a column without spheres), shape (n_columns,)."""
    best = np.full(n_columns, -np.inf)
    sel = column >= 0
    np.maximum.at(best, column[sel], top[sel])
    return best


def surface_height(pos, radius, floor_z, disc_radius, cell):
    """Free-surface height above the floor (m); NaN when no sphere is in the disc.

    The disc r < ``disc_radius`` is cut into square columns ``cell`` wide (those whose
    centre lies in the disc); per column the highest sphere top z + radius is taken;
    the surface height is the median of these column maxima, minus ``floor_z``
    (:func:`surface_columns`, :func:`column_maxima`).
    """
    column, n_columns = surface_columns(pos, disc_radius, cell)
    if n_columns == 0:
        return float("nan")
    best = column_maxima(pos[:, 2] + radius, column, n_columns)
    return float(np.median(best) - floor_z)


def central_region(p, h):
    """(r_max, z_low, z_high) of the central region, m, z above the floor.

    Away from the wall, the floor and the free surface at height ``h`` by
    ``measure.wall_margin``, ``floor_margin``, ``surface_margin`` particle diameters.
    """
    d = p["dem.particle_diameter"]
    rmax = p["bin.diameter"] / 2 - p["measure.wall_margin"] * d
    zlo = p["measure.floor_margin"] * d
    zhi = h - p["measure.surface_margin"] * d
    return rmax, zlo, zhi


def in_region(points, region, floor_z):
    """Mask of the points (shape (k, 3), absolute z) inside the central region."""
    rmax, zlo, zhi = region
    z = points[:, 2] - floor_z
    return (points[:, 0] ** 2 + points[:, 1] ** 2 < rmax * rmax) & (z > zlo) & (z < zhi)


def grid_axes(region, step):
    """The sampling grid of the central region: x (= y) and z centres, m above the floor.

    Cells of side ``step`` from -r_max (x, y) and z_low (z), sampled at their centres;
    z stops below z_high.
    """
    rmax, zlo, zhi = region
    xs = np.arange(-rmax, rmax, step) + 0.5 * step
    zs = np.arange(zlo, zhi, step) + 0.5 * step
    return xs, zs[zs < zhi]


def _inside_grid(pos, radius, floor_z, region, step):
    """The grid of :func:`grid_axes` and which of its points lie inside a sphere.

    Returns (inside, disc, zs): ``inside`` bool (nx, nx, nz), ``disc`` bool (nx, nx) the
    columns within r < r_max, ``zs`` the z centres above the floor (m); None when the
    region holds no grid point (bed too shallow).
    """
    rmax, zlo, zhi = region
    if not (rmax > 0 and zhi > zlo):
        return None
    xs, zs = grid_axes(region, step)
    disc = xs[:, None] ** 2 + xs[None, :] ** 2 < rmax * rmax
    if not disc.any() or len(zs) == 0:
        return None
    za = zs + floor_z
    inside = np.zeros((len(xs), len(xs), len(zs)), dtype=bool)

    def span(axis, c, r):
        # indices of the grid values within r of c (the grid is regular)
        lo = int(math.ceil((c - r - axis[0]) / step)) - 1
        hi = int(math.floor((c + r - axis[0]) / step)) + 2
        return max(lo, 0), min(hi, len(axis))

    for (cx, cy, cz), r in zip(pos, radius):
        i0, i1 = span(xs, cx, r)
        j0, j1 = span(xs, cy, r)
        k0, k1 = span(za, cz, r)
        if i0 >= i1 or j0 >= j1 or k0 >= k1:
            continue
        d2 = ((xs[i0:i1, None, None] - cx) ** 2 + (xs[None, j0:j1, None] - cy) ** 2
              + (za[None, None, k0:k1] - cz) ** 2)
        inside[i0:i1, j0:j1, k0:k1] |= d2 < r * r
    return inside, disc, zs


def solid_fraction(pos, radius, floor_z, region, step):
    """Share of the grid points of the central region that lie inside a sphere (1).

    The grid is that of :func:`grid_axes` restricted to the disc r < r_max; a point is
    inside when its distance to some sphere centre is below that sphere's radius.
    NaN when the region holds no grid point (bed too shallow).
    """
    grid = _inside_grid(pos, radius, floor_z, region, step)
    if grid is None:
        return float("nan")
    inside, disc, _ = grid
    return float(inside[disc].mean())


def band_edges(h0, band):
    """Fixed height bands above the floor for the band solid fractions, m.

    ``band`` wide from the floor up to one band above ``h0`` (the bed's height at the
    start), so a bed in flight stays inside them; shape (n + 1,).
    """
    n = int(math.ceil(h0 / band)) + 1
    return band * np.arange(n + 1)


def solid_fraction_bands(pos, radius, floor_z, region, step, edges):
    """The solid fraction of the central region in the height bands ``edges`` (1).

    Same grid and points as :func:`solid_fraction`; band k holds the grid points with
    edges[k] <= z < edges[k+1] (above the floor), so a band is cut by the region (z
    between z_low and z_high = surface - margin). NaN for a band without grid points.
    The point-weighted mean of the bands is :func:`solid_fraction` (when the bands
    cover the region). Returns (fractions, grid points), shape (n,) each.
    """
    return _band_fractions(_inside_grid(pos, radius, floor_z, region, step), edges)


def _band_fractions(grid, edges):
    edges = np.asarray(edges, dtype=float)
    nb = len(edges) - 1
    frac = np.full(nb, np.nan)
    points = np.zeros(nb, dtype=np.int64)
    if grid is None:
        return frac, points
    inside, disc, zs = grid
    col = inside[disc]                      # (columns, nz)
    k = np.searchsorted(edges, zs, side="right") - 1
    for b in range(nb):
        sel = k == b
        if sel.any():
            points[b] = col.shape[0] * int(sel.sum())
            frac[b] = float(col[:, sel].mean())
    return frac, points


# --------------------------------------------------------------------------
# contact network
# --------------------------------------------------------------------------
def angle_stats(ss):
    """Structure-angle statistics of sphere-sphere contacts (angle above horizontal).

    Returns a dict: ``mean``, ``median`` (deg), ``force_weighted`` (weights |F_n|),
    ``load_weighted`` (weights the vertical load |F_n n_z|), ``histogram`` (counts in
    :data:`ANGLE_EDGES`), ``count``, ``fabric`` (<n_i n_j>, shape (3, 3), trace 1).
    """
    out = {}
    if len(ss) == 0:
        for k in ANGLE_STATS:
            out[k] = float("nan")
        out["histogram"] = np.zeros(len(ANGLE_EDGES) - 1, dtype=np.int64)
        out["count"] = 0
        out["fabric"] = np.full((3, 3), np.nan)
        return out
    n = ss[:, C_NORMAL]
    nz = np.abs(n[:, 2])
    ang = np.degrees(np.arcsin(np.clip(nz, 0.0, 1.0)))
    fn = np.linalg.norm(ss[:, C_FN], axis=1)
    fz = fn * nz  # vertical component of the normal force (vertical load carried)
    out["mean"] = float(ang.mean())
    out["median"] = float(np.median(ang))
    out["force_weighted"] = float((ang * fn).sum() / fn.sum()) if fn.sum() > 0 else float("nan")
    out["load_weighted"] = float((ang * fz).sum() / fz.sum()) if fz.sum() > 0 else float("nan")
    out["histogram"] = np.histogram(ang, bins=ANGLE_EDGES)[0].astype(np.int64)
    out["count"] = int(len(ss))
    out["fabric"] = (n[:, :, None] * n[:, None, :]).mean(axis=0)
    return out


def coordination_number(n_contacts, n_spheres):
    """2 x sphere-sphere contacts / spheres (1)."""
    return 2.0 * n_contacts / n_spheres


# --------------------------------------------------------------------------
# forces on the container, stresses
# --------------------------------------------------------------------------
def wall_bands(sw, sphere_ids, floor_ids, floor_z, h, band, bin_radius):
    """Forces of the sphere-wall contacts on the container, per height band.

    The force on the wall is minus the force on the sphere. Bands of height ``band``
    from the floor up to the surface height ``h`` (the top band is cut at h) sort the
    side-wall contacts by contact point.

    Returns a dict: ``floor_force`` (N, downward push on the floor), ``wall_vertical_force``
    (N, friction the side wall carries, positive upwards on the bed), and per band
    ``band_bottom``, ``band_top``, ``band_center`` (m above the floor),
    ``wall_force_horizontal`` (N, sum of the horizontal force magnitudes),
    ``wall_force_vertical`` (N), ``wall_contacts`` (1), ``wall_pressure`` (Pa,
    horizontal force over the band's wall area 2 pi R dz).
    """
    nb = max(1, int(math.ceil(h / band))) if math.isfinite(h) else 1
    edges = np.arange(nb + 1) * band
    sphere_first = np.isin(sw[:, C_ID1], sphere_ids)
    f = sw[:, C_FN] + sw[:, C_FS]                     # force on body 2
    fw = np.where(sphere_first[:, None], f, -f)       # force on the wall
    wall = np.where(sphere_first, sw[:, C_ID2], sw[:, C_ID1])
    on_floor = np.isin(wall, floor_ids)
    side = ~on_floor
    k = np.floor_divide(sw[:, C_POINT][:, 2] - floor_z, band)
    banded = side & (k >= 0) & (k < nb)
    kb = k[banded].astype(np.int64)
    fh = np.bincount(kb, weights=np.hypot(fw[banded, 0], fw[banded, 1]), minlength=nb)
    fv = np.bincount(kb, weights=-fw[banded, 2], minlength=nb)
    ncont = np.bincount(kb, minlength=nb).astype(np.int64)
    band_top = np.minimum(edges[1:], h) if math.isfinite(h) else edges[1:]
    band_top = np.maximum(band_top, edges[:-1] + 1e-12)
    area = 2 * math.pi * bin_radius * (band_top - edges[:-1])
    return {
        "floor_force": float(-fw[on_floor, 2].sum()),
        "wall_vertical_force": float(-fw[side, 2].sum()),
        "band_bottom": edges[:-1], "band_top": band_top,
        "band_center": 0.5 * (edges[:-1] + band_top),
        "wall_force_horizontal": fh, "wall_force_vertical": fv, "wall_contacts": ncont,
        "wall_pressure": fh / area,
    }


def vertical_stress(ss, pos, sphere_ids, floor_z, heights, bin_radius):
    """Vertical stress across the horizontal planes at ``heights`` (Pa, compression > 0).

    Per plane: the downward force that the upper sphere of each sphere-sphere contact
    whose branch vector crosses the plane exerts on the lower one, summed, over the
    section pi R^2.
    """
    sigv = np.zeros(len(heights))
    if len(ss) == 0:
        return sigv
    index = np.full(int(np.max(sphere_ids)) + 1, -1, dtype=np.int64)
    index[np.asarray(sphere_ids, dtype=np.int64)] = np.arange(len(sphere_ids))
    z1 = pos[index[ss[:, C_ID1].astype(np.int64)], 2] - floor_z
    z2 = pos[index[ss[:, C_ID2].astype(np.int64)], 2] - floor_z
    fz = ss[:, C_FN][:, 2] + ss[:, C_FS][:, 2]          # on body 2
    f_low_z = np.where(z2 < z1, fz, -fz)                # on the lower body of the pair
    lo, hi = np.minimum(z1, z2), np.maximum(z1, z2)
    for k, zc in enumerate(heights):
        cross = (lo < zc) & (hi >= zc)
        sigv[k] = -f_low_z[cross].sum() / (math.pi * bin_radius * bin_radius)
    return sigv


def apparent_k(pressure, sigv, centers, h):
    """Apparent K per band (wall pressure / vertical stress, NaN where sigv <= 0) and of
    the lower bed (sum of the pressures / sum of the stresses over the bands whose
    centre is below h/2; NaN when there are none)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        kapp = np.where(sigv > 0, pressure / sigv, np.nan)
    lower = (centers < 0.5 * h) & np.isfinite(kapp)
    k_lower = (float(pressure[lower].sum() / sigv[lower].sum())
               if lower.any() and sigv[lower].sum() > 0 else float("nan"))
    return kapp, k_lower


# --------------------------------------------------------------------------
# a whole state, and the per-sample observables
# --------------------------------------------------------------------------
def surface_of(p, pk):
    """The surface height of a packing with the parameters ``p`` (m)."""
    R = p["bin.diameter"] / 2
    return surface_height(pk.pos, pk.radius, pk.floor_z, p["measure.surface_radius_fraction"] * R,
                          p["dem.particle_diameter"])


def full_measure(p, pk, weight):
    """Everything of a state at rest; returns (scalars, arrays {name: (array, unit)}).

    ``weight`` is the bed's weight (N). The solid fraction is sampled every d/10.
    """
    R = p["bin.diameter"] / 2
    h = surface_of(p, pk)
    region = central_region(p, h)
    phi = solid_fraction(pk.pos, pk.radius, pk.floor_z, region, 0.1 * p["dem.particle_diameter"])
    sc = {"surface_height": h, "solid_fraction": phi,
          "bulk_density": phi * p["material.particle_density"],
          "bulk_density_overall": float(pk.mass.sum() / (math.pi * R * R * h))}
    st = angle_stats(pk.ss)
    for k in ANGLE_STATS:
        sc["structure_angle_" + k] = st[k]
    sc["contacts_sphere_sphere"] = st["count"]
    sc["coordination_number"] = coordination_number(st["count"], len(pk.ids))
    central = pk.ss[in_region(pk.ss[:, C_POINT], region, pk.floor_z)] if len(pk.ss) else pk.ss
    stc = angle_stats(central)
    for k in ANGLE_STATS:
        sc["structure_angle_central_" + k] = stc[k]
    sc["contacts_central"] = stc["count"]
    wb = wall_bands(pk.sw, pk.ids, pk.floor_ids, pk.floor_z, h, p["measure.band_height"], R)
    sigv = vertical_stress(pk.ss, pk.pos, pk.ids, pk.floor_z, wb["band_center"], R)
    kapp, k_lower = apparent_k(wb["wall_pressure"], sigv, wb["band_center"], h)
    floor_fz, wall_fz = wb["floor_force"], wb["wall_vertical_force"]
    sc["floor_force"] = floor_fz
    sc["wall_vertical_force"] = wall_fz
    sc["weight"] = weight
    sc["floor_force_ratio"] = floor_fz / weight
    sc["container_force_ratio"] = (floor_fz + wall_fz) / weight
    sc["apparent_K_lower"] = k_lower
    sc["wall_pressure_mean"] = (float(wb["wall_force_horizontal"].sum() / (2 * math.pi * R * h))
                                if h > 0 else float("nan"))
    arrays = {name: (wb[name], unit) for name, unit in (
        ("band_bottom", "m"), ("band_top", "m"), ("band_center", "m"),
        ("wall_force_horizontal", "N"), ("wall_force_vertical", "N"), ("wall_contacts", "1"),
        ("wall_pressure", "Pa"))}
    arrays.update({
        "vertical_stress": (sigv, "Pa"),
        "apparent_K": (kapp, "1"),
        "angle_bin_edges": (ANGLE_EDGES, "deg"),
        "angle_histogram": (st["histogram"], "1"),
        "angle_histogram_central": (stc["histogram"], "1"),
        "fabric_tensor": (st["fabric"], "1"),
        "fabric_tensor_central": (stc["fabric"], "1"),
    })
    return sc, arrays


def quick_measure(p, pk, h0, edges=None):
    """The per-sample observables (cheap enough for every record interval).

    ``h0`` is the reference surface height of the settlement (None: settlement 0).
    The solid fraction is sampled every d/5. With ``edges`` (m above the floor, see
    :func:`band_edges`) the result also holds ``solid_fraction_bands`` (1, one per
    band, from the same grid: :func:`solid_fraction_bands`).
    """
    h = surface_of(p, pk)
    region = central_region(p, h)
    step = 0.2 * p["dem.particle_diameter"]
    grid = _inside_grid(pk.pos, pk.radius, pk.floor_z, region, step)
    phi = float("nan") if grid is None else float(grid[0][grid[1]].mean())
    extra = {}
    if edges is not None:
        extra["solid_fraction_bands"] = _band_fractions(grid, edges)[0]
    st = angle_stats(pk.ss)
    return dict(extra, **{
        "settlement": (h0 - h) if h0 is not None else 0.0,
        "surface_height": h,
        "solid_fraction": phi,
        "structure_angle_mean": st["mean"],
        "structure_angle_median": st["median"],
        "structure_angle_load_weighted": st["load_weighted"],
        "coordination_number": coordination_number(st["count"], len(pk.ids)),
    })
