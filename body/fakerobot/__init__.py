"""A fake Pioneer 2: the ARCOS firmware emulated behind a serial port, bytes only.

``FakePioneer`` is the server side of the protocol. It never shares an object with the
client: it reads the client's packets with its own ``PacketReceiver`` and answers with
bytes, so every test of the client, the controller and the brain runs the real
protocol end to end. What it emulates, as the Pioneer operations manual describes:

* the handshake: SYNC0 and SYNC1 echoed, SYNC2 answered with name, class, subclass;
* after OPEN, one SIP every 100 ms, in the robot units of its ``RobotParams`` (so the
  client's decode must get mm and degrees right); CLOSE stops the robot and goes back
  to waiting for SYNC0; OPEN resets the odometry origin;
* MOVE, ROTATE, HEAD, DHEAD, DCHEAD, VEL, RVEL, VEL2, STOP, E_STOP and the limits
  SETV, SETA, SETRV, SETRA, integrated in 10 ms physics sub-steps up to the clock's
  present whenever a command arrives or a SIP is due; ENABLE gates the motors;
* its own watchdog: without a client packet for 2 s the drives halt, and resume when
  a packet arrives;
* the world: each sub-step asks ``BodyWorld.advance`` whether the wheels may turn; a
  refusal stalls the wheels (no odometry progress, stall flags in the next SIP, motion
  setpoints dropped). The 8 front sonars hear ``BodyWorld.sonar_ranges_mm``, a few
  sonars per SIP round-robin as the firmware fires them.

Faults for tests: ``drop`` and ``corrupt`` (fractions of bytes lost or bit-flipped, in
both directions, from a seeded generator), ``go_silent()`` (no more bytes from the
robot), ``go_deaf()`` (the client's bytes no longer reach the robot), ``babble``
(noise instead of the protocol, as at a wrong baud rate), ``press_estop()`` (motors
off, ENABLE refused),
``unplug()`` (every read and write on the open port raises ``serial.SerialException``,
like a pulled USB adapter; ``unplug(for_s=...)`` plugs it back in later).

Time: one participant thread per robot wakes every SIP cycle through the injected
clock; commands are handled in the writer's thread at the clock's present. With a
``VirtualClock`` shared with the client, a minute of driving costs milliseconds.

Where each part lives: ``drive`` (the servos and their limits), ``firmware`` (the
connection states, the command set, the cycle, the faults), ``reports`` (the SIP and
CONFIG it sends), ``cable`` (the robot's end of the port) and ``registry`` (the
names behind ``fakepioneer://NAME``). Everything is importable from here.
"""

from __future__ import annotations

import serial

from body.fakerobot.cable import CableLink
from body.fakerobot.drive import PHYSICS_STEP_S, DriveLimits, FirmwareDrive
from body.fakerobot.firmware import BATTERY_V, WATCHDOG_S, FakePioneer, FirmwareState, ReceivedCommand
from body.fakerobot.registry import (
    fake_robot,
    parse_fake_url,
    register_fake_robot,
    robot_for_url,
    unregister_fake_robot,
)
from body.fakerobot.reports import SIP_CYCLE_S

URL_HANDLER_PACKAGE = "body.urlhandler"
if URL_HANDLER_PACKAGE not in serial.protocol_handler_packages:
    serial.protocol_handler_packages.append(URL_HANDLER_PACKAGE)

__all__ = [
    "BATTERY_V",
    "PHYSICS_STEP_S",
    "SIP_CYCLE_S",
    "WATCHDOG_S",
    "CableLink",
    "DriveLimits",
    "FakePioneer",
    "FirmwareDrive",
    "FirmwareState",
    "ReceivedCommand",
    "fake_robot",
    "parse_fake_url",
    "register_fake_robot",
    "robot_for_url",
    "unregister_fake_robot",
]
