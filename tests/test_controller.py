"""BodyController over a PioneerClient over the fake robot's bytes.

Set ROBOT_PORT to run the plain-motion tests on a real robot (in real time, with
room to drive 0.5 m); the fault tests need the fake robot and are skipped then.
"""

from __future__ import annotations

import itertools
import math
import os

import pytest

from body.arcos import commands as cmd
from body.arcos.sip import SonarReading
from body.client import PioneerClient, RobotState
from body.controller import BodyController, FrontSonarCheck, MotionLimits, MotionResult
from body.errors import BodyError, LinkLostError, MotorsError
from body.fakerobot import register_fake_robot, unregister_fake_robot
from body.world import SONAR_MAX_RANGE_MM, EmptyWorld
from memory.clock import RealClock, VirtualClock
from memory.outcome import Outcome

ROBOT_PORT = os.environ.get("ROBOT_PORT")
needs_fake = pytest.mark.skipif(ROBOT_PORT is not None, reason="needs the fake robot's test worlds")
_names = itertools.count()


class TruePose(EmptyWorld):
    """Integrates the true pose, as a sim world would."""

    def __init__(self) -> None:
        self.x_mm = self.y_mm = self.theta_rad = 0.0

    def advance(self, wheel_distance_mm, wheel_rotation_rad):
        if not self.allowed(wheel_distance_mm):
            return False
        mid = self.theta_rad + wheel_rotation_rad / 2.0
        self.x_mm += wheel_distance_mm * math.cos(mid)
        self.y_mm += wheel_distance_mm * math.sin(mid)
        self.theta_rad += wheel_rotation_rad
        return True

    def allowed(self, wheel_distance_mm: float) -> bool:
        return True


class WallAt300(TruePose):
    """The wheels stall beyond x = 300 mm (the wall the sonars do not see)."""

    def allowed(self, wheel_distance_mm):
        return self.x_mm + wheel_distance_mm * math.cos(self.theta_rad) <= 300.0


class WallAhead(TruePose):
    """A wall across the x axis at 1000 mm that the front sonars hear."""

    def sonar_ranges_mm(self, sonar_poses):
        ranges = []
        for x, _y, heading in sonar_poses:
            if abs(heading) > 45:
                ranges.append(SONAR_MAX_RANGE_MM)
            else:
                ranges.append(max(0.0, (1000.0 - self.x_mm - x) / math.cos(math.radians(heading))))
        return ranges


@pytest.fixture
def clock():
    clock = RealClock() if ROBOT_PORT else VirtualClock()
    with clock.participant():
        yield clock


def connect(clock, world=None, **controller_options):
    if ROBOT_PORT:
        url, robot, name = ROBOT_PORT, None, None
    else:
        name = f"ctl{next(_names)}"
        robot = register_fake_robot(name, world=world, clock=clock)
        url = f"fakepioneer://{name}"
    client = PioneerClient(url, clock, stop_at_exit=False, warn=lambda _msg: None)
    client.connect()
    return robot, client, BodyController(client, clock, **controller_options), name


@pytest.fixture
def rig(clock, request):
    world = getattr(request, "param", None)
    made = connect(clock, world() if world else None, obstacle=300.0)
    yield made
    robot, client, _controller, name = made
    client.close()
    if name:
        unregister_fake_robot(name)


def test_a_500_mm_move_ends_within_one_percent(rig):
    _robot, client, controller, _ = rig
    result = controller.move(500.0)
    assert result.outcome == "done"
    assert result.distance_mm == pytest.approx(500.0, rel=0.01)
    assert client.state.x_mm == pytest.approx(500.0, rel=0.01)
    assert result.duration_s > 0


@pytest.mark.parametrize("degrees", [90.0, -90.0])
def test_a_90_degree_turn_ends_within_one_degree(rig, degrees):
    _robot, client, controller, _ = rig
    result = controller.turn(degrees)
    assert result.outcome == "done"
    assert result.rotation_deg == pytest.approx(degrees, abs=1.0)
    assert client.state.theta_deg == pytest.approx(degrees, abs=1.0)
    assert abs(result.distance_mm) < 1.0


@needs_fake
def test_a_turn_beyond_180_degrees_is_done_in_parts(rig):
    _robot, _client, controller, _ = rig
    result = controller.turn(270.0)
    assert result.outcome == "done"
    assert result.rotation_deg == pytest.approx(270.0, abs=1.0)


