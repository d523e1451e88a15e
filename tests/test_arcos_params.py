"""Robot parameters per model: values from ARIA's ArRobotTypes.cpp and params/*.p."""

from __future__ import annotations

import pytest

from body.arcos.params import GENERIC_PARAMS, MODELS, params_for
from body.errors import BodyError


def test_p2dx_matches_arias_parameter_file() -> None:
    # ARIA params/p2dx.p: DistConvFactor 0.84, RangeConvFactor 0.268,
    # AngleConvFactor 0.001534 (2 pi / 4096), DiffConvFactor 0.0056, Vel2Divisor 20.
    p = params_for("Pioneer", "p2dx", warn=pytest.fail)
    assert (p.dist_conv_factor, p.range_conv_factor, p.angle_conv_factor) == (0.84, 0.268, 0.001534)
    assert (p.vel_conv_factor, p.diff_conv_factor, p.vel2_divisor_mm_s) == (1.0, 0.0056, 20.0)
    assert (p.robot_radius_mm, p.robot_width_mm, p.robot_length_mm) == (250, 425, 511)
    assert (p.max_velocity_mm_s, p.max_rot_velocity_deg_s) == (2200, 500)
    assert p.switch_to_baud_rate == 38400
    assert len(p.sonar_poses) == 16
    assert p.sonar_poses[0] == (69, 136, 90) and p.sonar_poses[15] == (-157, 136, 90)


@pytest.mark.parametrize(
    "subclass, dist, rng",
    [
        ("p2de", 0.969, 0.268),
        ("p2dxe", 0.969, 0.268),  # ARIA's ArRobotP2DXe registers as "p2de"
        ("p3dx", 0.485, 1.0),
        ("p3dx-sh", 1.0, 1.0),
        ("p2at", 1.32, 0.268),
        ("p3at", 0.465, 1.0),
    ],
)
def test_conversion_factors_per_model(subclass: str, dist: float, rng: float) -> None:
    p = params_for("Pioneer", subclass, warn=pytest.fail)
    assert (p.dist_conv_factor, p.range_conv_factor) == (dist, rng)
    assert p.subclass == subclass and len(p.sonar_poses) == 16


def test_at_models_have_the_wider_body_and_their_own_sonar_ring() -> None:
    p = MODELS["p3at"]
    assert (p.robot_width_mm, p.robot_length_mm, p.max_velocity_mm_s) == (505, 626, 1200)
    assert p.sonar_poses[0] == (147, 136, 90)


def test_subclass_lookup_ignores_case_as_aria_does() -> None:
    assert params_for("Pioneer", "P2DX", warn=pytest.fail).dist_conv_factor == 0.84


def test_unknown_model_warns_and_falls_back_to_generic_factors() -> None:
    warnings: list[str] = []
    p = params_for("Pioneer", "p9zz", warn=warnings.append)
    assert len(warnings) == 1 and "p9zz" in warnings[0] and "\n" not in warnings[0]
    assert p.subclass == "p9zz"
    assert (p.dist_conv_factor, p.range_conv_factor) == (1.0, 1.0)
    assert p.angle_conv_factor == GENERIC_PARAMS.angle_conv_factor
    assert p.max_velocity_mm_s is None and p.sonar_poses == ()


@pytest.mark.parametrize("subclass", sorted(MODELS))
def test_front_ring_and_forward_sonars_come_from_the_sonar_poses(subclass) -> None:
    p = MODELS[subclass]
    assert [heading for _x, _y, heading in p.front_ring] == [90, 50, 30, 10, -10, -30, -50, -90]
    assert p.forward_sonars == (2, 3, 4, 5)


def test_forward_sonars_follow_overridden_poses() -> None:
    poses = [[100, 100, 45], [150, 0, 360], [150, -20, -25], [-150, 0, 180]]
    p = params_for("Pioneer", "p2dx", overrides={"sonar_poses": poses}, warn=pytest.fail)
    assert p.forward_sonars == (1, 2)
    assert GENERIC_PARAMS.forward_sonars == () and GENERIC_PARAMS.front_ring == ()


def test_overrides_win_in_our_names_and_in_arias_keys() -> None:
    p = params_for(
        "Pioneer",
        "p9zz",
        overrides={"DistConvFactor": 0.5, "range_conv_factor": 0.25, "SonarUnit": [[1, 2, 3]]},
        warn=lambda message: None,
    )
    assert (p.dist_conv_factor, p.range_conv_factor) == (0.5, 0.25)
    assert p.sonar_poses == ((1.0, 2.0, 3.0),)
    known = params_for("Pioneer", "p2dx", overrides={"max_velocity_mm_s": 800}, warn=pytest.fail)
    assert known.max_velocity_mm_s == 800 and known.dist_conv_factor == 0.84


@pytest.mark.parametrize(
    "overrides",
    [
        {"DistConvFactr": 1.0},
        {"dist_conv_factor": "fast"},
        {"dist_conv_factor": 0},
        {"dist_conv_factor": float("nan")},
        {"sonar_poses": [[1, 2]]},
        {"has_move_command": "yes"},
    ],
)
def test_bad_overrides_raise_a_one_line_body_error(overrides: dict) -> None:
    with pytest.raises(BodyError) as caught:
        params_for("Pioneer", "p2dx", overrides=overrides, warn=pytest.fail)
    assert "\n" not in str(caught.value)
