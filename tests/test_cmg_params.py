"""CMG parameter set: docs/design.md defaults, TOML round trip, overrides, validation."""

from __future__ import annotations

import dataclasses
import math

import pytest

import cmg
from cmg import CMGParams

# docs/design.md section 6 table, typed in independently of cmg/defaults.toml
DESIGN_TABLE = {
    "flywheel.mass": 5.0,
    "flywheel.inertia_transverse": 0.024,
    "flywheel.inertia_polar": 0.040,
    "flywheel_bearings.radial_stiffness": 2.0e7,
    "flywheel_bearings.axial_stiffness": 1.0e7,
    "flywheel_bearings.half_span": 0.035,
    "gimbal.mass": 4.0,
    "gimbal.inertia_x": 0.050,
    "gimbal.inertia_y": 0.035,
    "gimbal.inertia_z": 0.030,
    "gimbal_bearings.radial_stiffness": 1.0e8,
    "gimbal_bearings.axial_stiffness": 5.0e7,
    "gimbal_bearings.half_span": 0.10,
    "servo.stiffness": 5.0e3,
    "bracket.mass": 3.0,
    "bracket.inertia_x": 0.030,
    "bracket.inertia_y": 0.030,
    "bracket.inertia_z": 0.040,
    "com_height": 0.15,
    "damping_beta": 1.6e-5,
    "speed_rpm": 6000.0,
    "imbalance.static": 1.0e-5,
    "imbalance.dynamic": 1.0e-7,
    "imbalance.static_phase_rad": 0.0,
    "imbalance.dynamic_phase_rad": 0.0,
}


def test_defaults_are_the_design_table():
    p = CMGParams.default()
    assert p.to_dict() == DESIGN_TABLE
    assert math.isclose(p.spin_rad_s, 200 * math.pi)
    assert set(CMGParams.valid_keys()) == set(DESIGN_TABLE)


def test_frozen():
    p = CMGParams.default()
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.speed_rpm = 1.0  # type: ignore[misc]


def test_toml_round_trip(tmp_path):
    p = CMGParams.default().with_overrides({"flywheel.mass": 5.2, "speed_rpm": 8000, "imbalance.static_phase_rad": -0.25})
    text = p.to_toml_str()
    assert CMGParams.from_toml_str(text) == p
    f = tmp_path / "cmg.toml"
    f.write_text(text)
    assert CMGParams.from_toml(f) == p


def test_partial_toml_takes_defaults(tmp_path):
    f = tmp_path / "cmg.toml"
    f.write_text("speed_rpm = 8000\n[flywheel]\nmass = 5.2\n")
    p = CMGParams.from_toml(f)
    assert p.speed_rpm == 8000.0 and p.flywheel.mass == 5.2
    assert p.gimbal == CMGParams.default().gimbal


def test_overrides():
    p = CMGParams.default().with_overrides({"flywheel.mass": 5.2, "speed_rpm": 8000})
    assert p.flywheel.mass == 5.2 and p.speed_rpm == 8000.0 and isinstance(p.speed_rpm, float)
    assert CMGParams.default().flywheel.mass == 5.0  # original untouched


def test_unknown_key_lists_valid_keys(tmp_path):
    with pytest.raises(KeyError) as err:
        CMGParams.default().with_overrides({"flywheel.massa": 1.0})
    msg = str(err.value)
    assert "flywheel.massa" in msg and "flywheel.mass" in msg and "servo.stiffness" in msg
    f = tmp_path / "bad.toml"
    f.write_text("[gimbal]\nmas = 3.0\n")
    with pytest.raises(KeyError, match="gimbal.mas"):
        CMGParams.from_toml(f)


@pytest.mark.parametrize(
    "key, value, match",
    [
        ("flywheel.mass", 0.0, r"flywheel.mass.*> 0.*kg"),
        ("gimbal.mass", -1.0, r"gimbal.mass"),
        ("flywheel_bearings.radial_stiffness", -1.0, r"flywheel_bearings.radial_stiffness.*>= 0.*N/m"),
        ("gimbal_bearings.half_span", 0.0, r"gimbal_bearings.half_span.*> 0.*m"),
        ("servo.stiffness", -5.0, r"servo.stiffness"),
        ("flywheel.inertia_polar", 0.05, r"flywheel.inertia_polar.*not physical"),
        ("gimbal.inertia_x", 0.1, r"gimbal.inertia.*not physical"),
        ("bracket.inertia_z", 0.07, r"bracket.inertia.*not physical"),
        ("speed_rpm", float("nan"), r"speed_rpm"),
        ("damping_beta", -1e-6, r"damping_beta"),
        ("imbalance.static", -1e-5, r"imbalance.static"),
    ],
)
def test_bad_values_name_the_field(key, value, match):
    with pytest.raises(ValueError, match=match):
        CMGParams.default().with_overrides({key: value})


@pytest.mark.parametrize("value", ["5", True, None, [1.0]])
def test_non_numbers_rejected(value):
    with pytest.raises(TypeError, match="flywheel.mass"):
        CMGParams.default().with_overrides({"flywheel.mass": value})


def test_invalid_toml(tmp_path):
    f = tmp_path / "x.toml"
    f.write_text("speed_rpm = = 3")
    with pytest.raises(ValueError, match="not valid TOML"):
        CMGParams.from_toml(f)


def test_describe_keys_has_units():
    d = CMGParams.describe_keys()
    assert d["flywheel.mass"][0] == "kg" and d["servo.stiffness"][0] == "N m/rad"
    assert d["speed_rpm"][0] == "rpm" and d["imbalance.dynamic"][0] == "kg m^2"
    assert isinstance(cmg.CMGParams.default().flywheel, cmg.Flywheel)


def test_every_key_is_documented_with_its_unit():
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[1] / "docs" / "cmg.md").read_text(encoding="utf-8")
    rows = {line.split("|")[1].strip().strip("`"): line.split("|")[2].strip() for line in doc.splitlines() if line.startswith("| `")}
    for key, (unit, _, _) in CMGParams.describe_keys().items():
        assert rows.get(key) == unit, key
