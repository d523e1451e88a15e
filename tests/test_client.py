"""PioneerClient against the fake robot, bytes through a fakepioneer:// port.

Tests that need only a robot run against ``ROBOT_PORT`` when that environment
variable names a real one (e.g. /dev/ttyS0 or socket://localhost:8101), in real
time; tests that inject faults need the fake robot and are skipped then.
"""

from __future__ import annotations

import errno
import itertools
import os

import pytest

from body.arcos import commands as cmd
from body.client import LinkStatus, PioneerClient
from body.port import port_problem
from body.robotstate import compose, relative
from body.errors import HandshakeError, PortError
from body.fakerobot import register_fake_robot, unregister_fake_robot
from memory.clock import RealClock, VirtualClock

ROBOT_PORT = os.environ.get("ROBOT_PORT")
needs_fake = pytest.mark.skipif(ROBOT_PORT is not None, reason="injects faults into the fake robot")
_names = itertools.count()


@pytest.fixture
def clock():
    clock = RealClock() if ROBOT_PORT else VirtualClock()
    with clock.participant():
        yield clock


@pytest.fixture
def fake(clock):
    """A fake robot of its own for each test (None against a real robot)."""
    if ROBOT_PORT:
        yield None, ROBOT_PORT
        return
    name = f"client{next(_names)}"
    robot = register_fake_robot(name, clock=clock)
    yield robot, f"fakepioneer://{name}"
    unregister_fake_robot(name)


@pytest.fixture
def client(fake, clock):
    _robot, url = fake
    client = PioneerClient(url, clock, stop_at_exit=False, warn=lambda _msg: None)
    client.connect()
    yield client
    client.close()


def test_connect_reports_the_identity_and_picks_the_params(client):
    assert client.identity.robot_class == "Pioneer"
    assert client.params.subclass == client.identity.subclass.lower()
    assert client.link.status == LinkStatus.CONNECTED
    state = client.wait_for_sips(2, 1.0)
    assert state.motors_enabled
    assert state.pose == pytest.approx((0.0, 0.0, 0.0), abs=1.0)


@needs_fake
def test_identity_of_another_model_chooses_its_conversion_factors(clock):
    name = f"client{next(_names)}"
    robot = register_fake_robot(name, clock=clock, name="Pat", subclass="p3dx")
    try:
        with PioneerClient(f"fakepioneer://{name}", clock, stop_at_exit=False) as client:
            assert (client.identity.name, client.identity.subclass) == ("Pat", "p3dx")
            assert client.params.dist_conv_factor == pytest.approx(0.485)
            client.send(cmd.move(300))
            client.wait_for_state(lambda st: not st.moving and st.x_mm > 290, 5.0)
            assert client.state.x_mm == pytest.approx(robot.odometry_pose[0], abs=0.5)
    finally:
        unregister_fake_robot(name)


def test_states_reach_listeners_in_order(client):
    seen = []
    remove = client.add_state_listener(seen.append)
    client.wait_for_sips(5, 2.0)
    remove()
    count = len(seen)
    client.wait_for_sips(3, 2.0)
    assert count >= 5 and len(seen) == count
    assert [s.sip_count for s in seen] == sorted(s.sip_count for s in seen)
    assert all(b.time_s >= a.time_s for a, b in zip(seen, seen[1:]))


@needs_fake
def test_heartbeat_keeps_the_robot_watchdog_quiet(client, fake):
    robot, _url = fake
    client.clock.sleep(5.0)
    pulses = robot.commands_named(cmd.PULSE)
    assert len(pulses) >= 8
    gaps = [b.time_s - a.time_s for a, b in zip(pulses, pulses[1:])]
    assert max(gaps) <= 0.6
    assert not robot.watchdog_tripped


@needs_fake
def test_close_stops_the_motors_and_closes_the_connection(client, fake):
    robot, _url = fake
    client.send(cmd.vel(300))
    client.clock.sleep(1.0)
    assert robot.moving
    client.close()
    assert client.link.status == LinkStatus.CLOSED
    assert not robot.moving
    assert not robot.is_open
    assert robot.commands_named(cmd.STOP)


@needs_fake
def test_a_dead_client_leaves_the_robot_stopped_by_its_watchdog(fake, clock):
    robot, url = fake
    client = PioneerClient(url, clock, stop_at_exit=False)
    client.connect()
    client.send(cmd.vel(300))
    clock.sleep(0.5)
    died_s = clock.now()
    client.abandon()  # the process dies: its threads stop, nothing more is sent
    assert client.link.status == LinkStatus.CLOSED
    clock.sleep(3.0)
    assert robot.watchdog_tripped
    assert not robot.moving
    assert not [c for c in robot.received if c.time_s > died_s]


@needs_fake
def test_reconnects_after_the_cable_comes_back(client, fake):
    robot, _url = fake
    client.send(cmd.move(400))
    client.wait_for_state(lambda st: st.x_mm > 200, 5.0)
    robot.unplug(for_s=1.5)
    client.clock.wait_for(lambda: client.link.status == LinkStatus.BACKOFF, 1.0)
    assert "failed" in client.link.reason
    assert client.clock.wait_for(lambda: client.link.status == LinkStatus.CONNECTED, 10.0)
    assert client.link.sessions == 2
    state = client.wait_for_sips(2, 1.0)
    assert state.session == 2
    assert state.x_mm > 200  # the pose continues across the reconnect


