"""Truck numbers behind the margin and the turning radius (docs/vehicle.md, "Parameters")."""

import dataclasses

import numpy as np
import pytest

from agv_core.regions import RegionSettings
from tests.regions.truck import SETTINGS

F_ZR0 = 12696.0  # the published static rear axle load (Eq. 17-18), docs/vehicle.md


def test_the_truck_numbers_have_no_defaults() -> None:
    with pytest.raises(TypeError, match="truck_width"):
        RegionSettings()  # type: ignore[call-arg]


def test_lift_off_lateral_acceleration_from_the_rear_axle_load() -> None:
    # (F_zr0/2 - F_z,threshold)/K_zyr with threshold 1000 N, K_zyr 1076 N/(m/s^2)
    assert SETTINGS.a_y_max == pytest.approx((F_ZR0 / 2 - 1000.0) / 1076.0)
    assert SETTINGS.a_y_max == pytest.approx(4.970, abs=1e-3)


def test_turning_radius_is_the_larger_of_steering_and_lift_off_limits() -> None:
    s = SETTINGS
    steering = 3.302 / np.tan(np.deg2rad(30.0))
    assert s.turning_radius(0.0) == pytest.approx(steering)
    assert s.turning_radius(5.0) == pytest.approx(steering)  # 25/4.97 = 5.03 m < 5.72 m
    assert s.turning_radius(20.0) == pytest.approx(400.0 / s.a_y_max)  # about 80.5 m
    assert s.turning_radius(20.0) == pytest.approx(80.48, abs=0.01)


def test_margin_is_half_the_width_plus_the_buffer() -> None:
    assert SETTINGS.margin == pytest.approx(2.2 / 2 + 0.5)
    assert dataclasses.replace(SETTINGS, margin_buffer=1.0).margin == pytest.approx(2.1)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("truck_width", 0.0),
        ("margin_buffer", -0.1),
        ("delta_max_deg", 95.0),
        ("max_chord_deg", 0.5),
        ("merge_loss", 1.0),
        ("max_sequences", -1),
        ("simplify_tol", float("nan")),
        ("F_z_threshold", 7000.0),
        ("brake_levels", 0),
        ("brake_jerk", 0.0),
        ("K_zx", -1.0),
        ("brake_decel", 20.0),
    ],
)
def test_bad_settings_are_refused_naming_the_field(field: str, value: float) -> None:
    with pytest.raises(ValueError, match="RegionSettings"):
        dataclasses.replace(SETTINGS, **{field: value})


def test_negative_speed_is_refused() -> None:
    with pytest.raises(ValueError, match="speed"):
        SETTINGS.turning_radius(-1.0)


def test_settings_are_frozen() -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        SETTINGS.margin_buffer = 1.0  # type: ignore[misc]
