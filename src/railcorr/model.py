"""The Exudyn model of one dynamics run, for ``railcorr.simulate`` and for your own Exudyn solver scripts.

``build_model(params, ...)`` builds the bogie with its two flexible wheelsets on the flexible FE track,
coupled by the wheel-rail force element, in its quasi-static start state (paper sections 3 and 5; the
set-up is described in ``railcorr.simulate``) and returns a :class:`Model`: Exudyn's ``SC`` and ``mbs``
and the item numbers of every part (``model.bogie``, ``model.coupling``, ``model.track``, ...). An
Exudyn user extends ``model.mbs`` like any other system, with own bodies, markers, loads and sensors,
chooses the solver settings (``model.simulation_settings()`` gives railcorr's, to be changed at will)
and calls Exudyn's own ``exu.SolveDynamic``; ``model.record(out)`` stores the run on the way (a
PostStep function writes the contact record and the structural states through
``railcorr.results.RunWriter``), so that the wear post-process reads it like a ``railcorr.simulate``
run::

    import exudyn as exu
    from exudyn.itemInterface import SensorObject
    from railcorr.model import build_model
    from railcorr.wear import postprocess

    model = build_model("stockholm-c20", length=0.05)
    SC, mbs = model.SC, model.mbs
    spring = model.bogie.primary_connectors[0][0]      # leading wheelset, low-rail axle box
    sensor = mbs.AddSensor(SensorObject(objectNumber=spring, storeInternal=True,
                                        outputVariableType=exu.OutputVariableType.Force))
    recorder = model.record("run.nc")          # before mbs.Assemble(): it sets the PostStep function
    mbs.Assemble()
    ss = model.simulation_settings()           # RK44 at numerics.time_step, EigenSparse; change freely
    exu.SolveDynamic(mbs, ss, solverType=model.solver_type())
    run = recorder.close()                     # the stored railcorr.results.Run
    wear = postprocess(run, contact="fastsim", wheel="leading_low")

``studies/exudyn_passage.py`` is that script in full.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from railcorr.params import ParameterSet
    from railcorr.results import ContactSlot, Run, RunWriter

INTEGRATORS = ("RK44", "DOPRI5", "GeneralizedAlpha")


class SimulationError(ValueError):
    """Invalid simulation input (names the parameter and the allowed values)."""


def _load_params(params):
    from railcorr import params as P

    if isinstance(params, (str, Path)):
        return P.load(str(params))
    return params


def _irregularity_surfaces(p, irregularity, track_length: float) -> tuple[dict, int | None]:
    """{"low"/"high": RailSurface} from the run's [roughness] section or the explicit ``irregularity``:
    None = from the parameters; "none"; a dict of RailSurfaces; or an (x, r) profile for the rail(s) of
    ``roughness.rail``. Returns (surfaces, seed)."""
    from railcorr.contact.rail_surface import RailSurface

    rough = p.roughness
    rails = {"low": ("low",), "high": ("high",), "both": ("low", "high")}
    if str(rough.rail) not in rails:
        raise SimulationError(f"roughness.rail must be 'low', 'high' or 'both', got {rough.rail!r}")
    seed = int(rough.seed) if str(rough.kind) == "broadband" else None
    if isinstance(irregularity, dict):
        for k, v in irregularity.items():
            if k not in ("low", "high") or not isinstance(v, RailSurface):
                raise SimulationError("irregularity dict must map 'low'/'high' to RailSurface objects")
        return dict(irregularity), seed
    if isinstance(irregularity, str) and irregularity == "none":
        return {}, None
    n = p.numerics
    if irregularity is None:
        if str(rough.kind) == "none":
            return {}, None
        from railcorr.growth import initial_surface_from_params  # the loop's initial surface, same mesh

        if str(rough.kind) == "measured":  # one record per rail
            return {
                side: initial_surface_from_params(p, track_length, side=side) for side in rails[str(rough.rail)]
            }, seed
        surface = initial_surface_from_params(p, track_length)
        return {side: surface.copy() for side in rails[str(rough.rail)]}, seed
    else:
        try:
            x, r = (np.asarray(a, float) for a in irregularity)
        except Exception as exc:  # noqa: BLE001
            raise SimulationError(
                "irregularity must be None, 'none', a dict of RailSurfaces or an (x, r) profile"
            ) from exc
    out = {}
    for side in rails[str(rough.rail)]:
        out[side] = RailSurface.from_profile(
            x,
            r,
            half_width=float(n.rail_surface_half_width),
            element_length=float(n.rail_element_length),
            element_width=float(n.rail_element_width),
        )
    return out, seed


def _rotated_segments(seg: np.ndarray, psi_mid: float) -> np.ndarray:
    """Alignment segment table rotated by -psi_mid about the global origin (heading psi_mid -> 0)."""
    seg = np.array(seg, float)
    c, s = math.cos(-psi_mid), math.sin(-psi_mid)
    x, y = seg[:, 1].copy(), seg[:, 2].copy()
    seg[:, 1] = c * x - s * y
    seg[:, 2] = s * x + c * y
    seg[:, 3] -= psi_mid
    return np.ascontiguousarray(seg)


def _frame_at(seg, s):
    from railcorr.models.track_geometry import alignment_eval_kernel

    x, y, psi, kappa, phi, w = alignment_eval_kernel(float(s), seg)
    cps, sps, cph, sph = math.cos(psi), math.sin(psi), math.cos(phi), math.sin(phi)
    R = np.array([[cps, -sps * cph, sps * sph], [sps, cps * cph, -cps * sph], [0.0, sph, cph]])
    return np.array([x, y, 0.0]), R, kappa


def _move_node_rigidly(mbs, node: int, origin_straight, C, R) -> None:
    """Move a RotationRxyz node's initial state by the rigid motion P -> C + R (P - origin_straight)."""
    import exudyn.utilities as eu

    ref = np.asarray(mbs.GetNodeParameter(node, "referenceCoordinates"), float)
    ini = np.asarray(mbs.GetNodeParameter(node, "initialCoordinates"), float)
    vel = np.asarray(mbs.GetNodeParameter(node, "initialVelocities"), float)
    pos = ref[:3] + ini[:3]
    th = ref[3:] + ini[3:]
    A = eu.RotXYZ2RotationMatrix(th)
    om_body = eu.RotXYZ2GLocal(th) @ vel[3:]
    pos_n = C + R @ (pos - origin_straight)
    th_n = np.asarray(eu.RotationMatrix2RotXYZ(R @ A), float)
    thd_n = np.linalg.solve(eu.RotXYZ2GLocal(th_n), om_body)
    mbs.SetNodeParameter(node, "initialCoordinates", list(np.concatenate([pos_n - ref[:3], th_n - ref[3:]])))
    mbs.SetNodeParameter(node, "initialVelocities", list(np.concatenate([R @ vel[:3], thd_n])))


