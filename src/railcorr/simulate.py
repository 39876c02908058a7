"""One high-frequency vehicle-track dynamics run (paper sections 3 and 5): bogie with two flexible wheelsets
on the flexible FE track, coupled by the wheel-rail force element, stored as a run dataset (``results``).

``simulate(params, irregularity=..., contact="online" | "kpf", out=..., length=...)`` -> the stored run
(:class:`railcorr.results.Run`). The model is built by ``railcorr.model.build_model`` (also the entry
point of your own Exudyn solver scripts, ``studies/exudyn_passage.py``) and recorded by its
``RunRecorder``; this module checks the inputs and the output, resumes an interrupted run and solves.

Set-up
------
* Track: ``models.track.build_track`` (low rail on the track's -y side, high rail on +y as in
  ``contact.profiles``); modal coordinates in one ``NodeGenericODE2``.
* Alignment: ``curve = True`` (default) places the flexible track section on the circular arc of
  ``track_geometry.TrackAlignment`` (track x = 0 at arclength ``s_flex0`` = start of the arc + 5 m); the
  straight-track variant (``curve = False``, verification) uses a straight along global x. Exudyn's global
  frame is rotated so that the track heading is zero in the middle of the run: the primary suspension of
  ``models.bogie`` acts along the global axes, and with a heading within +-length/(2R) (+-0.06 rad for 14 m on
  R = 120 m) its axes stay within that angle of the track axes (stated simplification).
* Bogie: ``models.bogie.build_bogie`` (rigid frame, two FFRF wheelsets, non-linear primary suspension, secondary
  loads on the frame). On the curve the secondary loads come from the curving pre-process
  (``models.curving.run_curving``: table vs the frame's arclength, track-frame components rotated into the
  global frame at each arclength) and the wheelsets start at its steady lateral positions and angles of attack
  (the frame at their mean lateral position); ``curving=False`` uses the constant carbody-weight share of
  ``models.bogie`` plus the quasi-static centripetal reaction of that carbody mass (m V^2 / R outwards) and a
  centred start. The straight variant uses the constant carbody share. The bogie built in the straight frame
  is moved rigidly onto the alignment at the start (positions, orientations, velocities; body-frame angular
  velocities kept).
* Start: quasi-static (``coupling.static_settle``): wheelset heights/rolls and track modal coordinates such
  that the wheels carry the static wheel loads of ``models.bogie`` (to 1e-4, the leading wheelset's flange
  contact on the high rail included) and the track is in static equilibrium under them (the creep forces
  of the rolling start aside). The run's attribute ``static_settle_load_error`` holds each wheel's relative
  load error, printed when above 1e-3 (a wheel whose iteration ended off equilibrium); the vehicle's own
  start transient (its lateral dynamics into the curve) is over within ~0.2 s, inside the studies' run-in.
* Recording: every ``record_every`` steps the contact record of the accepted state (RK44: the next step's
  first force evaluation, which is at that state; other solvers: a re-evaluation in the PostStep function) is
  appended the contact outputs (what the wear post-process and the plots read)
  through ``results.RunWriter`` (chunked, compressed, flushed: an interrupted run keeps its data); the
  structural states (wheelset and frame coordinates and velocities, wheelset and track modal coordinates and
  velocities, the contact kernel's memory) every ``state_interval`` (default 1 ms): they are the complete
  state of the model, so ``simulate(..., resume=True)`` continues an interrupted run from its last stored state.
* Progress: tqdm bar in simulated distance [m] with ETA.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from railcorr.model import (  # noqa: F401  (re-exported: the names of railcorr.simulate before the split)
    BUILTIN_LAWS,
    INTEGRATORS,
    STATE_INTERVAL,
    Model,
    RunRecorder,
    SimulationError,
    _fault_text,
    _load_params,
    build_model,
    check_run_settings,
    json_list,
    law_description,
)

if TYPE_CHECKING:
    from railcorr.params import ParameterSet
    from railcorr.results import Run


#: run attributes that must agree for a run to be resumed (they define what is computed)
_RESUME_KEYS = (
    "contact_method",
    "integrator",
    "time_step",
    "speed",
    "curve",
    "length",
    "record_every",
    "state_every",
    "start_lateral",
    "fastsim_grid",
    "curving_preprocess",
)


def _last_state(out: Path, attrs: dict):
    """(time, step index, {state name: values}) of the last stored state of the incomplete run ``out``."""
    import h5py

    from railcorr import results as RS

    with h5py.File(out, "r") as f:
        if RS.STATE_TIME not in f:
            raise SimulationError(f"resume: {out} stores no states; it cannot be resumed (run it again)")
        ts = np.asarray(f[RS.STATE_TIME][()])
        t = np.asarray(f["time"][()])
        t_last = float(np.nanmax(t)) if np.any(np.isfinite(t)) else -np.inf
        ok = np.flatnonzero(np.isfinite(ts) & (ts <= t_last + 1e-12))
        if ok.size == 0:
            return None
        k = int(ok[-1])
        names = [
            n
            for n, d in f.items()
            if isinstance(d, h5py.Dataset)
            and d.dims
            and len(d.dims[0])
            and d.dims[0][0].name.lstrip("/") == RS.STATE_TIME
            and n != RS.STATE_TIME
        ]
        st = {n: np.asarray(f[n][k], float) for n in names}
    h = float(attrs["time_step"])
    return float(ts[k]), int(round(float(ts[k]) / h)), st


def simulate(
    params: ParameterSet | str | Path,
    irregularity=None,
    contact: str = "online",
    out: str | Path | None = None,
    length: float | None = None,
    curve: bool = True,
    integrator: str | None = None,
    time_step: float | None = None,
    record_every: int = 1,
    progress: bool = True,
    start_lateral=None,
    overwrite: bool = False,
    chunk_steps: int = 1000,
    curving=None,
    fastsim_grid: tuple[int, int] | None = None,
    state_interval: float = STATE_INTERVAL,
    resume: bool = False,
    tangential_law=None,
    normal_law=None,
) -> Run:
    """Run the bogie over ``length`` [m] (default ``curve.studied_length``) of the flexible track and store it.

    Parameters
    ----------
    params : ParameterSet, str or Path
        The parameter set, or its name / TOML path for ``railcorr.params.load``.
    irregularity, contact, length, curve, start_lateral, curving, fastsim_grid
        The model, as in :func:`railcorr.model.build_model` (irregularity: None = the parameters'
        roughness, "none", ``{side: RailSurface}`` or an (x, r) profile; contact: "online" | "kpf";
        curving: None/True = the curving pre-process gives the secondary loads and the start,
        False = the constant carbody load; fastsim_grid: FASTSIM (nx, ny) during the time
        integration, default ``numerics.dynamics_fastsim_nx/ny``, 20 x 20 in stockholm-c20: creep
        forces within 0.6 % of 80 x 80 for this case at half the cost of 40 x 40; the wear
        post-process uses ``numerics.fastsim_nx/ny`` on the stored data).
    out : str or Path, optional
        The run file (netCDF). Default: the results directory (``$RAILCORR_RESULTS`` or
        ``~/railcorr-results``), file ``run-<fingerprint>-<arguments>.nc`` (``railcorr.run_output``).
        The free disk space is checked against the run's estimated size before the model is built.
    integrator : {"RK44", "DOPRI5", "GeneralizedAlpha"}, optional
        Exudyn's time integration (default ``numerics.integrator``).
    time_step : float, optional
        Time step [s] (default ``numerics.time_step``; the maximum step for DOPRI5).
    record_every : int
        Store the contact outputs of every n-th step.
    progress : bool
        Progress bar in simulated distance, and the announcement of the output path and size.
    overwrite : bool
        Replace an existing run at ``out`` (default False: an existing run is an error).
    chunk_steps : int
        Steps per written chunk (an interrupted run keeps every completed chunk).
    state_interval : float
        Interval of the stored structural states [s] (default :data:`STATE_INTERVAL`; 0 = at every
        stored step; rounded to a whole number of stored steps).
    resume : bool
        If ``out`` is an interrupted run (``complete = 0``) of the same inputs, continue it from its
        last stored state (the steps after it are recomputed) instead of starting again (one that
        stored no state yet starts again from t = 0 in the same file); a complete run is returned as
        it is.
    tangential_law, normal_law : callable or (callable, parameters), optional
        The contact laws of the force element, None = FASTSIM and Hertz; else a function or a (function,
        parameters) pair with the signatures documented in ``railcorr.contact.laws`` (numba-compiled or
        plain Python, e.g. ``railcorr.contact.polach(...)``). ``railcorr.contact.fastsim_law`` passed
        explicitly gives the default run. Their names and parameters are the run's attribute
        ``contact_laws``; other laws than the built-ins give another default run path.

    Returns
    -------
    Run
        The :class:`railcorr.results.Run` of the stored dataset (``run.path``, ``run.dataset``,
        ``run.params``, ``run.surfaces``; ``results.open_run(path)`` gives the same for a stored
        file). Rail surfaces built here (irregularity from the parameters or an (x, r) profile) or
        passed in are stored next to the run as ``<run>.rail_<side>.npz`` and named in its attributes.

    Raises
    ------
    SimulationError
        An input outside its range (named, before any work), a resume of a run of other inputs, or a
        fault of the time integration (time, contact and the parameter to change; the steps before
        are stored and the run is marked incomplete).
    """
    from railcorr import results as RS
    from railcorr.models import coupling as CP

    p = _load_params(params)
    if contact not in CP.CONTACT_METHODS:
        raise SimulationError(f"contact must be one of {CP.CONTACT_METHODS}, got {contact!r}")
    integrator, h, record_every, state_every = check_run_settings(
        p, integrator, time_step, record_every, state_interval
    )
    arguments = dict(
        length=length,
        contact=contact,
        curve=curve,
        integrator=integrator,
        time_step=h,
        record_every=record_every,
        irregularity=irregularity if irregularity is None or isinstance(irregularity, str) else "given",
        start_lateral=start_lateral,
        fastsim_grid=fastsim_grid,
    )
    laws = law_description(normal_law, tangential_law)
    if laws:
        arguments["contact_laws"] = laws  # other laws, another default run path (the built-ins keep theirs)
    previous = None
    if resume:
        candidate = _out_path(p, out, arguments)
        if candidate.exists():
            prev_attrs = RS.run_attrs(candidate)
            if int(prev_attrs.get("complete", 0)) == 1:
                return RS.open_run(candidate)
            previous, out = prev_attrs, candidate
    if previous is None:
        out = _run_output(p, out, overwrite, progress, **arguments)
    m = build_model(
        p, irregularity, contact, length, curve, start_lateral, curving, fastsim_grid, normal_law, tangential_law
    )
    attrs = m.run_attributes(integrator, h, record_every, state_every)
    settle = np.abs(np.asarray(m.static_settle_load_error, float))
    if progress and settle.size and settle.max() > 1e-3:
        print(
            f"note: the quasi-static start leaves a wheel-load error of {100 * settle.max():.2f} % (wheel "
            f"{int(settle.argmax())} in wheelset-major, low/high order): a start transient, excluded by the run-in"
        )
    resume_at = None
    if previous is not None:
        _check_resumable(out, previous, p, attrs)
        resume_at = _last_state(out, previous)
    # the rail surfaces of the run (built here or passed in) are stored next to it and named in its
    # attributes (results: rail_surface_<side>), so that the stored run is complete on its own
    m.save_surfaces(out, attrs, keep_existing=resume_at is not None)
    step0 = 0  # post-step calls before the start (Exudyn calls it at the start time too: step 1 is t = 0)
    if resume_at is not None:
        t_s, step0, st = resume_at
        _set_start_state(m, st)
        writer = RS.RunWriter.resume(out, t_s, chunk_steps=chunk_steps)
        writer.attrs["resumed_at"] = json_list(json.loads(previous.get("resumed_at", "[]")) + [t_s])
    else:
        # a new run; or, resuming, an interrupted run of these same inputs that stored no state yet (stopped
        # within its first state interval): nothing to continue from, so it starts again at t = 0 in its file
        t_s = 0.0
        writer = m.writer(out, attrs, chunk_steps=chunk_steps, overwrite=overwrite or previous is not None)
    # RK44 (without end-of-step accelerations, simulation_settings): the record of an accepted step is the
    # next step's first force evaluation, at the same state (RunRecorder: no extra kernel call per step)
    recorder = RunRecorder(
        m,
        writer,
        h,
        integrator,
        record_every,
        state_every,
        step0=step0,
        t_start=t_s,
        progress=progress,
        defer=integrator == "RK44",
    )
    m.mbs.SetPostStepUserFunction(recorder.post_step)
    m.mbs.Assemble()
    ss = m.simulation_settings(h, integrator, start_time=t_s, first_step=step0)
    ok = False
    recorder.started = (time.perf_counter(), time.process_time())
    try:
        ok = _solve_dynamic(m.mbs, ss, m.solver_type(integrator), recorder.fault, recorder.slots, h, integrator)
    finally:
        recorder.close(complete=ok, previous=previous)
    return recorder.run


def _check_resumable(out: Path, previous: dict, p, attrs: dict) -> None:
    """Raise a :class:`SimulationError` unless the interrupted run ``out`` (attributes ``previous``) was
    computed with the parameters ``p`` and the run attributes ``attrs`` of :data:`_RESUME_KEYS`."""
    if str(previous.get("parameters")) != p.to_toml():
        raise SimulationError(
            f"resume: {out} was computed with other parameters; use another out or resume=False to start again"
        )
    if str(previous.get("contact_laws", BUILTIN_LAWS)) != attrs["contact_laws"]:
        raise SimulationError(
            f"resume: {out} was computed with the contact laws {previous.get('contact_laws')!r}, "
            f"not {attrs['contact_laws']!r}; use another out or resume=False to start again"
        )
    for key in _RESUME_KEYS:
        a, b = previous.get(key), attrs[key]
        if a is None:
            same = False
        elif key in ("start_lateral", "fastsim_grid"):
            same = np.allclose(json.loads(a), json.loads(b), rtol=1e-12, atol=0.0)
        elif isinstance(b, str):
            same = str(a) == b
        else:
            same = bool(np.isclose(float(a), float(b), rtol=1e-12, atol=0.0))
        if not same:
            raise SimulationError(
                f"resume: {out} differs in {key} ({a!r} stored, {b!r} now); use another out "
                "or resume=False to start again"
            )


def _solve_dynamic(mbs, ss, solver, fault: dict, slots, h: float, integrator: str) -> bool:
    """``exudyn.SolveDynamic``; a fault (an error of the recording step, an exception of Exudyn or of a user
    function, a solver that gives up) becomes one ``SimulationError`` naming the time, the contact and the
    parameter to change."""
    import exudyn as exu

    try:
        ok = exu.SolveDynamic(mbs, ss, solverType=solver)
    except Exception as exc:  # Exudyn wraps errors of user functions (also ours) in its own exception
        if "error" in fault:
            raise fault["error"] from None
        detail = next(
            (ln.strip() for ln in str(exc).splitlines() if ln.strip() and not ln.startswith("Error in")),
            type(exc).__name__,
        )
        t = float(mbs.systemData.GetTime(exu.ConfigurationType.Current))
        raise SimulationError(_fault_text("exudyn", t, fault, slots, h, integrator, detail=detail[:200])) from None
    if ok is False:
        t = float(mbs.systemData.GetTime(exu.ConfigurationType.Current))
        raise SimulationError(
            _fault_text("exudyn", t, fault, slots, h, integrator, detail="the solver reported failure")
        )
    return True


def _run_output(p, out, overwrite: bool, announce: bool, **arguments) -> Path:
    """The run's path (``railcorr.run_output``: results directory by default, no overwrite unless asked, free
    disk space for the estimated size), checked before any model is built."""
    from railcorr.params.resource_estimate import run_output_bytes
    from railcorr.run_output import prepare_run_output

    out = _out_path(p, out, arguments)
    length = float(p.curve.studied_length if arguments["length"] is None else arguments["length"])
    size = run_output_bytes(p.to_dict(values_only=True), length, arguments["time_step"], arguments["record_every"])
    return prepare_run_output(
        out,
        overwrite=overwrite,
        estimated_bytes=size,
        announce=announce,
        side_files=(f"{out.name}.rail_low.npz", f"{out.name}.rail_high.npz"),
    )


def _out_path(p, out, arguments: dict) -> Path:
    """``out``, or the default run path of these arguments (``railcorr.run_output.default_run_path``)."""
    from railcorr.run_output import default_run_path

    if out is None:
        args = {k: (np.asarray(v).tolist() if isinstance(v, np.ndarray) else v) for k, v in arguments.items()}
        out = default_run_path(p.fingerprint(), args)
    return Path(out)


def _set_start_state(m: Model, st: dict) -> None:
    """Initial coordinates and velocities of every node of the model ``m`` (and the contact kernel's memory)
    from a stored state (names of ``railcorr.model._state_variables``): the restart of a resumed run."""
    mbs, cpl, bh = m.mbs, m.coupling, m.bogie

    def put(node, q, qd, generic):
        mbs.SetNodeParameter(node, "initialCoordinates", np.asarray(q, float).tolist())
        mbs.SetNodeParameter(
            node, "initialCoordinates_t" if generic else "initialVelocities", np.asarray(qd, float).tolist()
        )

    ref_frame = np.asarray(mbs.GetNodeParameter(bh.frame_node, "referenceCoordinates"), float)
    put(bh.frame_node, st["bogie_coordinates"] - ref_frame, st["bogie_velocities"], False)
    for i, hh in enumerate(bh.wheelsets):
        ref_ws = np.asarray(mbs.GetNodeParameter(hh.node_rigid, "referenceCoordinates"), float)
        put(hh.node_rigid, st["wheelset_coordinates"][i] - ref_ws, st["wheelset_velocities"][i], False)
        put(hh.node_modal, st["wheelset_modal_coordinates"][i], st["wheelset_modal_velocities"][i], True)
    put(cpl.node_numbers[-1], st["track_modal_coordinates"], st["track_modal_velocities"], True)
    cpl.wheel_state[...] = st["coupling_kernel_state"]
