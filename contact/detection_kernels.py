"""The online contact detection pipeline in compiled stages (paper section 3.4, Fig. 3): one implementation for
the force element of the dynamics (``models.contact_kernel``), the Python API (``detection.detect``,
``contact_windows``, ``detect_auto``, ``detect_fast``) and the wear post-process's re-detection.

Frames, the rigid penetration h (overlap along the rail-head z, paper Eq. (9) with the sign of an overlap)
and the patch quantities are those of ``detection.py``. The stages, each a numba function:

1. ``column_scan``: per rail-head column y_j (a line of the lateral scan) the wheel's lowest point over it,
   x*_j, the overlap there h*_j (irregularity excluded) and the curvature k_j = d2t/dx2 of the wheel height
   t(x) along the rail-head z: the osculating parabola t(x) = t* + k/2 (x - x*)^2 at the lowest point, from
   the exact height (``wheel_entry_height``: Newton on |P - axis| = r(y_w)) and its closed-form slope and
   curvature (``wheel_height_slope_curvature``). The wheel's section along x is circle-like of radius ~r0:
   the parabola's error over a patch half-length l is ~l^4 / (8 r0^3) (< 0.01 um at l = 8 mm).
2. the irregularity r(x*_j, y_j) added to the column overlaps (``surface_eval`` of the rail surface mesh,
   one batched call).
3. ``windows_from_scan``: potential contact areas around the groups of columns that can touch (overlap, or
   the parabolic peak between columns, above -margin); x-extent from the overlap half-length
   sqrt(2 (r0 + 30 mm) (h + margin)) plus one element; lateral elements refined up to ``max_subdivision``
   where the profile is steep or the overlap narrow (flange patches).
4. the penetration field on each window, either
   - exact (``penetration_field``): one Newton solve per grid point, or
   - from the columns (``field_from_columns``): h = h*_j - k_j/2 (x - x*_j)^2 + r(x, y_j) on windows whose
     columns are the scan columns (lattice scan, no lateral subdivision); the error is the parabola's above.
     The force element uses this (4 Newton solves per column instead of one per grid point).
5. patches: 4-connected components of h > 0 (``label_patches``), their sums (``patch_sums``: volume,
   centroid = the contact point, "the centre-of-gravity of the rigid penetration"), the largest overlap
   refined between the grid points (``patch_peaks``: vertex of the parabolas through the largest element and
   its neighbours, their curvature bounded by the patch's second moments; the grid maximum alone is up to
   (A + B) element^2 / 4 low, ~1 % of a 60 um approach at 1 mm) and the overlap's equivalent relative
   curvatures h0 / (6 var) (second moments of h0 (1 - x^2/ax^2 - y^2/by^2): var_x = ax^2 / 6, so
   A_eq = h0 / (6 var_x)), a floor for near-conformal or non-convex local Hessians.
6. ``patch_geometry``: contact point, normal, contact angle, relative curvatures A, B from the gap Hessian
   (wheel by central differences of the Newton kernel, rail profile analytically, irregularity from its mesh),
   wheel profile coordinate and rolling radius.

``detect_patches`` chains them for one wheel; patches are rows of ``PATCH_FIELDS``. When more patches are
found than rows are given, the rows keep those with the largest penetration volume. Everything works in
caller-provided scratch arrays (``DetectionScratch``): nothing is allocated per call.
"""

from __future__ import annotations

from collections import namedtuple

import numba
import numpy as np

from .profiles import MM, profile_eval_mm
from .rail_surface import surface_eval

#: columns of a patch row (``detect_patches``, ``detection.detect_fast``)
PATCH_FIELDS = (
    "x",
    "contact_y_rail",
    "point_x",
    "point_y",
    "point_z",
    "normal_x",
    "normal_y",
    "normal_z",
    "contact_angle",
    "h_max",
    "hertz_approach",
    "area",
    "n_elements",
    "hertz_A",
    "hertz_B",
    "axis_angle",
    "contact_y_wheel",
    "rolling_radius",
    "truncated",
    "h_peak",
    "hertz_approach_peak",
    "A_overlap",
    "B_overlap",
    "volume",
)
N_PATCH_FIELDS = len(PATCH_FIELDS)
P = namedtuple("PatchColumns", PATCH_FIELDS)(*range(N_PATCH_FIELDS))

#: status bits of ``detect_patches``
STATUS_OFF_SURFACE = 1  # a query point of the irregularity lies outside the meshed rail surface
STATUS_WINDOW_CLIPPED = 2  # a window was larger than the scratch arrays and was clipped (patch may be cut)
STATUS_TOO_MANY_PATCHES = 4  # a window held more separate patches than the scratch arrays (extra ones dropped)

MAX_SUBDIVISION = 8  # finest lateral element = element / 8 (contact angles up to ~83 deg resolved)

#: the wheel in its pose: centre (cx, cy, cz) and unit axle (ax, ay, az) in the frame of the detection,
#: side sign (+1 high, -1 low), nominal radius r0 [m] and radial elastic offset [m]
WheelArgs = namedtuple("WheelArgs", "cx cy cz ax ay az side r0 radial_offset")
#: the placed (displaced) rail head: origin (y, z) and cos / sin of its roll
RailArgs = namedtuple("RailArgs", "origin_y origin_z cos_roll sin_roll")
#: a piecewise profile's arrays (``PiecewiseProfile.arrays``)
ProfileArrays = namedtuple("ProfileArrays", "breaks kinds coefs circles")
#: the rail surface mesh (``RailSurface.kernel_data``); ``on`` False: smooth rail; ``env_dx``, ``env_up``: an
#: upper bound of the interpolated height r over bins of x (from x0, width env_dx) across the whole band
#: (``surface_envelope``): where the smooth-surface overlap is below -env_up the irregularity cannot make it
#: positive, so it is not evaluated there
SurfaceArrays = namedtuple("SurfaceArrays", "on z stride nx ny x0 y0 dx dy env_dx env_up")

ENVELOPE_BIN = 8  # mesh elements along x per bin of the height envelope


