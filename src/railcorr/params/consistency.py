"""Relations between parameters that single-field ranges cannot express (mesh sizes, lengths, rates, the
wheelset's geometry against the track and itself, element sizes against the contact patch, the time step
against the highest kept mode).

Each rule names the key it blames, the offending value and the range that key must lie in given
the others. Rules run on the plain value tree and skip themselves when one of their inputs is
missing or already invalid, so every independent error is still reported in one pass.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from .messages import fmt, range_text

#: Minimum number of rail surface elements per shortest irregularity wavelength. Quadratic
#: (3 nodes per element, spacing h/2) interpolation of A sin(2 pi x / lambda) errs by at most
#: A (pi h / lambda)^3 / (9 sqrt 3) (Lagrange remainder), i.e. < 0.4 % of A for >= 8 elements.
ELEMENTS_PER_WAVELENGTH = 8


class _Unavailable(Exception):
    pass


Rule = Callable[[Callable[[str], Any]], "list[str]"]


def _outside(path: str, value: float, lo: float, hi: float, lo_open: bool, hi_open: bool, why: str) -> str:
    return f"{path}: {fmt(value)} is outside the allowed range {range_text(lo, hi, lo_open, hi_open)} ({why})"


def _time_step_at_most(dt, limit, why):
    """The error list of a time-step bound numerics.time_step <= ``limit`` (empty when it holds)."""
    if dt > limit:
        return [_outside("numerics.time_step", dt, 0.0, limit, True, False, why)]
    return []


def _contact_grid_not_finer_than_mesh(v):
    c, h = v("numerics.contact_element_size"), v("numerics.rail_element_length")
    if c < h:
        return [
            _outside(
                "numerics.contact_element_size",
                c,
                h,
                math.inf,
                False,
                True,
                f"a contact grid finer than the rail surface mesh, numerics.rail_element_length = {fmt(h)} m, "
                "would resolve detail the surface does not hold",
            )
        ]
    return []


def _surface_band_wider_than_elements(v):
    hw, w = v("numerics.rail_surface_half_width"), v("numerics.rail_element_width")
    if hw <= 2 * w:
        return [
            _outside(
                "numerics.rail_surface_half_width",
                hw,
                2 * w,
                math.inf,
                True,
                True,
                f"must exceed 2 x numerics.rail_element_width = {fmt(2 * w)} m",
            )
        ]
    return []


def _studied_length_fits_track(v):
    s = v("curve.studied_length")
    flexible = v("track.bays") * v("track.sleeper_spacing")
    if s > flexible:
        return [
            _outside(
                "curve.studied_length",
                s,
                0.0,
                flexible,
                True,
                False,
                f"must fit in the flexible track, track.bays x track.sleeper_spacing = {fmt(flexible)} m",
            )
        ]
    return []


def _flexible_track_in_circular_curve(v):
    circ = v("curve.circular_length")
    flexible = v("track.bays") * v("track.sleeper_spacing")
    if circ < flexible:
        return [
            _outside(
                "curve.circular_length",
                circ,
                flexible,
                math.inf,
                False,
                True,
                f"the flexible track, track.bays x track.sleeper_spacing = {fmt(flexible)} m, "
                "lies in the circular curve",
            )
        ]
    return []


def _wavelength_band_ordered(v):
    lo, hi = v("roughness.wavelength_min"), v("roughness.wavelength_max")
    if hi <= lo:
        return [
            _outside(
                "roughness.wavelength_max",
                hi,
                lo,
                math.inf,
                True,
                True,
                f"must exceed roughness.wavelength_min = {fmt(lo)} m",
            )
        ]
    return []


def _longest_wavelength_fits_study(v):
    hi, s = v("roughness.wavelength_max"), v("curve.studied_length")
    if hi > s:
        return [
            _outside(
                "roughness.wavelength_max", hi, 0.0, s, True, False, f"must fit in curve.studied_length = {fmt(s)} m"
            )
        ]
    return []


def _wavelengths_resolved_by_mesh(v):
    h = v("numerics.rail_element_length")
    need = ELEMENTS_PER_WAVELENGTH * h
    errors = []
    for key in ("roughness.wavelength_min", "roughness.sinusoid_wavelength"):
        lam = v(key)
        if lam < need:
            errors.append(
                _outside(
                    key,
                    lam,
                    need,
                    math.inf,
                    False,
                    True,
                    f"the rail mesh needs {ELEMENTS_PER_WAVELENGTH} elements per wavelength, "
                    f"numerics.rail_element_length = {fmt(h)} m",
                )
            )
    return errors


def _time_step_samples_surface(v):
    dt, speed, h = v("numerics.time_step"), v("operation.speed"), v("numerics.rail_element_length")
    return _time_step_at_most(
        dt,
        h / speed,
        f"the wheel must not pass more than one rail element (numerics.rail_element_length = "
        f"{fmt(h)} m) per step at operation.speed = {fmt(speed)} m/s",
    )


#: [s^2/m] the explicit step per metre per second of rolling speed that the creep damping allows: the
#: linear creep force acts like a damper c = G a b C_ii / V between wheel and rail (Kalker's linear theory,
#: creep force = c x sliding velocity), and an explicit step is stable and accurate only while h c / m of the
#: lightest coupled (track) mode stays bounded, so the admissible step grows with V. Measured on 1 m passages of
#: stockholm-c20 on the curve (per wheel, from 0.2 s, RMS difference to a 1e-5 s run in % of the mean normal
#: force): 10 km/h at 4e-5 s: 0.07-0.14 %; 5 km/h at 4e-5 s: 0.53-2.8 %, at 2e-5 s: 0.04-1.2 %. The ratio of
#: the step that holds at 10 km/h to that speed: 4e-5 s / 2.78 m/s
CREEP_STEP_PER_SPEED = 4.0e-5 / (10.0 / 3.6)


def _time_step_within_creep_damping_limit(v):
    dt, speed, integrator = v("numerics.time_step"), v("operation.speed"), v("numerics.integrator")
    if integrator != "RK44":
        return []  # the adaptive and implicit integrators choose or do not need this bound
    return _time_step_at_most(
        dt,
        CREEP_STEP_PER_SPEED * speed,
        f"RK44's step under the creep damping G a b C22 / V grows with the speed: at most "
        f"{fmt(CREEP_STEP_PER_SPEED)} s^2/m x operation.speed = {fmt(speed)} m/s "
        "(measured: 4e-5 s holds at 10 km/h within 0.14 % of the forces of a 1e-5 s run, not at 5 km/h)",
    )


def _lowpass_below_nyquist(v):
    fc, dt = v("wear.lowpass_frequency"), v("numerics.time_step")
    nyquist = 0.5 / dt
    if fc >= nyquist:
        return [
            _outside(
                "wear.lowpass_frequency",
                fc,
                0.0,
                nyquist,
                True,
                True,
                f"must be below the Nyquist frequency 1 / (2 numerics.time_step) = {fmt(nyquist)} Hz",
            )
        ]
    return []


def _cant_below_gauge(v):
    cant, gauge = v("curve.cant"), v("track.gauge")
    if cant >= gauge:
        return [_outside("curve.cant", cant, 0.0, gauge, False, True, f"must be below track.gauge = {fmt(gauge)} m")]
    return []


def _centroid_inside_rail(v):
    zc, hr = v("rail.centroid_height"), v("rail.rail_height")
    if zc >= hr:
        return [
            _outside("rail.centroid_height", zc, 0.0, hr, True, True, f"must be below rail.rail_height = {fmt(hr)} m")
        ]
    return []


def _wheelset_fits_gauge(v):
    errors = []
    back, gauge = v("vehicle.flange_back_spacing"), v("track.gauge")
    if back >= gauge:
        errors.append(
            _outside(
                "vehicle.flange_back_spacing",
                back,
                0.0,
                gauge,
                True,
                True,
                f"the wheel backs must lie inside track.gauge = {fmt(gauge)} m",
            )
        )
    taping = v("vehicle.taping_line_distance")
    if taping <= back:
        errors.append(
            _outside(
                "vehicle.taping_line_distance",
                taping,
                back,
                math.inf,
                True,
                True,
                f"the taping lines lie outside the wheel backs, vehicle.flange_back_spacing = {fmt(back)} m",
            )
        )
    return errors


def _axle_holds_journals_and_disc(v):
    errors = []
    length, journals = v("vehicle.wheelset.axle_length"), v("vehicle.wheelset.journal_distance")
    if journals > length:
        errors.append(
            _outside(
                "vehicle.wheelset.journal_distance",
                journals,
                0.0,
                length,
                True,
                False,
                f"the journals lie on the axle, vehicle.wheelset.axle_length = {fmt(length)} m",
            )
        )
    pos, width = v("vehicle.wheelset.disc_position"), v("vehicle.wheelset.disc_width")
    back = v("vehicle.flange_back_spacing")
    limit = 0.5 * back - 0.5 * width
    if pos > limit:
        errors.append(
            _outside(
                "vehicle.wheelset.disc_position",
                pos,
                0.0,
                limit,
                False,
                False,
                "the disc must lie between the wheels: vehicle.flange_back_spacing / 2 - "
                "vehicle.wheelset.disc_width / 2",
            )
        )
    return errors


#: BV50 rail crown radius [m] (the 300 mm arc of contact.profiles' outline) for the Hertz patch estimate.
RAIL_CROWN_RADIUS = 0.3
#: Contact grid elements along the patch length 2a: at least 8 (Kalker's discretised normal problem is
#: then within a few per cent of Hertz's force-approach relation).
ELEMENTS_PER_PATCH = 8
#: Rail surface elements across the patch width: at least 4 quadratic elements (9 nodes; the paper's
#: 1.5 mm gives 7 across the ~10 mm patch).
SURFACE_ELEMENTS_ACROSS_PATCH = 4
#: RK4's stability limit on the imaginary axis, |h omega| <= 2 sqrt(2) (Hairer & Wanner, Solving ODEs II,
#: Fig. IV.2.1); the undamped modes of the reduced track are on that axis.
RK4_STABILITY = 2.0 * math.sqrt(2.0)


_HERTZ_KEYS = (
    "vehicle.axle_load, operation.gravity, vehicle.wheel_radius, materials.youngs_modulus, materials.poisson_ratio"
)


def hertz_semi_axis(v) -> float:
    """Radius a [m] of the Hertz contact circle of the static wheel load N = vehicle.axle_load g / 2 between
    the wheel (vehicle.wheel_radius) and the rail crown (radius 0.3 m), steel on steel: equivalent radius
    R_e = sqrt(R_w R_c), a = (3 N R_e / (4 E*))^(1/3), E* = E / (2 (1 - nu^2)) (Johnson 1985, Eq. (4.23),
    4.29); about 5 mm for the default set."""
    n = v("vehicle.axle_load") * v("operation.gravity") / 2
    r_e = math.sqrt(v("vehicle.wheel_radius") * RAIL_CROWN_RADIUS)
    e_star = v("materials.youngs_modulus") / (2 * (1 - v("materials.poisson_ratio") ** 2))
    return (3 * n * r_e / (4 * e_star)) ** (1.0 / 3.0)


def _wheel_covers_running_band(v):
    width, band = v("vehicle.wheelset.wheel_width"), 2 * v("numerics.rail_surface_half_width")
    if width <= band:
        return [
            _outside(
                "vehicle.wheelset.wheel_width",
                width,
                band,
                math.inf,
                True,
                True,
                f"the tread covers the rail's running band, 2 x numerics.rail_surface_half_width = {fmt(band)} m",
            )
        ]
    return []


def _taping_lines_over_the_rails(v):
    taping, gauge, width = v("vehicle.taping_line_distance"), v("track.gauge"), v("vehicle.wheelset.wheel_width")
    if width > 2 * v("numerics.rail_surface_half_width") and not gauge < taping < gauge + width:
        return [
            _outside(
                "vehicle.taping_line_distance",
                taping,
                gauge,
                gauge + width,
                True,
                True,
                f"the taping lines lie over the rail heads: outside track.gauge = {fmt(gauge)} m and less "
                f"than one wheel width, vehicle.wheelset.wheel_width = {fmt(width)} m, beyond it",
            )
        ]
    return []


def _axle_carries_wheels_and_boxes(v):
    errors = []
    taping, width = v("vehicle.taping_line_distance"), v("vehicle.wheelset.wheel_width")
    length, journals = v("vehicle.wheelset.axle_length"), v("vehicle.wheelset.journal_distance")
    hubs = taping + width
    if length < hubs:
        errors.append(
            _outside(
                "vehicle.wheelset.axle_length",
                length,
                hubs,
                math.inf,
                False,
                True,
                "the wheel hubs sit on the axle: vehicle.taping_line_distance + "
                f"vehicle.wheelset.wheel_width = {fmt(hubs)} m",
            )
        )
    if journals <= hubs:
        errors.append(
            _outside(
                "vehicle.wheelset.journal_distance",
                journals,
                hubs,
                math.inf,
                True,
                True,
                "the axle boxes sit outboard of the wheel hubs: vehicle.taping_line_distance + "
                f"vehicle.wheelset.wheel_width = {fmt(hubs)} m",
            )
        )
    return errors


def _axle_diameters_fit_wheel_and_disc(v):
    errors = []
    seat = v("vehicle.wheelset.wheel_seat_diameter")
    for key in ("vehicle.wheelset.axle_body_diameter", "vehicle.wheelset.journal_diameter"):
        d = v(key)
        if d > seat:
            errors.append(
                _outside(
                    key,
                    d,
                    0.0,
                    seat,
                    True,
                    False,
                    "a wheel is pressed on over the journal and the body onto its seat (EN 13104): at "
                    f"most vehicle.wheelset.wheel_seat_diameter = {fmt(seat)} m",
                )
            )
    r_wheel = v("vehicle.wheel_radius")
    if seat >= r_wheel:
        errors.append(
            _outside(
                "vehicle.wheelset.wheel_seat_diameter",
                seat,
                0.0,
                r_wheel,
                True,
                True,
                f"the wheel's hub and web lie between the seat and the tread: below the wheel radius "
                f"vehicle.wheel_radius = {fmt(r_wheel)} m",
            )
        )
    disc, central = v("vehicle.wheelset.disc_radius"), v("vehicle.wheelset.central_seat_diameter")
    if disc >= r_wheel:
        errors.append(
            _outside(
                "vehicle.wheelset.disc_radius",
                disc,
                central / 2,
                r_wheel,
                True,
                True,
                f"the gear disc stays above the rail top: below vehicle.wheel_radius = {fmt(r_wheel)} m",
            )
        )
    elif disc <= central / 2:
        errors.append(
            _outside(
                "vehicle.wheelset.disc_radius",
                disc,
                central / 2,
                r_wheel,
                True,
                True,
                "the gear disc sits on the central seat: above vehicle.wheelset.central_seat_diameter / 2",
            )
        )
    return errors


def _contact_grid_resolves_patch(v):
    a = hertz_semi_axis(v)
    errors = []
    limit = 2 * a / ELEMENTS_PER_PATCH
    c = v("numerics.contact_element_size")
    if c > limit:
        errors.append(
            _outside(
                "numerics.contact_element_size",
                c,
                0.0,
                limit,
                True,
                False,
                f"{ELEMENTS_PER_PATCH} elements along the Hertz patch length 2a = {fmt(2 * a)} m of "
                f"the static "
                f"wheel load ({_HERTZ_KEYS})",
            )
        )
    w, w_limit = v("numerics.rail_element_width"), 2 * a / SURFACE_ELEMENTS_ACROSS_PATCH
    if w > w_limit:
        errors.append(
            _outside(
                "numerics.rail_element_width",
                w,
                0.0,
                w_limit,
                True,
                False,
                f"{SURFACE_ELEMENTS_ACROSS_PATCH} rail surface elements (quadratic) across the Hertz "
                f"patch "
                f"width 2a = {fmt(2 * a)} m of the static wheel load ({_HERTZ_KEYS})",
            )
        )
    return errors


def _time_step_resolves_highest_mode(v):
    f_max = max(v("track.modal.cutoff_frequency"), v("track.modal.vertical_cutoff_frequency"))
    return _time_step_at_most(
        v("numerics.time_step"),
        RK4_STABILITY / (2 * math.pi * f_max),
        f"2 sqrt(2) / (2 pi f_max): the explicit integrators' stability limit for the highest kept "
        f"track mode, f_max = {fmt(f_max)} Hz (track.modal.cutoff_frequency, "
        "track.modal.vertical_cutoff_frequency)",
    )


#: the keys whose (validated) text the rules may read; every other key is a number
TEXT_KEYS = frozenset({"numerics.integrator"})

RULES: list[Rule] = [
    _contact_grid_not_finer_than_mesh,
    _surface_band_wider_than_elements,
    _studied_length_fits_track,
    _flexible_track_in_circular_curve,
    _wavelength_band_ordered,
    _longest_wavelength_fits_study,
    _wavelengths_resolved_by_mesh,
    _time_step_samples_surface,
    _time_step_within_creep_damping_limit,
    _lowpass_below_nyquist,
    _cant_below_gauge,
    _centroid_inside_rail,
    _wheelset_fits_gauge,
    _axle_holds_journals_and_disc,
    _wheel_covers_running_band,
    _taping_lines_over_the_rails,
    _axle_carries_wheels_and_boxes,
    _axle_diameters_fit_wheel_and_disc,
    _contact_grid_resolves_patch,
    _time_step_resolves_highest_mode,
]


def check(values: dict[str, Any], invalid: set[str]) -> list[str]:
    """Run every rule on the plain value tree; rules touching a path in ``invalid`` (or a missing one) skip."""

    def lookup(path: str) -> Any:
        if path in invalid:
            raise _Unavailable(path)
        node: Any = values
        for part in path.split("."):
            if not isinstance(node, dict) or part not in node:
                raise _Unavailable(path)
            node = node[part]
        if path in TEXT_KEYS and isinstance(node, str):
            return node
        if isinstance(node, bool) or not isinstance(node, (int, float)):
            raise _Unavailable(path)
        return node

    errors: list[str] = []
    for rule in RULES:
        try:
            errors.extend(rule(lookup))
        except (_Unavailable, ArithmeticError):  # an input missing, invalid or out of float range
            continue
    return errors
