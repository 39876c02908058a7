"""The wheel-rail coupling force element in Exudyn (paper section 3.4; exudyn-findings section 3c / 4.6).

One ``ObjectGenericODE2`` with a ZERO (sparse, empty) mass matrix whose node list spans
``[ws0 rigid, ws0 modal, ws1 rigid, ws1 modal, ..., track modal]``: its ``forceUserFunction`` sees the states
of all wheelsets and of the track in its own q, q_t and returns the generalised contact forces on all of them
from ONE numba kernel call (``contact_kernel.contact_kernel``: online 3-D contact detection or KPF, Hertz in
series with the track's residual flexibility, FASTSIM). The record of an accepted state is taken by the run's
recorder (``railcorr.model.RunRecorder``): from RK44's first stage of the next step, which is evaluated at
that state (``Coupling.take``), or by re-evaluating the kernel in a PostStep function (exudyn-findings P14: the
other stage calls of RK44 and the perturbed Jacobian calls of implicit solvers must not be recorded).

Wheelsets enter through :class:`WheelsetRef` (item numbers + wheel kinematics): :func:`ref_from_handle` for the
flexible wheelset of ``models.wheelset`` (FFRF body, rigid-fit matrices per wheel), :func:`ref_rigid` for a
rigid body with a RotationRxyz node whose local z is the axle (verification models).

Frames: global = Exudyn's inertial frame; track frame at a wheel from the alignment (``track_geometry``:
x along the track, y towards the HIGH rail, z up); the FE track model is straight in track coordinates with
track x = alignment arclength - ``track_s0``. Rails: index 0 = low, 1 = high (``Track`` with
``low_rail_side = -1``, i.e. the low rail on the track's -y side as in ``contact.profiles``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from railcorr.contact import detection_kernels as DK
from railcorr.contact import laws as LAWS
from railcorr.contact.kpf import N_GRID_FIELDS
from railcorr.contact.materials import Material
from railcorr.contact.profiles import (
    MM,
    S1002,
    SIDES,
    WheelsetGeometry,
    place_rails,
    profile_eval_mm,
    rail_profiles_from_params,
    wheel_profile_from_params,
)

from . import contact_kernel as ck
from . import contact_kinematics as CK
from . import contact_record as CR

CONTACT_METHODS = ("online", "kpf")
RAIL_INDEX = {side: i for i, side in enumerate(SIDES)}  # 0 low, 1 high (profiles.SIDES)


class CouplingError(ValueError):
    """Invalid input to the coupling element (names the parameter and the allowed values)."""


@dataclass
class WheelSide:
    """Kinematics of one wheel on its wheelset body (body frame of the rigid node).

    ``centre`` (3,): point of the axle axis in the wheel's taping-line plane; ``axle`` (3,): unit axle
    direction towards the HIGH side; ``T_u``, ``T_theta`` (3, n_m): rigid-fit matrices of the elastic motion
    of that point (displacement, rotation) per modal coordinate (zero columns for a rigid wheelset)."""

    centre: np.ndarray
    axle: np.ndarray
    T_u: np.ndarray
    T_theta: np.ndarray


@dataclass
class WheelsetRef:
    """What the coupling needs of one wheelset: its nodes, the rigid node's reference coordinates
    (x, y, z, Rxyz angles) and both wheels (``wheels["low"]``, ``wheels["high"]``)."""

    node_rigid: int
    node_modal: int | None
    n_modes: int
    reference: np.ndarray
    wheels: dict


def _fold_offset(T_u, T_theta, d):
    """Fit matrices of the point c + d when T_u, T_theta refer to c: u' = u + theta x d."""
    dx, dy, dz = d
    S = np.array([[0.0, dz, -dy], [-dz, 0.0, dx], [dy, -dx, 0.0]])  # theta x d = S theta
    return T_u + S @ T_theta, T_theta


def ref_from_handle(handle, taping_half: float) -> WheelsetRef:
    """WheelsetRef of a flexible wheelset added by ``Wheelset.add_to`` (``models.wheelset.WheelsetHandle``).

    The wheelset's axle frame has local z along the axle towards track +y (the high side); wheel 0 is on
    track y < 0 (low), wheel 1 on y > 0 (high). The rigid fits refer to the wheel disc centres; they are
    moved to the taping-line points (axial distance ``taping_half`` from the axle centre)."""
    ws = handle.wheelset
    wheels = {}
    for side, wi in (("low", 0), ("high", 1)):
        c = np.asarray(ws.wheel_centres_local[wi], float)
        s = 1.0 if side == "high" else -1.0
        tap = np.array([0.0, 0.0, s * taping_half])
        Tu, Tt = _fold_offset(np.asarray(ws.wheel_T_u[wi], float), np.asarray(ws.wheel_T_theta[wi], float), tap - c)
        wheels[side] = WheelSide(tap, np.array([0.0, 0.0, 1.0]), Tu, Tt)
    ref = np.concatenate([np.asarray(handle.position_ref, float), np.asarray(handle.rotation_ref, float)])
    return WheelsetRef(int(handle.node_rigid), int(handle.node_modal), int(ws.n_modes), ref, wheels)