@numba.njit(cache=True)
def surface_envelope(z, stride, nx, ny, bin_elements, out):
    """Upper bound of the serendipity interpolant over bins of ``bin_elements`` elements along x (all of y):
    2 max - min of the bin's nodal values (in an element u = sum N_i z_i with sum N_i = 1 and the negative
    weights summing to at most 1 in magnitude, so u <= z_max + (z_max - z_min))."""
    nb = out.shape[0]
    nline = 2 * ny + 1
    for b in range(nb):
        k0 = b * bin_elements
        k1 = min((b + 1) * bin_elements, nx)
        zmax = -np.inf
        zmin = np.inf
        for k in range(k0, k1 + 1):  # corner lines k0..k1 and the mid lines between them
            base = k * stride
            for m in range(nline):
                v = z[base + m]
                zmax = max(zmax, v)
                zmin = min(zmin, v)
            if k < k1:
                for m in range(ny + 1):
                    v = z[base + nline + m]
                    zmax = max(zmax, v)
                    zmin = min(zmin, v)
        out[b] = 2.0 * zmax - zmin


def surface_arrays(surface=None) -> SurfaceArrays:
    """``SurfaceArrays`` of a ``RailSurface`` (None: a smooth rail), with its height envelope."""
    if surface is None:
        return SurfaceArrays(False, np.zeros(1), 1, 1, 1, 0.0, 0.0, 1.0, 1.0, 1.0, np.zeros(1))
    z, stride, nx, ny, x0, y0, dx, dy = surface.kernel_data()
    nb = max(1, -(-int(nx) // ENVELOPE_BIN))
    env = np.zeros(nb)
    surface_envelope(z, int(stride), int(nx), int(ny), ENVELOPE_BIN, env)
    return SurfaceArrays(
        True,
        z,
        int(stride),
        int(nx),
        int(ny),
        float(x0),
        float(y0),
        float(dx),
        float(dy),
        float(dx) * ENVELOPE_BIN,
        env,
    )


@numba.njit(cache=True, nogil=True)
def surface_upper_bound(surf, xa, xb):
    """Upper bound of the irregularity height over x in [xa, xb] (``SurfaceArrays`` envelope)."""
    nb = surf.env_up.shape[0]
    b0 = int(np.floor((xa - surf.x0) / surf.env_dx))
    b1 = int(np.floor((xb - surf.x0) / surf.env_dx))
    b0 = min(max(b0, 0), nb - 1)
    b1 = min(max(b1, 0), nb - 1)
    up = -np.inf
    for b in range(b0, b1 + 1):
        up = max(up, surf.env_up[b])
    return up


#: settings of the pipeline: element [m], margin [m], curvature_step [m], band_half [m] (half width of the
#: element lattice), max_subdivision (lateral), column_field (True: stage 4 from the columns)
DetectionConfig = namedtuple("DetectionConfig", "element margin curvature_step band_half max_subdivision column_field")
#: work arrays (``detection_scratch``)
DetectionScratch = namedtuple(
    "DetectionScratch",
    "h_col h_cand x_col k_col h labels r stack xq yq rq xg xgeo yg windows wl stats peaks geo der xa ya",
)


def detection_scratch(
    n_columns: int, max_nx: int = 96, max_ny: int = 80, max_windows: int = 4, max_labels: int = 64
) -> DetectionScratch:
    """Work arrays of ``detect_patches`` for a scan of ``n_columns`` and windows up to max_nx x max_ny."""
    n = max(max_nx * max_ny, n_columns, 2 * max_labels)
    return DetectionScratch(
        h_col=np.empty(n_columns),
        h_cand=np.empty(n_columns),
        x_col=np.empty(n_columns),
        k_col=np.empty(n_columns),
        h=np.empty((max_nx, max_ny)),
        labels=np.zeros((max_nx, max_ny), np.int32),
        r=np.zeros((max_nx, max_ny)),
        stack=np.empty(max_nx * max_ny, np.int64),
        xq=np.empty(n),
        yq=np.empty(n),
        rq=np.empty((n, 3)),
        xg=np.empty(max_nx),
        xgeo=np.empty(max_nx),
        yg=np.empty(max_ny),
        windows=np.zeros((max_windows, 5), np.int64),
        wl=np.zeros((max_windows + 1, 5)),
        stats=np.zeros((max_labels, 6)),
        peaks=np.zeros((max_labels, 4)),
        geo=np.zeros((max_labels, 16)),
        der=np.zeros((6, max_labels)),
        xa=np.empty(max_labels),
        ya=np.empty(max_labels),
    )


@numba.njit(cache=True, nogil=True)
def wheel_entry_height(
    px, py0, pz0, ey, ez, cx, cy, cz, ax, ay, az, s, r0, roff, brk, kind, coef, circ, t_start=np.nan
):
    """Height t along (0, ey, ez) where the line (px, py0, pz0) + t (0, ey, ez) enters the wheel from below.

    Returns (t, y_w [m], ok). The wheel is the surface |P - axis| = r0 + z(y_w) + roff, y_w = s (P - c) . a.
    ``t_start``: Newton start (e.g. the neighbouring grid point's answer); NaN = start one radius below the
    axle, which is below the entry point, where Newton's iteration on the convex distance converges from.
    """
    qx = px - cx
    qy = py0 - cy
    qz = pz0 - cz
    ea = ey * ay + ez * az
    tc = -(qy * ey + qz * ez)  # t of the point of the line nearest the wheel centre
    ylo = brk[0] * MM
    yhi = brk[brk.shape[0] - 1] * MM
    axial = qx * ax + qy * ay + qz * az + tc * ea
    yw = s * axial
    if yw < ylo or yw > yhi:
        return 0.0, yw, False
    if np.isnan(t_start):
        # exact entry point into the cylinder of the local radius (axis nearly perpendicular to the line)
        z, d1, d2 = profile_eval_mm(yw / MM, brk, kind, coef, circ)
        rho = r0 + z * MM + roff
        mx = qx + tc * 0.0 - axial * ax
        my = qy + tc * ey - axial * ay
        mz = qz + tc * ez - axial * az
        dmin2 = mx * mx + my * my + mz * mz
        if dmin2 >= rho * rho:
            t = tc - rho
        else:
            t = tc - np.sqrt(rho * rho - dmin2)
    else:
        t = t_start
    for _ in range(40):
        wx = qx + 0.0
        wy = qy + t * ey
        wz = qz + t * ez
        axial = wx * ax + wy * ay + wz * az
        yw = s * axial
        if yw < ylo or yw > yhi:
            return 0.0, yw, False
        wx -= axial * ax
        wy -= axial * ay
        wz -= axial * az
        d = np.sqrt(wx * wx + wy * wy + wz * wz)
        z, d1, d2 = profile_eval_mm(yw / MM, brk, kind, coef, circ)
        f = d - (r0 + z * MM + roff)
        fp = (wy * ey + wz * ez) / d - s * d1 * ea
        if fp > -1e-6:
            return 0.0, yw, False  # above the axle or tangent: no entry point from below
        dt = f / fp
        t -= dt
        # quadratic convergence: after a step below 1 nm the error is ~ dt^2 / r < 1e-17 m
        if abs(dt) < 1e-9:
            return t, yw, True
    return 0.0, yw, False


@numba.njit(cache=True, nogil=True)
def _entry_warm(px, py0, pz0, ey, ez, cx, cy, cz, ax, ay, az, s, r0, roff, brk, kind, coef, circ, t_start):
    """``wheel_entry_height`` from ``t_start`` (a neighbouring point's answer), from the safe start if that fails."""
    t, yw, ok = wheel_entry_height(
        px, py0, pz0, ey, ez, cx, cy, cz, ax, ay, az, s, r0, roff, brk, kind, coef, circ, t_start
    )
    if not ok and not np.isnan(t_start):
        t, yw, ok = wheel_entry_height(
            px, py0, pz0, ey, ez, cx, cy, cz, ax, ay, az, s, r0, roff, brk, kind, coef, circ, np.nan
        )
    return t, yw, ok


@numba.njit(cache=True, nogil=True)
def wheel_height_slope_curvature(px, py0, pz0, ey, ez, t, cx, cy, cz, ax, ay, az, s, r0, roff, brk, kind, coef, circ):
    """First and second derivative along x of the entry height t(x) of ``wheel_entry_height`` at a solved point
    (px, t): t(x) is defined by F(x, t) = |w| - R(u) = 0 with P = (x, py0 + t ey, pz0 + t ez), u = s (P - c) . a
    the wheel profile coordinate, w = P - c - ((P - c) . a) a and R = r0 + z(u) + roff, so
    t' = -F_x / F_t,  t'' = -(F_xx + 2 F_xt t' + F_tt t'^2) / F_t  (implicit differentiation; the partial
    derivatives of |w| and R(u) in closed form). Returns (t', t'')."""
    qx = px - cx
    qy = py0 + t * ey - cy
    qz = pz0 + t * ez - cz
    axial = qx * ax + qy * ay + qz * az
    wx = qx - axial * ax
    wy = qy - axial * ay
    wz = qz - axial * az
    d = np.sqrt(wx * wx + wy * wy + wz * wz)
    z, d1, d2 = profile_eval_mm(s * axial / MM, brk, kind, coef, circ)
    r2 = d2 / MM  # R''(u) [1/m]
    a_t = ey * ay + ez * az  # a . e_t, e_t = (0, ey, ez)
    w_x = wx  # w . e_x
    w_t = wy * ey + wz * ez  # w . e_t
    fx = w_x / d - s * d1 * ax
    ft = w_t / d - s * d1 * a_t
    fxx = ((1.0 - ax * ax) - (w_x / d) ** 2) / d - r2 * ax * ax
    ftt = ((1.0 - a_t * a_t) - (w_t / d) ** 2) / d - r2 * a_t * a_t
    fxt = (-ax * a_t - w_x * w_t / (d * d)) / d - r2 * ax * a_t
    tp = -fx / ft
    tpp = -(fxx + 2.0 * fxt * tp + ftt * tp * tp) / ft
    return tp, tpp


PARABOLA_STEP = 2.0e-3  # [m] stencil of the per-column parabola in x (stage 1)


@numba.njit(cache=True, nogil=True)
def column_scan(ys, j_from, j_to, rail, wheel, wp, rp, hcol, xcol, kcol):
    """Stage 1 for the columns j in [j_from, j_to): lowest point x*, overlap h* = z_rail - t*, curvature k
    (module docstring). The wheel height t over the column is solved at the first-order lowest point (the axle
    point with the same axial coordinate) and at +- ``PARABOLA_STEP`` from it; the 3-point parabola
    t(x) = t* + k/2 (x - x*)^2 through them gives the vertex: the wheel's section along x is a circle-like
    curve of radius ~ r0, so the parabola's error over a patch half-length l is ~ l^4 / (8 r0^3) (< 0.01 um at
    l = 8 mm). Columns outside the rail band or the wheel get h* = -1 (no surface); columns whose overlap is
    below -2 mm skip the parabola (they cannot be brought into contact by a shift in x)."""
    rb, rk, rc, rcc = rp.breaks, rp.kinds, rp.coefs, rp.circles
    wb, wk, wc, wcc = wp.breaks, wp.kinds, wp.coefs, wp.circles
    oy, oz, croll, sroll = rail.origin_y, rail.origin_z, rail.cos_roll, rail.sin_roll
    cx, cy, cz, ax, ay, az = wheel.cx, wheel.cy, wheel.cz, wheel.ax, wheel.ay, wheel.az
    s, r0, roff = wheel.side, wheel.r0, wheel.radial_offset
    rlo = rb[0] * MM
    rhi = rb[rb.shape[0] - 1] * MM
    ey = -sroll
    ez = croll
    e = PARABOLA_STEP
    t_prev = np.nan
    for j in range(j_from, j_to):
        y = ys[j]
        hcol[j] = -1.0
        xcol[j] = cx
        kcol[j] = 1.0 / r0
        if y < rlo or y > rhi:
            t_prev = np.nan
            continue
        zr, d1, d2 = profile_eval_mm(y / MM, rb, rk, rc, rcc)
        zr *= MM
        py0 = oy + y * croll
        pz0 = oz + y * sroll
        # Newton from the neighbouring column's answer (1 element apart), the safe start if that fails
        t, yw, ok = _entry_warm(cx, py0, pz0, ey, ez, cx, cy, cz, ax, ay, az, s, r0, roff, wb, wk, wc, wcc, t_prev)
        if not ok:
            t_prev = np.nan
            continue
        t_prev = t
        if zr - t < -2e-3:
            hcol[j] = zr - t
            continue
        axial = (py0 + t * ey - cy) * ay + (pz0 + t * ez - cz) * az
        x = cx + axial * ax
        ok0 = True
        if abs(x - cx) < 0.5 * e:
            x = cx  # the first-order lowest point lies inside the stencil: centre it on the known value
            t0 = t
        else:
            t0, yw, ok0 = wheel_entry_height(
                x, py0, pz0, ey, ez, cx, cy, cz, ax, ay, az, s, r0, roff, wb, wk, wc, wcc, t
            )
        tm, yw, okm = wheel_entry_height(
            x - e, py0, pz0, ey, ez, cx, cy, cz, ax, ay, az, s, r0, roff, wb, wk, wc, wcc, t0
        )
        tp, yw, okp = wheel_entry_height(
            x + e, py0, pz0, ey, ez, cx, cy, cz, ax, ay, az, s, r0, roff, wb, wk, wc, wcc, t0
        )
        if not (ok0 and okm and okp):
            if ok0:
                hcol[j] = zr - t0
                xcol[j] = x
            continue
        c2 = tp - 2.0 * t0 + tm
        if c2 <= 0.0:
            hcol[j] = zr - t0
            xcol[j] = x
            continue
        xcol[j] = x - e * (tp - tm) / (2.0 * c2)
        hcol[j] = zr - (t0 - (tp - tm) ** 2 / (8.0 * c2))
        kcol[j] = c2 / (e * e)


@numba.njit(cache=True, nogil=True)
def surface_in_range(surf, x, y):
    """True if (x, y) lies on the meshed rail surface."""
    return surf.x0 <= x <= surf.x0 + surf.nx * surf.dx and surf.y0 <= y <= surf.y0 + surf.ny * surf.dy


@numba.njit(cache=True, nogil=True)
def windows_from_scan(hs, xs, ys, cosv, margin, rho, x_ref, element, band_half, max_sub, between, wl, out):
    """Stage 3: potential contact areas around the groups of scan lines that can touch.

    A scan line is a candidate when its overlap ``hs`` (irregularity included), or (``between`` True) the
    vertex of the parabola through it and its two neighbours, exceeds -margin. Runs of candidates (gaps of one line
    allowed) form groups; each group gives a window (rows of ``out``: i0, nx, m, j0, ny): x elements of
    ``element`` at (i + 1/2) element about x_ref, lateral elements of element / m (m: lateral element at
    most element x cos(slope), and at least four elements across the overlap width estimated from the
    parabola; at most ``max_sub``) on the lattice y = -band_half + (j + 1/2) element / m. Windows
    overlapping in y are merged; ``wl`` (len(out) + 1, 5): work array of the provisional windows. Returns
    (number of windows, first and last candidate line or -1).
    """
    n = hs.shape[0]
    jlo = -1
    jhi = -1
    nw = 0
    # provisional windows (ylo, yhi, m, xlo, xhi), group by group
    j = 0
    while j < n:
        hp, m, ok = _line_peak(hs, cosv, margin, j, n, between)
        if not (ok and hp > -margin):
            j += 1
            continue
        g0 = j
        g1 = j
        m_grp = min(m, max_sub)
        half = np.sqrt(2.0 * rho * max(hp + margin, 0.0))
        xlo = xs[j] - half
        xhi = xs[j] + half
        k = j + 1
        while k < n:
            hk, mk, okk = _line_peak(hs, cosv, margin, k, n, between)
            cand_k = okk and hk > -margin
            if not cand_k:
                if k + 1 < n:
                    hk1, mk1, okk1 = _line_peak(hs, cosv, margin, k + 1, n, between)
                    if okk1 and hk1 > -margin:
                        k += 1
                        continue
                break
            g1 = k
            m_grp = max(m_grp, min(mk, max_sub))
            half = np.sqrt(2.0 * rho * max(hk + margin, 0.0))
            xlo = min(xlo, xs[k] - half)
            xhi = max(xhi, xs[k] + half)
            k += 1
        if jlo < 0:
            jlo = g0
        jhi = g1
        j = g1 + 1
        ylo = ys[max(g0 - 1, 0)]
        yhi = ys[min(g1 + 1, n - 1)]
        if nw > 0 and ylo <= wl[nw - 1, 1]:
            w = wl[nw - 1]
            w[1] = max(w[1], yhi)
            w[2] = max(w[2], m_grp)
            w[3] = min(w[3], xlo)
            w[4] = max(w[4], xhi)
        elif nw < wl.shape[0]:
            wl[nw, 0] = ylo
            wl[nw, 1] = yhi
            wl[nw, 2] = m_grp
            wl[nw, 3] = xlo
            wl[nw, 4] = xhi
            nw += 1
    nout = min(nw, out.shape[0])
    for k in range(nout):
        w = wl[k]
        m = int(w[2])
        dy = element / m
        ncolm = int(np.floor(2.0 * band_half / dy + 1e-6))
        j0 = int(np.floor((w[0] + band_half) / dy - 0.5 + 1e-9))
        j1 = int(np.ceil((w[1] + band_half) / dy - 0.5 - 1e-9))
        j0 = max(j0, 0)
        j1 = min(j1, ncolm - 1)
        i0 = int(np.floor((w[3] - x_ref - element) / element))
        i1 = int(np.ceil((w[4] - x_ref + element) / element))
        out[k, 0] = i0
        out[k, 1] = max(i1 - i0, 1)
        out[k, 2] = m
        out[k, 3] = j0
        out[k, 4] = max(j1 - j0 + 1, 1)
    return nout, jlo, jhi


@numba.njit(cache=True, nogil=True, inline="always")
def _line_peak(hs, cosv, margin, j, n, between):
    """(peak overlap, lateral subdivision, has surface) of scan line j: the line's overlap or (``between``)
    the vertex of the parabola through it and its neighbours (within the neighbours), and the subdivision from
    the slope (lateral element <= element x cos, 10 % tolerance) and from the overlap width at local maxima."""
    if hs[j] <= -1.0:
        return -1e300, 1, False
    hp = hs[j]
    mq = int(np.ceil(1.0 / cosv[j] - 0.1))
    if 0 < j < n - 1 and hs[j - 1] > -1.0 and hs[j + 1] > -1.0:
        b = 0.5 * (hs[j + 1] - hs[j - 1])
        c = 0.5 * (hs[j + 1] - 2.0 * hs[j] + hs[j - 1])
        if c < 0.0:
            u = -b / (2.0 * c)
            if between and abs(u) <= 1.0:
                hv = hs[j] - b * b / (4.0 * c)
                if hv > hp:
                    hp = hv
            # half-width of the overlap across the lines (in line spacings) from the parabola; at least four
            # lateral elements across it (narrow flange patches)
            if hs[j] >= hs[j - 1] and hs[j] >= hs[j + 1]:
                wh = np.sqrt(max(hp, margin) / (-c))
                mw = int(np.ceil(2.0 / (wh * cosv[j])))
                if mw > mq:
                    mq = mw
    return hp, max(1, min(mq, MAX_SUBDIVISION)), True


@numba.njit(cache=True, nogil=True)
def penetration_field(xs, ys, r_irr, rail, wheel, wp, rp, h):
    """Stage 4, exact: h on the grid xs (nx,) x ys (ny,) [geometric x, rail-head y_r] with the irregularity
    ``r_irr`` (nx, ny); one Newton solve per point (warm-started along x); -1 where no surface."""
    rb, rk, rc, rcc = rp.breaks, rp.kinds, rp.coefs, rp.circles
    wb, wk, wc, wcc = wp.breaks, wp.kinds, wp.coefs, wp.circles
    oy, oz, croll, sroll = rail.origin_y, rail.origin_z, rail.cos_roll, rail.sin_roll
    cx, cy, cz, ax, ay, az = wheel.cx, wheel.cy, wheel.cz, wheel.ax, wheel.ay, wheel.az
    s, r0, roff = wheel.side, wheel.r0, wheel.radial_offset
    nx = xs.shape[0]
    ny = ys.shape[0]
    rlo = rb[0] * MM
    rhi = rb[rb.shape[0] - 1] * MM
    ey = -sroll
    ez = croll
    for j in range(ny):
        y = ys[j]
        if y < rlo or y > rhi:
            for i in range(nx):
                h[i, j] = -1.0
            continue
        zr, d1, d2 = profile_eval_mm(y / MM, rb, rk, rc, rcc)
        zr *= MM
        py0 = oy + y * croll
        pz0 = oz + y * sroll
        t_prev = np.nan
        for i in range(nx):
            t, yw, ok = wheel_entry_height(
                xs[i], py0, pz0, ey, ez, cx, cy, cz, ax, ay, az, s, r0, roff, wb, wk, wc, wcc, t_prev
            )
            if not ok and not np.isnan(t_prev):  # retry from the safe start
                t, yw, ok = wheel_entry_height(
                    xs[i], py0, pz0, ey, ez, cx, cy, cz, ax, ay, az, s, r0, roff, wb, wk, wc, wcc, np.nan
                )
            if ok:
                h[i, j] = zr + r_irr[i, j] - t
                t_prev = t
            else:
                h[i, j] = -1.0
                t_prev = np.nan


@numba.njit(cache=True, nogil=True)
def field_from_columns(xg, j0, hs, xs, ks, r_irr, h):
    """Stage 4 from the columns: h[i, j] = h*_{j0+j} - k/2 (xg_i - x*)^2 + r_irr[i, j] (module docstring);
    -1 in columns without surface."""
    nx, ny = h.shape
    for j in range(ny):
        jj = j0 + j
        hcj = hs[jj]
        if hcj <= -1.0:
            for i in range(nx):
                h[i, j] = -1.0
            continue
        for i in range(nx):
            dxp = xg[i] - xs[jj]
            h[i, j] = hcj - 0.5 * ks[jj] * dxp * dxp + r_irr[i, j]


@numba.njit(cache=True, nogil=True)
def label_patches(h, labels, stack):
    """4-connected components of h > 0 (flood fill); labels 1..n in order of first element; returns n."""
    nx, ny = h.shape
    n = 0
    for i0 in range(nx):
        for j0 in range(ny):
            if h[i0, j0] <= 0.0 or labels[i0, j0] != 0:
                continue
            n += 1
            labels[i0, j0] = n
            top = 0
            stack[0] = i0 * ny + j0
            top = 1
            while top > 0:
                top -= 1
                p = stack[top]
                i = p // ny
                j = p - i * ny
                for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                    a = i + di
                    b = j + dj
                    if 0 <= a < nx and 0 <= b < ny and labels[a, b] == 0 and h[a, b] > 0.0:
                        labels[a, b] = n
                        stack[top] = a * ny + b
                        top += 1
    return n


@numba.njit(cache=True, nogil=True)
def patch_sums(h, labels, xs, ys, out):
    """Per label k (row k-1): sum h, sum h x, sum h y, max h, element count, touches the grid edge."""
    nx, ny = h.shape
    for i in range(nx):
        for j in range(ny):
            k = labels[i, j]
            if k == 0:
                continue
            v = h[i, j]
            r = out[k - 1]
            r[0] += v
            r[1] += v * xs[i]
            r[2] += v * ys[j]
            if v > r[3]:
                r[3] = v
            r[4] += 1.0
            if i == 0 or j == 0 or i == nx - 1 or j == ny - 1:
                r[5] = 1.0


@numba.njit(cache=True, nogil=True, inline="always")
def _vertex_gain(h_lo, h_c, h_hi, c_m):
    """Height of the vertex above the largest sample h_c of three equally spaced samples (h_lo, h_c, h_hi).

    ``c_m``: the second difference the patch's second moments give (``patch_peaks``). Where the three-point
    second difference c = h_lo + h_hi - 2 h_c is at most ``PEAK_CONSISTENCY`` c_m, the three points lie on one
    smooth surface: the three-point vertex, gain (h_hi - h_lo)^2 / (8 c). Beyond it they do not (a neighbour
    beyond a profile edge: the rail's gauge face next to a gauge-corner contact lies ~10 mm lower, which made
    the three-point gain ~1 mm): the parabola of second difference c_m through h_c and the higher neighbour
    h_s, whose vertex lies u = 1/2 - (h_c - h_s) / c_m sample spacings from h_c towards h_s (clipped to
    [-1/2, 1/2]: either side), gain c_m u^2 / 2."""
    c = 2.0 * h_c - h_lo - h_hi
    if c <= 0.0:
        return 0.0
    if c <= PEAK_CONSISTENCY * c_m:
        return (h_hi - h_lo) ** 2 / (8.0 * c)
    if c_m <= 0.0:
        return 0.0
    u = 0.5 - (h_c - max(h_lo, h_hi)) / c_m
    if u < -0.5:
        u = -0.5
    return 0.5 * c_m * u * u


#: ratio of a three-point second difference to the patch's second-moment one (``_vertex_gain``) above which
#: the three samples are taken as not lying on one smooth surface. The two agree on a resolved paraboloid to
#: the moments' discretisation (the moment about the largest sample exceeds the one about the vertex by at
#: most e^2 / 4); a cliff beside a contact gives ratios of 10-100
PEAK_CONSISTENCY = 2.0


@numba.njit(cache=True, nogil=True)
def patch_peaks(h, labels, xs, ys, dx, dy, stats, n, out):
    """Stage 5 for the n labels of ``patch_sums`` (``stats``): per label row [h_peak, A_overlap, B_overlap, -]
    in ``out``: the largest overlap refined between the grid points and the equivalent relative curvatures
    of the overlap (module docstring).

    The refinement along x and along y is the vertex of the parabola through the largest element and its
    neighbours (``_vertex_gain``), checked against the paraboloid with the patch's second moments about the
    largest element, h0 (1 - x^2/ax^2 - y^2/by^2) with var_x = ax^2 / 6: d2h/dx2 = -2 h0 / ax^2 =
    -h0 / (3 var_x), a second difference of h0 dx^2 / (3 var_x). The moments about the largest element (not
    the centroid) keep this right for a patch cut by a profile edge (half a paraboloid has the full one's
    moment about its vertex)."""
    nx, ny = h.shape
    for k in range(n):
        out[k, 0] = -1.0  # largest element value, then its refinement
        out[k, 1] = 0.0  # sum h (x - xc)^2
        out[k, 2] = 0.0  # sum h (y - yc)^2
        out[k, 3] = 0.0  # flat index of the largest element
    for i in range(nx):
        for j in range(ny):
            lb = labels[i, j]
            if lb == 0:
                continue
            k = lb - 1
            hh = h[i, j]
            xc = stats[k, 1] / stats[k, 0]
            yc = stats[k, 2] / stats[k, 0]
            out[k, 1] += hh * (xs[i] - xc) ** 2
            out[k, 2] += hh * (ys[j] - yc) ** 2
            if hh > out[k, 0]:
                out[k, 0] = hh
                out[k, 3] = i * ny + j
    for k in range(n):
        p = int(out[k, 3])
        i = p // ny
        j = p - i * ny
        h0 = stats[k, 3]
        add = 0.0
        ok_x = 0 < i < nx - 1 and h[i - 1, j] > -1.0 and h[i + 1, j] > -1.0
        ok_y = 0 < j < ny - 1 and h[i, j - 1] > -1.0 and h[i, j + 1] > -1.0
        vx = out[k, 1] / stats[k, 0] + dx * dx / 12.0
        vy = out[k, 2] / stats[k, 0] + dy * dy / 12.0
        # second moments about the largest element from those about the centroid (parallel axes:
        # sum h (x - xp)^2 = sum h (x - xc)^2 + (xc - xp)^2 sum h), no second pass over the field
        xc = stats[k, 1] / stats[k, 0]
        yc = stats[k, 2] / stats[k, 0]
        if ok_x:
            vpx = vx + (xc - xs[i]) ** 2
            add += _vertex_gain(h[i - 1, j], h[i, j], h[i + 1, j], h0 * dx * dx / (3.0 * vpx))
        if ok_y:
            vpy = vy + (yc - ys[j]) ** 2
            add += _vertex_gain(h[i, j - 1], h[i, j], h[i, j + 1], h0 * dy * dy / (3.0 * vpy))
        peak = h0 + add
        out[k, 0] = peak
        out[k, 1] = peak / (6.0 * vx)
        out[k, 2] = peak / (6.0 * vy)


@numba.njit(cache=True, nogil=True)
def patch_geometry(xa, yc, der, e, rail, wheel, wp, rp, out):
    """Stage 6: contact point, normal, angle, cos(inclination), A, B, axis angle, y_w, rolling radius, ok per
    patch (xa, yc: centroids [geometric x, y_r]; der (6, n): irregularity r, r_x, r_y, r_xx, r_xy, r_yy there).

    Columns of ``out``: 0-2 point, 3-5 normal (frame of the detection), 6 contact angle, 7 cos of the normal's
    inclination from the rail-head z, 8 A, 9 B, 10 axis angle, 11 y_w, 12 rolling radius, 15 ok (wheel stencil
    complete).
    """
    rb, rk, rc, rcc = rp.breaks, rp.kinds, rp.coefs, rp.circles
    wb, wk, wc, wcc = wp.breaks, wp.kinds, wp.coefs, wp.circles
    oy, oz, croll, sroll = rail.origin_y, rail.origin_z, rail.cos_roll, rail.sin_roll
    cx, cy, cz, ax, ay, az = wheel.cx, wheel.cy, wheel.cz, wheel.ax, wheel.ay, wheel.az
    s, r0, roff = wheel.side, wheel.r0, wheel.radial_offset
    ey = -sroll
    ez = croll
    for k in range(xa.shape[0]):
        x = xa[k]
        y = yc[k]
        zp, zp1, zp2 = profile_eval_mm(y / MM, rb, rk, rc, rcc)
        zp *= MM
        zp2 /= MM
        gx = der[1, k]
        gy = zp1 + der[2, k]
        rxx = der[3, k]
        rxy = der[4, k]
        ryy = zp2 + der[5, k]
        # the stencil of the wheel height: the centre from the safe start, its neighbours from the centre
        ey0 = oy + y * croll
        ez0 = oz + y * sroll
        t11, yw0, ok = wheel_entry_height(
            x, ey0, ez0, ey, ez, cx, cy, cz, ax, ay, az, s, r0, roff, wb, wk, wc, wcc, np.nan
        )
        ym = y - e
        yp = y + e
        pym = oy + ym * croll
        pzm = oz + ym * sroll
        pyp = oy + yp * croll
        pzp = oz + yp * sroll
        t00, yw, ok00 = _entry_warm(x - e, pym, pzm, ey, ez, cx, cy, cz, ax, ay, az, s, r0, roff, wb, wk, wc, wcc, t11)
        t01, yw, ok01 = _entry_warm(x - e, ey0, ez0, ey, ez, cx, cy, cz, ax, ay, az, s, r0, roff, wb, wk, wc, wcc, t11)
        t02, yw, ok02 = _entry_warm(x - e, pyp, pzp, ey, ez, cx, cy, cz, ax, ay, az, s, r0, roff, wb, wk, wc, wcc, t11)
        t10, yw, ok10 = _entry_warm(x, pym, pzm, ey, ez, cx, cy, cz, ax, ay, az, s, r0, roff, wb, wk, wc, wcc, t11)
        t12, yw, ok12 = _entry_warm(x, pyp, pzp, ey, ez, cx, cy, cz, ax, ay, az, s, r0, roff, wb, wk, wc, wcc, t11)
        t20, yw, ok20 = _entry_warm(x + e, pym, pzm, ey, ez, cx, cy, cz, ax, ay, az, s, r0, roff, wb, wk, wc, wcc, t11)
        t21, yw, ok21 = _entry_warm(x + e, ey0, ez0, ey, ez, cx, cy, cz, ax, ay, az, s, r0, roff, wb, wk, wc, wcc, t11)
        t22, yw, ok22 = _entry_warm(x + e, pyp, pzp, ey, ez, cx, cy, cz, ax, ay, az, s, r0, roff, wb, wk, wc, wcc, t11)
        ok = ok and ok00 and ok01 and ok02 and ok10 and ok12 and ok20 and ok21 and ok22
        if ok:
            txx = (t21 - 2 * t11 + t01) / (e * e)
            tyy = (t12 - 2 * t11 + t10) / (e * e)
            txy = (t22 - t20 - t02 + t00) / (4 * e * e)
        else:
            txx = 0.0
            tyy = 0.0
            txy = 0.0
        # Hessian of the gap g = z_wheel - z_rail, second fundamental form II = H / q, metric I
        hxx = txx - rxx
        hxy = txy - rxy
        hyy = tyy - ryy
        q = np.sqrt(1.0 + gx * gx + gy * gy)
        i11 = 1.0 + gx * gx
        i12 = gx * gy
        i22 = 1.0 + gy * gy
        det = i11 * i22 - i12 * i12
        # M = I^-1 II
        m11 = (i22 * hxx - i12 * hxy) / (det * q)
        m12 = (i22 * hxy - i12 * hyy) / (det * q)
        m21 = (-i12 * hxx + i11 * hxy) / (det * q)
        m22 = (-i12 * hxy + i11 * hyy) / (det * q)
        tr = m11 + m22
        dm = m11 * m22 - m12 * m21
        disc = tr * tr / 4.0 - dm
        if disc < 0.0:
            disc = 0.0
        sq = np.sqrt(disc)
        l1 = tr / 2.0 + sq
        l2 = tr / 2.0 - sq
        # eigenvector of l1 in parameter space
        if abs(m12) + abs(l1 - m11) > abs(l1 - m22) + abs(m21):
            v1x, v1y = m12, l1 - m11
        else:
            v1x, v1y = l1 - m22, m21
        nv = np.sqrt(v1x * v1x + v1y * v1y)
        if nv < 1e-300:  # isotropic: any direction; take x
            v1x, v1y, nv = 1.0, 0.0, 1.0
        v1x /= nv
        v1y /= nv
        if abs(v1x) >= abs(v1y):
            A = 0.5 * l1
            B = 0.5 * l2
            ang = np.arctan2(v1y, v1x)
        else:
            A = 0.5 * l2
            B = 0.5 * l1
            # direction of l2: I-orthogonal to v1
            wx = -(i12 * v1x + i22 * v1y)
            wy = i11 * v1x + i12 * v1y
            ang = np.arctan2(wy, wx)
        if ang > np.pi / 2:
            ang -= np.pi
        elif ang < -np.pi / 2:
            ang += np.pi
        nrx = -gx / q
        nry = -gy / q
        nrz = 1.0 / q
        ny_t = nry * croll - nrz * sroll
        nz_t = nry * sroll + nrz * croll
        zc = zp + der[0, k]
        py = oy + y * croll - zc * sroll
        pz = oz + y * sroll + zc * croll
        o = out[k]
        o[0] = x
        o[1] = py
        o[2] = pz
        o[3] = nrx
        o[4] = ny_t
        o[5] = nz_t
        o[6] = np.arctan2(-s * ny_t, nz_t)
        o[7] = nrz
        o[8] = A
        o[9] = B
        o[10] = ang
        o[11] = yw0
        zw, zw1, zw2 = profile_eval_mm(yw0 / MM, wb, wk, wc, wcc)
        o[12] = r0 + zw * MM + roff
        o[15] = 1.0 if ok else 0.0


@numba.njit(cache=True, nogil=True)
def _irregularity_batch(surf, n, xq, yq, order, rq):
    """surface_eval of order 0, 1 or 2 at the n points (xq, yq) into rq[:n]; False if one is off the mesh."""
    surface_eval(
        surf.z, surf.stride, surf.nx, surf.ny, surf.x0, surf.y0, surf.dx, surf.dy, xq[:n], yq[:n], order, rq[:n]
    )
    inside = True
    for p in range(n):
        if not surface_in_range(surf, xq[p], yq[p]):
            inside = False
    return inside


@numba.njit(cache=True, nogil=True)
def detect_patches(rail, wheel, wp, rp, surf, cfg, ys, cosv, j_from, j_to, x_ref, x_surface, sc, out):
    """The pipeline for one wheel (module docstring): scan of the columns ``ys`` in [j_from, j_to), windows,
    fields, patches, geometry. ``x_ref``: geometric x of the windows' element lattice origin; ``x_surface``:
    rail-surface x of geometric x = 0 (the irregularity is evaluated at x_surface + x). With
    ``cfg.column_field`` the columns ``ys`` must be the element lattice of the band and ``max_subdivision``
    1. Patch rows go to ``out`` (columns ``PATCH_FIELDS``; x relative to x_ref, point_x geometric).

    Returns (patches found, rows written, first and last candidate column (-1: none), status bits).
    """
    element = cfg.element
    ncol = ys.shape[0]
    hs = sc.h_col
    hc = sc.h_cand
    xs = sc.x_col
    ks = sc.k_col
    for j in range(ncol):
        hs[j] = -1.0
        hc[j] = -1.0
    column_scan(ys, j_from, j_to, rail, wheel, wp, rp, hs, xs, ks)
    status = 0
    # stage 2: irregularity at the columns' lowest points (candidacy only: the fields add their own)
    nq = 0
    for j in range(j_from, j_to):
        if hs[j] > -1.0:
            sc.xq[nq] = x_surface + xs[j]
            sc.yq[nq] = ys[j]
            nq += 1
    if surf.on and nq > 0:
        if not _irregularity_batch(surf, nq, sc.xq, sc.yq, 0, sc.rq):
            status |= STATUS_OFF_SURFACE
    nq = 0
    for j in range(j_from, j_to):
        if hs[j] > -1.0:
            hc[j] = hs[j]
            if surf.on:
                hc[j] += sc.rq[nq, 0]
            nq += 1
    nw, jlo, jhi = windows_from_scan(
        hc,
        xs,
        ys,
        cosv,
        cfg.margin,
        wheel.r0 + 0.03,
        x_ref,
        element,
        cfg.band_half,
        cfg.max_subdivision,
        not cfg.column_field,
        sc.wl,
        sc.windows,
    )
    nfound = 0
    nrows = 0
    cap_x = sc.h.shape[0]
    cap_y = sc.h.shape[1]
    cap_lab = sc.stats.shape[0]
    for iw in range(nw):
        i0 = sc.windows[iw, 0]
        nxw = sc.windows[iw, 1]
        m = sc.windows[iw, 2]
        j0 = sc.windows[iw, 3]
        nyw = sc.windows[iw, 4]
        if nxw > cap_x:  # keep the window centred on x_ref if it would be too long
            i0 = -(cap_x // 2)
            nxw = cap_x
            status |= STATUS_WINDOW_CLIPPED
        if nyw > cap_y:
            nyw = cap_y
            status |= STATUS_WINDOW_CLIPPED
        dyw = element / m
        xg = sc.xg[:nxw]  # element centres relative to x_ref
        xgeo = sc.xgeo[:nxw]  # geometric x
        yg = sc.yg[:nyw]
        for i in range(nxw):
            xg[i] = (i0 + i + 0.5) * element
            xgeo[i] = x_ref + xg[i]
        if cfg.column_field:
            for j in range(nyw):
                yg[j] = ys[j0 + j]
        else:
            for j in range(nyw):
                yg[j] = -cfg.band_half + (j0 + j + 0.5) * dyw
        h = sc.h[:nxw, :nyw]
        lv = sc.labels[:nxw, :nyw]
        r_irr = sc.r[:nxw, :nyw]
        for i in range(nxw):
            for j in range(nyw):
                r_irr[i, j] = 0.0
        # the field of the smooth surfaces, then the irregularity added where the overlap can become positive
        # (h > -upper bound of r over the window): elsewhere h stays below zero with or without it
        if cfg.column_field:
            field_from_columns(xgeo, j0, hs, xs, ks, r_irr, h)
        else:
            penetration_field(xgeo, yg, r_irr, rail, wheel, wp, rp, h)
        if surf.on:
            nq = 0
            # h + r <= h + max(bound, 0) <= 0 below lim: those points keep h (<= 0) without the evaluation; with a
            # negative bound (a rail below its nominal surface) every point of positive h still gets its r
            lim = -max(surface_upper_bound(surf, x_surface + xgeo[0], x_surface + xgeo[nxw - 1]), 0.0) - 1e-12
            for i in range(nxw):
                for j in range(nyw):
                    if h[i, j] > lim and h[i, j] > -1.0:
                        sc.xq[nq] = x_surface + xgeo[i]
                        sc.yq[nq] = yg[j]
                        nq += 1
            if nq > 0 and not _irregularity_batch(surf, nq, sc.xq, sc.yq, 0, sc.rq):
                status |= STATUS_OFF_SURFACE
            nq = 0
            for i in range(nxw):
                for j in range(nyw):
                    if h[i, j] > lim and h[i, j] > -1.0:
                        h[i, j] += sc.rq[nq, 0]
                        nq += 1
        for i in range(nxw):
            for j in range(nyw):
                lv[i, j] = 0
        nlab = label_patches(h, lv, sc.stack)
        if nlab == 0:
            continue
        if nlab > cap_lab:  # more islands than the scratch holds: keep the first ones (flagged)
            status |= STATUS_TOO_MANY_PATCHES
            for i in range(nxw):
                for j in range(nyw):
                    if lv[i, j] > cap_lab:
                        lv[i, j] = 0
            nlab = cap_lab
        st = sc.stats[:nlab]
        for k in range(nlab):
            for c in range(6):
                st[k, c] = 0.0
        patch_sums(h, lv, xg, yg, st)
        pk = sc.peaks[:nlab]
        patch_peaks(h, lv, xg, yg, element, dyw, st, nlab, pk)
        xa = sc.xa[:nlab]
        yc = sc.ya[:nlab]
        for k in range(nlab):
            xa[k] = st[k, 1] / st[k, 0] + x_ref
            yc[k] = st[k, 2] / st[k, 0]
        der = sc.der[:, :nlab]
        for c in range(6):
            for k in range(nlab):
                der[c, k] = 0.0
        if surf.on:
            for k in range(nlab):
                sc.xq[k] = x_surface + xa[k]
                sc.yq[k] = yc[k]
            for order in range(3):
                surface_eval(
                    surf.z,
                    surf.stride,
                    surf.nx,
                    surf.ny,
                    surf.x0,
                    surf.y0,
                    surf.dx,
                    surf.dy,
                    sc.xq[:nlab],
                    sc.yq[:nlab],
                    order,
                    sc.rq[:nlab],
                )
                for k in range(nlab):
                    if order == 0:
                        der[0, k] = sc.rq[k, 0]
                    elif order == 1:
                        der[1, k] = sc.rq[k, 0]
                        der[2, k] = sc.rq[k, 1]
                    else:
                        der[3, k] = sc.rq[k, 0]
                        der[4, k] = sc.rq[k, 1]
                        der[5, k] = sc.rq[k, 2]
        geo = sc.geo[:nlab]
        patch_geometry(xa, yc, der, cfg.curvature_step, rail, wheel, wp, rp, geo)
        area = element * dyw
        for k in range(nlab):
            nfound += 1
            row = nrows
            if nrows < out.shape[0]:
                nrows += 1
            else:  # rows full: replace the smallest-volume row if this patch is larger
                row = -1
                vmin = st[k, 0]
                for rr in range(out.shape[0]):
                    if out[rr, P.volume] < vmin:
                        vmin = out[rr, P.volume]
                        row = rr
                if row < 0:
                    continue
            g = geo[k]
            o = out[row]
            o[P.x] = xa[k] - x_ref
            o[P.contact_y_rail] = yc[k]
            for f in range(6):
                o[P.point_x + f] = g[f]
            o[P.contact_angle] = g[6]
            o[P.h_max] = st[k, 3]
            o[P.hertz_approach] = st[k, 3] * g[7]
            o[P.area] = st[k, 4] * area
            o[P.n_elements] = st[k, 4]
            o[P.hertz_A] = g[8]
            o[P.hertz_B] = g[9]
            o[P.axis_angle] = g[10]
            o[P.contact_y_wheel] = g[11]
            o[P.rolling_radius] = g[12]
            o[P.truncated] = 1.0 if (st[k, 5] > 0.5 or g[15] < 0.5) else 0.0
            o[P.h_peak] = pk[k, 0]
            o[P.hertz_approach_peak] = pk[k, 0] * g[7]
            o[P.A_overlap] = pk[k, 1]
            o[P.B_overlap] = pk[k, 2]
            o[P.volume] = st[k, 0]
    return nfound, nrows, jlo, jhi, status
