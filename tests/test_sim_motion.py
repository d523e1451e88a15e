"""The simulated body: sonar echoes match the geometry, collisions stall, the
actuation noise has the configured statistics, and a seed fixes everything."""

from __future__ import annotations

import math
from collections import deque
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from sim.errors import SimError
from sim.geometry import (
    convex_polygons_overlap,
    points_in_convex_polygon,
    polygon_overlaps_segments,
    ray_distances,
    segments_cross,
)
from sim.motion import NO_NOISE, PIONEER_2DX, ActuationNoise, SimBody, SonarModel
from sim.world import load_world

# ARIA's Pioneer 2-DX front sonar ring: (x_mm, y_mm, heading_deg)
P2DX_FRONT_SONARS = [(69, 136, 90), (114, 119, 50), (148, 78, 30), (166, 27, 10),
                     (166, -27, -10), (148, -78, -30), (114, -119, -50), (69, -136, -90)]

ROOM = """
arena: [0, 0, 4000, 4000]
ceiling_height_mm: 2800
camera: {height_mm: 400, tilt_deg: 5, hfov_deg: 60}
surfaces:
  wall: {texture: plain, color_bgr: [200, 200, 200]}
floor: wall
ceiling: wall
lights: [{kind: ambient, intensity: 1}]
walls:
  - {start: [0, 0], end: [4000, 0], height_mm: 500, surface: wall}
  - {start: [4000, 0], end: [4000, 4000], height_mm: 500, surface: wall}
  - {start: [4000, 4000], end: [0, 4000], height_mm: 500, surface: wall}
  - {start: [0, 4000], end: [0, 0], height_mm: 500, surface: wall}
  - {start: [1000, 3000], end: [3000, 3000], base_mm: 1200, height_mm: 500, surface: wall}
obstacles:
  - {name: low, kind: box, box: {center: [2000, 1500], size: [200, 200]}, height_mm: 100, surface: wall}
  - {name: tall, kind: box, box: {center: [3000, 2000], size: [200, 200]}, height_mm: 400, surface: wall}
PEOPLE
"""


@pytest.fixture
def room(tmp_path: Path):
    def make(people: str = "people: []"):
        path = tmp_path / "room.yaml"
        path.write_text(ROOM.replace("PEOPLE", people))
        return load_world(path)
    return make


def centre_sonar(sigma_mm: float = 0.0, beam_deg: float = 0.0, rays: int = 1) -> SonarModel:
    return SonarModel(beam_width_deg=beam_deg, rays_per_beam=rays, range_sigma_mm=sigma_mm)


# -- geometry ----------------------------------------------------------------------


def test_rays_hit_the_nearest_segment_or_report_max_range():
    segments = np.array([[1000, -500, 1000, 500], [2000, -500, 2000, 500], [0, 300, 1000, 300]])
    origins = np.zeros((4, 2))
    angles = np.radians([0.0, 90.0, 180.0, 30.0])
    d = ray_distances(origins, angles, segments, 5000.0)
    assert d[0] == pytest.approx(1000.0)
    assert d[1] == pytest.approx(300.0)
    assert d[2] == 5000.0
    assert d[3] == pytest.approx(300 / math.sin(math.radians(30)))


def test_segment_and_polygon_tests():
    crossing = segments_cross(np.array([[0, 0, 10, 10]]), np.array([[0, 10, 10, 0], [20, 0, 20, 10]]))
    assert crossing.tolist() == [[True, False]]
    square = np.array([[0, 0], [10, 0], [10, 10], [0, 10]])
    assert points_in_convex_polygon(np.array([[5, 5], [15, 5]]), square).tolist() == [True, False]
    assert polygon_overlaps_segments(square, np.array([[2, 2, 3, 3]]))  # wholly inside
    assert not polygon_overlaps_segments(square, np.array([[11, 0, 11, 10]]))
    assert convex_polygons_overlap(square, square + 9.5) and not convex_polygons_overlap(square, square + 10.5)


# -- sonar -------------------------------------------------------------------------


def test_sonar_ranges_match_the_geometry(room):
    body = SimBody(room(), (1000, 1000, 0), sonar=centre_sonar(), noise=NO_NOISE)
    sonars = [(0, 0, 0), (0, 0, 90), (0, 0, 180), (0, 0, -90), (0, 0, 45), (100, 0, 0)]
    ranges = body.sonar_ranges_mm(sonars)
    assert ranges == pytest.approx([3000, 3000, 1000, 1000, 3000 * math.sqrt(2), 2900])


def test_obstacles_echo_only_if_they_reach_the_sonar(room):
    # the low box (100 mm) is straight ahead at 1400 mm, the tall one (400 mm) after
    body = SimBody(room(), (500, 2000, 0), sonar=centre_sonar(), noise=NO_NOISE)
    assert body.sonar_ranges_mm([(0, 0, 0)]) == pytest.approx([2400.0])  # the tall box's face at x = 2900
    body.place_at((500, 1500, 0))
    assert body.sonar_ranges_mm([(0, 0, 0)]) == pytest.approx([3500.0])  # over the low box, to the wall
    body.place_at((2000, 2000, 90))
    assert body.sonar_ranges_mm([(0, 0, 0)]) == pytest.approx([2000.0])  # under the raised band at y = 3000