def ref_rigid(node_rigid: int, reference, taping_half: float) -> WheelsetRef:
    """WheelsetRef of a rigid wheelset body whose RotationRxyz node has its local z along the axle
    (reference rotation Rx(-pi/2), spin = 3rd angle)."""
    wheels = {
        side: WheelSide(
            np.array([0.0, 0.0, (1.0 if side == "high" else -1.0) * taping_half]),
            np.array([0.0, 0.0, 1.0]),
            np.zeros((3, 0)),
            np.zeros((3, 0)),
        )
        for side in SIDES
    }
    return WheelsetRef(int(node_rigid), None, 0, np.asarray(reference, float).reshape(6), wheels)


def straight_alignment(length: float = 1.0e4) -> tuple[np.ndarray, float]:
    """Segment table (``track_geometry`` layout) of a straight alignment along global +x from the origin."""
    return np.zeros((1, 10)), float(length)


@dataclass
class ContactSettings:
    """Numbers of the contact law (SI). ``from_params(p)`` reads [materials], [operation], [numerics]."""

    youngs_modulus: float = 210e9
    poisson_ratio: float = 0.3
    friction_tread: float = 0.3
    friction_gauge_face: float = 0.1
    gauge_face_contact_angle: float = 0.35
    element: float = 1.0e-3  # potential contact area element (paper 3.4: 1 mm)
    margin: float = 1.0e-5  # window margin of contact.detection.contact_windows
    curvature_step: float = 5.0e-4
    fastsim_nx: int = 40
    fastsim_ny: int = 40
    min_rolling_speed: float = 0.1  # creepage reference floor [m/s] (standstill: no division by zero)
    wheel_radius: float = 0.39
    flange_back_spacing: float = 1.360
    gauge: float = 1.435
    gauge_widening: float = 0.0
    inclination: float = 1.0 / 40.0
    measuring_depth: float = 0.014
    wheel_profile: object = None  # None: S1002(wheel_radius); else a wheel profile (contact.read_profile)
    rail_profiles: object = None  # None: BV50 on both rails; else a profile or {"high", "low": profile}

    def __post_init__(self):
        checks = {
            "friction_tread": (0.0, 2.0),
            "friction_gauge_face": (0.0, 2.0),
            "poisson_ratio": (0.0, 0.5),
            "element": (1e-4, 5e-3),
            "gauge_face_contact_angle": (0.0, 1.5),
            "margin": (0.0, 5e-3),
        }
        for name, (lo, hi) in checks.items():
            v = getattr(self, name)
            if not (np.isfinite(v) and lo <= v <= hi):
                raise CouplingError(f"ContactSettings.{name} must lie in [{lo}, {hi}], got {v!r}")
        for name in ("fastsim_nx", "fastsim_ny"):
            v = getattr(self, name)
            if int(v) != v or not 4 <= v <= 200:
                raise CouplingError(f"ContactSettings.{name} must be an integer in [4, 200], got {v!r}")

    @classmethod
    def from_params(cls, p, **overrides) -> ContactSettings:
        o, n, m, v, t = p.operation, p.numerics, p.materials, p.vehicle, p.track
        kw = dict(
            youngs_modulus=m.youngs_modulus,
            poisson_ratio=m.poisson_ratio,
            friction_tread=o.friction_tread,
            friction_gauge_face=o.friction_gauge_face,
            gauge_face_contact_angle=o.gauge_face_contact_angle,
            element=n.contact_element_size,
            fastsim_nx=int(n.fastsim_nx),
            fastsim_ny=int(n.fastsim_ny),
            wheel_radius=v.wheel_radius,
            flange_back_spacing=v.flange_back_spacing,
            gauge=t.gauge,
            gauge_widening=t.gauge_widening,
            inclination=p.rail.inclination,
            measuring_depth=t.gauge_measuring_depth,
            wheel_profile=wheel_profile_from_params(p),
            rail_profiles=rail_profiles_from_params(p),
        )
        kw.update(overrides)
        return cls(**kw)


