"""railcorr.params: the default set against the paper's tables, validation, overrides, export."""

from __future__ import annotations

import copy
import math
import re
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from railcorr import params
from railcorr.params import ParameterError, ParameterSet
from railcorr.params.fields import field_unit, leaf_kind


@pytest.fixture(scope="module")
def p() -> ParameterSet:
    return params.load("stockholm-c20")


@pytest.fixture(scope="module")
def tree(p) -> dict:
    return p.to_dict()


def errors_of(tree: dict, **kw) -> list[str]:
    with pytest.raises(ParameterError) as info:
        params.from_dict(tree, **kw)
    assert info.value.errors, "a ParameterError must carry its errors"
    assert all("\n" not in e for e in info.value.errors), "one line per error"
    return info.value.errors


def modified(tree: dict, path: str, value, field: str = "value") -> dict:
    t = copy.deepcopy(tree)
    *parents, key = path.split(".")
    node = t
    for part in parents:
        node = node[part]
    if field is None:
        node[key] = value
    else:
        node[key][field] = value
    return t


# -- the default set ------------------------------------------------------------------------------
def test_default_set_is_packaged(p):
    assert "stockholm-c20" in params.available()
    assert p.name == "stockholm-c20"


def test_values_are_plain_python_and_numpy(p):
    assert p.track.pad.stiffness_vertical == 200e6 and type(p.track.pad.stiffness_vertical) is float
    assert p.track.bays == 70 and type(p.track.bays) is int
    assert p.numerics.integrator == "RK44"
    assert p.wear.subtract_mean is True
    spring = p.vehicle.primary.spring_vertical
    assert isinstance(spring.x, np.ndarray) and isinstance(spring.f, np.ndarray)
    assert spring.x.dtype == float and spring.x.shape == spring.f.shape


def test_paper_tables_transcribed(p):
    """Numbers the paper states (Appendix Tables 1 and 2, sections 3-5), transcribed here independently."""
    mn, kns = 1e6, 1e3
    expected = {
        "rail.bending_stiffness_vertical": 4.32e6,
        "rail.bending_stiffness_lateral": 0.74e6,
        "rail.torsional_stiffness": 0.18e6,
        "rail.mass_per_length": 50.0,
        "rail.cross_section_area": 6.371e-3,
        "materials.youngs_modulus": 210e9,
        "materials.poisson_ratio": 0.3,
        "track.pad.stiffness_lateral": 30 * mn,
        "track.pad.stiffness_vertical": 200 * mn,
        "track.ballast.stiffness_lateral": 5 * mn,
        "track.ballast.stiffness_vertical": 30 * mn,
        "track.pad.damping_lateral": 5 * kns,
        "track.pad.damping_vertical": 48 * kns,
        "track.ballast.damping_lateral": 32 * kns,
        "track.ballast.damping_vertical": 32 * kns,
        "track.sleeper.mass": 125.0,
        "track.gauge": 1.435,
        "track.gauge_widening": 0.009,
        "track.sleeper_spacing": 0.6,
        "track.bays": 70,
        "track.elements_per_bay": 20,
        "track.modal.cutoff_frequency": 300.0,
        "curve.radius": 120.0,
        "curve.studied_length": 14.0,
        "vehicle.axle_load": 12500.0,
        "vehicle.axle_distance": 2.3,
        "vehicle.wheel_radius": 0.39,
        "operation.friction_tread": 0.3,
        "operation.friction_gauge_face": 0.1,
        "wear.archard_coefficient": 1e-4,
        "wear.hardness": 3.2e9,
        "wear.lowpass_frequency": 300.0,
        "wear.magnification": 100.0,
        "numerics.contact_element_size": 1.0e-3,
        "numerics.rail_element_length": 1.0e-3,
        "numerics.rail_element_width": 1.5e-3,
        "numerics.fastsim_nx": 40,
        "numerics.fastsim_ny": 40,
        "roughness.sines_per_band": 100,
        "roughness.wavelength_min": 0.03,
        "roughness.wavelength_max": 0.63,
    }
    for path, value in expected.items():
        assert p.get(path) == pytest.approx(value, rel=1e-12), path
    assert p.operation.speed * 3.6 == pytest.approx(25.0, rel=1e-12)
    assert p.rail.inclination == pytest.approx(1 / 40)
    # flexible track 70 x 0.6 = 42 m holds the 14 m studied length (paper sections 3.1, 5.2)
    assert p.track.flexible_length == pytest.approx(42.0)


