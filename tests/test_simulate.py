"""railcorr.simulate: bogie (two flexible wheelsets) on the flexible track -> stored run dataset.

Short runs (a few cm): the dataset follows the results schema, the run starts in static equilibrium
(wheel loads = the bogie's static wheel loads within 1 %), no NaN; the KPF contact method runs too.
"""

from __future__ import annotations

import json
import shutil

import exudyn  # noqa: E402,F401  (a pinned dependency: a broken install must fail, not skip)
import numpy as np
import pytest

from railcorr.results import REQUIRED_CONTACT_VARIABLES, open_run  # noqa: E402
from railcorr.simulate import SimulationError, simulate  # noqa: E402


def _wheel_loads(ds):
    Nz = (ds.normal_force * np.cos(ds.contact_angle)).values  # (time, contact)
    w = ds.wheelset.values
    s = ds.side.values
    return np.array([[Nz[:, (w == iw) & (s == side)].sum(axis=1) for side in ("low", "high")] for iw in (0, 1)])


def _run_interrupted_after(appends: int, out, kw: dict, monkeypatch) -> None:
    """Run ``simulate`` into ``out`` and interrupt it by an exception after ``appends`` record appends
    (the run file is left as an interrupted run leaves it)."""
    from railcorr import results as RS

    append, calls = RS.RunWriter.append, {"n": 0}

    def interrupted(self, *a, **k):
        calls["n"] += 1
        if calls["n"] > appends:
            raise RuntimeError("test: interrupted")
        return append(self, *a, **k)

    monkeypatch.setattr(RS.RunWriter, "append", interrupted)
    with pytest.raises(Exception, match="interrupted"):
        simulate("stockholm-c20", out=out, **kw)
    monkeypatch.setattr(RS.RunWriter, "append", append)


def test_straight_run_static_equilibrium_and_schema(tmp_path):
    path = simulate(
        "stockholm-c20", irregularity="none", out=tmp_path / "run.nc", length=0.03, curve=False, progress=False
    )
    ds = open_run(path).dataset
    assert ds.attrs["complete"] == 1 and "parameters" in ds.attrs and "railcorr_version" in ds.attrs
    for name in REQUIRED_CONTACT_VARIABLES:
        assert name in ds and np.all(np.isfinite(ds[name].values))
    for name in ("wheelset_coordinates", "wheelset_velocities", "track_modal_coordinates", "bogie_coordinates"):
        assert name in ds
    Q = np.array(eval(ds.attrs["static_wheel_loads"])).reshape(2, 2)
    loads = _wheel_loads(ds)  # (wheelset, side, time)
    n_1ms = int(round(1e-3 / float(ds.attrs["time_step"])))  # the first millisecond of the start
    assert np.max(np.abs(loads[:, :, :n_1ms] / Q[:, :, None] - 1.0)) < 0.01
    # the quasi-static start: on straight track every wheel has one contact and the settle converges to its
    # tolerance (1e-4 of the load); the stored error is that of the first recorded step (the settled state),
    # to the float32 storage of the forces (~1e-7)
    err = np.array(eval(ds.attrs["static_settle_load_error"])).reshape(2, 2)
    assert np.max(np.abs(err)) < 1e-4
    np.testing.assert_allclose(loads[:, :, 0] / Q - 1.0, err, atol=1e-6)
    # and the model's static loads are the axle load of the parameter set (12.5 t, paper 3.2) per
    # axle, each wheel within 1 % of half of it (the gear-disc offset splits them by ~0.8 %)
    from railcorr.params import load

    p = load("stockholm-c20")
    q_nom = p.vehicle.axle_load * p.operation.gravity / 2
    np.testing.assert_allclose(Q.sum(axis=1), 2 * q_nom, rtol=2e-3)
    np.testing.assert_allclose(loads[:, :, :n_1ms].mean(axis=2), q_nom, rtol=0.012)
    assert ds.sizes["time"] == pytest.approx(0.03 / ds.attrs["speed"] / ds.attrs["time_step"], abs=2)