@dataclass
class Coupling:
    """The built coupling element: Exudyn numbers, kernel data and the latest accepted-state record.

    ``data`` (``contact_kernel.ElementData``), ``scratch`` and the per-wheel ``wheel_state`` are the kernel's
    inputs; ``kernel`` is the element function for the chosen contact laws (``contact_kernel.element_kernel``).
    ``evaluate`` (the PostStep recorder, static settling, tests) and the force calls share the wheel state
    (the partial-scan cadence included), as the element did before its rebuild."""

    object_number: int
    node_numbers: list
    n_coordinates: int
    slots: list  # [(wheelset, side, patch)] one per record row
    data: tuple = field(repr=False)
    scratch: tuple = field(repr=False)
    f: np.ndarray = field(repr=False)
    rec: np.ndarray = field(repr=False)
    wheel_state: np.ndarray = field(repr=False)
    settings: ContactSettings = field(default=None, repr=False)
    kernel: object = field(default=None, repr=False)
    ltg: np.ndarray | None = field(default=None, repr=False)
    calls: int = 0
    #: None, or a function ``take(q, qd, rec)`` that the NEXT force call hands its coordinates and contact
    #: record to (once; then reset to None): the recording of an explicit Runge-Kutta run, whose first stage
    #: of a step is evaluated at exactly the accepted state of the step before (``model.RunRecorder``)
    take: object = field(default=None, repr=False)

    def evaluate(self, q, qd) -> tuple[np.ndarray, np.ndarray]:
        """(generalised forces (n,), record (n_slots, N_REC)) at the element coordinates q, qd."""
        qa = np.ascontiguousarray(q, dtype=float)
        qda = np.ascontiguousarray(qd, dtype=float)
        self.kernel(qa, qda, self.data, self.scratch, self.wheel_state, self.f, self.rec)
        return self.f.copy(), self.rec.copy()

    def element_state(self, mbs) -> tuple[np.ndarray, np.ndarray]:
        """The element's (q, q_t) read from the system's current (accepted) coordinates."""
        import exudyn as exu

        if self.ltg is None:
            self.ltg = np.asarray(mbs.systemData.GetObjectLTGODE2(self.object_number), dtype=np.int64)
        q = np.asarray(mbs.systemData.GetODE2Coordinates(exu.ConfigurationType.Current))[self.ltg]
        qd = np.asarray(mbs.systemData.GetODE2Coordinates_t(exu.ConfigurationType.Current))[self.ltg]
        return q, qd

    def record_at(self, mbs) -> dict[str, np.ndarray]:
        """Contact record (name -> values per slot) at the accepted state of ``mbs``."""
        q, qd = self.element_state(mbs)
        _, rec = self.evaluate(q, qd)
        return {name: rec[:, i] for i, name in enumerate(CR.RECORD_FIELDS)}


def rail_profile_arrays(rails) -> tuple:
    """The kernel's rail profiles of the placed rails {"low"/"high": RailPlacement or profile}: one
    ``detection_kernels.ProfileArrays`` per rail in ``profiles.SIDES`` order (a measured, asymmetric head is
    mirrored for the high rail by ``place_rails``, so the rails need not share one profile)."""
    out = []
    for side in SIDES:
        prof = getattr(rails[side], "profile", rails[side])
        out.append(DK.ProfileArrays(*(np.ascontiguousarray(a) for a in prof.arrays)))
    return tuple(out)


def _rail_arrays(settings: ContactSettings, track):
    rails = place_rails(
        settings.gauge, settings.inclination, settings.gauge_widening, settings.measuring_depth, settings.rail_profiles
    )
    rail_flt = np.zeros((2, 5))
    for side, i in RAIL_INDEX.items():
        rp = rails[side]
        _, _, _, c, s, _ = track.kernel_data(side)
        rail_flt[i] = [rp.origin_y, rp.origin_z, rp.roll, c, s]
    return rails, rail_flt


def _kpf_grid_table(settings: ContactSettings):
    """The (dy, roll) KPF table of the curving model (``models.curving.contact_table``, cached on disk) for the
    element's wheel and rail profiles at this gauge, without widening (the kernel moves each rail by half of
    it): ONE table of the KPF contact geometry for both models."""
    from railcorr.contact.profiles import BV50

    from .curving import contact_table

    wheel = settings.wheel_profile if settings.wheel_profile is not None else S1002(settings.wheel_radius)
    rp = settings.rail_profiles if settings.rail_profiles is not None else BV50()
    high, low = (rp["high"], rp["low"]) if isinstance(rp, dict) else (rp, rp)
    nominal = isinstance(wheel, S1002) and isinstance(high, BV50) and isinstance(low, BV50)
    profiles = None if nominal else (wheel, high, low)  # the nominal pair: the curving model's default table
    tab, grid = contact_table(
        settings.flange_back_spacing,
        settings.wheel_radius,
        settings.gauge,
        settings.inclination,
        0.0,
        settings.measuring_depth,
        profiles=profiles,
    )
    return np.ascontiguousarray(tab), np.ascontiguousarray(grid, dtype=float)


