"""Contact laws of the wheel-rail force element as functions: the normal law and the tangential law.

The coupling element (``models.contact_kernel``) solves, per contact patch, first the normal problem and then
the tangential one by calling two functions. The built-ins are Hertz (``hertz_law``, paper ref. [27]) and
FASTSIM (``fastsim_law``, paper ref. [28]); any function with the same signature can replace them
(``railcorr.simulate(..., normal_law=..., tangential_law=...)``). Both are called with positional
arguments only.

Normal law
----------
``normal_law(delta, A, B, e_star, params) -> (N, dN_ddelta, a, b)``

- ``delta`` [m] > 0: approach of the two bodies along the contact normal at the contact (the rigid
  penetration of Eq. (9) projected on the normal, the track's static residual deflection already taken
  off by the element: see below);
- ``A``, ``B`` [1/m] > 0: relative curvatures of the undeformed gap A x^2 + B y^2 (x rolling direction);
- ``e_star`` [Pa]: the combined modulus E* of ``materials.Material``;
- ``params``: 1-D float64 array, the law's own parameters (may be empty);
- returns the normal force N [N] >= 0, its derivative dN/d(delta) [N/m] >= 0 (used by the element's
  Newton iteration), and the semi-axes a (along x), b [m] > 0 of the elliptic contact patch handed to the
  tangential law.

The element puts the law in series with the static residual compliance g [m/N] of the truncated track
modes: it solves N = normal_law(delta - g N) by Newton's method on r(N) = N - f(delta - g N),
r' = 1 + g f'(delta - g N), from N = f(delta) downwards (f increasing). The law must therefore be
monotone non-decreasing in delta.

Tangential law
--------------
``tangential_law(a, b, N, mu, xi, eta, phi, V, G, nu, params) -> (Fx, Fy, Mz)``

- ``a``, ``b`` [m]: semi-axes from the normal law; ``N`` [N] > 0 normal force;
- ``mu`` [-]: friction coefficient of the contact zone (Eqs. (13)-(14));
- ``xi``, ``eta`` [-], ``phi`` [1/m]: longitudinal, lateral and spin creepage (Eq. (12): wheel relative to
  rail over the rolling speed, ``contact/grid.py`` conventions);
- ``V`` [m/s] > 0: rolling speed (the creepage reference; slip velocity = creepage x V);
- ``G`` [Pa], ``nu`` [-]: combined shear modulus and Poisson's ratio (``materials.Material``);
- ``params``: 1-D float64 array of the law's own parameters;
- returns the tangential forces Fx (along x_c), Fy (along y_c) [N] and the spin moment Mz [N m] about the
  normal, all ON THE WHEEL (Eq. (16)).

Speed: a numba-compiled law (``@numba.njit``) runs inside the compiled element (the element is compiled
once per process for each pair of laws that is not the built-in pair, ~30 s, not cached on disk) at the
built-in's cost. A plain Python function is accepted too: the element then runs its compiled stages
(detection, kinematics, creepages, generalised forces) around a Python loop over the contacts that calls the
law. Measured (``benchmarks/bench_contact_laws.py``, the 2-wheelset bogie's start state on the curve, 5
contacts, 2-core machine at load ~7): the built-in element ~460 us per call; a plain Python tangential law
adds ~45-60 us per contact and element call (a Python law calling the compiled FASTSIM: +62 us, Polach's law
as plain Python maths: +55 us; both laws in Python: +43 us, within the noise of that machine), i.e. ~1.5-1.7x
the element's cost, about +1 ms per RK44 step (4 element calls) or +7 s per simulated metre at 2e-5 s and
25 km/h (+3.6 s at the default 4e-5 s).

Built-in laws
-------------
``hertz_law``: Hertz's solution (``hertz.py``, fast table of the Hertz coefficients), N = C(A, B) delta^1.5,
dN/d delta = 1.5 C sqrt(delta), semi-axes for that N; ``params`` unused.

``fastsim_law``: Kalker's FASTSIM (``fastsim.py``: Kalker 1982, parabolic traction bound, strips marched
from the exact leading edge, flexibility weighted by the creepages) on the Hertz ellipse, forces only
(no traction fields kept, nothing allocated). ``params = (nx, ny)``: cells of the ellipse's bounding box.
The ellipse is brought into Kalker's table range 0.1 < a/b < 10 keeping its area (the creep coefficient
table ends there). Identical, operation for operation, to ``fastsim.fastsim_ellipse_kernel``.

Worked example of another published law
---------------------------------------
``polach_law``: Polach's creep-force model (O. Polach, "A fast wheel-rail forces calculation computer code",
Vehicle System Dynamics 33 suppl. (1999) 728-739; with the extension for large creepage, O. Polach, "Creep
forces in simulations of traction vehicles running on adhesion limit", Wear 258 (2005) 992-1000).
``params = (k_A, k_S, A, B)`` (2005: reduction factors of Kalker's coefficient in the area of adhesion and
of slip, 0 < k_S <= k_A <= 1; friction falling with the slip velocity w, mu(w) = mu ((1 - A) exp(-B w) + A),
A = mu_inf / mu_0 in (0, 1], B [s/m] >= 0). ``polach(k_A, k_S, A, B)`` returns the (function, params) pair.
With s_C the resultant creepage (below), the tangential force magnitude is

    F = (2 N mu / pi) (k_A eps / (1 + (k_A eps)^2) + arctan(k_S eps)),
    eps = (pi G a b c_jj / (4 N mu)) s_C,   c_jj = sqrt((C11 xi / s)^2 + (C22 eta / s)^2),  s = sqrt(xi^2 + eta^2),

with Fx = -F xi / s_C, Fy = -F eta / s_C + F_yS; the lateral force from spin (1999)

    F_yS = (9 / 16) a N mu K_M (1 + 6.3 (1 - exp(-a / b))) phi / s_C,
    K_M = |eps_M| (delta^3 / 3 - delta^2 / 2 + 1 / 6) - sqrt((1 - delta^2)^3) / 3,
    delta = (eps_M^2 - 1) / (eps_M^2 + 1),  eps_M = 8 G b sqrt(a b) C23 s_C / (3 N mu (1 + 6.3 (1 - exp(-a / b)))),

and the resultant creepage s_C = sqrt(xi^2 + eta_C^2), eta_C = eta + phi a where |eta + phi a| > |eta|, else
eta. C_ij: Kalker's coefficients at a/b (``creep.py``). For small creepage with k_A = k_S = 1 the model is
Kalker's linear theory (Fx = -G a b C11 xi, Fy = -G a b C22 eta - G (a b)^1.5 C23 phi); for large creepage
|F| -> N mu(w) (full sliding). Simplification of the model (as published): no spin moment, Mz = 0.
"""