def test_kpf_run(tmp_path):
    path = simulate(
        "stockholm-c20",
        irregularity="none",
        contact="kpf",
        out=tmp_path / "kpf.nc",
        length=0.01,
        curve=False,
        progress=False,
    )
    ds = open_run(path).dataset
    assert ds.attrs["contact_method"] == "kpf"
    assert np.all(np.isfinite(ds.normal_force.values))
    Q = np.array(eval(ds.attrs["static_wheel_loads"])).reshape(2, 2)
    loads = _wheel_loads(ds)
    assert np.max(np.abs(loads[:, :, :20] / Q[:, :, None] - 1.0)) < 0.01
    # KPF: the contact sits below the wheel centre (no geometric shift)
    assert np.all(np.abs(ds.contact_x_wheel.values) < 1e-12)


def test_bad_input():
    with pytest.raises(SimulationError, match="contact"):
        simulate("stockholm-c20", contact="hertz", length=0.01)
    with pytest.raises(SimulationError, match="length"):
        simulate("stockholm-c20", length=100.0)


@pytest.mark.slow
def test_curve_run(tmp_path):
    path = simulate("stockholm-c20", out=tmp_path / "curve.nc", length=0.2, progress=False)
    ds = open_run(path).dataset
    assert ds.attrs["complete"] == 1 and np.all(np.isfinite(ds.normal_force.values))
    # on the curve the start's wheel-load error is stored (the settle's convergence there, the leading high
    # wheel in flange contact: tests/test_static_settle.py); it is that of the first recorded step
    Q = np.array(eval(ds.attrs["static_wheel_loads"])).reshape(2, 2)
    err = np.array(eval(ds.attrs["static_settle_load_error"])).reshape(2, 2)
    np.testing.assert_allclose(_wheel_loads(ds)[:, :, 0] / Q - 1.0, err, atol=1e-6)


def _track_state(ds):
    """(lateral displacement [m], angle of attack [rad]) of both wheelsets vs time, track frame."""
    import json

    import exudyn.utilities as eu

    from railcorr.models.track_geometry import project_kernel

    seg = np.asarray(json.loads(ds.attrs["alignment_segments"]))
    s_end = float(ds.attrs["alignment_end"])
    wc = ds.wheelset_coordinates.values
    out = np.zeros((wc.shape[0], 2, 2))
    for k in range(wc.shape[0]):
        for i in range(2):
            x, y, z = wc[k, i, :3]
            s0 = float(ds.attrs["track_s0"]) + float(ds.attrs["bogie_start_x"])
            s, yt, zt, psi, kap, phi, w, ok = project_kernel(x, y, z, s0, seg, s_end)
            assert ok
            a = eu.RotXYZ2RotationMatrix(wc[k, i, 3:]) @ np.array([0.0, 0.0, 1.0])
            ax_t = np.cos(psi) * a[0] + np.sin(psi) * a[1]
            ay_t = -np.sin(psi) * a[0] + np.cos(psi) * a[1]
            out[k, i] = yt, np.arctan2(-ax_t, ay_t)
    return out[..., 0], out[..., 1]


