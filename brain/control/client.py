"""The control socket's client: one request, one reply, one connection, retried
briefly while the daemon's listen queue is full."""

from __future__ import annotations

import json
import os
import socket
from pathlib import Path
from typing import Any

from brain.control.protocol import (
    BUSY,
    MAX_REPLY_BYTES,
    CommandRejected,
    ControlError,
    ControlProtocolError,
    DaemonNotRunning,
    encode_line,
    error_reply,
    short,
)
from memory.clock import Clock, RealClock

CONNECT_RETRY_S = (0.01, 0.02, 0.05, 0.1, 0.2, 0.4)  # [s] waits before the connect retries on a full queue


class ControlClient:
    """One request, one reply, one connection: what ``brain status`` and the console use."""

    def __init__(self, path: str | Path, timeout_s: float = 5.0, clock: Clock | None = None) -> None:
        """``clock``: the wall clock the retries wait on (tests inject one)."""
        self.path = Path(path)
        self.timeout_s = timeout_s
        self._wall = clock or RealClock()

    def request(self, request: dict) -> dict:
        """Send a request and return the daemon's reply (``ok`` true or false)."""
        try:
            line = encode_line(request)
        except (TypeError, ValueError) as exc:
            raise ControlError(f"cannot send this request to {self.path}: {exc}") from None
        deadline_s = self._wall.now() + self.timeout_s
        sock = self._connect_retrying(deadline_s)
        if sock is None:
            return error_reply(
                BUSY, f"the daemon at {self.path} has too many connections waiting (its queue is full): try again"
            )
        try:
            try:
                try:
                    sock.sendall(line)
                except (BrokenPipeError, ConnectionResetError):
                    pass  # it may have answered (e.g. busy) and closed before reading us
                raw = self._read_line(sock, deadline_s)
            except socket.timeout:
                raise ControlError(f"the daemon at {self.path} did not answer within {self.timeout_s:g} s") from None
            except OSError as exc:
                raise ControlProtocolError(f"the daemon at {self.path} dropped the connection: {exc.strerror or exc}") from None
        finally:
            sock.close()
        return self._parse_reply(raw)

    def call(self, command: str, **fields: Any) -> Any:
        """The result of a command; ``CommandRejected`` when the daemon says no."""
        reply = self.request({"command": command, **fields})
        if not reply["ok"]:
            raise CommandRejected(self.path, command, reply["code"], reply["error"])
        return reply.get("result")

    def _connect_retrying(self, deadline_s: float) -> socket.socket | None:
        """A connected socket, or None when the daemon's listen queue stayed full
        (a burst of clients: the kernel answers EAGAIN at once instead of waiting)."""
        for wait_s in (*CONNECT_RETRY_S, None):
            sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
            try:
                sock.settimeout(max(0.001, deadline_s - self._wall.now()))
                self._connect(sock)
                return sock
            except BlockingIOError:
                sock.close()
            except BaseException:
                sock.close()
                raise
            if wait_s is None or self._wall.now() + wait_s >= deadline_s:
                return None
            self._wall.sleep(wait_s)
        return None

    def _connect(self, sock: socket.socket) -> None:
        try:
            sock.connect(os.fspath(self.path))
        except BlockingIOError:
            raise  # a full listen queue: the caller retries
        except (FileNotFoundError, ConnectionRefusedError):
            raise DaemonNotRunning(self.path) from None
        except PermissionError:
            raise ControlError(
                f"permission denied on the control socket {self.path}: add your user to its group "
                "(robot-brain) and log in again"
            ) from None
        except socket.timeout:
            raise ControlError(f"the daemon at {self.path} did not accept the connection within {self.timeout_s:g} s") from None
        except OSError as exc:
            raise ControlError(f"cannot connect to the control socket {self.path}: {exc.strerror or exc}") from None

    def _read_line(self, sock: socket.socket, deadline_s: float) -> bytes:
        received = bytearray()
        while b"\n" not in received:
            remaining_s = deadline_s - self._wall.now()
            if remaining_s <= 0:
                raise socket.timeout()
            sock.settimeout(remaining_s)
            chunk = sock.recv(65536)
            if not chunk:
                raise ControlProtocolError(f"the daemon at {self.path} closed the connection without a reply")
            received += chunk
            if len(received) > MAX_REPLY_BYTES:
                raise ControlProtocolError(f"the daemon at {self.path} sent a reply longer than {MAX_REPLY_BYTES} bytes")
        return bytes(received[: received.index(b"\n")])

    def _parse_reply(self, raw: bytes) -> dict:
        try:
            reply = json.loads(raw.decode("utf-8"))
        except (UnicodeDecodeError, ValueError, RecursionError):
            raise ControlProtocolError(f"the daemon at {self.path} sent a reply that is not JSON: {short(raw)}") from None
        if not isinstance(reply, dict) or not isinstance(reply.get("ok"), bool):
            raise ControlProtocolError(f'the daemon at {self.path} sent a reply without "ok": {short(reply)}')
        if not reply["ok"] and not (isinstance(reply.get("error"), str) and isinstance(reply.get("code"), str)):
            raise ControlProtocolError(f'the daemon at {self.path} sent an error reply without "error" and "code": {short(reply)}')
        return reply