def test_every_leaf_has_schema_unit_and_a_source(p):
    rows = p.leaves()
    assert len(rows) > 100
    n_numbers = 0
    for path, value, unit, source in rows:
        if isinstance(value, (str, bool)):
            continue
        n_numbers += 1
        *parents, key = path.split(".")
        model = ParameterSet
        for part in parents:
            model = model.model_fields[part].annotation
        assert unit == field_unit(model.model_fields[key]), path
        assert source.strip(), f"{path} has no source"
    assert n_numbers > 100
    assert p.unit("track.pad.stiffness_roll") == "N m/rad"
    assert p.source("track.pad.stiffness_vertical") == "paper Table 2 (k_p, z)"
    assert p.unit("vehicle.primary.spring_vertical") == "m, N"


def test_spring_tables_pass_through_origin_and_stiffen(p):
    for name in ("spring_longitudinal", "spring_lateral", "spring_vertical"):
        c = getattr(p.vehicle.primary, name)
        assert float(c(0.0)) == 0.0
        k = np.diff(c.f) / np.diff(c.x)
        assert np.all(k > 0)
        # odd characteristic (same in compression and extension) and stiffening away from 0
        assert np.allclose(c.f, -c.f[::-1]) and k[-1] > k[len(k) // 2]
    # vertical: 1.2 MN/m near the static position (source string: "1.2 MN/m")
    assert p.vehicle.primary.spring_vertical.stiffness_at_zero() == pytest.approx(1.2e6)


def test_characteristic_interpolates_and_extrapolates_linearly(p):
    c = p.vehicle.primary.spring_vertical  # x = [-0.04, -0.025, 0, 0.025, 0.04], f = [-8e4, -3e4, 0, 3e4, 8e4]
    assert float(c(0.0125)) == pytest.approx(1.5e4)
    assert float(c(0.0325)) == pytest.approx(5.5e4)
    slope = 5e4 / 0.015
    assert float(c(0.05)) == pytest.approx(8e4 + slope * 0.01)
    assert float(c(-0.05)) == pytest.approx(-8e4 - slope * 0.01)


def test_parameter_set_is_immutable(p):
    with pytest.raises(ValidationError, match="frozen"):
        p.operation.speed = 1.0
    with pytest.raises(ValueError):
        p.vehicle.primary.spring_vertical.x[0] = 1.0


# -- round trip and fingerprint ------------------------------------------------------------------------
def test_to_toml_round_trips_through_a_file(p, tmp_path):
    f = tmp_path / "copy.toml"
    f.write_text(p.to_toml(), encoding="utf-8")
    q = params.load(f)
    assert q == p
    assert q.to_dict() == p.to_dict()
    assert q.fingerprint() == p.fingerprint()
    assert params.load(str(f)).to_dict(values_only=True) == p.to_dict(values_only=True)


def test_to_dict_round_trips(p):
    q = params.from_dict(p.to_dict())
    assert q == p and q.fingerprint() == p.fingerprint()
    plain = p.to_dict(values_only=True)
    assert plain["track"]["pad"]["stiffness_vertical"] == 200e6
    assert plain["vehicle"]["primary"]["spring_vertical"]["x"] == p.vehicle.primary.spring_vertical.x.tolist()


@settings(max_examples=40, deadline=None)
@given(source=st.text(min_size=1).filter(lambda s: s.strip()))
def test_toml_writer_keeps_any_source_text(p, source):
    q = p.with_overrides({"operation.speed": {"value": 5.0, "source": source}})
    r = params.loads(q.to_toml())
    assert r.source("operation.speed") == source and r == q


def test_fingerprint_is_stable_and_tracks_values(p):
    fp = p.fingerprint()
    assert re.fullmatch(r"[0-9a-f]{64}", fp)
    assert params.load("stockholm-c20").fingerprint() == fp
    faster = p.with_overrides({"operation.speed": 8.0})
    assert faster.fingerprint() != fp
    assert faster.fingerprint("track") == p.fingerprint("track")
    assert faster.fingerprint("operation") != p.fingerprint("operation")
    assert p.fingerprint("track") != p.fingerprint("track.pad")
    # sources and names are not values: they do not change the fingerprint
    resourced = p.with_overrides(
        {"operation.speed": {"value": p.operation.speed, "source": "elsewhere"}, "meta.name": "renamed"}
    )
    assert resourced.fingerprint() == fp
    with pytest.raises(KeyError):
        p.fingerprint("track.nonexistent")


def test_fingerprint_is_the_same_in_a_fresh_process(p):
    code = "from railcorr import params; print(params.load('stockholm-c20').fingerprint('vehicle'))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == p.fingerprint("vehicle")


# -- invalid input: one message per error with the key path and the allowed range ---------------------
def test_unknown_keys_anywhere(tree):
    t = copy.deepcopy(tree)
    t["track"]["pad"]["stifness_vertical"] = t["track"]["pad"]["stiffness_vertical"]
    t["operation"]["speed"]["sorce"] = "x"
    t["bogus"] = {"a": 1}
    errors = errors_of(t)
    assert any(e.startswith("track.pad.stifness_vertical: unknown key") and "stiffness_vertical" in e for e in errors)
    assert any(e.startswith("operation.speed.sorce: unknown key") for e in errors)
    assert any(e.startswith("bogus: unknown key") for e in errors)
    assert len(errors) == 3


def test_missing_value_unit_source_and_section(tree):
    t = copy.deepcopy(tree)
    del t["track"]["pad"]["stiffness_vertical"]
    del t["track"]["ballast"]["damping_lateral"]["value"]
    del t["operation"]["speed"]["source"]
    del t["operation"]["gravity"]["unit"]
    del t["wear"]
    errors = errors_of(t)
    assert any(e.startswith("track.pad.stiffness_vertical: missing value") for e in errors)
    assert "track.ballast.damping_lateral: missing value" in errors
    assert any(e.startswith("operation.speed: missing source") for e in errors)
    assert any(e.startswith("operation.gravity: missing unit") and "'m/s^2'" in e for e in errors)
    assert "wear: missing section" in errors
    assert len(errors) == 5


@pytest.mark.parametrize("value", [-2e8, 0.0])
def test_non_positive_stiffness_rejected(tree, value):
    errors = errors_of(modified(tree, "track.pad.stiffness_vertical", value))
    assert errors == [f"track.pad.stiffness_vertical: {value:.10g} is outside the allowed range (0, inf)"]


@pytest.mark.parametrize("value", [0.0, 1.5, -0.1])
def test_friction_outside_zero_one(tree, value):
    errors = errors_of(modified(tree, "operation.friction_tread", value))
    assert errors == [f"operation.friction_tread: {value:.10g} is outside the allowed range (0, 1]"]


def test_friction_one_is_allowed(tree):
    assert params.from_dict(modified(tree, "operation.friction_tread", 1.0)).operation.friction_tread == 1.0


def test_speed_zero_rejected(tree):
    errors = errors_of(modified(tree, "operation.speed", 0.0))
    assert errors[0] == "operation.speed: 0 is outside the allowed range (0, inf)"


def test_poisson_ratio_half_open(tree):
    assert errors_of(modified(tree, "materials.poisson_ratio", 0.5)) == [
        "materials.poisson_ratio: 0.5 is outside the allowed range [0, 0.5)"
    ]
    assert params.from_dict(modified(tree, "materials.poisson_ratio", 0.0)).materials.poisson_ratio == 0.0


def test_negative_mass_and_length(tree):
    t = modified(tree, "vehicle.carbody.mass", -1.0)
    t = modified(t, "track.sleeper_spacing", 0.0)
    errors = errors_of(t)
    assert "vehicle.carbody.mass: -1 is outside the allowed range (0, inf)" in errors
    assert "track.sleeper_spacing: 0 is outside the allowed range (0, inf)" in errors


def test_contact_grid_finer_than_rail_mesh(tree):
    errors = errors_of(modified(tree, "numerics.contact_element_size", 0.5e-3))
    assert len(errors) == 1
    assert errors[0].startswith("numerics.contact_element_size: 0.0005 is outside the allowed range [0.001, inf)")
    assert "numerics.rail_element_length" in errors[0]
    # equal sizes (the paper's 1.0 mm / 1.0 mm) and a coarser contact grid (still 8 elements along the
    # ~10 mm patch, consistency.ELEMENTS_PER_PATCH) are fine
    assert (
        params.from_dict(modified(tree, "numerics.contact_element_size", 1.2e-3)).numerics.contact_element_size
        == 1.2e-3
    )


def test_other_mesh_fits(tree):
    assert errors_of(modified(tree, "numerics.fastsim_nx", 3)) == [
        "numerics.fastsim_nx: 3 is outside the allowed range [4, inf)"
    ]
    e = errors_of(modified(tree, "numerics.rail_surface_half_width", 0.003))
    assert len(e) == 1 and e[0].startswith(
        "numerics.rail_surface_half_width: 0.003 is outside the allowed range (0.003, inf)"
    )
    e = errors_of(modified(tree, "curve.studied_length", 43.0))
    assert len(e) == 1 and e[0].startswith("curve.studied_length: 43 is outside the allowed range (0, 42]")
    # a coarser rail mesh no longer resolves the 3 cm wavelength with 8 elements
    e = errors_of(modified(tree, "numerics.rail_element_length", 5e-3))
    assert any(x.startswith("roughness.wavelength_min: 0.03 is outside the allowed range [0.04, inf)") for x in e)


def test_wrong_types(tree):
    t = modified(tree, "track.bays", 70.5)
    t = modified(t, "operation.speed", "fast")
    t = modified(t, "wear.subtract_mean", "yes", field=None)
    t = modified(t, "materials.density", True)
    errors = errors_of(t)
    assert "track.bays: 70.5 has the wrong type (expected an integer)" in errors
    assert "operation.speed: 'fast' has the wrong type (expected a number)" in errors
    assert "wear.subtract_mean: 'yes' has the wrong type (expected true or false)" in errors
    assert "materials.density: true has the wrong type (expected a number)" in errors


def test_nan_and_inf_rejected(tree):
    errors = errors_of(modified(modified(tree, "rail.inclination", math.nan), "curve.radius", math.inf))
    assert any(e.startswith("rail.inclination: nan is not a finite number") for e in errors)
    assert any(e.startswith("curve.radius: inf is not a finite number") for e in errors)


def test_unit_other_than_schema_si_unit(tree):
    errors = errors_of(modified(tree, "track.pad.stiffness_vertical", "MN/m", field="unit"))
    assert errors == [
        "track.pad.stiffness_vertical: unit 'MN/m' is not the schema's unit 'N/m' (values are SI; convert the value)"
    ]


def test_bare_number_in_a_parameter_file(tree):
    errors = errors_of(modified(tree, "track.pad.stiffness_vertical", 2e8, field=None))
    assert len(errors) == 1 and errors[0].startswith(
        "track.pad.stiffness_vertical: a bare 200000000 has no unit and source"
    )


@pytest.mark.parametrize(
    "x, f, expected",
    [
        ([-0.04, -0.025, 0.0, 0.02, 0.02], [-8e4, -3e4, 0.0, 3e4, 8e4], "x must be strictly increasing"),
        ([-0.04, -0.025, 0.0, 0.025, 0.04], [-8e4, -3e4, 1e3, 3e4, 8e4], "must pass through (0, 0)"),
        ([0.01, 0.02, 0.03], [1e3, 2e3, 3e3], "must pass through (0, 0)"),
        ([-0.04, -0.025, 0.0, 0.025, 0.04], [-8e4, -3e4, 0.0, 9e4, 8e4], "f must be monotonically non-decreasing"),
        ([-0.04, 0.0, 0.04], [-8e4, 0.0], "same length"),
        ([-0.04, 0.0, "a"], [-8e4, 0.0, 1.0], "list of numbers"),
    ],
)
def test_bad_spring_tables(tree, x, f, expected):
    t = modified(tree, "vehicle.primary.spring_vertical", x, field="x")
    t = modified(t, "vehicle.primary.spring_vertical", f, field="f")
    errors = errors_of(t)
    assert len(errors) == 1
    assert errors[0].startswith("vehicle.primary.spring_vertical") and expected in errors[0]


def test_spring_table_with_clearance_is_allowed(tree):
    t = modified(tree, "vehicle.primary.spring_lateral", [-0.02, -0.01, 0.0, 0.01, 0.02], field="x")
    t = modified(t, "vehicle.primary.spring_lateral", [-4e4, 0.0, 0.0, 0.0, 4e4], field="f")
    assert float(params.from_dict(t).vehicle.primary.spring_lateral(0.005)) == 0.0


def test_bad_choice_strings(tree):
    t = modified(tree, "numerics.integrator", "RK4", field=None)
    t = modified(t, "roughness.kind", "white", field=None)
    errors = errors_of(t)
    assert "numerics.integrator: 'RK4' is not an allowed choice (one of 'RK44', 'DOPRI5', 'GeneralizedAlpha')" in errors
    assert any(e.startswith("roughness.kind: 'white' is not an allowed choice") and "'broadband'" in e for e in errors)


def test_all_errors_reported_together(tree):
    t = modified(tree, "operation.friction_tread", 1.4)
    t = modified(t, "track.pad.stiffness_vertical", -1.0)
    t = modified(t, "numerics.integrator", "Euler", field=None)
    t = modified(t, "numerics.contact_element_size", 1e-4)
    t = modified(t, "operation.speed", 0.0)
    t["track"]["pad"]["extra"] = {"value": 1.0, "unit": "-", "source": "x"}
    with pytest.raises(ParameterError) as info:
        params.from_dict(t)
    errors = info.value.errors
    assert len(errors) == 6
    assert "operation.friction_tread: 1.4 is outside the allowed range (0, 1]" in errors
    text = str(info.value)
    assert text.splitlines()[0] == "6 errors in <dict>:" and len(text.splitlines()) == 7
    assert isinstance(info.value, ValueError)


def test_unknown_name_and_missing_file(tmp_path):
    with pytest.raises(ParameterError, match="stockholm-c20"):
        params.load("no-such-set")
    with pytest.raises(ParameterError, match="not found"):
        params.load(tmp_path / "absent.toml")
    bad = tmp_path / "broken.toml"
    bad.write_text("[track\nbays = 3\n")
    with pytest.raises(ParameterError, match="not valid TOML"):
        params.load(bad)


# -- overrides ----------------------------------------------------------------------------------------
def test_override_file_plain_and_full_leaves(tmp_path, p):
    f = tmp_path / "fast.toml"
    f.write_text(
        'numerics.integrator = "DOPRI5"\n'
        "[operation]\n"
        "speed = 8.33\n"
        'friction_tread = { value = 0.6, source = "paper section 5 (growth case)" }\n'
        "[vehicle.primary.spring_vertical]\n"
        "x = [-0.02, 0.0, 0.02]\nf = [-2.4e4, 0.0, 2.4e4]\n"
    )
    q = params.load("stockholm-c20", overrides=f)
    assert q.operation.speed == 8.33
    assert q.source("operation.speed") == "override: fast.toml"
    assert q.unit("operation.speed") == "m/s"
    assert q.operation.friction_tread == 0.6
    assert q.source("operation.friction_tread") == "paper section 5 (growth case)"
    assert q.numerics.integrator == "DOPRI5" and q.source("numerics.integrator") == "override: fast.toml"
    assert q.vehicle.primary.spring_vertical.stiffness_at_zero() == pytest.approx(1.2e6)
    assert q.source("vehicle.primary.spring_vertical") == "override: fast.toml"
    # untouched values keep their sources
    assert q.source("track.pad.stiffness_vertical") == p.source("track.pad.stiffness_vertical")
    assert q.track == p.track
    assert "fast.toml" in q.origin
    # the overridden set round-trips with its override sources
    assert params.loads(q.to_toml()) == q


def test_override_dict_nested_and_dotted(p):
    q = params.load("stockholm-c20", overrides={"operation": {"speed": 5.0}, "track.pad.stiffness_vertical": 1.2e8})
    assert q.operation.speed == 5.0 and q.track.pad.stiffness_vertical == 1.2e8
    assert q.source("track.pad.stiffness_vertical") == "override: dict"
    r = p.with_overrides({"curve.radius": 200.0}, label="study radius")
    assert r.curve.radius == 200.0 and r.source("curve.radius") == "override: study radius"
    s = params.load("stockholm-c20", overrides=[{"operation.speed": 5.0}, {"operation.speed": 6.0}])
    assert s.operation.speed == 6.0
    with pytest.raises(ParameterError, match="operation.speed: set twice"):
        params.load("stockholm-c20", overrides={"operation.speed": 5.0, "operation": {"speed": 6.0}})


def test_override_errors_are_validated_like_the_base(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("[operation]\nsped = 8.0\nfriction_tread = 1.5\n[track]\npad = 3.0\n")
    with pytest.raises(ParameterError) as info:
        params.load("stockholm-c20", overrides=f)
    errors = info.value.errors
    assert any(e.startswith("operation.sped: unknown key (did you mean 'speed'?)") and "bad.toml" in e for e in errors)
    assert "operation.friction_tread: 1.5 is outside the allowed range (0, 1]" in errors
    assert any(e.startswith("track.pad:") and "section" in e for e in errors)
    assert len(errors) == 3
    with pytest.raises(ParameterError, match="unit 'km/h'"):
        params.load("stockholm-c20", overrides={"operation.speed": {"value": 25.0, "unit": "km/h"}})
    with pytest.raises(ParameterError, match="override file not found"):
        params.load("stockholm-c20", overrides=tmp_path / "absent.toml")


def test_override_can_make_relations_fail(p):
    """Cross-field rules see the merged set: the 14 m studied section does not fit 20 bays x 0.6 m = 12 m."""
    with pytest.raises(ParameterError) as info:
        p.with_overrides({"track.bays": 20})
    assert any(e.startswith("curve.studied_length: 14 is outside the allowed range (0, 12]") for e in info.value.errors)


# -- properties -------------------------------------------------------------------------------------
finite = dict(allow_nan=False, allow_infinity=False)


@settings(max_examples=60, deadline=None)
@given(k=st.floats(min_value=1e-300, max_value=1e300, **finite))
def test_any_positive_stiffness_accepted(p, k):
    q = p.with_overrides({"track.ballast.stiffness_vertical": k})
    assert q.track.ballast.stiffness_vertical == k


@settings(max_examples=60, deadline=None)
@given(k=st.floats(max_value=0.0, **finite))
def test_any_non_positive_stiffness_rejected(p, k):
    with pytest.raises(ParameterError) as info:
        p.with_overrides({"track.ballast.stiffness_vertical": k})
    assert info.value.errors == [f"track.ballast.stiffness_vertical: {k:.10g} is outside the allowed range (0, inf)"]


@settings(max_examples=60, deadline=None)
@given(mu=st.floats(**finite))
def test_friction_accepted_exactly_in_zero_one(p, mu):
    if 0.0 < mu <= 1.0:
        assert p.with_overrides({"operation.friction_gauge_face": mu}).operation.friction_gauge_face == mu
    else:
        with pytest.raises(ParameterError, match=re.escape("allowed range (0, 1]")):
            p.with_overrides({"operation.friction_gauge_face": mu})


def test_schema_declares_a_unit_for_every_numeric_leaf():
    def walk(model, prefix=""):
        for key, info in model.model_fields.items():
            kind = leaf_kind(info.annotation)
            if kind == "section":
                yield from walk(info.annotation, prefix + key + ".")
            elif kind in ("quantity", "table"):
                yield prefix + key, field_unit(info)

    rows = list(walk(ParameterSet))
    assert rows and all(unit for _, unit in rows), [path for path, unit in rows if not unit]


def test_the_explicit_step_limit_of_the_creep_damping_follows_the_speed():
    """RK44's admissible step under the creep damping c = G a b C22 / V grows in proportion to the speed
    (consistency.CREEP_STEP_PER_SPEED, measured: 4e-5 s at 10 km/h): the default step passes at 10 km/h and
    above, is rejected at 5 km/h naming numerics.time_step with the bound of half the 10 km/h step, and a step
    within that bound, or an integrator that chooses its own step, passes."""
    from railcorr.params.consistency import CREEP_STEP_PER_SPEED

    base = params.load("stockholm-c20")
    assert base.numerics.time_step <= CREEP_STEP_PER_SPEED * base.operation.speed
    params.load("stockholm-c20", overrides={"operation.speed": 10.0 / 3.6})
    with pytest.raises(params.ParameterError) as info:
        params.load("stockholm-c20", overrides={"operation.speed": 5.0 / 3.6})
    (msg,) = info.value.errors
    assert msg.startswith("numerics.time_step: 4e-05 is outside the allowed range (0, 2e-05]")
    params.load("stockholm-c20", overrides={"operation.speed": 5.0 / 3.6, "numerics.time_step": 2e-5})
    params.load("stockholm-c20", overrides={"operation.speed": 5.0 / 3.6, "numerics.integrator": "DOPRI5"})
