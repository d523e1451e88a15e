"""The body's errors: what went wrong between the brain and the robot base.

The CLI prints any ``BodyError`` as one line, so every message names the port (or the
bytes) at fault and says what to check.
"""

from __future__ import annotations


class BodyError(Exception):
    """Base of every failure of the robot base, its link or its protocol."""


class PacketError(BodyError):
    """Bytes that are not a well-formed ARCOS packet, or a value a packet cannot carry."""


class PortError(BodyError):
    """The serial port or socket cannot be opened: missing, busy or permission denied."""


class HandshakeError(BodyError):
    """Something answers on the port but never completes the SYNC0/SYNC1/SYNC2 handshake."""


class LinkLostError(BodyError):
    """The robot stopped sending server information packets for too long."""


class MotorsError(BodyError):
    """The motors do not enable or stay disabled (motor switch off, e-stop pressed)."""