def test_wide_beams_hear_the_nearest_echo_in_the_cone(room):
    body = SimBody(room(), (2000, 1000, 0), sonar=centre_sonar(beam_deg=30, rays=7), noise=NO_NOISE)
    # facing 140 deg: the west wall 2000 mm away is met first by the 155 deg edge ray
    expected = 2000 / math.cos(math.radians(25))
    assert body.sonar_ranges_mm([(0, 0, 140)])[0] == pytest.approx(expected, rel=1e-6)
    assert SimBody(room(), (2000, 1000, 0), sonar=centre_sonar(), noise=NO_NOISE).sonar_ranges_mm(
        [(0, 0, 140)])[0] == pytest.approx(2000 / math.cos(math.radians(40)))


def test_sonar_noise_has_the_configured_spread(room):
    body = SimBody(room(), (1000, 1000, 0), sonar=centre_sonar(sigma_mm=15.0), noise=NO_NOISE, seed=3)
    samples = np.array([body.sonar_ranges_mm([(0, 0, 180)])[0] for _ in range(600)])
    assert abs(samples.mean() - 1000.0) < 3 * 15.0 / math.sqrt(600)
    assert samples.std() == pytest.approx(15.0, rel=0.15)


def test_nothing_in_range_reads_max_range(room):
    body = SimBody(room(), (2000, 2000, 0), sonar=SonarModel(max_range_mm=1500, range_sigma_mm=20), noise=NO_NOISE)
    assert body.sonar_ranges_mm([(0, 0, 180), (0, 0, 90)]) == [1500.0, 1500.0]


def test_the_p2dx_ring_in_the_default_world_hears_its_surroundings():
    body = SimBody(load_world("default"), "sw-corner-east", noise=NO_NOISE, sonar=SonarModel(range_sigma_mm=0))
    ranges = body.sonar_ranges_mm(P2DX_FRONT_SONARS)
    assert len(ranges) == 8
    # the side sonars look at the south wall 500 mm away (sonar 7 sits 136 mm to the right)
    assert ranges[7] == pytest.approx(500 - 136, abs=1)
    assert all(0 < r <= 5000 for r in ranges)


# -- collisions --------------------------------------------------------------------


def test_driving_into_a_wall_stalls_at_the_wall(room):
    body = SimBody(room(), (2000, 500, 0), noise=NO_NOISE)
    moved = [body.advance(20.0, 0.0) for _ in range(120)]
    assert moved[0] and not moved[-1]
    x, y, theta = body.true_pose
    assert 4000 - PIONEER_2DX.front_mm - 20 <= x < 4000 - PIONEER_2DX.front_mm
    before = body.true_pose
    assert body.advance(20.0, 0.0) is False and body.true_pose == before
    assert body.advance(-20.0, 0.0) is True  # backing off is free


def test_turning_in_place_next_to_a_wall_stalls(room):
    body = SimBody(room(), (3700, 2000, 0), noise=NO_NOISE)  # the rear corner sweeps 368 mm
    assert body.advance(0.0, math.radians(1.0)) is True  # nudging is fine
    turns = [body.advance(0.0, math.radians(5.0)) for _ in range(36)]
    assert all(turns[:18]) and not all(turns)  # blocked once the long rear swings towards the wall


def test_boxes_block_the_robot(room):
    body = SimBody(room(), (2500, 2000, 0), noise=NO_NOISE)
    for _ in range(50):
        body.advance(20.0, 0.0)
    assert body.true_pose[0] == pytest.approx(2900 - PIONEER_2DX.front_mm, abs=20)


def test_a_standing_person_blocks_and_a_walking_one_passes(room):
    standing = "people:\n  - {name: p, path: [[2600, 2000]], speed_mm_s: 0, radius_mm: 200, height_mm: 1700, surface: wall}"
    body = SimBody(room(standing), (1500, 2000, 0), noise=NO_NOISE)
    for _ in range(60):
        body.advance(20.0, 0.0)
    assert body.true_pose[0] == pytest.approx(2400 - PIONEER_2DX.front_mm, abs=20)
    walking = ("people:\n  - {name: p, path: [[1500, 1000], [1500, 3000]], speed_mm_s: 500, "
               "radius_mm: 200, height_mm: 1700, surface: wall}")
    body = SimBody(room(walking), (1900, 2000, 0), noise=NO_NOISE)
    body.time_s = 2.0  # the walker stands on the robot's tail
    assert body.collides(body.true_pose)
    assert body.advance(20.0, 0.0) is True  # the robot may still drive away