def _resolve_law(law, builtin, builtin_params):
    """(function, parameters) of a contact law argument: None = the built-in with its parameters; a function
    alone gets the built-in's parameters if it is the built-in, none otherwise; or a (function, parameters)
    pair."""
    if law is None:
        return builtin, builtin_params
    if isinstance(law, tuple):
        return LAWS.split_law(law, None)
    return LAWS.split_law(law, builtin_params if law is builtin else np.zeros(0))


def add_coupling(
    mbs,
    track,
    track_node: int,
    wheelsets: list[WheelsetRef],
    settings: ContactSettings,
    contact: str = "online",
    irregularity: dict | None = None,
    alignment=None,
    track_s0: float = 0.0,
    normal_law=None,
    tangential_law=None,
) -> Coupling:
    """Add the coupling ``ObjectGenericODE2`` to ``mbs`` and return the :class:`Coupling`.

    track: ``models.track.Track`` (built with ``low_rail_side = -1``); track_node: its NodeGenericODE2;
    wheelsets: leading first; irregularity: {"low"/"high": RailSurface} (rail-surface x = track x; rails
    not given are smooth); alignment: ``(segments, s_end)`` of ``track_geometry`` (default a straight along
    global x); track_s0: alignment arclength of track x = 0; contact: "online" or "kpf"; normal_law,
    tangential_law: None (Hertz, FASTSIM) or a function or a (function, parameters) pair with the signatures
    of ``railcorr.contact.laws`` (checked on a typical contact before anything is built).
    """
    import exudyn as exu
    import exudyn.itemInterface as eii

    if contact not in CONTACT_METHODS:
        raise CouplingError(f"contact must be one of {CONTACT_METHODS}, got {contact!r}")
    if track.params.low_rail_side != -1:
        raise CouplingError(
            "the Track must be built with low_rail_side = -1 (low rail on the track's -y side, "
            "high rail on +y as in railcorr.contact.profiles and track_geometry)"
        )
    if not wheelsets:
        raise CouplingError("wheelsets must list at least one WheelsetRef")
    irregularity = dict(irregularity or {})
    for k in irregularity:
        if k not in SIDES:
            raise CouplingError(f"irregularity keys must be 'low' / 'high', got {k!r}")
    mat = Material(settings.youngs_modulus, settings.poisson_ratio)
    n_fn, n_params = _resolve_law(normal_law, LAWS.hertz_law, np.zeros(0))
    t_fn, t_params = _resolve_law(
        tangential_law, LAWS.fastsim_law, np.array([settings.fastsim_nx, settings.fastsim_ny], dtype=float)
    )
    LAWS.check_normal_law(n_fn, n_params, mat.E_star)
    LAWS.check_tangential_law(t_fn, t_params, mat.G, mat.nu)
    seg, s_end = alignment if alignment is not None else straight_alignment()
    seg = np.ascontiguousarray(seg, dtype=float)

    profile = settings.wheel_profile if settings.wheel_profile is not None else S1002(settings.wheel_radius)
    wsg = WheelsetGeometry(settings.flange_back_spacing, profile)
    rails, placement = _rail_arrays(settings, track)

    # node list and coordinate offsets inside the element
    nodes, offset = [], 0
    cols = {
        k: []
        for k in ("rigid_offset", "modal_offset", "n_modes", "rail", "side", "wheelset", "centre", "axle", "reference")
    }
    fits, slots = [], []
    nm_max = max([1] + [w.n_modes for w in wheelsets])
    for iw, w in enumerate(wheelsets):
        o_r = offset
        nodes.append(w.node_rigid)
        offset += 6
        o_m = offset
        if w.node_modal is not None and w.n_modes > 0:
            nodes.append(w.node_modal)
            offset += w.n_modes
        for side in SIDES:
            ws_side = w.wheels[side]
            for k, v in (
                ("rigid_offset", o_r),
                ("modal_offset", o_m),
                ("n_modes", w.n_modes),
                ("rail", RAIL_INDEX[side]),
                ("side", 1 if side == "high" else -1),
                ("wheelset", iw),
                ("centre", ws_side.centre),
                ("axle", ws_side.axle),
                ("reference", w.reference),
            ):
                cols[k].append(v)
            F = np.zeros((6, nm_max))
            if w.n_modes:
                F[:3, : w.n_modes] = ws_side.T_u
                F[3:, : w.n_modes] = ws_side.T_theta
            fits.append(F)
            for patch in range(ck.N_SLOTS):
                slots.append((iw, side, patch))
    wheels = CK.WheelData(
        *(
            np.ascontiguousarray(np.asarray(cols[k], dtype=np.int64))
            for k in ("rigid_offset", "modal_offset", "n_modes", "rail", "side", "wheelset")
        ),
        *(np.ascontiguousarray(np.asarray(cols[k], dtype=float)) for k in ("centre", "axle", "reference")),
        np.ascontiguousarray(np.stack(fits)),
    )
    o_t = offset
    nodes.append(track_node)
    offset += track.n_modes
    kd = {side: track.kernel_data(side) for side in SIDES}
    track_data = ck.TrackData(
        np.ascontiguousarray(np.stack([kd[s][1] for s in SIDES])),
        np.ascontiguousarray(np.stack([kd[s][5] for s in SIDES])),
        np.array([o_t + track.modal_slice(s).start for s in SIDES], dtype=np.int64),
        np.ascontiguousarray(placement),
    )
    surfaces = tuple(DK.surface_arrays(irregularity.get(side)) for side in SIDES)
    if contact == "kpf":
        kpf_tab, kpf_grid = _kpf_grid_table(settings)
    else:
        kpf_tab, kpf_grid = np.zeros((2, 2, 2, 2, N_GRID_FIELDS)), np.array([0.0, 1.0, 2.0, 0.0, 1.0, 2.0])
    w_ = rails["high"].profile.y_max
    ncol = int(np.floor(2 * w_ / settings.element))
    if int(np.floor(2 * rails["low"].profile.y_max / settings.element)) != ncol:
        raise CouplingError(
            f"the two rail profiles must give the same lateral scan ({settings.element} m columns over "
            f"|y| <= y_max), got y_max {rails['low'].profile.y_max} m (low) and {w_} m (high)"
        )
    band = 0.5 * ncol * settings.element
    ys_cols = -band + 0.5 * settings.element + settings.element * np.arange(ncol)
    est = ck.ElementSettings(
        e_star=mat.E_star,
        G=mat.G,
        nu=mat.nu,
        mu_tread=float(settings.friction_tread),
        mu_gauge=float(settings.friction_gauge_face),
        gauge_angle=float(settings.gauge_face_contact_angle),
        track_s0=float(track_s0),
        track_length=float(track.params.length),
        s_end=float(s_end),
        head_height=float(track.params.head_height_above_centroid),
        element_length=float(track.params.element_length),
        v_min=float(settings.min_rolling_speed),
        kpf=contact == "kpf",
        taping_half=float(wsg.taping_half),
        widening=float(settings.gauge_widening),
        wheel_r0=float(profile.r0),
    )
    cfg = DK.DetectionConfig(
        float(settings.element), float(settings.margin), float(settings.curvature_step), float(band), 1, True
    )
    data = ck.ElementData(
        est,
        wheels,
        track_data,
        DK.ProfileArrays(*(np.ascontiguousarray(a) for a in profile.arrays)),
        rail_profile_arrays(rails),
        surfaces,
        np.ascontiguousarray(ys_cols),
        np.ones(ncol),
        cfg,
        kpf_tab,
        kpf_grid,
        seg,
        n_params,
        t_params,
    )
    n = offset
    scratch = ck.element_scratch(len(wheelsets) * 2, ncol)
    f = np.zeros(n)
    rec = np.zeros((len(slots), CR.N_REC))
    wstate = np.zeros((len(wheelsets) * 2, 8))
    wstate[:, 4:6] = -1.0
    kernel = ck.element_kernel(n_fn, t_fn)
    # the compiled entry point for these argument types (the kernel is called with C-contiguous float64 q)
    q_probe = np.zeros(offset)
    kernel = ck.bind_entry(
        kernel, q_probe, q_probe, data, scratch, wstate.copy(), np.zeros(offset), np.zeros((len(slots), CR.N_REC))
    )

    cpl = Coupling(
        object_number=-1,
        node_numbers=nodes,
        n_coordinates=n,
        slots=slots,
        data=data,
        scratch=scratch,
        f=f,
        rec=rec,
        wheel_state=wstate,
        settings=settings,
        kernel=kernel,
    )
    # separate output buffers for the force UF (the recorder must not overwrite what the solver reads)
    f_uf = np.zeros(n)
    rec_uf = np.zeros_like(rec)

    # q, q_t arrive as lists: copied into preallocated arrays (15 us per 528 values instead of the 22 us of
    # a new array each)
    q_uf = np.zeros(n)
    qd_uf = np.zeros(n)

    def uf_force(mbs_, t, itemNumber, q, q_t):
        q_uf[:] = q
        qd_uf[:] = q_t
        kernel(q_uf, qd_uf, data, scratch, wstate, f_uf, rec_uf)
        cpl.calls += 1
        take = cpl.take
        if take is not None:
            cpl.take = None
            take(q_uf, qd_uf, rec_uf)
        return f_uf.tolist()

    Z = exu.MatrixContainer()
    Z.Initialize(n, n, useDenseMatrix=False)
    obj = mbs.AddObject(
        eii.ObjectGenericODE2(nodeNumbers=nodes, massMatrix=Z, forceUserFunction=uf_force, name="wheel_rail_coupling")
    )
    cpl.object_number = int(obj)
    cpl._uf = uf_force  # keep a reference
    return cpl