@pytest.mark.slow
def test_curving_steady_state_vs_preprocess(tmp_path):
    """Curve run started from the curving pre-process (rigid track, KPF contact): after 2 m the wheelsets'
    lateral positions and angles of attack stay near the pre-process's steady values. Expected differences:
    the flexible track (the flanging leading wheelset follows the high rail's elastic lateral displacement,
    ~3 mm under the guiding force) and the online vs KPF contact geometry."""
    import railcorr.params as P
    from railcorr.models.curving import run_curving

    p = P.load("stockholm-c20")
    cres = run_curving(p)
    path = simulate(p, out=tmp_path / "curve.nc", length=2.0, progress=False, curving=cres, record_every=10)
    ds = open_run(path).dataset
    lat, aoa = _track_state(ds)
    n = lat.shape[0]
    last = slice(int(0.75 * n), n)
    st = cres.steady
    # elastic lateral displacement of the rails at the contacts of each wheelset (slot-weighted by N), the
    # difference the rigid-track pre-process cannot have: the wheelset follows the rails outwards
    N = ds.normal_force.values[last]
    u = ds.rail_displacement_lateral.values[last]
    w, side = ds.wheelset.values, ds.side.values
    for i in range(2):
        y_ref = float(st["lateral_displacement"].values[i])
        a_ref = float(st["angle_of_attack"].values[i])
        sel = (w == i) & (side == "high")
        u_hi = float((N[:, sel] * u[:, sel]).sum() / max(N[:, sel].sum(), 1e-9))
        sel = (w == i) & (side == "low")
        u_lo = float((N[:, sel] * u[:, sel]).sum() / max(N[:, sel].sum(), 1e-9))
        dy = lat[last, i].mean() - y_ref
        print(
            f"wheelset {i}: lateral {lat[last, i].mean() * 1e3:.2f} mm (pre-process {y_ref * 1e3:.2f}; rail lateral "
            f"displacement high {u_hi * 1e3:.2f}, low {u_lo * 1e3:.2f} mm), angle of attack "
            f"{aoa[last, i].mean() * 1e3:.2f} mrad (pre-process {a_ref * 1e3:.2f})"
        )
        if i == 0:
            # leading wheelset in flange contact with the high rail: it follows the rail's elastic outward
            # displacement (measured: shift 3.6 mm, rail 2.7 mm)
            assert dy == pytest.approx(u_hi, abs=1.5e-3)
        else:
            # trailing wheelset on the treads, placed by the creep forces: no rail deflection to follow;
            # differences from the online vs KPF geometry and the elastic track (measured: +0.6 mm)
            assert abs(dy) < 2e-3
        assert aoa[last, i].mean() == pytest.approx(a_ref, abs=2e-3)  # measured +1.2 mrad both


def test_cli_simulate(tmp_path):
    from typer.testing import CliRunner

    from railcorr.cli import app

    out = tmp_path / "cli.nc"
    res = CliRunner().invoke(
        app,
        [
            "simulate",
            "stockholm-c20",
            "--out",
            str(out),
            "--length",
            "0.005",
            "--straight",
            "--irregularity",
            "none",
            "--no-progress",
        ],
    )
    assert res.exit_code == 0, res.output
    assert out.exists() and str(out) in res.output
    ds = open_run(out).dataset
    assert ds.attrs["complete"] == 1
    bad = CliRunner().invoke(app, ["simulate", "stockholm-c20", "--contact", "magic"])
    assert bad.exit_code == 2 and "contact" in bad.output


def test_surfaces_built_by_the_run_are_stored_for_the_postprocess(tmp_path):
    """An (x, r) irregularity becomes a rail surface that the run stores and names, so that
    railcorr.wear finds it without --surface; its heights are the given profile."""
    from railcorr.contact.rail_surface import RailSurface
    from railcorr.results import run_attrs

    x = np.linspace(0.0, 0.5, 501)
    r = 2e-6 * np.sin(2 * np.pi * x / 0.05)
    path = simulate(
        "stockholm-c20", irregularity=(x, r), out=tmp_path / "irr.nc", length=0.005, curve=False, progress=False
    )
    a = run_attrs(path)
    name = a["rail_surface_low"]  # stockholm-c20: roughness on the low rail
    surf = RailSurface.load(tmp_path / name)
    xq = np.array([0.1234, 0.3])
    np.testing.assert_allclose(surf.height(xq, np.zeros(2)), 2e-6 * np.sin(2 * np.pi * xq / 0.05), atol=2e-9)
    assert "rail_surface_high" not in a


