"""Bad values are caught before work starts: the parameter fuzz (tests/param_fuzz.py) and the resource
estimates and geometric rules of railcorr.params (resource_estimate, consistency, model_limits).

The fuzz runs in a child process whose address space is limited (RLIMIT_AS), with the memory limit of
the parameter check set below it: an estimate that misses a giant allocation then fails with a
MemoryError in a builder (a defect) instead of swapping the machine.
"""

import json
import os
import resource
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from railcorr import params
from railcorr.params import resource_estimate as RE

FUZZ = Path(__file__).with_name("param_fuzz.py")
ADDRESS_SPACE = 8 * 1024**3  # child's RLIMIT_AS (Python, numba and the builders need ~2-3 GiB virtual)
MEMORY_LIMIT = "4G"  # RAILCORR_MEMORY_LIMIT of the child: accepted sets fit in its address space


def _limit_address_space():
    resource.setrlimit(resource.RLIMIT_AS, (ADDRESS_SPACE, ADDRESS_SPACE))


def _fuzz(tmp_path, n_edits: int, seed: int, *extra: str) -> dict:
    out = tmp_path / f"fuzz-{seed}.json"
    env = dict(os.environ, RAILCORR_MEMORY_LIMIT=MEMORY_LIMIT, RAILCORR_CACHE=str(tmp_path / "cache"))
    r = subprocess.run(
        [sys.executable, str(FUZZ), str(n_edits), str(seed), str(out), *extra],
        env=env,
        capture_output=True,
        text=True,
        timeout=3600,
        preexec_fn=_limit_address_space,
        check=False,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    result = json.loads(out.read_text())
    print(f"fuzz seed {seed}: {result['counts']} by kind (rejected, passed): {result['by_kind']}")
    return result


def _report(defects) -> str:
    return "\n".join(f"edit {d['edit']} {d['kind']} {d['key']}: {d['problem']}\n{d['message']}" for d in defects[:10])


def test_parameter_fuzz_every_edit_rejected_with_its_key_or_builds(tmp_path):
    r = _fuzz(tmp_path, 300, 20240613)
    assert not r["defects"], _report(r["defects"])
    c = r["counts"]
    assert c["edits"] == 300 and c["rejected"] + c["passed"] == 300
    assert c["rejected"] > 100 and c["passed"] > 20  # both outcomes exercised


@pytest.mark.slow
def test_parameter_fuzz_more_edits_default_wheelset_mesh(tmp_path):
    r = _fuzz(tmp_path, 3000, 7, "0.06")
    assert not r["defects"], _report(r["defects"])


# -- the issue's cases ---------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "override, key",
    [
        ({"numerics.rail_element_width": 1.5e-9}, "numerics.rail_element_width"),  # typo for 1.5e-3
        ({"vehicle.wheelset.axle_length": 2.2e6}, "vehicle.wheelset.axle_length"),  # x 1e6
        ({"vehicle.wheelset.axle_body_diameter": 135.0}, "vehicle.wheelset.axle_body_diameter"),  # 0.135 km
        ({"vehicle.wheelset.wheel_width": 1e-7}, "vehicle.wheelset.wheel_width"),  # 0.1 um
    ],
)
def test_issue_values_rejected_naming_the_key(override, key):
    with pytest.raises(params.ParameterError) as info:
        params.load("stockholm-c20", overrides=override)
    assert info.value.errors[0].startswith(key + ":"), info.value.errors


def test_rail_element_width_typo_names_memory_and_mesh():
    with pytest.raises(params.ParameterError) as info:
        params.load("stockholm-c20", overrides={"numerics.rail_element_width": 1.5e-9})
    msg = info.value.errors[0]
    assert "TiB" in msg and "rail surface" in msg and "nodes" in msg


def test_estimates_of_the_default_set_against_independent_counts():
    p = params.load("stockholm-c20")
    est = RE.estimate(p.to_dict(values_only=True))
    # rail surface: 42 m / 1 mm = 42000 elements along, 72 mm / 1.5 mm = 48 across, 8-node serendipity
    assert est.get("rail_surface_nodes") == 42000 * (3 * 48 + 2) + 2 * 48 + 1
    # 14 m at 25 km/h with dt = 4e-5 s
    assert est.get("time_steps") == pytest.approx(14.0 / (25 / 3.6) / 4e-5, rel=1e-6)
    # the built models: track DOFs, kept modes (247 per rail, cache of the default track), output per step
    from railcorr.models.track_fe import assemble_rail
    from railcorr.models.track_params import TrackParameters

    assert est.get("track_dofs") == assemble_rail(TrackParameters.from_params(p), +1).n_free
    assert est.get("track_modes") == pytest.approx(2 * 247, rel=0.1)
    # per step: 8 slots x 38 fields (float32, 4 float64) + time; the states (247 modes per rail) every 1 ms = 25 steps
    per_step = 8 * (34 * 4 + 4 * 8) + 8 + 8 * (24 + 44 + 12 + 2 * 247 * 2 + 32 + 1) / 25
    assert est.get("output_bytes") / est.get("time_steps") == pytest.approx(1.05 * per_step, rel=0.1)
    assert est.get("peak_memory_bytes") >= est.get("output_bytes")  # the post-process reads the run