from __future__ import annotations

import numba
import numpy as np

from .creep import CREEP_KNOTS, CREEP_SPLINE, creep_coefficients_kernel
from .fastsim import flexibility_kernel
from .hertz import FAST_TABLE, FAST_TABLE_STEP, hertz_fast_kernel, hertz_force_fast_kernel

#: a/b range of the built-in tangential laws (Kalker's creep coefficient table, with a margin)
_AB_MIN = 0.1001
_AB_MAX = 9.99


class ContactLawError(ValueError):
    """A contact law that cannot be used (wrong signature, non-finite or negative output, bad parameters)."""


# ------------------------------------------------------------------------------------------------------------
# normal laws


@numba.njit(cache=True)
def hertz_law(delta, A, B, e_star, params):
    """Hertz's normal law (module docstring): ``(N, dN/d delta, a, b)``; ``params`` unused."""
    C = hertz_force_fast_kernel(A, B, 1.0, e_star, FAST_TABLE_STEP, FAST_TABLE)
    if delta <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    sq = np.sqrt(delta)
    N = C * delta * sq
    a, b, p0, appr, fc = hertz_fast_kernel(A, B, N, e_star, FAST_TABLE_STEP, FAST_TABLE)
    return N, 1.5 * C * sq, a, b


# ------------------------------------------------------------------------------------------------------------
# tangential laws


@numba.njit(cache=True, inline="always")
def kalker_range_ellipse(a, b):
    """Semi-axes of the ellipse of the same area with a/b within Kalker's table range [0.1001, 9.99]."""
    ab = a * b
    ratio = a / b
    if ratio < _AB_MIN:
        ratio = _AB_MIN
    elif ratio > _AB_MAX:
        ratio = _AB_MAX
    return np.sqrt(ab * ratio), np.sqrt(ab / ratio)