def _regula_falsi(fun, x0, f0, step, xtol, expand: int = 8, iterations: int = 60):
    """Root of a monotonic scalar function ``fun(x) -> (value, done)`` from ``x0`` (value ``f0``): bracketed
    by steps ``step``, ``2 step``, ... until the value changes sign, then refined by the Illinois variant of
    regula falsi (the retained end's value halved each time it is kept; Dowell & Jarratt 1971) with a
    bisection step whenever the bracket did not halve in two steps. Stops at the first ``done``, when the
    bracket is narrower than ``xtol`` (the function jumps across zero) or after ``iterations`` refinements.
    Returns (x with the smallest |value| of the bracket's ends, that value, whether x is the last point
    evaluated); without a sign change within ``expand`` steps the start (x0, f0, False)."""
    start = (x0, f0, False)
    x1, f1 = x0, f0
    for _ in range(expand):
        x1 = x0 + step
        f1, done = fun(x1)
        if done:
            return x1, f1, True
        if (f1 > 0) != (f0 > 0):
            break
        x0, f0, step = x1, f1, 2.0 * step
    else:
        return start
    v0 = f0  # the value at x0 (f0 is the Illinois-weighted one)
    width = [abs(x1 - x0)] * 2
    for _ in range(iterations):
        if abs(x1 - x0) > 0.5 * width[-2]:
            x2 = 0.5 * (x0 + x1)
        else:
            x2 = x1 - f1 * (x1 - x0) / (f1 - f0)
        f2, done = fun(x2)
        if done:
            return x2, f2, True
        if (f2 > 0) != (f1 > 0):
            x0, f0, v0 = x1, f1, f1
        else:
            f0 *= 0.5
        x1, f1 = x2, f2
        width.append(abs(x1 - x0))
        if width[-1] < xtol:
            break
    if abs(v0) < abs(f1):
        return x0, v0, False
    return x1, f1, True


