"""The fake Pioneer through raw bytes only: a client written by hand in each test."""

from __future__ import annotations

import itertools

import pytest
import serial

from body.arcos import commands as cmd
from body.arcos.params import params_for
from body.arcos.receiver import PacketReceiver
from body.arcos.identity import decode_sync2_reply
from body.arcos.sip import OdometryTracker, decode_sip, is_sip
from body.robotstate import compose, relative
from body.fakerobot import (
    DriveLimits,
    FakePioneer,
    FirmwareDrive,
    parse_fake_url,
    register_fake_robot,
    unregister_fake_robot,
)
from body.world import EmptyWorld
from memory.clock import VirtualClock

_names = itertools.count()


class WallAhead(EmptyWorld):
    """The true pose moves along x only; the wheels stall beyond x = 300 mm."""

    def __init__(self, wall_x_mm: float = 300.0) -> None:
        self.x_mm = 0.0
        self.wall_x_mm = wall_x_mm

    def advance(self, wheel_distance_mm, wheel_rotation_rad):
        if self.x_mm + wheel_distance_mm > self.wall_x_mm:
            return False
        self.x_mm += wheel_distance_mm
        return True


class NearSonars(EmptyWorld):
    def sonar_ranges_mm(self, sonar_poses):
        return [1000.0 + 10.0 * heading for _x, _y, heading in sonar_poses]


@pytest.fixture
def clock():
    clock = VirtualClock()
    with clock.participant():
        yield clock


class RawClient:
    """The client side, by hand: a port, a receiver, the packets so far."""

    def __init__(self, url: str, clock: VirtualClock) -> None:
        self.clock = clock
        self.port = serial.serial_for_url(url, timeout=0.05)
        self.receiver = PacketReceiver()
        self.params = params_for("Pioneer", "p2dx")

    def send(self, frame: bytes) -> None:
        self.port.write(frame)

    def packets(self, seconds: float) -> list[bytes]:
        """Every packet that arrives within ``seconds`` of virtual time."""
        end = self.clock.now() + seconds
        found: list[bytes] = []
        while self.clock.now() < end - 1e-9:
            found += self.receiver.data_received(self.port.read(4096))
        return found

    def sips(self, seconds: float):
        return [decode_sip(p, self.params) for p in self.packets(seconds) if is_sip(p)]

    def open_session(self) -> None:
        for n in (cmd.SYNC0, cmd.SYNC1, cmd.SYNC2):
            self.send(cmd.sync(n))
            self.packets(0.2)
        self.send(cmd.open_())
        self.send(cmd.enable(True))


def make_robot(clock, **options):
    name = f"raw{next(_names)}"
    robot = register_fake_robot(name, clock=clock, **options)
    return name, robot


@pytest.fixture
def robot_and_client(clock):
    name, robot = make_robot(clock)
    client = RawClient(f"fakepioneer://{name}", clock)
    yield robot, client
    client.port.close()
    unregister_fake_robot(name)


def test_exactly_180_deg_is_folded_the_same_way_by_the_robot_and_the_client():
    drive = FirmwareDrive(DriveLimits())
    for heading_deg in (180.0, -180.0, 540.0):
        drive.set_heading(heading_deg)
        assert drive.heading_goal_deg == 180.0
    assert relative((0.0, 0.0, 0.0), (0.0, 0.0, -180.0))[2] == 180.0
    assert compose((0.0, 0.0, 90.0), (0.0, 0.0, 90.0))[2] == 180.0


def test_handshake_echoes_sync0_sync1_and_names_the_robot(clock):
    name, robot = make_robot(clock, name="Robbie", subclass="p3dx")
    client = RawClient(f"fakepioneer://{name}", clock)
    try:
        client.send(cmd.sync(cmd.SYNC0))
        assert client.packets(0.2) == [b"\x00"]
        client.send(cmd.sync(cmd.SYNC1))
        assert client.packets(0.2) == [b"\x01"]
        client.send(cmd.sync(cmd.SYNC2))
        (reply,) = client.packets(0.2)
        identity = decode_sync2_reply(reply)
        assert (identity.name, identity.robot_class, identity.subclass) == ("Robbie", "Pioneer", "p3dx")
    finally:
        unregister_fake_robot(name)


