"""Telling systemd how the daemon is doing (the ``sd_notify`` protocol, by hand).

Under ``Type=notify`` systemd passes ``$NOTIFY_SOCKET``, an AF_UNIX datagram socket
(a path, or an abstract name when it starts with ``@``). The daemon sends
newline-separated ``KEY=VALUE`` lines: ``READY=1`` once the robot answers and the
control socket listens, ``WATCHDOG=1`` at least every half of ``$WATCHDOG_USEC``,
``STATUS=...`` for ``systemctl status``, ``STOPPING=1`` when shutting down.

Outside systemd (no ``NOTIFY_SOCKET``) every call does nothing, so the daemon runs
the same from a terminal. A notification that cannot be delivered is logged, never
raised: systemd being unreachable must not stop the robot.
"""

from __future__ import annotations

import logging
import os
import socket
from typing import Callable, Mapping

from memory.clock import Clock

log = logging.getLogger("brain.systemd")


class SystemdNotifier:
    """Sends state lines to systemd; ``environ`` and ``pid`` are injectable for tests."""

    def __init__(self, environ: Mapping[str, str] | None = None, pid: int | None = None) -> None:
        self.environ = os.environ if environ is None else environ
        self.pid = os.getpid() if pid is None else pid
        self.address = self._address(self.environ.get("NOTIFY_SOCKET", ""))
        self._socket: socket.socket | None = None
        self._warned = False

    @staticmethod
    def _address(value: str) -> str | bytes | None:
        if not value:
            return None
        if value.startswith("@"):
            return b"\0" + value[1:].encode()
        if value.startswith("/"):
            return value
        log.warning("NOTIFY_SOCKET=%s is neither a path nor an abstract socket: not notifying systemd", value)
        return None

    @property
    def enabled(self) -> bool:
        return self.address is not None

    def ready(self, status: str | None = None) -> bool:
        return self.notify("READY=1", *(() if status is None else (self._status_line(status),)))

    def watchdog(self) -> bool:
        return self.notify("WATCHDOG=1")

    def status(self, text: str) -> bool:
        return self.notify(self._status_line(text))

    def stopping(self, status: str | None = None) -> bool:
        return self.notify("STOPPING=1", *(() if status is None else (self._status_line(status),)))

    def watchdog_interval_s(self) -> float | None:
        """How often to send ``WATCHDOG=1`` [s]: half the watchdog timeout, or ``None``
        when systemd does not watch this process (like ``sd_watchdog_enabled``)."""
        usec = self.environ.get("WATCHDOG_USEC", "")
        if not usec:
            return None
        watched_pid = self.environ.get("WATCHDOG_PID", "")
        if watched_pid and watched_pid != str(self.pid):
            return None
        try:
            timeout_us = int(usec)
        except ValueError:
            log.warning("WATCHDOG_USEC=%s is not a number of microseconds: not pinging the watchdog", usec)
            return None
        if timeout_us <= 0:
            return None
        return timeout_us / 1e6 / 2.0

    def notify(self, *lines: str) -> bool:
        """Send one datagram of ``KEY=VALUE`` lines; True when systemd got it."""
        if self.address is None:
            return False
        payload = "\n".join(lines).encode("utf-8")
        try:
            if self._socket is None:
                self._socket = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM | socket.SOCK_CLOEXEC)
            self._socket.sendto(payload, self.address)
        except OSError as exc:
            if not self._warned:
                log.warning("cannot notify systemd at %s: %s", self.environ.get("NOTIFY_SOCKET"), exc.strerror or exc)
                self._warned = True
            return False
        return True

    def close(self) -> None:
        if self._socket is not None:
            self._socket.close()
            self._socket = None

    @staticmethod
    def _status_line(text: str) -> str:
        return "STATUS=" + " ".join(str(text).split())


class WatchdogPinger:
    """Sends ``WATCHDOG=1`` when due; the daemon's poll loop calls ``poll()`` every cycle.

    ``clock`` must be wall-clock time (a ``RealClock``) on a real service: systemd's
    watchdog counts real seconds even when the brain runs in simulated time.
    ``healthy`` lets the loop withhold the ping when it is stuck, so systemd restarts us.
    """

    def __init__(self, notifier: SystemdNotifier, clock: Clock, healthy: Callable[[], bool] | None = None) -> None:
        self.notifier = notifier
        self.clock = clock
        self.interval_s = notifier.watchdog_interval_s()
        self.healthy = healthy
        self.last_ping_s: float | None = None
        self.pings = 0

    @property
    def enabled(self) -> bool:
        return self.interval_s is not None and self.notifier.enabled

    def seconds_until_due(self) -> float | None:
        """How long the loop may wait before the next ping [s] (``None``: never)."""
        if not self.enabled:
            return None
        if self.last_ping_s is None:
            return 0.0
        return max(0.0, self.last_ping_s + self.interval_s - self.clock.now())

    def poll(self) -> bool:
        """Ping if due (and healthy); True when a ping was sent."""
        due = self.seconds_until_due()
        if due is None or due > 0.0:
            return False
        if self.healthy is not None and not self.healthy():
            return False
        self.last_ping_s = self.clock.now()
        if self.notifier.watchdog():
            self.pings += 1
            return True
        return False
