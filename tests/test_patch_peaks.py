"""The refined peak overlap of a patch (``detection_kernels.patch_peaks``, stage 5 of the detection pipeline).

References: a paraboloid h0 - A (x - x0)^2 - B (y - y0)^2 sampled on a grid, whose maximum is known in closed
form, and the bound that follows from it: between samples of spacing e a smooth field of curvature 2B rises
at most B e^2 / 4 above its largest sample (vertex midway between two samples).
"""

import numpy as np
import pytest

from railcorr.contact import detection_kernels as DK


def _peak(h, dx, dy):
    """(refined peak, A_overlap, B_overlap, largest sample) of the one patch of the field h."""
    nx, ny = h.shape
    xs = (np.arange(nx) + 0.5) * dx
    ys = (np.arange(ny) + 0.5) * dy
    labels = np.zeros(h.shape, dtype=np.int32)
    n = DK.label_patches(h, labels, np.empty(h.size, dtype=np.int64))
    assert n == 1
    stats = np.zeros((n, 6))
    DK.patch_sums(h, labels, xs, ys, stats)
    out = np.zeros((n, 4))
    DK.patch_peaks(h, labels, xs, ys, dx, dy, stats, n, out)
    return out[0, 0], out[0, 1], out[0, 2], stats[0, 3]


def _paraboloid(nx, ny, dx, dy, x0, y0, h0, A, B):
    xs = (np.arange(nx) + 0.5) * dx
    ys = (np.arange(ny) + 0.5) * dy
    return h0 - A * (xs[:, None] - x0) ** 2 - B * (ys[None, :] - y0) ** 2


@pytest.mark.parametrize("fx, fy", [(0.5, 0.5), (0.23, 0.71), (0.49, 0.02)])
def test_peak_of_a_resolved_paraboloid_is_its_vertex(fx, fy):
    """A patch of semi-axes 6 mm x 3 mm on 0.5 mm elements, vertex anywhere in an element: the refined peak is
    the vertex height h0 (the three-point parabola is exact for a paraboloid and the bound does not act)."""
    dx = dy = 5e-4
    h0, A, B = 60e-6, 60e-6 / 0.006**2, 60e-6 / 0.003**2
    nx, ny = 40, 24
    x0 = (nx // 2 + fx) * dx
    y0 = (ny // 2 + fy) * dy
    h = _paraboloid(nx, ny, dx, dy, x0, y0, h0, A, B)
    peak, _, _, h_sample = _peak(h, dx, dy)
    assert h_sample < h0 or (fx, fy) == (0.5, 0.5)
    assert peak == pytest.approx(h0, rel=1e-12, abs=1e-18)


@pytest.mark.parametrize("y_frac", [0.55, 0.75, 0.95])
def test_a_cliff_beside_the_largest_sample_does_not_raise_the_peak(y_frac):
    """The gauge corner: the contact band ends at the rail's edge, beyond which the rail surface (and with it
    the overlap) falls ~10 mm within one column. The largest sample lies next to the cliff; the refined peak
    must stay within the smooth field's bound h_sample + B dy^2 / 4 (the plain three-point parabola through
    the cliff sample gave ~(10 mm) / 8 = 1.25 mm, 4x the overlap itself: the force spikes of a flanging wheel
    at mu 0.6)."""
    dx, dy = 5e-4, 1e-3
    h0 = 3.2e-4
    A, B = h0 / 0.012**2, h0 / 0.006**2  # a wide near-conformal band (lateral half-width of the overlap 6 mm)
    nx, ny = 60, 16
    y0 = (1 + y_frac - 0.5) * dy  # the vertex beyond the centre of column 1, towards the cliff at column 0
    h = _paraboloid(nx, ny, dx, dy, 0.5 * nx * dx + 0.1 * dx, y0, h0, A, B)
    h[:, 0] = -1.07e-2  # the gauge face: 10.7 mm below (the caught state of the flanging wheel)
    peak, _, _, h_sample = _peak(h, dx, dy)
    assert h_sample <= peak <= h_sample + (A * dx**2 + B * dy**2) / 4.0 + 1e-15
    # and it still refines: at least the x-direction's exact gain
    xs = (np.arange(nx) + 0.5) * dx
    i = int(np.argmax(h[:, 1]))
    gain_x = A * ((xs[i] - (0.5 * nx * dx + 0.1 * dx)) ** 2)
    assert peak >= h_sample + gain_x - 1e-15


def test_vertex_gain_is_the_three_point_parabola_for_consistent_samples_and_two_point_beyond():
    """``_vertex_gain``: (h_hi - h_lo)^2 / (8 c) when the three-point second difference c is consistent with the
    moments' c_m (c <= PEAK_CONSISTENCY c_m); beyond, the parabola of second difference c_m through h_c and the
    higher neighbour, vertex u = 1/2 - (h_c - h_s) / c_m spacings towards it (either side), gain c_m u^2 / 2."""
    h_lo, h_c, h_hi = 1.0, 3.0, 2.5
    c = 2 * h_c - h_lo - h_hi
    assert DK._vertex_gain(h_lo, h_c, h_hi, c) == pytest.approx((h_hi - h_lo) ** 2 / (8 * c), rel=1e-14)
    c_m = c / (2.0 * DK.PEAK_CONSISTENCY)
    u = 0.5 - (h_c - h_hi) / c_m
    assert DK._vertex_gain(h_lo, h_c, h_hi, c_m) == pytest.approx(0.5 * c_m * u * u, rel=1e-14)
    assert DK._vertex_gain(2.0, 2.0, 2.0, 1.0) == 0.0  # flat