def test_a_colliding_start_is_refused(room):
    with pytest.raises(SimError, match="collides"):
        SimBody(room(), (3000, 2000, 0))
    with pytest.raises(SimError, match="no place"):
        SimBody(load_world("default"), "nowhere")


def test_every_place_of_every_world_is_free():
    for name in ("default", "default-day2", "default-changed"):
        world = replace(load_world(name), people=())  # people walk on; the places stay free
        body = SimBody(world, noise=NO_NOISE)
        for place in world.places.values():
            assert not body.collides(place.pose, t_s=0.0), (name, place.name)


def _grid_actions(body: SimBody, start, goal) -> int:
    """Fewest 500 mm moves and 90 deg turns from start to goal (free cells only)."""
    def key(p):
        return (round(p[0]), round(p[1]), round(p[2]) % 360)

    frontier, seen = deque([(key(start), 0)]), {key(start)}
    while frontier:
        (x, y, th), n = frontier.popleft()
        if (x, y, th) == key(goal):
            return n
        step = (round(x + 500 * math.cos(math.radians(th))), round(y + 500 * math.sin(math.radians(th))), th)
        for nxt in (step, (x, y, (th + 90) % 360), (x, y, (th - 90) % 360)):
            if nxt not in seen and not body.collides(nxt):
                seen.add(nxt)
                frontier.append((nxt, n + 1))
    return -1


def test_scenario_goals_are_reachable_on_the_grid_and_several_turns_away():
    world = load_world("default")
    body = SimBody(world, noise=NO_NOISE)
    for scenario in world.scenarios:
        for start in scenario.starts:
            actions = _grid_actions(body, world.place(start).pose, world.place(scenario.goal).pose)
            assert actions >= 6, (scenario.name, start, actions)


# -- actuation noise ---------------------------------------------------------------


def _drive_once(body: SimBody, distance_mm: float, steps: int) -> None:
    for _ in range(steps):
        body.advance(distance_mm / steps, 0.0)
    body.advance(0.0, 0.0)  # stop: the next move draws its own slip


def test_distance_and_heading_errors_have_the_configured_statistics():
    noise = ActuationNoise(distance_slip_sigma=0.02, heading_slip_deg_per_m=2.0, rotation_slip_sigma=0.0)
    world = load_world("default")
    errors, headings = [], []
    body = SimBody(world, (1000, 2000, 0), noise=noise, seed=7)
    for _ in range(300):
        body.place_at((1000, 2000, 0))
        _drive_once(body, 500.0, 10)
        x, y, theta = body.true_pose
        errors.append(x - 1500.0 if abs(theta) < 45 else math.nan)
        headings.append(theta)
    errors, headings = np.array(errors), np.array(headings)
    assert abs(errors.mean()) < 3 * 10.0 / math.sqrt(300)
    assert errors.std() == pytest.approx(500 * 0.02, rel=0.15)
    assert headings.std() == pytest.approx(0.5 * 2.0, rel=0.15)


def test_turn_errors_have_the_configured_statistics():
    noise = ActuationNoise(distance_slip_sigma=0.0, heading_slip_deg_per_m=0.0, rotation_slip_sigma=0.03)
    body = SimBody(load_world("default"), (2000, 3000, 0), noise=noise, seed=11)
    errors = []
    for _ in range(300):
        body.place_at((2000, 3000, 0))
        for _ in range(9):
            body.advance(0.0, math.radians(10.0))
        body.advance(0.0, 0.0)
        errors.append(body.true_pose[2] - 90.0)
    errors = np.array(errors)
    assert abs(errors.mean()) < 3 * 2.7 / math.sqrt(300)
    assert errors.std() == pytest.approx(90 * 0.03, rel=0.15)
    assert body.true_pose[:2] == (2000.0, 3000.0)  # a turn in place does not move the centre


def test_a_seed_fixes_the_true_path_and_the_sonar_noise():
    def run(seed: int):
        body = SimBody(load_world("default"), "scenario23-start", seed=seed, record_truth=True)
        readings = []
        for _ in range(3):
            _drive_once(body, 500.0, 10)
            for _ in range(9):
                body.advance(0.0, math.radians(10.0))
            body.advance(0.0, 0.0)
            readings.append(body.sonar_ranges_mm(P2DX_FRONT_SONARS))
        return body.truth_log, readings

    assert run(5) == run(5)
    assert run(5) != run(6)


def test_truth_log_records_every_move_with_the_time():
    body = SimBody(load_world("default"), "scenario23-start", noise=NO_NOISE, record_truth=True)
    body.time_s = 1.5
    body.advance(100.0, 0.0)
    body.advance(0.0, 0.0)
    assert body.truth_log == [(0.0, 2000.0, 500.0, 90.0), (1.5, pytest.approx(2000.0), 600.0, 90.0)]
    assert SimBody(load_world("default"), noise=NO_NOISE).truth_log is None
