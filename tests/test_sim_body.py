"""The arena plugged into the fake Pioneer: real ARCOS bytes move the true pose."""

from __future__ import annotations

import math

import pytest

from body.client import PioneerClient
from body.controller import BodyController
from body.fakerobot import register_fake_robot, unregister_fake_robot
from memory.clock import VirtualClock
from sim.motion import NO_NOISE, ActuationNoise, SimBody
from sim.world import load_world


@pytest.fixture
def drive():
    opened = []

    def connect(name: str, start, noise=NO_NOISE):
        clock = VirtualClock()
        body = SimBody(load_world("default"), start, seed=3, noise=noise, clock=clock, record_truth=True)
        register_fake_robot(name, world=body, clock=clock)
        client = PioneerClient(f"fakepioneer://{name}", clock)
        opened.append((name, client))
        with clock.participant():
            client.connect()
        return body, BodyController(client, clock), clock

    yield connect
    for name, client in opened:
        client.close()
        unregister_fake_robot(name)


def test_a_500_mm_move_moves_the_true_pose_500_mm(drive):
    body, controller, clock = drive("sim-move", "scenario23-start")
    with clock.participant():
        result = controller.move(500)
    assert result.outcome == "done"
    x, y, theta = body.true_pose
    assert math.hypot(x - 2000, y - 500) == pytest.approx(500, abs=15)
    assert theta == pytest.approx(90, abs=1)
    assert body.truth_log[-1][0] > 0  # the log carries the clock's time


def test_driving_into_the_arena_wall_stalls(drive):
    body, controller, clock = drive("sim-wall", (2000, 3500, 90))
    with clock.participant():
        result = controller.move(500)
    assert result.outcome == "stalled"
    assert body.true_pose[1] < 4000 - body.footprint.front_mm
    assert body.true_pose[1] > 3500 + 200


def test_odometry_drifts_from_the_truth_with_slip(drive):
    noise = ActuationNoise(distance_slip_sigma=0.05, heading_slip_deg_per_m=0.0, rotation_slip_sigma=0.0)
    body, controller, clock = drive("sim-slip", "scenario1-start-a", noise=noise)
    with clock.participant():
        result = controller.move(500)
    assert result.outcome == "done"
    assert result.distance_mm == pytest.approx(500, abs=15)  # odometry: what the wheels did
    travelled = body.true_pose[0] - 500
    assert abs(travelled - result.distance_mm) > 1.0  # the truth slipped away from it