def test_out_of_order_sync_is_not_answered_with_an_identity(robot_and_client):
    robot, client = robot_and_client
    client.send(cmd.sync(cmd.SYNC2))
    assert client.packets(0.3) == []
    assert not robot.is_open


def test_sips_flow_every_100_ms_only_after_open(robot_and_client):
    robot, client = robot_and_client
    for n in (cmd.SYNC0, cmd.SYNC1, cmd.SYNC2):
        client.send(cmd.sync(n))
    client.packets(0.2)
    assert client.sips(1.0) == []
    client.send(cmd.open_())
    assert 9 <= len(client.sips(1.0)) <= 11


def test_move_500_mm_reaches_the_odometry_in_robot_units(robot_and_client):
    robot, client = robot_and_client
    client.open_session()
    client.send(cmd.move(500))
    tracker = OdometryTracker(client.params)
    sips = client.sips(4.0)
    for sip in sips:
        tracker.update(sip)
    assert any(s.moving for s in sips)
    assert not sips[-1].moving
    assert tracker.x_mm == pytest.approx(500.0, abs=1.0)
    assert robot.odometry_pose[0] == pytest.approx(500.0, abs=0.1)


def test_dhead_90_turns_counter_clockwise(robot_and_client):
    robot, client = robot_and_client
    client.open_session()
    client.send(cmd.dhead(90))
    sips = client.sips(3.0)
    assert sips[-1].theta_deg == pytest.approx(90.0, abs=0.2)
    assert max(s.rot_vel_deg_s for s in sips) > 0


def test_velocity_respects_setv_and_the_acceleration_limit(robot_and_client):
    robot, client = robot_and_client
    client.open_session()
    client.send(cmd.setv(200))
    client.send(cmd.vel(1000))
    sips = client.sips(0.3)
    assert sips[0].vel_mm_s <= 300.0 * 0.1 + 1.0  # first cycle: at most accel x 100 ms
    sips = client.sips(2.0)
    assert max(s.vel_mm_s for s in sips) == pytest.approx(200.0, abs=1.0)


def test_motors_do_not_move_until_enabled(robot_and_client):
    robot, client = robot_and_client
    for n in (cmd.SYNC0, cmd.SYNC1, cmd.SYNC2):
        client.send(cmd.sync(n))
    client.send(cmd.open_())
    client.send(cmd.move(500))
    sips = client.sips(2.0)
    assert not any(s.motors_enabled for s in sips)
    assert robot.odometry_pose == (0.0, 0.0, 0.0)
    client.send(cmd.enable(True))
    client.sips(3.0)
    assert robot.odometry_pose[0] == pytest.approx(500.0, abs=0.1)


def test_watchdog_halts_the_drive_without_commands_and_a_pulse_resumes(robot_and_client):
    robot, client = robot_and_client
    client.open_session()
    client.send(cmd.vel(200))
    client.sips(4.0)  # the client says nothing for 4 s
    assert robot.watchdog_tripped
    halted_at = robot.odometry_pose[0]
    client.sips(1.0)
    assert robot.odometry_pose[0] == pytest.approx(halted_at, abs=0.01)
    assert halted_at < 200.0 * 2.5
    client.send(cmd.pulse())
    client.sips(1.0)
    assert robot.odometry_pose[0] > halted_at + 50.0


def test_stall_stops_the_wheels_and_sets_the_flags(clock):
    name, robot = make_robot(clock, world=WallAhead(300.0))
    client = RawClient(f"fakepioneer://{name}", clock)
    try:
        client.open_session()
        client.send(cmd.move(1000))
        sips = client.sips(3.0)
        assert any(s.left_stalled and s.right_stalled for s in sips)
        assert robot.odometry_pose[0] <= 300.0
        assert not sips[-1].moving
    finally:
        unregister_fake_robot(name)