def test_simulate_returns_the_run_with_its_surfaces_stored(tmp_path):
    """simulate returns a Run: its parameter object, its start state as stored, and the rail surface
    passed in as a dict stored next to the run (the stored run is complete on its own)."""
    from railcorr import params
    from railcorr.contact.rail_surface import RailSurface
    from railcorr.results import Run, open_run

    p = params.load("stockholm-c20")
    surf = RailSurface.from_params(p)
    surf.set_from_function(lambda x, y: 3e-6 * np.sin(2 * np.pi * x / 0.05) + 0.0 * y)
    run = simulate(p, irregularity={"low": surf}, out=tmp_path / "dict.nc", length=0.005, curve=False, progress=False)
    assert isinstance(run, Run) and run.params is p and run.surfaces["low"] is surf
    assert run.simulator == "dynamics" and run.length == pytest.approx(0.005)
    a = run.attrs
    assert run.start.bogie_x == a["bogie_start_x"] and list(run.start.lateral) == [0.0, 0.0]
    half = 0.5 * p.vehicle.axle_distance
    assert run.wheel_travel("trailing_low") == pytest.approx(
        (a["bogie_start_x"] - half, a["bogie_start_x"] - half + 0.005)
    )
    stored = open_run(run.path).surfaces
    assert set(stored) == {"low"}
    xq = np.array([5.0, 12.3456])
    np.testing.assert_allclose(stored["low"].height(xq, np.zeros(2)), surf.height(xq, np.zeros(2)), atol=0)


def test_states_at_an_interval_and_resume_from_the_last_state(tmp_path, monkeypatch):
    """The structural states are stored every state_interval and hold the whole model state: a run
    interrupted after 150 steps and resumed from its last stored state gives the same contact
    outputs as the uninterrupted run (the RK44 step only depends on the state; the resumed run's step
    differs from the original by rounding, so values agree to the storage precision, not bit for bit)."""

    kw = dict(irregularity="none", length=0.08, curve=False, progress=False, state_interval=2e-4, chunk_steps=50)
    full = open_run(simulate("stockholm-c20", out=tmp_path / "full.nc", **kw)).dataset
    n, every = full.sizes["time"], int(full.attrs["state_every"])
    assert every == round(2e-4 / full.attrs["time_step"])
    assert full.sizes["state_time"] == n // every
    np.testing.assert_allclose(full["state_time"].values, full["time"].values[every - 1 :: every])

    _run_interrupted_after(150, tmp_path / "cut.nc", kw, monkeypatch)
    cut = open_run(tmp_path / "cut.nc").dataset
    assert cut.attrs["complete"] == 0 and cut.sizes["time"] == 150
    shutil.copy(tmp_path / "cut.nc", tmp_path / "cut2.nc")
    path = simulate("stockholm-c20", out=tmp_path / "cut.nc", resume=True, **kw).path
    res = open_run(path).dataset
    assert res.attrs["complete"] == 1 and res.sizes["time"] == n
    assert json.loads(res.attrs["resumed_at"]) == pytest.approx([full["time"].values[150 - 150 % every - 1]])
    np.testing.assert_allclose(res["time"].values, full["time"].values, rtol=0, atol=1e-12)
    for name in ("normal_force", "lateral_creep_force", "longitudinal_creepage", "contact_x"):
        # equal to the storage precision (float32: a value next to a rounding boundary may flip one ulp)
        np.testing.assert_allclose(
            res[name].values, full[name].values, rtol=2.4e-7, atol=1e-9 * np.abs(full[name].values).max()
        )
    # a complete run is returned as it is; a run of other inputs is not continued
    assert simulate("stockholm-c20", out=path, resume=True, **kw).path == path
    with pytest.raises(SimulationError, match="resume: .* differs in length"):
        simulate("stockholm-c20", out=tmp_path / "cut2.nc", resume=True, **(kw | {"length": 0.05}))