def static_settle(cpl: Coupling, track, q, qd, targets, iterations: int = 30, tol: float = 1e-4):
    """Quasi-static start (exudyn-findings 4.9): wheelset heights and rolls and track modal coordinates such
    that the wheels carry ``targets`` [N] (vertical load per wheel, array (n_wheelsets, 2) [low, high], or per
    wheelset (n_wheelsets,) split evenly) and the track is in static equilibrium under them (q_track =
    Q / omega^2; Q of the target loads at the contact patches: the contact is stiffer than the track, so a
    fixed point on the track coordinates under the contact forces diverges). ``q, qd``: element
    coordinates (q is copied). Returns (q, dz per wheelset [m], vertical contact force per wheel [N] at the
    returned q).

    Inner, at a fixed track: the height of each wheel (wheelset height +- roll * taping half; dz > 0 lifts
    it) is a root of F(dz) - target, F the wheel's vertical contact load (its patches' N cos(contact
    angle)), falling in dz, with kinks where a patch (dis)appears and, at a flange, a slope that grows by
    orders of magnitude within 0.3 mm (the contact runs down the flange root: 77 kN to 700 kN). Each wheel
    in turn (Gauss-Seidel: a wheelset's roll couples its two wheels, ~5 % of a wheel's stiffness) is
    solved by :func:`_regula_falsi` on (F / target)^(2/3) - 1 (linear in the approach for Hertz's
    F ~ delta^(3/2)), to ``tol`` * target.

    Outer: the track pre-load is the target vertical load of each wheel, split over its patches by their
    vertical loads, at the patch positions, and the lateral load ``ratio`` * target (the patches' normal
    forces' lateral components, Fv tan(angle)), at the kernel's force points (head profile height). At a
    flange the lateral load moves the rail by mm (5.2 mm for the leading high wheel on the 120 m curve),
    much more than the contact's own travel: re-placing the pre-load from each iterate's contact cycles
    (the flange contact pushes the rail away, the tread contact then lets it back; a fixed point on heights
    and pre-load ended at -62 % / +24 % / 40x of that wheel's load). So each wheel's ``ratio`` is solved as
    the root of (ratio of the converged contact at the track placed with it) - ratio, falling in ratio, by
    :func:`_regula_falsi` to 1e-3 (the lateral load to 1e-3 of the vertical, ~60 N, a few um of rail
    displacement); each trial places the track and solves the heights until the patches' positions and
    shares repeat (the vertical load's position rolls the rail: a pre-load from the previous trial's
    patches makes the ratio jump between a flange-only and a two-point contact). The creep forces of the
    rolling wheelsets are not in the pre-load (at the start they act on the track in the dynamics).

    Stops when the ratios are converged, or after ``iterations`` outer sweeps without an error (compare
    the returned forces with ``targets``); the returned state has the heights solved at the returned
    track. Every evaluation scans the whole rail band (the element's partial scans follow the previous
    window, which a settle step outruns); the element's wheel state is that of the returned q."""
    q = np.array(q, dtype=float)
    o_r = sorted(set(int(v) for v in cpl.data.wheels.rigid_offset))
    nws = len(o_r)
    targets = np.asarray(targets, float)
    if targets.shape == (nws,):
        targets = np.repeat(targets[:, None] / 2.0, 2, axis=1)
    if targets.shape != (nws, 2) or not np.all(np.isfinite(targets)) or np.any(targets <= 0):
        raise CouplingError(f"static_settle: targets must be positive forces [N] of shape ({nws}, 2) or ({nws},)")
    if int(iterations) != iterations or iterations < 1:
        raise CouplingError(f"static_settle: iterations must be a positive integer, got {iterations!r}")
    if not (np.isfinite(tol) and 0.0 < tol < 0.1):
        raise CouplingError(f"static_settle: tol must lie in (0, 0.1) (relative load error), got {tol!r}")
    lateral_tol = 1e-3
    o_t = int(cpl.data.track.rail_offset[RAIL_INDEX["low"]]) - track.modal_slice("low").start
    omega2 = track.omega**2
    half = float(cpl.data.wheels.centre[RAIL_INDEX["high"], 2])  # taping half (high wheel's body z)
    z0 = np.array([[q[o + 2], q[o + 3]] for o in o_r])
    dzw = np.zeros((nws, 2))  # height change of each wheel [low, high]
    # vertical stiffness of a wheel on its rail [N/m] for the first step (tread contact in series with the
    # track), then per wheel the slope of its last two evaluations; a wheel without a sign change of
    # its load error within 8 doubled steps (25 mm down from no contact: off the flexible track section)
    # keeps its height
    slope = np.full((nws, 2), 1.5e8)

    def loads():
        """Vertical load per wheel [N] and the record at the current heights (full lateral scan)."""
        for i, o in enumerate(o_r):
            q[o + 2] = z0[i, 0] + 0.5 * (dzw[i, 0] + dzw[i, 1])
            q[o + 3] = z0[i, 1] + (dzw[i, 1] - dzw[i, 0]) / (2.0 * half)
        cpl.wheel_state[:, 4:6] = -1.0
        _, rec = cpl.evaluate(q, qd)
        F = np.zeros((nws, 2))
        for r, (iw, side, _patch) in enumerate(cpl.slots):
            F[iw, RAIL_INDEX[side]] += rec[r, CR.INDEX["normal_force"]] * np.cos(rec[r, CR.INDEX["contact_angle"]])
        return F, rec

    def patches(rec):
        """Per wheel [(x, y and z of the contact point on the rail head profile, share of the wheel's
        vertical load, lateral/vertical ratio of the normal force on the rail)] of its load-carrying patches
        in ``rec`` (the kernel's force point); the top of the head under the wheel centre (share 1, ratio 0)
        where it has none."""
        out = [[[], []] for _ in range(nws)]
        wheel_v = np.zeros((nws, 2))
        for r, (iw, side, _patch) in enumerate(cpl.slots):
            N = max(rec[r, CR.INDEX["normal_force"]], 0.0)
            wheel_v[iw, RAIL_INDEX[side]] += N * np.cos(rec[r, CR.INDEX["contact_angle"]])
        for r, (iw, side, _patch) in enumerate(cpl.slots):
            N = rec[r, CR.INDEX["normal_force"]]
            j = RAIL_INDEX[side]
            if N > 0 and wheel_v[iw, j] > 0:
                ang = rec[r, CR.INDEX["contact_angle"]]
                sgn = 1.0 if side == "high" else -1.0
                share = N * np.cos(ang) / wheel_v[iw, j]
                lat = sgn * np.sin(ang) / max(np.cos(ang), 0.2)
                y_r = rec[r, CR.INDEX["contact_y_rail"]]
                rp = cpl.data.rail_profiles[j]
                z_r = profile_eval_mm(y_r / MM, rp.breaks, rp.kinds, rp.coefs, rp.circles)[0] * MM
                out[iw][j].append((rec[r, CR.INDEX["contact_x"]], y_r, z_r, share, lat))
        for iw in range(nws):
            for j in range(2):
                if not out[iw][j]:
                    out[iw][j].append((float(cpl.wheel_state[2 * iw + j, 1]), 0.0, 0.0, 1.0, 0.0))
        return out

    def own_ratio(pt):
        """Lateral load on the rail per vertical load of each wheel's patches ``pt`` (sum of share * ratio)."""
        return np.array([[sum(p[3] * p[4] for p in pt[iw][j]) for j in range(2)] for iw in range(nws)])

    def same_patches(a, b):
        return all(
            len(a[iw][j]) == len(b[iw][j])
            and all(
                abs(pa[1] - pb[1]) <= 1e-6 and abs(pa[3] - pb[3]) <= 0.1 * lateral_tol
                for pa, pb in zip(a[iw][j], b[iw][j], strict=True)
            )
            for iw in range(nws)
            for j in range(2)
        ) and np.all(np.abs(own_ratio(a) - own_ratio(b)) <= 0.1 * lateral_tol)

    def place_track(pt, ratio):
        Q = np.zeros(track.n_modes)
        own = own_ratio(pt)
        for iw in range(nws):
            for j, side in enumerate(SIDES):
                for x_c, y_r, z_r, share, lat in pt[iw][j]:
                    if not (0.0 <= x_c <= track.params.length):
                        continue
                    w_lat = share * lat / own[iw, j] if abs(own[iw, j]) > 1e-12 else share
                    Fl, Fv = targets[iw, j] * ratio[iw, j] * w_lat, targets[iw, j] * share
                    track.modal_force(x_c, side, Fl, -Fv, 0.0, y_r, z_r, out=Q)  # forces ON the rail
        q[o_t : o_t + track.n_modes] = Q / omega2

    def phi(F, i, j):
        return (max(F[i, j], 0.0) / targets[i, j]) ** (2.0 / 3.0) - 1.0

    def solve_heights():
        """Every wheel's height at the current track (Gauss-Seidel sweeps); loads and record at q."""
        F, rec = loads()
        for _sweep in range(20):
            if np.all(np.abs(F - targets) <= tol * targets):
                break
            for i in range(nws):
                for j in range(2):
                    if abs(F[i, j] - targets[i, j]) <= tol * targets[i, j]:
                        continue
                    last = {}

                    def g(d, i=i, j=j, last=last):
                        Fp = last["F"][i, j] if last else None
                        dp = dzw[i, j]
                        dzw[i, j] = d
                        last["F"], last["rec"] = loads()
                        Fn = last["F"][i, j]
                        if Fp is not None and d != dp and Fn != Fp:
                            slope[i, j] = max(abs(Fn - Fp) / abs(d - dp), 1e6)
                        return phi(last["F"], i, j), abs(Fn - targets[i, j]) <= tol * targets[i, j]

                    last["F"] = F
                    err = F[i, j] - targets[i, j]
                    step = err / slope[i, j] if F[i, j] > 0 else -1e-4  # err > 0: too much load, lift
                    step = float(np.copysign(min(max(abs(step), 1e-7), 2e-4), step))
                    x, _, is_last = _regula_falsi(g, dzw[i, j], phi(F, i, j), step, 1e-11)
                    if not is_last:
                        g(x)
                    F, rec = last["F"], last["rec"]
        return F, rec

    ratio = np.zeros((nws, 2))
    F, rec = loads()
    pt = patches(rec)
    ratio[...] = own_ratio(pt)

    def settle_at(t=None, iw=0, j=0):
        """Track placed with the ratios (wheel (iw, j)'s set to t) and heights solved, repeated until the
        patches repeat; returns (ratio residuals of all wheels, loads, record)."""
        nonlocal pt
        if t is not None:
            ratio[iw, j] = t
        for _rep in range(10):
            place_track(pt, ratio)
            F, rec = solve_heights()
            new = patches(rec)
            done = same_patches(new, pt)
            pt = new
            if done:
                break
        return own_ratio(pt) - ratio, F, rec

    for _ in range(int(iterations)):
        res, F, rec = settle_at()
        if np.all(np.abs(res) <= lateral_tol):
            break
        for iw in range(nws):
            for j in range(2):
                if abs(res[iw, j]) <= lateral_tol:
                    continue

                def hfun(t, iw=iw, j=j):
                    r = settle_at(t, iw, j)[0]
                    return r[iw, j], abs(r[iw, j]) <= lateral_tol

                x, _, is_last = _regula_falsi(hfun, ratio[iw, j], res[iw, j], res[iw, j], 1e-9)
                if not is_last:
                    hfun(x)
                res = own_ratio(pt) - ratio
    F, _ = loads()  # at the returned q (the last solve may have been a trial's)
    return q, 0.5 * (dzw[:, 0] + dzw[:, 1]), F