def test_the_x_second_rule_ends_a_long_move_as_timeout(rig):
    robot, client, controller, _ = rig
    result = controller.move(3000.0, timeout_s=1.5)
    assert result.outcome == "timeout"
    assert 0.0 < result.distance_mm < 3000.0
    assert 1.5 <= result.duration_s <= 1.5 + 3.0  # the X seconds, then braking to rest
    assert not client.state.moving
    assert client.state.x_mm == pytest.approx(result.distance_mm, abs=1.0)


@needs_fake
@pytest.mark.parametrize("rig", [WallAt300], indirect=True)
def test_a_wall_stalls_the_wheels_and_the_move_ends_stalled(rig):
    robot, _client, controller, _ = rig
    result = controller.move(1000.0)
    assert result.outcome == "stalled"
    assert result.distance_mm == pytest.approx(300.0, abs=5.0)
    assert robot.world.x_mm <= 300.0


@needs_fake
@pytest.mark.parametrize("rig", [WallAhead], indirect=True)
def test_a_near_sonar_echo_ends_the_move_as_obstacle_and_back_off_follows(rig):
    robot, client, controller, _ = rig
    result = controller.move(1000.0)
    assert result.outcome == "obstacle"
    assert result.distance_mm < 1000.0 - 166.0 - 250.0
    assert not client.state.moving
    assert robot.commands_named(cmd.E_STOP)
    backed = controller.move(-300.0, check_obstacle=False)
    assert backed.outcome == "done"
    assert backed.distance_mm == pytest.approx(-300.0, rel=0.01)


@needs_fake
@pytest.mark.parametrize("seed", [7, 8])
def test_a_noisy_line_costs_packets_but_not_the_move(clock, seed):
    name = f"ctl{next(_names)}"
    robot = register_fake_robot(name, clock=clock, drop=0.003, corrupt=0.003, seed=seed)
    client = PioneerClient(f"fakepioneer://{name}", clock, stop_at_exit=False, warn=lambda _msg: None)
    try:
        client.connect()
        controller = BodyController(client, clock)
        for _ in range(3):
            result = controller.move(500.0)
            assert result.outcome == "done"
            assert result.distance_mm == pytest.approx(500.0, rel=0.01)
        assert robot.odometry_pose[0] == pytest.approx(1500.0, rel=0.01)
    finally:
        client.close()
        unregister_fake_robot(name)


@needs_fake
def test_a_callable_obstacle_check_is_honoured(clock):
    robot, client, controller, name = connect(clock, obstacle=lambda st: st.x_mm > 150.0)
    try:
        result = controller.move(500.0)
        assert result.outcome == "obstacle"
        assert 150.0 < result.distance_mm < 250.0
    finally:
        client.close()
        unregister_fake_robot(name)


def test_start_and_poll_do_not_block(rig, clock):
    _robot, client, controller, _ = rig
    controller.start_move(200.0)
    started = clock.now()
    assert controller.poll() is None
    assert clock.now() == started
    result = None
    while result is None:
        client.wait_for_sips(1, 0.5)
        result = controller.poll()
    assert result.outcome == "done"
    assert not controller.busy


@needs_fake
def test_the_move_survives_a_cable_pulled_mid_move(rig):
    robot, client, controller, _ = rig
    controller.start_move(1000.0, timeout_s=20.0)
    client.wait_for_state(lambda st: st.x_mm > 300.0, 5.0)
    robot.unplug(for_s=1.5)
    result = None
    while result is None:
        client.clock.sleep(0.1)
        result = controller.poll()
    assert result.outcome == "done"
    assert result.distance_mm == pytest.approx(1000.0, rel=0.01)
    assert client.link.sessions == 2


@needs_fake
def test_a_silent_robot_ends_the_move_with_link_lost_and_its_reason(rig):
    robot, client, controller, _ = rig
    controller.start_move(500.0, timeout_s=200.0)
    robot.go_silent()
    with pytest.raises(LinkLostError, match="no SIP .* for 8"):
        while controller.poll() is None:
            client.clock.sleep(0.2)


@needs_fake
def test_an_exception_inside_a_blocking_move_still_stops_the_motors(clock):
    def broken_check(state):
        if state.x_mm > 100.0:
            raise RuntimeError("sensor bug")
        return False

    robot, client, controller, name = connect(clock, obstacle=broken_check)
    try:
        with pytest.raises(RuntimeError, match="sensor bug"):
            controller.move(1000.0)
        assert robot.commands_named(cmd.STOP)
        client.wait_for_sips(20, 5.0)
        assert not robot.moving
    finally:
        client.close()
        unregister_fake_robot(name)