@numba.njit(cache=True)
def fastsim_forces(a, b, N, mu, xi, eta, phi, G, nu, nx, ny):
    """FASTSIM on the ellipse (a, b), parabolic traction bound: ``(Fx, Fy, Mz)`` on the wheel.

    The arithmetic of ``fastsim.fastsim_ellipse_kernel`` + ``march_strips_kernel`` (same operations in the
    same order) without the traction fields: the bound is recomputed per element from the parabola, the
    leading edge of each strip from the ellipse. Raises ValueError if no cell centre lies in the ellipse.
    """
    c11, c22, c23, c33 = creep_coefficients_kernel(a / b, nu, CREEP_KNOTS, CREEP_SPLINE)
    L = flexibility_kernel(a, b, xi, eta, phi, G, c11, c22, c23)
    dx = 2.0 * a / nx
    dy = 2.0 * b / ny
    total = 0.0
    for j in range(ny):
        yj = -b + dy * (j + 0.5)
        ey = 1.0 - (yj / b) ** 2
        half = a * np.sqrt(ey)
        i0 = max(0, int((a - half) / dx - 0.5) - 1)
        for i in range(i0, nx - i0):
            xi_ = -a + dx * (i + 0.5)
            r = ey - (xi_ / a) ** 2
            if r > 0.0:
                total += r
    if total <= 0.0:
        raise ValueError("fastsim: no element centre inside the contact ellipse (nx, ny too small)")
    scale = N / (total * dx * dy)
    inv_l = 1.0 / L
    fx = 0.0
    fy = 0.0
    mz = 0.0
    for j in range(ny):
        yj = -b + dy * (j + 0.5)
        ey = 1.0 - (yj / b) ** 2
        half = a * np.sqrt(ey)
        i0 = max(0, int((a - half) / dx - 0.5) - 1)
        wx = (xi - phi * yj) * inv_l
        wy0 = eta * inv_l
        wphi = phi * inv_l
        pxp = 0.0
        pyp = 0.0
        prev_in = False
        lead = 0.0
        have_lead = False
        fxj = 0.0
        fyj = 0.0
        mzj = 0.0
        for ii in range(nx):
            i = nx - 1 - ii
            xc = -a + dx * (i + 0.5)
            r = ey - (xc / a) ** 2 if i0 <= i < nx - i0 else 0.0
            if r <= 0.0:
                pxp = 0.0
                pyp = 0.0
                prev_in = False
                continue
            p = r * scale
            if not have_lead:
                lead = half - xc  # the leading cell of the strip is the first one met from large x
                have_lead = True
            if prev_in:
                step = dx
            else:
                step = lead
            hx = pxp - step * wx
            hy = pyp - step * (wy0 + wphi * (xc + 0.5 * step))
            bound = mu * p
            mag2 = hx * hx + hy * hy
            if mag2 > bound * bound:
                f = bound / np.sqrt(mag2)
                qx = hx * f
                qy = hy * f
            else:
                qx = hx
                qy = hy
            fxj += qx
            fyj += qy
            mzj += xc * qy
            pxp = qx
            pyp = qy
            prev_in = True
        fx += fxj
        fy += fyj
        mz += mzj - yj * fxj
    da = dx * dy
    return fx * da, fy * da, mz * da


@numba.njit(cache=True)
def fastsim_law(a, b, N, mu, xi, eta, phi, V, G, nu, params):
    """FASTSIM (module docstring): ``(Fx, Fy, Mz)``; ``params = (nx, ny)`` cells of the bounding box."""
    a_f, b_f = kalker_range_ellipse(a, b)
    return fastsim_forces(a_f, b_f, N, mu, xi, eta, phi, G, nu, int(params[0]), int(params[1]))


@numba.njit(cache=True)
def polach_law(a, b, N, mu, xi, eta, phi, V, G, nu, params):
    """Polach's creep-force model (module docstring; Polach 1999, 2005): ``(Fx, Fy, 0)``;
    ``params = (k_A, k_S, A, B)``."""
    k_a = params[0]
    k_s = params[1]
    a_inf = params[2]
    b_dec = params[3]
    a_f, b_f = kalker_range_ellipse(a, b)
    c11, c22, c23, c33 = creep_coefficients_kernel(a_f / b_f, nu, CREEP_KNOTS, CREEP_SPLINE)
    eta_c = eta + phi * a_f
    if abs(eta_c) <= abs(eta):
        eta_c = eta
    s_c = np.sqrt(xi * xi + eta_c * eta_c)
    if s_c <= 0.0 or N <= 0.0 or mu <= 0.0:
        return 0.0, 0.0, 0.0
    mu_w = mu * ((1.0 - a_inf) * np.exp(-b_dec * s_c * V) + a_inf)
    s = np.sqrt(xi * xi + eta * eta)
    c_jj = 0.0
    if s > 0.0:
        c_jj = np.sqrt((c11 * xi / s) ** 2 + (c22 * eta / s) ** 2)
    eps = np.pi * G * a_f * b_f * c_jj * s_c / (4.0 * N * mu_w)
    ka_eps = k_a * eps
    F = 2.0 * N * mu_w / np.pi * (ka_eps / (1.0 + ka_eps * ka_eps) + np.arctan(k_s * eps))
    k_spin = 1.0 + 6.3 * (1.0 - np.exp(-a_f / b_f))
    eps_m = 8.0 * G * b_f * np.sqrt(a_f * b_f) * c23 * s_c / (3.0 * N * mu_w * k_spin)
    dl = (eps_m * eps_m - 1.0) / (eps_m * eps_m + 1.0)
    k_m = abs(eps_m) * (dl**3 / 3.0 - dl * dl / 2.0 + 1.0 / 6.0) - np.sqrt((1.0 - dl * dl) ** 3) / 3.0
    f_ys = 9.0 / 16.0 * a_f * N * mu_w * k_m * k_spin * phi / s_c
    return -F * xi / s_c, -F * eta / s_c + f_ys, 0.0