def build_model(
    params: ParameterSet | str | Path,
    irregularity=None,
    contact: str = "online",
    length: float | None = None,
    curve: bool = True,
    start_lateral=None,
    curving=None,
    fastsim_grid: tuple[int, int] | None = None,
    normal_law=None,
    tangential_law=None,
) -> Model:
    """Build the Exudyn model of a dynamics run in its quasi-static start state.

    The public entry point of an Exudyn solver script (module docstring): the returned
    :class:`Model` holds ``SC`` and ``mbs`` (a system not yet assembled) and the item numbers of
    its parts; add your own items to ``model.mbs``, then solve it with Exudyn (``exu.SolveDynamic``)
    and, to store the run for the wear post-process, :meth:`Model.record` before ``mbs.Assemble()``.
    ``railcorr.simulate`` runs exactly this model.

    Parameters
    ----------
    params : ParameterSet, str or Path
        The parameter set, or its name / TOML path for ``railcorr.params.load``.
    irregularity : None, "none", dict or (x, r)
        The rail irregularity: None = the parameters' ``[roughness]`` (ISO 3095 broadband, measured
        record, ...); "none" = smooth rails; ``{"low" | "high": RailSurface}``; or an (x [m], r [m])
        profile for the rail(s) of ``roughness.rail``.
    contact : {"online", "kpf"}
        Contact detection of the coupling element (online 3-D detection, paper section 3.4, or the
        pre-calculated KPF table).
    length : float, optional
        Distance the bogie travels [m] (default ``curve.studied_length``); the run's end time is
        ``length / operation.speed``.
    curve : bool
        True: the flexible track section lies on the curve of the parameter set; False: straight
        track (verification).
    start_lateral : sequence of two floats, optional
        Initial lateral offsets of the leading and trailing wheelsets [m] (towards the high rail > 0;
        default on the curve: the steady curving position of the curving pre-process, else 0).
    curving : None, bool or CurvingResult
        On the curve: None/True = the curving pre-process (``models.curving.run_curving``, cached)
        gives the secondary loads and the start position; a ``CurvingResult``; False = the constant
        carbody load plus the centripetal reaction.
    fastsim_grid : (int, int), optional
        FASTSIM grid (nx, ny) during the time integration (default
        ``numerics.dynamics_fastsim_nx/ny``).
    normal_law, tangential_law : callable or (callable, parameters), optional
        The contact laws of the force element (None: Hertz and FASTSIM); signatures in
        ``railcorr.contact.laws`` (numba-compiled or plain Python).

    Returns
    -------
    Model
        The model (``model.SC``, ``model.mbs``, ``model.bogie``, ``model.coupling``, ...).

    Raises
    ------
    SimulationError
        An input outside its range (named, with the allowed values), before anything is built.
    """
    import exudyn as exu

    from railcorr.contact.profiles import WheelsetGeometry
    from railcorr.models import coupling as CP
    from railcorr.models.bogie import BogieParameters, build_bogie, carbody_share_load
    from railcorr.models.suspension import SecondaryLoadTable
    from railcorr.models.track import build_track
    from railcorr.models.track_geometry import TrackAlignment, alignment_eval_kernel
    from railcorr.models.wheelset import build_wheelset

    p = _load_params(params)
    if contact not in CP.CONTACT_METHODS:
        raise SimulationError(f"contact must be one of {CP.CONTACT_METHODS}, got {contact!r}")
    V = float(p.operation.speed)
    if not (0.5 <= V <= 40.0):
        raise SimulationError(f"operation.speed must lie in [0.5, 40] m/s, got {V!r}")

    track = build_track(p, low_rail_side=-1)
    L_track = track.params.length
    length = float(p.curve.studied_length if length is None else length)
    a = float(p.vehicle.axle_distance)
    if not (0.0 < length <= L_track - a - 4.0):
        raise SimulationError(f"length must lie in (0, {L_track - a - 4.0:g}] m (track {L_track:g} m minus the bogie)")
    x_bogie0 = 0.5 * (L_track - length)  # bogie centre at the start, track x
    T = length / V

    # alignment and the global frame
    if curve:
        al = TrackAlignment.from_params(p)
        s_flex0 = al.curve_start + 5.0
        if s_flex0 + L_track > al.length:
            raise SimulationError("curve.circular_length is too short for the flexible track section")
        seg0 = al.segments
        _, _, psi_mid, _, _, _ = alignment_eval_kernel(s_flex0 + x_bogie0 + 0.5 * length, seg0)
        seg = _rotated_segments(seg0, psi_mid)
        s_end = al.length
        radius = float(p.curve.radius)
        widening = float(p.track.gauge_widening)
    else:
        s_flex0 = 0.0
        seg, s_end = CP.straight_alignment()
        radius = math.inf
        widening = 0.0
    if fastsim_grid is None:
        fastsim_grid = (p.numerics.dynamics_fastsim_nx, p.numerics.dynamics_fastsim_ny)
    nx, ny = (int(v) for v in fastsim_grid)
    extra = dict(fastsim_nx=nx, fastsim_ny=ny)
    settings = CP.ContactSettings.from_params(p, gauge_widening=widening, **extra)
    surfaces, seed = _irregularity_surfaces(p, irregularity, L_track)

    # model
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    ws = build_wheelset(p)
    bp = BogieParameters.from_params(p)
    cres = None
    if curve and curving is not False:
        if curving is None or curving is True:
            from railcorr.models.curving import run_curving

            cres = run_curving(p)
        else:
            cres = curving
    s_b0 = s_flex0 + x_bogie0  # alignment arclength of the frame centre at t = 0
    yaw0 = np.zeros(2)
    if cres is not None:
        # secondary loads of the curving pre-process (track frame at the frame centre's arclength)
        s_tab = np.linspace(s_b0, s_b0 + length + 0.5, max(int((length + 0.5) / 0.05), 2) + 1)
        tab = cres.table.at(s_tab)
        F_tr = np.stack([np.asarray(tab[k], float) for k in ("Fx", "Fy", "Fz")], axis=1)
        M_tr = np.stack([np.asarray(tab[k], float) for k in ("Mx", "My", "Mz")], axis=1)
        sec = SecondaryLoadTable.constant(F_tr[0], M_tr[0])
        R_tab = np.stack([_frame_at(seg, si)[1] for si in s_tab])
        F_gl = np.einsum("nij,nj->ni", R_tab, F_tr)
        M_gl = np.einsum("nij,nj->ni", R_tab, M_tr)
        st = cres.steady
        if start_lateral is None:
            start_lateral = np.asarray(st["lateral_displacement"].values, float)[:2]
        yaw0 = np.asarray(st["angle_of_attack"].values, float)[:2]
    else:
        sec = carbody_share_load(bp, ws)
        if curve:
            m_share = -sec.force[0, 2] / bp.gravity
            # steady-curving centripetal reaction of the carbody share on the bogie (outwards = towards +y)
            sec = SecondaryLoadTable.constant([0.0, m_share * V**2 / radius, sec.force[0, 2]])
        s_tab = np.array([s_b0, s_b0 + length + 0.5])
        F0, M0 = sec.at(0.0)
        if curve:
            _, R_mid, _ = _frame_at(seg, s_b0 + 0.5 * length)
            F0, M0 = R_mid @ F0, R_mid @ M0
        F_gl = np.stack([F0, F0])
        M_gl = np.stack([M0, M0])
    bh = build_bogie(p, mbs, wheelset=ws, secondary=sec, x0=x_bogie0, speed=V)
    th = track.add_to(mbs)
    tap = WheelsetGeometry(settings.flange_back_spacing).taping_half
    refs = [CP.ref_from_handle(hh, tap) for hh in bh.wheelsets]
    # start position in the straight (bogie) frame: lateral offsets and angles of attack of the wheelsets,
    # the frame following their mean lateral position
    if start_lateral is not None:
        dy = np.asarray(start_lateral, float).reshape(2)
        for hh, d, yw in zip(bh.wheelsets, dy, yaw0, strict=True):
            ref = np.asarray(mbs.GetNodeParameter(hh.node_rigid, "referenceCoordinates"), float)
            centre = ref[:3].copy()
            c, sn = math.cos(yw), math.sin(yw)
            Rz = np.array([[c, -sn, 0.0], [sn, c, 0.0], [0.0, 0.0, 1.0]])
            _move_node_rigidly(mbs, hh.node_rigid, centre, centre + [0.0, d, 0.0], Rz)
        fi = np.asarray(mbs.GetNodeParameter(bh.frame_node, "initialCoordinates"), float)
        fi[1] += float(np.mean(dy))
        mbs.SetNodeParameter(bh.frame_node, "initialCoordinates", fi.tolist())
    if curve:
        C0, R0, _ = _frame_at(seg, s_b0)
        origin = np.array([x_bogie0, 0.0, 0.0])
        for node in [bh.frame_node] + [hh.node_rigid for hh in bh.wheelsets]:
            _move_node_rigidly(mbs, node, origin, C0, R0)
    lf, lt = bh.secondary_loads
    # linear interpolation on the uniform table in plain Python, one evaluation per stage time shared by
    # the force and the torque (np.interp per component cost ~6x more per call; these run at every stage)
    rows = np.hstack([F_gl, M_gl]).tolist()
    s_first, ds_tab, n_tab = float(s_tab[0]), float(s_tab[1] - s_tab[0]), len(s_tab)
    if not np.allclose(np.diff(s_tab), ds_tab, rtol=1e-9, atol=0.0):
        raise RuntimeError("simulate: the secondary-load table must be uniform in arclength")
    memo = {"t": None, "F": rows[0][:3], "M": rows[0][3:]}

    def secondary_at(t):
        if t != memo["t"]:
            u = (s_b0 + V * t - s_first) / ds_tab
            i = min(max(int(u), 0), n_tab - 2)
            w = min(max(u - i, 0.0), 1.0)
            a, b = rows[i], rows[i + 1]
            v = [a[k] + w * (b[k] - a[k]) for k in range(6)]
            memo.update(t=t, F=v[:3], M=v[3:])
        return memo

    def uf_force(mbs_, t, load):
        return secondary_at(t)["F"]

    def uf_torque(mbs_, t, load):
        return secondary_at(t)["M"]

    mbs.SetLoadParameter(lf, "loadVectorUserFunction", uf_force)
    mbs.SetLoadParameter(lt, "loadVectorUserFunction", uf_torque)
    cpl = CP.add_coupling(
        mbs,
        track,
        th["nodeNumber"],
        refs,
        settings,
        contact=contact,
        irregularity=surfaces,
        alignment=(seg, s_end),
        track_s0=s_flex0,
        normal_law=normal_law,
        tangential_law=tangential_law,
    )

    # quasi-static start: element coordinates from the node initial values
    def node_init(node, key):
        return np.asarray(mbs.GetNodeParameter(node, key), float)

    q0 = np.concatenate([node_init(n, "initialCoordinates") for n in cpl.node_numbers])
    qd0 = np.concatenate(
        [
            node_init(n, "initialCoordinates_t" if "GenericODE2" in mbs.GetNode(n)["nodeType"] else "initialVelocities")
            for n in cpl.node_numbers
        ]
    )
    loads = bh.static_wheel_loads  # [wheelset, (y<0 = low, y>0 = high)]
    qs, dz, Fz = CP.static_settle(cpl, track, q0, qd0, loads)
    # the settle stops at 1e-4 of each wheel's load (also in the leading high wheel's flange contact on the
    # curve, tests/test_static_settle.py); should a wheel's iteration end off equilibrium (a load that jumps
    # across its target), the run starts off by this much, a start transient that the studies' run-in
    # absorbs (tests/test_element_accuracy.py): stored, not silent
    settle_error = np.asarray(Fz, float) / np.asarray(loads, float).reshape(np.shape(Fz)) - 1.0
    off = 0
    for n in cpl.node_numbers:
        nn = len(node_init(n, "initialCoordinates"))
        mbs.SetNodeParameter(n, "initialCoordinates", qs[off : off + nn].tolist())
        off += nn
    # the frame follows the mean wheelset settlement (primary springs keep their static preload)
    fi = node_init(bh.frame_node, "initialCoordinates")
    fi[2] += float(np.mean(dz))
    mbs.SetNodeParameter(bh.frame_node, "initialCoordinates", fi.tolist())

    return Model(
        SC=SC,
        mbs=mbs,
        coupling=cpl,
        bogie=bh,
        wheelset=ws,
        track=track,
        params=p,
        speed=V,
        length=length,
        end_time=T,
        s_flex0=s_flex0,
        x_bogie0=x_bogie0,
        loads=loads,
        seed=seed,
        curve=bool(curve),
        contact=contact,
        segments=seg,
        s_end=float(s_end),
        curving_used=cres is not None,
        surfaces=surfaces,
        start_lateral=[0.0, 0.0] if start_lateral is None else [float(v) for v in np.ravel(start_lateral)],
        contact_laws=law_description(normal_law, tangential_law),
        static_settle_load_error=[float(v) for v in settle_error.ravel()],
    )