@needs_fake
def test_a_pressed_estop_is_a_motors_error_not_a_timeout(rig):
    robot, client, controller, _ = rig
    robot.press_estop()
    client.wait_for_state(lambda st: st.estop_pressed and not st.motors_enabled, 1.0)
    with pytest.raises(MotorsError, match="stay disabled") as caught:
        controller.move(500.0)
    assert "\n" not in str(caught.value)
    assert robot.odometry_pose == (0.0, 0.0, 0.0)
    robot.press_estop(False)
    assert controller.move(200.0).outcome == "done"


def _poll_until_ended(client, controller, wait_s: float = 10.0):
    for _ in range(int(wait_s / 0.05)):
        ended = controller.poll_action()
        if ended is not None:
            return ended
        client.wait_for_sips(1, 0.2)
    raise AssertionError("the action never ended")


def test_a_stop_mid_move_ends_it_as_stopped_with_the_odometry_of_the_braking_too(rig):
    robot, client, controller, _ = rig
    controller.start_action(2000.0, 0.0, timeout_s=10.0)
    client.wait_for_state(lambda st: st.x_mm > 300.0, 5.0)
    controller.stop()
    assert controller.busy
    outcome, distance_mm, rotation_deg = _poll_until_ended(client, controller)
    assert outcome is Outcome.STOPPED and not controller.busy
    assert not client.state.moving
    assert 300.0 < distance_mm < 2000.0
    assert distance_mm == pytest.approx(client.state.x_mm, abs=1.0)
    assert rotation_deg == pytest.approx(0.0, abs=0.5)


@needs_fake
def test_an_emergency_stop_brakes_with_e_stop_and_still_reports_the_turn_so_far(rig):
    robot, client, controller, _ = rig
    controller.start_action(0.0, 90.0, timeout_s=10.0)
    client.wait_for_state(lambda st: st.theta_deg > 20.0, 5.0)
    controller.stop(emergency=True)
    outcome, distance_mm, rotation_deg = _poll_until_ended(client, controller)
    assert outcome == "stopped"
    assert robot.commands_named(cmd.E_STOP)
    assert 20.0 < rotation_deg < 90.0
    assert rotation_deg == pytest.approx(client.state.theta_deg, abs=0.5)


def test_a_stop_with_nothing_under_way_only_stops_the_wheels(rig):
    _robot, client, controller, _ = rig
    controller.stop()
    assert not controller.busy and controller.poll_action() is None


@needs_fake
def test_motion_limits_are_sent_and_obeyed(clock):
    limits = MotionLimits(trans_vel_max_mm_s=150.0, trans_accel_mm_s2=500.0, rot_vel_max_deg_s=30.0)
    robot, client, controller, name = connect(clock, limits=limits)
    try:
        fastest = []
        remove = client.add_state_listener(lambda st: fastest.append(st.vel_mm_s))
        result = controller.move(600.0)
        remove()
        assert result.outcome == "done"
        assert max(fastest) == pytest.approx(150.0, abs=2.0)
        assert result.duration_s > 600.0 / 150.0
        assert [c.argument for c in robot.commands_named(cmd.SETV)] == [150]
        turned = controller.turn(90.0)
        assert turned.duration_s > 90.0 / 30.0
    finally:
        client.close()
        unregister_fake_robot(name)


def test_motion_limits_must_be_positive():
    with pytest.raises(BodyError, match="trans_vel_max_mm_s"):
        MotionLimits(trans_vel_max_mm_s=-5.0).commands()


def test_front_sonar_check_uses_only_fresh_forward_readings():
    from body.arcos.params import params_for

    numbers = params_for("Pioneer", "p2dx").forward_sonars
    assert numbers == (2, 3, 4, 5)
    check = FrontSonarCheck(300.0, numbers, max_age_s=0.5)

    def state(readings):
        return RobotState(
            time_s=10.0, sip_count=1, session=1, x_mm=0.0, y_mm=0.0, theta_deg=0.0,
            vel_mm_s=0.0, rot_vel_deg_s=0.0, left_vel_mm_s=0.0, right_vel_mm_s=0.0,
            battery_v=12.5, left_stalled=False, right_stalled=False, front_bumpers=0,
            rear_bumpers=0, motors_enabled=True, moving=False, estop_pressed=False,
            sonar={n: SonarReading(r, t) for n, (r, t) in readings.items()},
        )  # fmt: skip

    assert check(state({3: (250.0, 9.9)}))
    assert not check(state({3: (250.0, 9.0)}))  # stale
    assert not check(state({0: (100.0, 9.9)}))  # a side sonar
    assert not check(state({}))


def test_motion_result_refuses_an_unknown_outcome():
    with pytest.raises(ValueError, match="outcome"):
        MotionResult("crashed", 0.0, 0.0, 0.0)