def test_resume_of_a_run_stopped_before_its_first_state_starts_again(tmp_path, monkeypatch):
    """A run killed within its first state interval holds steps but no state to continue from: resume starts
    it again from t = 0 in the same file (it used to fail with 'RunWriter: ... exists'), and the result is
    the uninterrupted run's (the same steps from the same initial state, bit for bit)."""

    kw = dict(irregularity="none", length=0.01, curve=False, progress=False, state_interval=1e-3, chunk_steps=10)
    full = open_run(simulate("stockholm-c20", out=tmp_path / "full.nc", **kw)).dataset
    _run_interrupted_after(20, tmp_path / "cut.nc", kw, monkeypatch)
    cut = open_run(tmp_path / "cut.nc").dataset
    assert cut.attrs["complete"] == 0 and cut.sizes["time"] == 20 and cut.sizes["state_time"] == 0
    res = open_run(simulate("stockholm-c20", out=tmp_path / "cut.nc", resume=True, **kw)).dataset
    assert res.attrs["complete"] == 1 and "resumed_at" not in res.attrs
    assert res.sizes["time"] == full.sizes["time"] > 20
    for name in ("time", "normal_force", "lateral_creep_force", "contact_x"):
        np.testing.assert_array_equal(res[name].values, full[name].values)


def test_the_stored_wheel_pose_reproduces_the_contact_by_re_detection(tmp_path):
    """Every step stores the wheel pose and the rail cross-section displacement the kernel's detection
    used: contact.detection.detect on them (the wear post-process's geometry="detection") finds the same
    contact point and penetration as the kernel (tolerances of the kernel-vs-detection test in
    test_coupling.py: 0.3 mm laterally, 2 % penetration)."""
    from railcorr.contact.detection import WheelPose, default_grid, detect
    from railcorr.wear import DetectionGeometry

    run = open_run(
        simulate(
            "stockholm-c20", irregularity="none", out=tmp_path / "pose.nc", length=0.01, curve=False, progress=False
        )
    )
    ds = run.dataset
    geo = DetectionGeometry.from_run(run)  # a straight run: no gauge widening
    side_of = {"left": "low", "right": "high"}
    checked = 0
    for k in (0, ds.sizes["time"] // 2, ds.sizes["time"] - 1):
        for j in range(ds.sizes["contact"]):
            if ds.in_contact.values[k, j] < 0.5:
                continue
            side = str(ds.side.values[j])
            side = side_of.get(side, side)
            v = {n: float(ds[n].values[k, j]) for n in ds.data_vars if ds[n].dims == ("time", "contact")}
            pose = WheelPose(
                side,
                [v["wheel_centre_x"], v["wheel_centre_y"], v["wheel_centre_z"]],
                [v["wheel_axle_x"], v["wheel_axle_y"], v["wheel_axle_z"]],
            )
            res = detect(
                geo.wheel_profile,
                pose,
                geo.rails[side],
                default_grid(geo.rails[side]),
                rail_displacement=(v["rail_section_lateral"], v["rail_section_vertical"], v["rail_section_roll"]),
            )
            best = min(res.patches, key=lambda pt: abs(pt.contact_y_rail - v["contact_y_rail"]))
            assert best.contact_y_rail == pytest.approx(v["contact_y_rail"], abs=3e-4)
            assert best.h_max == pytest.approx(v["penetration"], rel=0.02)
            assert v["wheel_centre_x"] + best.x == pytest.approx(v["contact_x"], abs=3e-4)
            checked += 1
    assert checked >= 6


def test_resource_estimate_uses_the_runs_state_interval():
    """The resource estimate (``railcorr.params``, below the model layer) keeps its own copy of the default
    state interval: it must be the one the runs use."""
    from railcorr.model import STATE_INTERVAL
    from railcorr.params import resource_estimate as RE

    assert RE.STATE_INTERVAL == STATE_INTERVAL
