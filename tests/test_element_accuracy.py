"""Issue 12's "accuracy that must not move": the rebuilt contact element against the code before it.

Reference: ``benchmarks/data/passage2m_ef54648.npz``, the forces of a 2 m passage of the coupled dynamics
(stockholm-c20 on the curve, broadband roughness on the low rail, online detection) computed by the code
before issue 12 (main at ef54648: RK44 at 1e-5 s); ``benchmarks/reference_passage.py`` made it and compares.

The criterion is the issue's: contact forces' RMS difference <= 1 % of the mean normal force, here per wheel
(the forces of a wheel's tread and flange slots summed) and with the same in-contact pattern. It holds after
the start transient: the reference run started from a static settle of the leading wheelset's two-point
(tread + flange) contact on the high rail that did not converge in its iterations and landed elsewhere for
any round-off-level change of the model (the settle converges since; the reference's start is still that one), and
that difference decays with the vehicle's lateral dynamics
(measured 2026-12-17: leading high wheel normal force 2.5 % from 10 ms on, 0.7 % from 0.1 s on, 0.016 %
from 0.2 s on; at the element's time step 1e-5 s the same to 0.3 % points, so it is not the time step).
The comparison starts at 0.2 s (1.39 m at 25 km/h), inside the studies' 1.6 m run-in, which the wear
post-process never sees.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "benchmarks" / "data" / "passage2m_ef54648.npz"
#: start of the comparison [s]: after the start transient, before the end of the studies' run-in
T_MIN = 0.2


@pytest.mark.slow
def test_rebuilt_element_reproduces_the_forces_of_the_code_before_it(tmp_path):
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        import reference_passage as rp
    finally:
        sys.path.pop(0)
    rp.passage(tmp_path / "new.npz", tmp_path, length=2.0)
    res = rp.compare(REFERENCE, tmp_path / "reference_passage.nc", t_min=T_MIN)
    assert res["compared_steps"] > 4000 and res["in_contact_mismatch_steps"] == 0
    for force in rp.FORCES:
        worst = max(res[force + "_per_wheel"])
        assert worst <= 0.01, (
            f"{force}: RMS difference {100 * worst:.3f} % of the mean normal force (wheels {res['wheels']})"
        )