@needs_fake
def test_silent_robot_drops_the_link_with_a_reason_then_gives_up(client, fake):
    robot, url = fake
    robot.go_silent()
    clock = client.clock
    assert clock.wait_for(lambda: client.link.status != LinkStatus.CONNECTED, 9.0)
    assert "no SIP" in client.link.reason and url in client.link.reason
    assert clock.wait_for(lambda: client.link.status == LinkStatus.FATAL, 60.0)
    assert "gave up after 5 reconnect attempts" in client.link.reason
    assert "nothing answered" in client.link.reason


@needs_fake
def test_a_robot_still_serving_an_earlier_client_is_closed_and_reconnected(fake, clock):
    robot, url = fake
    first = PioneerClient(url, clock, stop_at_exit=False)
    first.connect()
    first._closing = True  # vanishes without CLOSE: the robot keeps streaming SIPs
    clock.sleep(0.5)
    first._close_port()
    second = PioneerClient(url, clock, stop_at_exit=False)
    try:
        assert second.connect().name == "FakePioneer"
        assert robot.commands_named(cmd.CLOSE)
    finally:
        second.close()


def test_nonexistent_port_is_a_one_line_port_error():
    client = PioneerClient("/dev/ttyDOESNOTEXIST", VirtualClock(), stop_at_exit=False)
    with pytest.raises(PortError) as caught:
        client.connect()
    message = str(caught.value)
    assert "/dev/ttyDOESNOTEXIST" in message and "does not exist" in message
    assert "\n" not in message


def test_a_closed_tcp_port_is_a_port_error_about_mobilesim():
    with pytest.raises(PortError, match="nothing listens at socket://127.0.0.1:1.*8101"):
        PioneerClient("socket://127.0.0.1:1", VirtualClock(), stop_at_exit=False).connect()


@pytest.mark.parametrize(
    "problem, advice",
    [
        (OSError(errno.EACCES, "Permission denied"), "dialout"),
        (OSError(errno.EBUSY, "Device or resource busy"), "busy"),
        (OSError(errno.ENOENT, "No such file or directory"), "does not exist"),
        (OSError(errno.EIO, "Input/output error"), "Input/output error"),
    ],
)
def test_port_problems_name_the_port_and_what_to_check(problem, advice):
    message = port_problem("/dev/ttyUSB7", problem)
    assert "/dev/ttyUSB7" in message and advice in message and "\n" not in message


def test_unknown_url_scheme_is_a_port_error():
    with pytest.raises(PortError, match="nosuch://x"):
        PioneerClient("nosuch://x", VirtualClock(), stop_at_exit=False).connect()


@needs_fake
def test_garbage_answers_are_a_handshake_error_naming_the_baud_rate(clock):
    name = f"client{next(_names)}"
    register_fake_robot(name, clock=clock, babble=True)
    try:
        with pytest.raises(HandshakeError, match="garbage.*baud rate") as caught:
            PioneerClient(f"fakepioneer://{name}", clock, stop_at_exit=False).connect()
        assert "\n" not in str(caught.value)
    finally:
        unregister_fake_robot(name)


@needs_fake
def test_nothing_answering_is_a_handshake_error(clock):
    name = f"client{next(_names)}"
    register_fake_robot(name, clock=clock, silent=True)
    try:
        with pytest.raises(HandshakeError, match="nothing answered"):
            PioneerClient(f"fakepioneer://{name}", clock, stop_at_exit=False).connect()
    finally:
        unregister_fake_robot(name)


def test_a_loopback_plug_is_not_mistaken_for_a_robot():
    # loop:// echoes every byte: SYNC0 and SYNC1 come back right, SYNC2 without a name.
    with pytest.raises(HandshakeError, match="SYNC2"):
        PioneerClient("loop://", RealClock(), stop_at_exit=False, reply_timeout_s=0.05).connect()


def test_compose_and_relative_are_inverse():
    origin = (120.0, -40.0, 75.0)
    p = (300.0, 210.0, -150.0)
    back = compose(origin, relative(origin, p))
    assert back == pytest.approx(p)


@needs_fake
def test_the_handshake_gets_through_a_noisy_line(clock):
    # 2% of the bytes dropped and 2% bit-flipped, both ways: a link that still runs
    # at 1%. A round of six packets rarely survives; the handshake keeps trying.
    connected = []
    for seed in range(20):
        name = f"client{next(_names)}"
        register_fake_robot(name, clock=clock, seed=seed, drop=0.02, corrupt=0.02)
        try:
            with PioneerClient(f"fakepioneer://{name}", clock, stop_at_exit=False, warn=lambda _m: None) as client:
                connected.append(client.identity.name == "FakePioneer")
        except HandshakeError as exc:
            connected.append(str(exc))
        finally:
            unregister_fake_robot(name)
    assert connected == [True] * 20


@needs_fake
def test_a_handshake_lost_in_noise_names_the_noise(clock):
    name = f"client{next(_names)}"
    register_fake_robot(name, clock=clock, seed=3, drop=0.06, corrupt=0.06)
    try:
        with pytest.raises(HandshakeError) as caught:
            PioneerClient(f"fakepioneer://{name}", clock, stop_at_exit=False, handshake_budget_s=5.0).connect()
        message = str(caught.value)
        assert "noisy" in message and "checksum" in message and f"fakepioneer://{name}" in message
        assert "power-cycle" not in message and "\n" not in message
    finally:
        unregister_fake_robot(name)