#: the run attribute ``contact_laws`` of a run with the built-in laws
BUILTIN_LAWS = "built-in: Hertz (railcorr.contact.hertz_law), FASTSIM (railcorr.contact.fastsim_law)"


def law_description(normal_law, tangential_law) -> str:
    """'' for the built-in laws (None or the built-in functions), else a text naming the laws (module.name) and
    their parameters: the run's attribute ``contact_laws`` and a part of its default path."""
    from railcorr.contact import laws as LAWS

    parts = []
    for kind, law, builtin in (
        ("normal", normal_law, LAWS.hertz_law),
        ("tangential", tangential_law, LAWS.fastsim_law),
    ):
        if law is None or law is builtin:
            continue
        fn, params = law if isinstance(law, tuple) and len(law) == 2 else (law, ())
        name = f"{getattr(fn, '__module__', '?')}.{getattr(fn, '__qualname__', getattr(fn, '__name__', repr(fn)))}"
        parts.append(f"{kind}={name}{list(np.asarray(params, float).ravel().tolist())}")
    return "; ".join(parts)


def check_run_settings(
    p: ParameterSet, integrator: str | None, time_step: float | None, record_every: int, state_interval: float
) -> tuple[str, float, int, int]:
    """The run's integrator, time step [s], recording interval and state interval in steps, checked.

    Parameters
    ----------
    p : ParameterSet
        The parameter set (defaults ``numerics.integrator``, ``numerics.time_step``).
    integrator : {"RK44", "DOPRI5", "GeneralizedAlpha"} or None
        Exudyn's time integration.
    time_step : float or None
        Time step [s] (the maximum step for DOPRI5), in [1e-7, 1e-3].
    record_every : int
        Store the contact outputs of every n-th step (>= 1).
    state_interval : float
        Interval of the stored structural states [s] in [0, 1] (0 = at every stored step); rounded to a
        whole number of stored steps.

    Returns
    -------
    tuple
        (integrator, time_step, record_every, state_every [steps]).

    Raises
    ------
    SimulationError
        A value outside its range, named.
    """
    integrator = str(integrator or p.numerics.integrator)
    if integrator not in INTEGRATORS:
        raise SimulationError(f"integrator must be one of {INTEGRATORS}, got {integrator!r}")
    h = float(time_step or p.numerics.time_step)
    if not (1e-7 <= h <= 1e-3):
        raise SimulationError(f"time_step must lie in [1e-7, 1e-3] s, got {h!r}")
    if int(record_every) != record_every or record_every < 1:
        raise SimulationError(f"record_every must be an integer >= 1, got {record_every!r}")
    if not (np.isfinite(state_interval) and 0.0 <= state_interval <= 1.0):
        raise SimulationError(f"state_interval must lie in [0, 1] s (0 = every stored step), got {state_interval!r}")
    record_every = int(record_every)
    state_every = record_every * max(1, int(round(state_interval / (h * record_every))))
    return integrator, h, record_every, state_every


