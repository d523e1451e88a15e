"""A link that dies one way must not leave the robot driving blind.

Everything runs on the fake robot and a ``VirtualClock``: the times asserted are
robot time, decided by the clock, not by the machine's load.
"""

from __future__ import annotations

import itertools

import pytest

from body.arcos import commands as cmd
from body.blindstop import BlindStop
from body.client import LinkStatus, PioneerClient
from body.controller import BodyController
from body.errors import BodyError, LinkLostError
from body.fakerobot import FirmwareState, register_fake_robot, unregister_fake_robot
from memory.clock import VirtualClock

_names = itertools.count()
STALE_S = 1.0  # [s] the client's stale-SIP bound in these tests (the default)


@pytest.fixture
def rig():
    clock = VirtualClock()
    with clock.participant():
        name = f"deadlink{next(_names)}"
        robot = register_fake_robot(name, clock=clock)
        client = PioneerClient(f"fakepioneer://{name}", clock, stop_at_exit=False, warn=lambda _msg: None,
                               sip_stale_s=STALE_S)
        client.connect()
        controller = BodyController(client, clock)
        try:
            yield clock, robot, client, controller
        finally:
            client.close()
            unregister_fake_robot(name)


def _drive_then_cut(clock, robot, client, controller, cut) -> float:
    """An 8 m move at full speed, then ``cut()``; the controller polled on for 12 s.
    Returns the cut's time [s, clock]."""
    controller.start_move(8000.0, timeout_s=60.0)
    assert client.wait_for_state(lambda st: st.x_mm > 1000.0 and st.moving, 10.0)
    cut_s = clock.now()
    cut()
    while clock.now() < cut_s + 12.0:
        clock.sleep(0.1)
        try:
            controller.poll()
        except LinkLostError:
            break
    return cut_s


def test_silent_robot_is_stopped_within_two_seconds(rig):
    clock, robot, client, controller = rig
    cut_s = _drive_then_cut(clock, robot, client, controller, robot.go_silent)
    assert robot.last_driven_s is not None
    assert robot.last_driven_s - cut_s <= 2.0
    assert robot.drive.trans_vel_mm_s == 0.0
    assert [c.number for c in robot.received if c.time_s > cut_s and c.number == cmd.E_STOP]


def test_deaf_robot_is_stopped_by_its_watchdog_within_two_seconds(rig):
    clock, robot, client, controller = rig
    cut_s = _drive_then_cut(clock, robot, client, controller, robot.go_deaf)
    assert robot.last_driven_s - cut_s <= 2.0
    assert robot.watchdog_tripped


def test_stale_sips_stop_the_pulses_and_the_reconnect_closes_first(rig):
    clock, robot, client, controller = rig
    client.send(cmd.vel(300))
    clock.sleep(1.0)
    cut_s = clock.now()
    robot.go_silent()
    assert clock.wait_for(lambda: "reconnect 1 failed" in client.link.reason, 20.0)
    late = [c for c in robot.received if c.time_s > cut_s + STALE_S + 0.5]
    # Nothing feeds the open session's watchdog after the stop (a SYNC0 is a PULSE to
    # an open robot); the reconnect's first packet is CLOSE.
    served = [c.number for c in late if c.state == FirmwareState.OPEN]
    assert served == [cmd.CLOSE]
    assert late[0].number == cmd.CLOSE
    assert not robot.is_open


def test_fresh_sips_after_a_stale_spell_let_commands_through_again(rig):
    clock, robot, client, controller = rig
    robot.go_silent()
    clock.sleep(STALE_S + 0.5)
    assert not client.send(cmd.vel(200))  # blind: refused
    assert client.sips_stale
    robot.speak_again()
    assert client.wait_for_sips(2, 1.0)
    assert not client.sips_stale
    assert client.link.status == LinkStatus.CONNECTED
    assert client.send(cmd.vel(200))
    assert client.wait_for_state(lambda st: st.vel_mm_s > 100.0, 3.0)


@pytest.mark.parametrize("bound_s", [0.0, -1.0, 2.0, 5.0])
def test_a_stale_bound_not_below_the_robot_watchdog_is_refused(bound_s):
    with pytest.raises(BodyError, match="sip_stale_s") as caught:
        PioneerClient("fakepioneer://unused", VirtualClock(), stop_at_exit=False, sip_stale_s=bound_s)
    assert "\n" not in str(caught.value)


def test_the_blind_stop_is_stop_then_one_e_stop_then_silence_until_seen():
    blind = BlindStop(estop_after_s=0.2)
    assert not blind.active and not blind.refuses(cmd.vel(100))
    assert blind.due(10.0) == cmd.stop()
    assert blind.active and blind.refuses(cmd.pulse()) and blind.refuses(cmd.vel(100))
    assert not blind.refuses(cmd.stop()) and not blind.refuses(cmd.e_stop())
    assert blind.due(10.1) is None
    assert blind.due(10.25) == cmd.e_stop()
    assert blind.due(11.0) is None
    assert blind.clear(11.5) == pytest.approx(1.5)
    assert not blind.active and blind.clear(12.0) is None
    assert blind.due(13.0) == cmd.stop()  # blind again: the whole sequence again
