"""The stop for a robot the client cannot see: its SIPs stopped while our commands
may still reach it, so it drives on blind and every PULSE feeds its watchdog.

STOP at once, E_STOP a little later (the robot cannot be seen, so it counts as
still moving), then nothing more: every other command is refused until a SIP
arrives, so the robot's own watchdog halts it too.
"""

from __future__ import annotations

from body.arcos import commands as cmd

ESTOP_AFTER_S = 0.2  # [s] after a blind STOP, E_STOP this much later


class BlindStop:
    """What the client may send while the SIPs are stale, and which stop is due."""

    def __init__(self, estop_after_s: float = ESTOP_AFTER_S) -> None:
        self._estop_after_s = float(estop_after_s)
        self._since_s: float | None = None  # [s, clock] when the blind STOP was due
        self._estop_sent = False

    @property
    def active(self) -> bool:
        return self._since_s is not None

    def refuses(self, frame: bytes) -> bool:
        """True, while blind, for every command but STOP and E_STOP."""
        return self._since_s is not None and frame not in (cmd.stop(), cmd.e_stop())

    def due(self, now_s: float) -> bytes | None:
        """The SIPs are stale at ``now_s`` [s]: the STOP or E_STOP to send now, if any."""
        if self._since_s is None:
            self._since_s = now_s
            return cmd.stop()
        if not self._estop_sent and now_s - self._since_s >= self._estop_after_s:
            self._estop_sent = True
            return cmd.e_stop()
        return None

    def clear(self, now_s: float) -> float | None:
        """The robot is seen again (a SIP, a new session): how long [s] it was blind,
        None if it was not."""
        since_s, self._since_s, self._estop_sent = self._since_s, None, False
        return None if since_s is None else now_s - since_s