def test_stated_limits_reject_with_the_key(monkeypatch):
    # the default 14 m run needs ~715 MiB, most of it the wheelset FE build (the lean run file, read as
    # float64 by the post-process, ~580 MiB): the message names the key of the largest item
    monkeypatch.setenv("RAILCORR_MEMORY_LIMIT", "600M")
    with pytest.raises(params.ParameterError) as info:
        params.load("stockholm-c20")
    assert "RAILCORR_MEMORY_LIMIT" in str(info.value) and "vehicle.wheelset.axle_length" in str(info.value)
    monkeypatch.delenv("RAILCORR_MEMORY_LIMIT")
    # 10 m at 25 km/h and 4e-5 s: 36000 steps of ~1.8 kB (the estimate above), ~64 MB
    monkeypatch.setenv("RAILCORR_OUTPUT_LIMIT", "40M")
    with pytest.raises(params.ParameterError) as info:
        params.load("stockholm-c20", overrides={"curve.studied_length": 10.0})
    assert info.value.errors[0].startswith("curve.studied_length:") and "RAILCORR_OUTPUT_LIMIT" in info.value.errors[0]


@pytest.mark.parametrize(
    "override, key",
    [
        ({"vehicle.wheelset.axle_length": 1.55}, "vehicle.wheelset.axle_length"),  # shorter than the hubs
        ({"vehicle.wheelset.journal_distance": 1.6}, "vehicle.wheelset.journal_distance"),  # boxes inside the hubs
        ({"vehicle.wheelset.axle_body_diameter": 0.25}, "vehicle.wheelset.axle_body_diameter"),  # thicker than the seat
        ({"vehicle.wheelset.wheel_seat_diameter": 0.5}, "vehicle.wheelset.wheel_seat_diameter"),  # beyond the wheel
        ({"vehicle.wheelset.disc_radius": 0.45}, "vehicle.wheelset.disc_radius"),  # reaches the rail
        ({"vehicle.wheelset.disc_position": 0.65}, "vehicle.wheelset.disc_position"),  # in the wheel (> 0.63 m)
        ({"vehicle.taping_line_distance": 1.65}, "vehicle.taping_line_distance"),  # off the rail heads
        ({"numerics.contact_element_size": 3e-3}, "numerics.contact_element_size"),  # < 8 across the patch
        ({"numerics.time_step": 6e-4}, "numerics.time_step"),  # RK4 limit at 1 kHz
        ({"vehicle.wheelset.wheel_width": 0.06}, "vehicle.wheelset.wheel_width"),  # narrower than the band
    ],
)
def test_geometric_consistency_rules(override, key):
    with pytest.raises(params.ParameterError) as info:
        params.load("stockholm-c20", overrides=override)
    assert any(e.startswith(key + ":") for e in info.value.errors), info.value.errors


def test_hertz_estimate_of_the_rules_against_the_hertz_module():
    """The patch radius of the rules (circle of the equivalent radius) against railcorr.contact.hertz's
    ellipse for the same load and radii: sqrt(a b) agrees within 5 %."""
    import math

    from railcorr.contact.hertz import hertz
    from railcorr.contact.materials import Material
    from railcorr.params.consistency import RAIL_CROWN_RADIUS, hertz_semi_axis

    p = params.load("stockholm-c20")
    vals = p.to_dict(values_only=True)

    def v(path):
        node = vals
        for part in path.split("."):
            node = node[part]
        return float(node)

    a_est = hertz_semi_axis(v)
    N = p.vehicle.axle_load * p.operation.gravity / 2
    A, B = 1 / (2 * p.vehicle.wheel_radius), 1 / (2 * RAIL_CROWN_RADIUS)
    h = hertz(A, B, N, Material(p.materials.youngs_modulus, p.materials.poisson_ratio))
    assert a_est == pytest.approx(math.sqrt(h.a * h.b), rel=0.05)


def test_params_check_prints_estimates_of_a_valid_set(tmp_path):
    from typer.testing import CliRunner

    from railcorr.cli import app

    r = CliRunner().invoke(app, ["params", "check", "stockholm-c20"])
    assert r.exit_code == 0, r.output
    assert "peak memory" in r.output and "output per run" in r.output and "GiB" in r.output
    assert "free disk at the results directory" in r.output
    bad = tmp_path / "bad.toml"
    text = (
        params.load("stockholm-c20")
        .to_toml()
        .replace("rail_element_width = { value = 0.0015", "rail_element_width = { value = 1.5e-9")
    )
    bad.write_text(text)
    r = CliRunner().invoke(app, ["params", "check", str(bad)])
    assert r.exit_code != 0 and "numerics.rail_element_width" in r.output


def test_rough_surface_with_an_element_length_that_does_not_divide_the_rail():
    """Found by the slow fuzz: the initial rough surface sampled the roughness at rail_element_length over a
    mesh of length / round(length / rail_element_length) elements, a record that is no whole number of
    samples (RoughnessInputError); it now samples at the mesh's element length."""
    from railcorr.growth import initial_surface_from_params

    p = params.load("stockholm-c20", overrides={"numerics.rail_element_length": 3.976e-4})
    s = initial_surface_from_params(p, length=1.0)
    assert s.nx == round(1.0 / 3.976e-4) and np.ptp(s.nodes) > 0