def polach(k_A: float = 1.0, k_S: float = 1.0, A: float = 1.0, B: float = 0.0):
    """``(polach_law, params)`` for ``simulate(tangential_law=...)``, parameters checked (module docstring).

    Defaults: Polach's 1999 model (k_A = k_S = 1: Kalker's linear theory at small creepage; constant
    friction, A = 1, B = 0). Polach (2005) fits k_A, k_S, A, B to measured adhesion curves."""
    vals = {"k_A": k_A, "k_S": k_S, "A": A, "B": B}
    for name, v in vals.items():
        if not np.isfinite(v):
            raise ContactLawError(f"polach: {name} must be finite, got {v!r}")
    if not (0.0 < k_S <= k_A <= 1.0):
        raise ContactLawError(f"polach: need 0 < k_S <= k_A <= 1, got k_A={k_A!r}, k_S={k_S!r}")
    if not (0.0 < A <= 1.0):
        raise ContactLawError(f"polach: A (mu_inf / mu_0) must lie in (0, 1], got {A!r}")
    if not (0.0 <= B <= 100.0):
        raise ContactLawError(f"polach: B (friction decrease rate) must lie in [0, 100] s/m, got {B!r}")
    return polach_law, np.array([k_A, k_S, A, B], dtype=float)


# ------------------------------------------------------------------------------------------------------------
# checks of user laws (called before a run starts)


def is_compiled(law) -> bool:
    """True for a numba ``njit`` dispatcher (runs inside the compiled element)."""
    return isinstance(law, numba.core.registry.CPUDispatcher)


def split_law(law, default_params) -> tuple:
    """``(function, params array)`` of a law given as a function or a ``(function, params)`` pair."""
    if isinstance(law, tuple):
        if len(law) != 2:
            raise ContactLawError("a contact law is a function or a (function, parameters) pair")
        fn, params = law
    else:
        fn, params = law, default_params
    if not callable(fn):
        raise ContactLawError(f"a contact law must be callable, got {type(fn).__name__}")
    params = np.ascontiguousarray(np.atleast_1d(np.asarray(params, dtype=float)))
    if params.ndim != 1 or not np.all(np.isfinite(params)):
        raise ContactLawError("contact law parameters must be a finite 1-D sequence of numbers")
    return fn, params


def check_normal_law(law, params, e_star: float, name: str = "normal_law") -> None:
    """Call the law once on a typical wheel-rail contact (60 um approach, A = 1.3, B = 3 1/m) and check the
    output: four finite numbers, N > 0 and growing with delta, a, b > 0. Raises ContactLawError."""
    out = []
    for delta in (6e-5, 6.6e-5):
        try:
            r = law(delta, 1.3, 3.0, float(e_star), params)
            r = tuple(float(v) for v in r)
        except Exception as exc:  # the user's function: report what it raised
            raise ContactLawError(f"{name}(delta, A, B, e_star, params) failed on a typical contact: {exc!r}") from exc
        if len(r) != 4 or not all(np.isfinite(r)):
            raise ContactLawError(f"{name} must return four finite numbers (N, dN/ddelta, a, b), got {r!r}")
        out.append(r)
    (n0, k0, a0, b0), (n1, _, _, _) = out
    if not (n0 > 0.0 and n1 >= n0 and k0 >= 0.0 and a0 > 0.0 and b0 > 0.0):
        raise ContactLawError(
            f"{name}: need N > 0 growing with delta, dN/ddelta >= 0 and a, b > 0 at a typical "
            f"contact, got N={n0!r} (then {n1!r}), dN/ddelta={k0!r}, a={a0!r}, b={b0!r}"
        )


def check_tangential_law(law, params, G: float, nu: float, name: str = "tangential_law") -> None:
    """Call the law once on a typical tread contact (a = 6 mm, b = 4 mm, 50 kN, mu = 0.3, xi = -1e-3,
    eta = 2e-3, phi = 0.1 1/m, V = 7 m/s) and check for three finite numbers. Raises ContactLawError."""
    try:
        r = law(6e-3, 4e-3, 5e4, 0.3, -1e-3, 2e-3, 0.1, 7.0, float(G), float(nu), params)
        r = tuple(float(v) for v in r)
    except Exception as exc:
        raise ContactLawError(
            f"{name}(a, b, N, mu, xi, eta, phi, V, G, nu, params) failed on a typical contact: {exc!r}"
        ) from exc
    if len(r) != 3 or not all(np.isfinite(r)):
        raise ContactLawError(f"{name} must return three finite numbers (Fx, Fy, Mz), got {r!r}")