def test_sonars_report_the_world_round_robin(clock):
    name, robot = make_robot(clock, world=NearSonars(), sonars_per_sip=3)
    client = RawClient(f"fakepioneer://{name}", clock)
    try:
        client.open_session()
        sips = client.sips(1.0)
        assert all(len(s.sonar) == 3 for s in sips)
        heard = {n: r for s in sips for n, r in s.sonar}
        assert sorted(heard) == list(range(8))
        poses = client.params.sonar_poses
        for n, range_mm in heard.items():
            assert range_mm == pytest.approx(1000.0 + 10.0 * poses[n][2], abs=0.5)
    finally:
        unregister_fake_robot(name)


def test_vel2_is_recomposed_into_translation_and_rotation(robot_and_client):
    robot, client = robot_and_client
    client.open_session()
    client.send(cmd.vel2(100, 300))
    sips = client.sips(1.5)
    assert sips[-1].vel_mm_s == pytest.approx(200.0, abs=2.0)
    assert sips[-1].rot_vel_deg_s > 0


def test_close_stops_the_robot_and_returns_to_the_handshake(robot_and_client):
    robot, client = robot_and_client
    client.open_session()
    client.send(cmd.vel(300))
    client.sips(1.0)
    client.send(cmd.close())
    client.packets(0.2)
    assert client.sips(1.0) == []
    assert not robot.moving
    client.send(cmd.sync(cmd.SYNC0))
    assert client.packets(0.2) == [b"\x00"]


def test_e_stop_halts_at_once(robot_and_client):
    robot, client = robot_and_client
    client.open_session()
    client.send(cmd.vel(400))
    client.sips(2.0)
    client.send(cmd.e_stop())
    sips = client.sips(0.3)
    assert sips[0].vel_mm_s == 0.0


def test_unplugged_port_raises_like_a_pulled_usb_adapter(robot_and_client):
    robot, client = robot_and_client
    client.open_session()
    robot.unplug(for_s=1.0)
    with pytest.raises(serial.SerialException):
        client.port.read(10)
    with pytest.raises(serial.SerialException):
        client.port.write(cmd.pulse())
    url = client.port.port
    with pytest.raises(serial.SerialException, match="could not open"):
        serial.serial_for_url(url)
    robot.clock.sleep(1.2)
    serial.serial_for_url(url).close()


def test_silent_robot_sends_nothing_but_still_listens(robot_and_client):
    robot, client = robot_and_client
    client.open_session()
    robot.go_silent()
    client.send(cmd.move(200))
    assert client.packets(1.0) == []
    client.sips(2.0)
    assert robot.odometry_pose[0] == pytest.approx(200.0, abs=0.1)


def test_corrupted_bytes_cost_packets_but_the_stream_recovers(clock):
    name, robot = make_robot(clock, corrupt=0.01, seed=3)
    client = RawClient(f"fakepioneer://{name}", clock)
    try:
        client.open_session()
        sips = client.sips(3.0)
        assert 10 <= len(sips) < 31
        assert client.receiver.bad_checksums + client.receiver.garbage_bytes > 0
    finally:
        unregister_fake_robot(name)


def test_babble_never_frames_a_packet(clock):
    name, robot = make_robot(clock, babble=True)
    client = RawClient(f"fakepioneer://{name}", clock)
    try:
        client.send(cmd.sync(cmd.SYNC0))
        assert client.packets(1.0) == []
        assert client.receiver.garbage_bytes > 100
    finally:
        unregister_fake_robot(name)


def test_url_options_are_parsed_and_unknown_ones_refused():
    name, options = parse_fake_url("fakepioneer://arena?seed=4&subclass=p3dx&drop=0.1&silent=1&class=Pioneer")
    assert name == "arena"
    assert options == {"seed": 4, "subclass": "p3dx", "drop": 0.1, "silent": True, "robot_class": "Pioneer"}
    with pytest.raises(ValueError, match="unknown option 'speed'"):
        parse_fake_url("fakepioneer://arena?speed=3")
    with pytest.raises(serial.SerialException, match="unknown option"):
        serial.serial_for_url("fakepioneer://arena?speed=3")


def test_fault_fractions_are_checked():
    with pytest.raises(ValueError, match="fractions"):
        FakePioneer(clock=VirtualClock(), drop=1.5)
