"""sd_notify by hand: datagrams to a real socket, the watchdog interval, the pinger."""

from __future__ import annotations

import os
import shutil
import socket
import tempfile
import uuid
from pathlib import Path

import pytest

from brain.systemd import SystemdNotifier, WatchdogPinger
from memory.clock import ManualClock


@pytest.fixture
def notify_socket():
    """A datagram socket bound where systemd would put NOTIFY_SOCKET (short path: sun_path is 108 bytes)."""
    folder = Path(tempfile.mkdtemp(prefix="rb-sd-"))
    path = folder / "notify"
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    sock.bind(os.fspath(path))
    sock.settimeout(2.0)
    yield path, sock
    sock.close()
    shutil.rmtree(folder, ignore_errors=True)


def received(sock: socket.socket) -> str:
    return sock.recv(4096).decode()


def test_ready_watchdog_status_stopping_reach_the_socket(notify_socket):
    path, sock = notify_socket
    notifier = SystemdNotifier({"NOTIFY_SOCKET": os.fspath(path)})
    assert notifier.enabled
    assert notifier.ready()
    assert received(sock) == "READY=1"
    assert notifier.watchdog()
    assert received(sock) == "WATCHDOG=1"
    assert notifier.status("training: 12 of\n200 actions")
    assert received(sock) == "STATUS=training: 12 of 200 actions"
    assert notifier.stopping("SIGTERM: stopping the motors")
    assert received(sock) == "STOPPING=1\nSTATUS=SIGTERM: stopping the motors"
    notifier.close()


def test_ready_can_carry_a_status(notify_socket):
    path, sock = notify_socket
    notifier = SystemdNotifier({"NOTIFY_SOCKET": os.fspath(path)})
    notifier.ready("robot on /dev/ttyS0, idle")
    assert received(sock) == "READY=1\nSTATUS=robot on /dev/ttyS0, idle"


def test_abstract_namespace_socket():
    name = f"robot-brain-test-{uuid.uuid4().hex}"
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    sock.settimeout(2.0)
    try:
        sock.bind(b"\0" + name.encode())
    except OSError as exc:
        sock.close()
        pytest.skip(f"no abstract unix sockets here: {exc}")
    try:
        notifier = SystemdNotifier({"NOTIFY_SOCKET": "@" + name})
        assert notifier.ready()
        assert received(sock) == "READY=1"
    finally:
        sock.close()


def test_without_notify_socket_everything_is_a_no_op():
    notifier = SystemdNotifier({})
    assert not notifier.enabled
    assert notifier.ready() is False
    assert notifier.watchdog() is False
    assert notifier.status("x") is False
    assert notifier.stopping() is False


def test_unreachable_socket_is_logged_not_raised(caplog):
    folder = Path(tempfile.mkdtemp(prefix="rb-sd-"))
    try:
        notifier = SystemdNotifier({"NOTIFY_SOCKET": os.fspath(folder / "gone")})
        assert notifier.ready() is False
        assert notifier.watchdog() is False
        warnings = [r for r in caplog.records if "cannot notify systemd" in r.getMessage()]
        assert len(warnings) == 1  # once, not every watchdog ping
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def test_garbled_notify_socket_disables_notification(caplog):
    notifier = SystemdNotifier({"NOTIFY_SOCKET": "vsock:2:1234"})
    assert not notifier.enabled
    assert notifier.ready() is False
    assert "neither a path" in caplog.text


@pytest.mark.parametrize(
    "environ, pid, expected",
    [
        ({"WATCHDOG_USEC": "10000000"}, 42, 5.0),
        ({"WATCHDOG_USEC": "10000000", "WATCHDOG_PID": "42"}, 42, 5.0),
        ({"WATCHDOG_USEC": "10000000", "WATCHDOG_PID": "43"}, 42, None),
        ({"WATCHDOG_USEC": "3000000"}, 42, 1.5),
        ({"WATCHDOG_USEC": "0"}, 42, None),
        ({"WATCHDOG_USEC": "ten seconds"}, 42, None),
        ({}, 42, None),
    ],
)
def test_watchdog_interval_is_half_the_timeout(environ, pid, expected):
    assert SystemdNotifier(environ, pid=pid).watchdog_interval_s() == expected


def test_pinger_pings_at_the_interval(notify_socket):
    path, sock = notify_socket
    clock = ManualClock()
    notifier = SystemdNotifier({"NOTIFY_SOCKET": os.fspath(path), "WATCHDOG_USEC": "10000000"})
    pinger = WatchdogPinger(notifier, clock)
    assert pinger.enabled and pinger.interval_s == 5.0
    assert pinger.poll() is True  # the first ping goes at once
    assert received(sock) == "WATCHDOG=1"
    clock.advance(4.9)
    assert pinger.poll() is False
    assert pinger.seconds_until_due() == pytest.approx(0.1)
    clock.advance(0.1)
    assert pinger.poll() is True
    assert received(sock) == "WATCHDOG=1"
    assert pinger.pings == 2


def test_pinger_withholds_the_ping_when_unhealthy(notify_socket):
    path, sock = notify_socket
    clock = ManualClock()
    healthy = [True]
    notifier = SystemdNotifier({"NOTIFY_SOCKET": os.fspath(path), "WATCHDOG_USEC": "2000000"})
    pinger = WatchdogPinger(notifier, clock, healthy=lambda: healthy[0])
    assert pinger.poll()
    assert received(sock) == "WATCHDOG=1"
    healthy[0] = False
    clock.advance(5.0)
    assert pinger.poll() is False
    sock.settimeout(0.1)
    with pytest.raises(socket.timeout):
        sock.recv(4096)
    healthy[0] = True
    assert pinger.poll()
    sock.settimeout(2.0)
    assert received(sock) == "WATCHDOG=1"


def test_pinger_without_watchdog_is_idle():
    pinger = WatchdogPinger(SystemdNotifier({"NOTIFY_SOCKET": "/run/systemd/notify"}), ManualClock())
    assert not pinger.enabled
    assert pinger.seconds_until_due() is None
    assert pinger.poll() is False