@dataclass(eq=False)
class Model:
    """The Exudyn model of one dynamics run, as :func:`build_model` returns it.

    Attributes
    ----------
    SC, mbs : exudyn.SystemContainer, exudyn.MainSystem
        Exudyn's system container and the system (not assembled).
    coupling : railcorr.models.coupling.Coupling
        The wheel-rail force element (``coupling.object_number``: its ``ObjectGenericODE2``;
        ``coupling.slots``: (wheelset, side, patch) of its contact record rows).
    bogie : railcorr.models.bogie.BogieHandle
        Frame node/body/marker, ``bogie.wheelsets`` (``WheelsetHandle`` with ``node_rigid``,
        ``node_modal``, ``object_ffrf``, journal markers), ``primary_connectors``, ``secondary_loads``.
    wheelset : railcorr.models.wheelset.Wheelset
        The flexible wheelset (modes, mass ``fe_mass`` [kg]).
    track : railcorr.models.track.Track
        The modal FE track (``n_modes``, ``frequencies``).
    params : ParameterSet
        The parameter set.
    speed, length, end_time : float
        Speed [m/s], distance travelled [m], end time [s] of the run.
    s_flex0, x_bogie0 : float
        Alignment arclength of the flexible track's x = 0 [m]; the bogie centre's track x at t = 0 [m].
    loads : numpy.ndarray
        Static wheel loads [N], (wheelset, side: low/left first).
    seed : int or None
        Seed of the roughness realisation.
    surfaces : dict
        ``{side: RailSurface}`` the coupling element sees.
    """

    SC: Any
    mbs: Any
    coupling: Any
    bogie: Any
    wheelset: Any
    track: Any
    params: Any
    speed: float
    length: float
    end_time: float
    s_flex0: float
    x_bogie0: float
    loads: np.ndarray
    seed: int | None
    curve: bool
    contact: str
    segments: np.ndarray
    s_end: float
    curving_used: bool
    surfaces: dict
    start_lateral: list = field(default_factory=list)
    contact_laws: str = ""  # "" = the built-in laws, else their names and parameters (law_description)
    #: relative vertical wheel-load error of the quasi-static start, per wheel (wheelset, low/high), [-]
    static_settle_load_error: list = field(default_factory=list)

    @property
    def slots(self) -> list[ContactSlot]:
        """The contact slots of the coupling's record (``railcorr.results.ContactSlot``), in row order."""
        from railcorr import results as RS

        return [RS.ContactSlot(iw, side, patch) for (iw, side, patch) in self.coupling.slots]

    def solver_type(self, integrator: str | None = None):
        """Exudyn's ``DynamicSolverType`` of ``integrator`` (default ``numerics.integrator``)."""
        import exudyn as exu

        integrator = str(integrator or self.params.numerics.integrator)
        if integrator not in INTEGRATORS:
            raise SimulationError(f"integrator must be one of {INTEGRATORS}, got {integrator!r}")
        return getattr(exu.DynamicSolverType, integrator)

    def simulation_settings(
        self,
        time_step: float | None = None,
        integrator: str | None = None,
        start_time: float = 0.0,
        first_step: int = 0,
    ):
        """railcorr's Exudyn settings for this model (what ``railcorr.simulate`` solves with).

        Parameters
        ----------
        time_step : float, optional
            Time step [s] (default ``numerics.time_step``; the maximum step for DOPRI5).
        integrator : str, optional
            "RK44" | "DOPRI5" | "GeneralizedAlpha" (default ``numerics.integrator``): DOPRI5 gets
            the automatic step size.
        start_time : float
            Start time [s] (a resumed run starts at its last stored state).
        first_step : int
            Steps done before ``start_time``.

        Returns
        -------
        exudyn.SimulationSettings
            End time = ``end_time``, ceil(end_time / time_step) steps, the sparse linear solver
            (EigenSparse: 20-50x faster than the dense default on the modal track), no solution
            file, no end-of-step accelerations (RK44: 4 instead of 5 system evaluations per step,
            same states), sensors written once per run (set ``ss.solution.sensors.writePeriod`` to
            record your sensors more often).
        """
        import exudyn as exu

        h = float(time_step or self.params.numerics.time_step)
        integrator = str(integrator or self.params.numerics.integrator)
        T = self.end_time
        n_steps = int(math.ceil(T / h - 1e-9))
        ss = exu.SimulationSettings()
        ss.timeIntegration.startTime = start_time
        ss.timeIntegration.endTime = T
        ss.timeIntegration.numberOfSteps = max(1, n_steps - first_step)
        ss.timeIntegration.verboseMode = 0
        # the accelerations at the end of a step are used by nothing (the RK stages are evaluated anyway and
        # the recording takes the contact at the accepted state from the next step's first stage, RunRecorder):
        # without them RK44 needs 4 instead of 5 evaluations of the system per step, with bit-identical states
        # (benchmarks/bench_simulate.py)
        ss.timeIntegration.explicit.computeEndOfStepAccelerations = False
        ss.linearSolver.solverType = exu.LinearSolverType.EigenSparse
        ss.solution.file.write = False
        ss.solution.sensors.writePeriod = T
        ss.show.computationTime = False
        if integrator == "DOPRI5":
            ss.timeIntegration.automaticStepSize = True
        return ss

    def run_attributes(self, integrator: str, time_step: float, record_every: int, state_every: int) -> dict:
        """The attributes a stored run of this model holds (``railcorr.results`` module docstring)."""
        import json

        st = self.coupling.settings
        return {
            "simulator": "dynamics",
            "contact_method": self.contact,
            "integrator": integrator,
            "time_step": time_step,
            "speed": self.speed,
            "curve": int(bool(self.curve)),
            "track_s0": self.s_flex0,
            "bogie_start_x": self.x_bogie0,
            "length": self.length,
            "static_wheel_loads": json_list(self.loads),
            "record_every": record_every,
            "state_every": int(state_every),
            "alignment_segments": json.dumps(np.asarray(self.segments).tolist()),
            "alignment_end": self.s_end,
            "curving_preprocess": int(bool(self.curving_used)),
            "start_lateral": json_list(self.start_lateral),
            "fastsim_grid": json_list([st.fastsim_nx, st.fastsim_ny]),
            "contact_laws": self.contact_laws or BUILTIN_LAWS,
            "static_settle_load_error": json_list(self.static_settle_load_error),
        }

    def state_variables(self) -> dict:
        """The structural states a run stores (``railcorr.results.StateVariable`` by name)."""
        cpl = self.coupling
        return _state_variables(self.track, self.wheelset.n_modes, cpl.wheel_state.shape[0], cpl.wheel_state.shape[1])

    def save_surfaces(self, out: Path, attrs: dict, keep_existing: bool = False) -> None:
        """Store the rail surfaces next to the run ``out`` (``<run>.rail_<side>.npz``) and name them in
        ``attrs`` (``rail_surface_<side>``), so that the stored run is complete on its own."""
        for side, surf in self.surfaces.items():
            name = f"{out.name}.rail_{side}.npz"
            attrs[f"rail_surface_{side}"] = name
            if not keep_existing or not (out.parent / name).exists():
                out.parent.mkdir(parents=True, exist_ok=True)
                surf.save(out.parent / name)

    def writer(self, out: Path, attrs: dict, chunk_steps: int = 1000, overwrite: bool = False) -> RunWriter:
        """A new :class:`railcorr.results.RunWriter` of this model's run at ``out``."""
        from railcorr import results as RS

        static = {"track_frequencies": (("track_mode",), self.track.frequencies, {"units": "Hz"})}
        return RS.RunWriter(
            out,
            self.slots,
            self.params.to_toml(),
            states=self.state_variables(),
            seed=self.seed,
            attrs=attrs,
            static=static,
            chunk_steps=chunk_steps,
            overwrite=overwrite,
        )

    def record(
        self,
        out: str | Path,
        *,
        time_step: float | None = None,
        integrator: str | None = None,
        record_every: int = 1,
        state_interval: float | None = None,
        overwrite: bool = False,
        chunk_steps: int = 1000,
        progress: bool = False,
    ) -> RunRecorder:
        """Store the run of this model at ``out`` as ``railcorr.simulate`` does: sets ``mbs``'s PostStep
        function (call it before ``mbs.Assemble()``; a PostStep function of your own replaces it, so
        call :meth:`RunRecorder.post_step` from yours) and saves the rail surfaces next to ``out``.

        Parameters
        ----------
        out : str or Path
            The run file (netCDF) to write.
        time_step, integrator : optional
            What the run is solved with (stored in the run's attributes; defaults as in
            :meth:`simulation_settings`); use the same in the solver settings.
        record_every : int
            Store the contact outputs of every n-th step.
        state_interval : float, optional
            Interval of the stored structural states [s] (default :data:`STATE_INTERVAL`).
        overwrite : bool
            Replace an existing run at ``out`` (default: an existing file is an error).
        chunk_steps : int
            Steps per written chunk.
        progress : bool
            Progress bar (simulated distance).

        Returns
        -------
        RunRecorder
            ``recorder.close()`` after the solve returns the stored :class:`railcorr.results.Run`.
        """
        from railcorr.run_output import prepare_run_output

        interval = STATE_INTERVAL if state_interval is None else state_interval
        integrator, h, record_every, state_every = check_run_settings(
            self.params, integrator, time_step, record_every, interval
        )
        out = prepare_run_output(
            Path(out),
            overwrite=overwrite,
            announce=False,
            side_files=(f"{Path(out).name}.rail_low.npz", f"{Path(out).name}.rail_high.npz"),
        )
        attrs = self.run_attributes(integrator, h, record_every, state_every)
        self.save_surfaces(out, attrs)
        rec = RunRecorder(
            self,
            self.writer(out, attrs, chunk_steps, overwrite),
            h,
            integrator,
            record_every,
            state_every,
            progress=progress,
        )
        self.mbs.SetPostStepUserFunction(rec.post_step)
        return rec


