"""The quasi-static start (models/coupling.py::static_settle) on the default 120 m curve.

The leading wheelset's high wheel runs in flange contact there: its load-height curve is steep (77 kN to
700 kN within 0.3 mm) and the flange's lateral load moves the rail by ~5 mm, so the former secant settle
cycled (its load error +24 % in this build, -56 % in a 0.6 m run, 43x in one at 10 km/h). References independent of the
settle's own bookkeeping: the contact kernel re-evaluated at the model's initial state (the node initial
coordinates Exudyn starts from) for the wheel loads, and the track's static equilibrium
omega^2 q_track = Q(contact forces) for the track pre-load.
"""

from __future__ import annotations

import numpy as np
import pytest

from railcorr.model import build_model
from railcorr.models import contact_record as CR


@pytest.fixture(scope="module")
def model():
    return build_model("stockholm-c20", length=1.0)  # the default curve case (25 km/h), 1 m of track


def _initial_state(m):
    mbs, cpl = m.mbs, m.coupling

    def init(n, key):
        return np.asarray(mbs.GetNodeParameter(n, key), float)

    q = np.concatenate([init(n, "initialCoordinates") for n in cpl.node_numbers])
    qd = np.concatenate(
        [
            init(n, "initialCoordinates_t" if "GenericODE2" in mbs.GetNode(n)["nodeType"] else "initialVelocities")
            for n in cpl.node_numbers
        ]
    )
    return q, qd


def test_every_wheel_carries_its_static_load(model):
    m = model
    cpl = m.coupling
    q, qd = _initial_state(m)
    saved = cpl.wheel_state.copy()
    cpl.wheel_state[:, 4:6] = -1.0  # full lateral scan
    _, rec = cpl.evaluate(q, qd)
    cpl.wheel_state[...] = saved
    N, ang = rec[:, CR.INDEX["normal_force"]], rec[:, CR.INDEX["contact_angle"]]
    F = np.zeros((2, 2))
    for r, (iw, side, _p) in enumerate(cpl.slots):
        F[iw, 1 if side == "high" else 0] += N[r] * np.cos(ang[r])
    # the case under test: the leading high wheel (slots 2, 3) has a flange patch (contact angle above
    # 0.6 rad; S1002 on BV50 1:40: the tread's and the flange root's stay below 0.5 rad)
    assert np.max(ang[2:4] * (N[2:4] > 0)) > 0.6
    # every wheel at its target: the settle stops at 1e-4 of the load (its tolerance; the load is
    # continuous in the wheel's height near every root here, so the tolerance is reached), and the run
    # attribute is the same relative error
    err = F / np.asarray(m.loads, float) - 1.0
    assert np.max(np.abs(err)) < 1e-4
    np.testing.assert_allclose(np.ravel(m.static_settle_load_error), err.ravel(), atol=1e-9)


def test_track_in_static_equilibrium_under_the_settled_contacts(model):
    """omega^2 q_track against the contact's generalised forces on the track modes, without the creep forces
    (qd = 0: no creepage): the settle solves each wheel's lateral load on its rail to 1e-3 of its vertical
    load and the vertical loads to 1e-4, so the residual is ~1e-3 of the forces (lateral and vertical
    loads are of one order at the flange, Fl / Fv = 0.89)."""
    m = model
    cpl, track = m.coupling, m.track
    q, qd = _initial_state(m)
    o_t = int(cpl.data.track.rail_offset[0]) - track.modal_slice("low").start
    sl = slice(o_t, o_t + track.n_modes)
    saved = cpl.wheel_state.copy()
    cpl.wheel_state[:, 4:6] = -1.0
    f, _ = cpl.evaluate(q, np.zeros_like(qd))
    cpl.wheel_state[...] = saved
    residual = f[sl] - track.omega**2 * q[sl]
    assert np.linalg.norm(residual) < 1e-3 * np.linalg.norm(f[sl])