class RunRecorder:
    """The PostStep recording of a run: at every ``record_every``-th accepted step it stores the contact
    record of the accepted state (and, every ``state_every`` steps, the structural states) through the
    run's :class:`railcorr.results.RunWriter`.

    The contact record of the accepted state is either evaluated in the PostStep function (one extra
    kernel call per step; any solver) or, with ``defer`` (RK44 without end-of-step accelerations, as
    ``railcorr.simulate`` runs it), taken from the next step's first force call: RK44's first stage is
    evaluated at exactly the accepted state (checked: the same q, q_t and t to the bit), so the record is
    the one the solver used, without a fifth kernel call per step (the last step's record is evaluated
    by :meth:`close`). The stored kernel state (``coupling_kernel_state``) is the one the next step starts
    with, so that a run resumed from a stored state repeats the uninterrupted one's calls.

    A non-finite state or contact output raises a :class:`SimulationError` naming the time, the
    contact and the parameter to change (kept in ``fault["error"]``). :meth:`close` marks the run
    complete (or not) and returns its :class:`railcorr.results.Run`.
    """

    def __init__(
        self,
        model: Model,
        writer: RunWriter,
        time_step: float,
        integrator: str,
        record_every: int,
        state_every: int,
        step0: int = 0,
        t_start: float = 0.0,
        progress: bool = False,
        defer: bool = False,
    ) -> None:
        import exudyn as exu
        from tqdm import tqdm

        from railcorr import results as RS
        from railcorr.models import contact_record as CR

        if tuple(RS.CONTACT_VARIABLES) != CR.RECORD_FIELDS:  # the run stores the kernel's record as it is
            raise RuntimeError("simulate: results.CONTACT_VARIABLES must be the contact record table")
        self.model, self.writer, self.h, self.integrator = model, writer, float(time_step), str(integrator)
        self.record_every, self.state_every = int(record_every), int(state_every)
        self.defer = bool(defer)
        self.slots = model.slots
        self.fault: dict = {}  # the last stored step's contact values, and the error a fault raised
        mbs, cpl, bh = model.mbs, model.coupling, model.bogie
        nodes_ws = [(hh.node_rigid, hh.node_modal) for hh in bh.wheelsets]
        self._ref_ws = np.stack(
            [np.asarray(mbs.GetNodeParameter(nr, "referenceCoordinates"), float) for nr, _ in nodes_ws]
        )
        self._ref_frame = np.asarray(mbs.GetNodeParameter(bh.frame_node, "referenceCoordinates"), float)
        if [n for n in cpl.node_numbers[:4]] != [nodes_ws[0][0], nodes_ws[0][1], nodes_ws[1][0], nodes_ws[1][1]]:
            raise RuntimeError("simulate: unexpected node order of the coupling element")
        # post-step calls before the start (Exudyn calls it at the start time too: step 1 is t = 0)
        self._step = {"n": int(step0), "last_x": min(model.speed * t_start, model.length)}
        self._idx: dict = {}
        self._pending: tuple | None = None  # (t, states or None) of the accepted step whose record is due
        self._bar = tqdm(
            total=round(model.length, 3),
            unit="m",
            desc="simulate",
            disable=not progress,
            initial=round(self._step["last_x"], 3),
            bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} m [{elapsed}<{remaining}]",
        )
        self._exu_current = exu.ConfigurationType.Current
        self.started = (time.perf_counter(), time.process_time())
        self.run: Run | None = None

    def post_step(self, mbs_, t: float) -> bool:
        """Exudyn PostStep user function: record the accepted step (see the class docstring)."""
        step, writer = self._step, self.writer
        step["n"] += 1
        n = step["n"]
        if n % self.record_every or t <= writer.last_time:  # (a resumed run starts with its stored state)
            return True
        if not self.defer:
            q, qd, qs, qds = self._element_state(mbs_)
            _, rec = self.model.coupling.evaluate(q, qd)
            self._store(t, q, qd, rec, self._states(q, qd, qs, qds) if n % self.state_every == 0 else None)
            return True
        states = None
        if n % self.state_every == 0:
            states = self._states(*self._element_state(mbs_))
        self._pending = (t, states)
        self.model.coupling.take = self._take
        return True

    def _element_state(self, mbs_):
        """(element q, q_t, system q, q_t) of the accepted state."""
        idx = self._idx
        qs = mbs_.systemData.GetODE2Coordinates(self._exu_current)
        qds = mbs_.systemData.GetODE2Coordinates_t(self._exu_current)
        if "ltg" not in idx:
            cpl, bh = self.model.coupling, self.model.bogie
            idx["ltg"] = np.asarray(mbs_.systemData.GetObjectLTGODE2(cpl.object_number), dtype=np.int64)
            idx["frame"] = np.asarray(mbs_.systemData.GetObjectLTGODE2(bh.frame_body), dtype=np.int64)
        return qs[idx["ltg"]], qds[idx["ltg"]], qs, qds

    def _states(self, q, qd, qs, qds) -> dict:
        """The structural states of the accepted state (copies; the kernel state the next step starts with)."""
        m, idx = self.model, self._idx
        nm, n_tr = m.wheelset.n_modes, m.track.n_modes
        o = [0, 6 + nm]  # element offsets of the two wheelsets: [rigid 6, modal nm] each
        return {
            "wheelset_coordinates": np.stack([q[k : k + 6] for k in o]) + self._ref_ws,
            "wheelset_velocities": np.stack([qd[k : k + 6] for k in o]),
            "wheelset_modal_coordinates": np.stack([q[k + 6 : k + 6 + nm] for k in o]),
            "wheelset_modal_velocities": np.stack([qd[k + 6 : k + 6 + nm] for k in o]),
            "bogie_coordinates": qs[idx["frame"]] + self._ref_frame,
            "bogie_velocities": qds[idx["frame"]],
            "track_modal_coordinates": np.array(q[-n_tr:]),
            "track_modal_velocities": np.array(qd[-n_tr:]),
            "coupling_kernel_state": m.coupling.wheel_state.copy(),
        }

    def _take(self, q, qd, rec) -> None:
        """The deferred record: the first force call of the step after the pending accepted one."""
        pending, self._pending = self._pending, None
        if pending is not None:
            self._store(pending[0], q, qd, rec, pending[1])

    def _store(self, t: float, q, qd, rec, states) -> None:
        """Check and append one accepted step (contact record ``rec`` at the element state q, qd)."""
        fault, m = self.fault, self.model
        if not (np.isfinite(q).all() and np.isfinite(qd).all()):
            fault["error"] = SimulationError(_fault_text("state", t, fault, self.slots, self.h, self.integrator))
            raise fault["error"]
        if not np.isfinite(rec).all():
            bad = [self.slots[i] for i in np.flatnonzero(~np.all(np.isfinite(rec), axis=1))]
            fault["error"] = SimulationError(_fault_text("contact", t, fault, self.slots, self.h, self.integrator, bad))
            raise fault["error"]
        fault["last"] = (t, rec.copy())
        self.writer.append(t, rec, states)
        step = self._step
        x = min(m.speed * t, m.length)
        if x - step["last_x"] >= 0.01 or x >= m.length:
            self._bar.update(x - step["last_x"])
            step["last_x"] = x

    def close(self, complete: bool = True, previous: dict | None = None) -> Run:
        """Close the run file (``complete``: the solve finished) with its wall and CPU time, the
        coupling's call count and the peak memory (added to those of ``previous``, the attributes of
        the run a resumed one continues), and return its :class:`railcorr.results.Run`."""
        import resource

        if self.run is not None:
            return self.run
        cpl = self.model.coupling
        cpl.take = None
        if self._pending is not None and complete:  # the last step's record: no force call followed it
            q, qd, _, _ = self._element_state(self.model.mbs)
            _, rec = cpl.evaluate(q, qd)
            self._take(q, qd, rec)
        self._pending = None
        self._bar.close()
        w = self.writer
        wall, cpu = time.perf_counter() - self.started[0], time.process_time() - self.started[1]
        if previous is not None:
            wall += float(previous.get("wall_time", 0.0))
            cpu += float(previous.get("cpu_time", 0.0))
        w.attrs["wall_time"] = wall
        w.attrs["cpu_time"] = cpu
        w.attrs["coupling_calls"] = int(self.model.coupling.calls) + int(
            previous.get("coupling_calls", 0) if previous else 0
        )
        w.attrs["peak_memory"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
        w.close(complete=complete)
        self.run = w.run(params=self.model.params, surfaces=self.model.surfaces)
        return self.run


#: default interval [s] of the stored structural states (track modal, wheelset, bogie): 1 kHz resolves the
#: vehicle's body and primary-suspension motion and lets an interrupted run resume with at most 1 ms
#: recomputed; the contact outputs (what the wear post-process reads) are stored at every step
STATE_INTERVAL = 1.0e-3


def _state_variables(track, nm: int, n_wheels: int, n_kernel_state: int) -> dict:
    from railcorr import results as RS

    return {
        "wheelset_coordinates": RS.StateVariable(
            ("wheelset_index", "rigid_coordinate"),
            (2, 6),
            "m, rad",
            "wheelset rigid node displacement (x, y, z) and Rxyz angles incl. reference",
            {"rigid_coordinate": np.array(["x", "y", "z", "rx", "ry", "rz"])},
        ),
        "wheelset_velocities": RS.StateVariable(
            ("wheelset_index", "rigid_coordinate"), (2, 6), "m/s, rad/s", "time derivatives of wheelset_coordinates"
        ),
        "wheelset_modal_coordinates": RS.StateVariable(
            ("wheelset_index", "wheelset_mode"), (2, nm), "1", "FFRF modal coordinates of the wheelsets"
        ),
        "wheelset_modal_velocities": RS.StateVariable(
            ("wheelset_index", "wheelset_mode"), (2, nm), "1/s", "FFRF modal velocities of the wheelsets"
        ),
        "bogie_coordinates": RS.StateVariable(
            ("rigid_coordinate",), (6,), "m, rad", "bogie frame position and Rxyz angles incl. reference"
        ),
        "bogie_velocities": RS.StateVariable(("rigid_coordinate",), (6,), "m/s, rad/s", "bogie frame velocities"),
        "track_modal_coordinates": RS.StateVariable(
            ("track_mode",),
            (track.n_modes,),
            "1",
            "track modal coordinates (low-rail block, then high)",
            {"track_mode": np.arange(track.n_modes)},
        ),
        "track_modal_velocities": RS.StateVariable(("track_mode",), (track.n_modes,), "1/s", "track modal velocities"),
        "coupling_kernel_state": RS.StateVariable(
            ("wheel", "kernel_state_entry"),
            (n_wheels, n_kernel_state),
            "mixed",
            "the contact kernel's memory between calls (models.contact_kernel: "
            "wheel_state), kept so that a resumed run continues exactly",
        ),
    }


def _contact_text(fault: dict, slots) -> str:
    """The contact of largest penetration at the last stored step, with its force and position."""
    if "last" not in fault:
        return "no step was stored"
    t_last, rec = fault["last"]
    from railcorr.models import contact_record as CR

    c = CR.as_dict(rec)
    i = int(np.argmax(c["penetration"]))
    sl = slots[i]
    return (
        f"last stored step t = {t_last:.6f} s, deepest contact: wheelset {sl.wheelset} on the {sl.side} rail, "
        f"patch {sl.patch} (penetration {1e3 * c['penetration'][i]:.4f} mm, normal force "
        f"{1e-3 * c['normal_force'][i]:.2f} kN at x = {c['contact_x'][i]:.4f} m)"
    )


def _fault_text(kind: str, t: float, fault: dict, slots, h: float, integrator: str, bad=(), detail: str = "") -> str:
    """One message for a fault of the time integration: when, which contact, what to change."""
    where = _contact_text(fault, slots)
    step = (
        f'reduce numerics.time_step (now {h:g} s) or set numerics.integrator = "DOPRI5" (adaptive step; '
        f"now {integrator!r})"
    )
    if kind == "state":
        head = f"the time integration diverged at t = {t:.6f} s (non-finite wheelset or track state)"
    elif kind == "contact":
        names = ", ".join(f"wheelset {sl.wheelset} {sl.side} patch {sl.patch}" for sl in bad)
        head = f"the contact element failed at t = {t:.6f} s: non-finite contact output at {names} with a finite state"
        step = (
            "check the irregularity (roughness.*, its amplitude against the contact patch) and "
            f"numerics.contact_element_size; or {step}"
        )
    else:
        head = f"the Exudyn time step failed at t = {t:.6f} s ({detail})"
    return f"simulate: {head}; {where}; {step}. The steps before were stored (the run is marked incomplete)."


def json_list(a) -> str:
    import json

    return json.dumps([float(v) for v in np.asarray(a).ravel()])
