"""The control socket's server: an edge thread (like the serial and camera readers)
running one ``selectors`` poll loop that accepts, reads request lines with a size
limit and a read timeout, and answers each with the handler's reply."""

from __future__ import annotations

import json
import logging
import selectors
import socket
import threading
from pathlib import Path
from typing import Any, Callable

from brain.control.protocol import (
    BAD_REQUEST,
    BUSY,
    FAILED,
    MAX_REQUEST_BYTES,
    CommandRefused,
    RequestError,
    checked_reply,
    encode_line,
    error_reply,
    validate_request,
)
from brain.control.socketfile import bind_control_socket, remove_socket_file
from memory.clock import Clock, RealClock

log = logging.getLogger("brain.control")

READ_TIMEOUT_S = 5.0  # a connection without a complete request for this long is closed
MAX_CONNECTIONS = 32  # more at once get a "busy" reply


class _Connection:
    """One client: what it has sent so far, what we still owe it, and its deadline."""

    def __init__(self, sock: socket.socket, deadline_s: float) -> None:
        self.sock = sock
        self.inbuf = bytearray()
        self.outbuf = bytearray()
        self.deadline_s = deadline_s
        self.closing = False  # no more requests; close once outbuf is sent


class ControlServer:
    """Listens on ``path`` and answers each request line with ``handler(request)``.

    ``handler`` gets a validated request dict and returns the reply:
    ``{"ok": True, "result": ...}`` or ``{"ok": False, "error": ..., "code": ...}``
    (``ok_reply`` / ``error_reply`` build them); it may also raise ``CommandRefused``.
    A malformed reply or any other exception becomes a ``failed`` reply and is
    logged: the server never dies of a request. The handler runs on the server
    thread, so while it works other clients wait: it should only queue work.

    ``clock`` (the session's) is notified after every request so a Brain loop
    waiting on it picks the work up at once. The read timeout is wall time: socket
    peers live in real time even when the brain runs in simulated time.
    """

    def __init__(
        self,
        path: str | Path,
        handler: Callable[[dict], Any],
        clock: Clock | None = None,
        read_timeout_s: float = READ_TIMEOUT_S,
        max_request_bytes: int = MAX_REQUEST_BYTES,
        max_connections: int = MAX_CONNECTIONS,
    ) -> None:
        self.path = Path(path)
        self.handler = handler
        self.clock = clock
        self.read_timeout_s = read_timeout_s
        self.max_request_bytes = max_request_bytes
        self.max_connections = max_connections
        self.requests_served = 0
        self._wall = RealClock()
        self._listener: socket.socket | None = None
        self._bound_id: tuple[int, int] | None = None  # (st_dev, st_ino) of our socket file
        self._selector: selectors.BaseSelector | None = None
        self._wake_r: socket.socket | None = None
        self._wake_w: socket.socket | None = None
        self._connections: dict[int, _Connection] = {}
        self._thread: threading.Thread | None = None
        self._closing = False

    # -- lifecycle ----------------------------------------------------------
    def claim(self) -> "ControlServer":
        """Bind the socket now, refusing one a live daemon answers on (errors surface
        here, in the caller), and serve later with ``start()``: a daemon claims its
        socket before it touches the robot. Clients connecting meanwhile wait in the
        listen backlog."""
        if self._listener is None:
            self._listener, self._bound_id = bind_control_socket(self.path)
        return self

    def start(self) -> "ControlServer":
        """Bind the socket unless ``claim()`` did (errors surface here) and start serving."""
        if self._thread is not None:
            return self
        self._closing = False
        self.claim()
        self._selector = selectors.DefaultSelector()
        self._wake_r, self._wake_w = socket.socketpair()
        self._wake_r.setblocking(False)
        self._wake_w.setblocking(False)
        self._selector.register(self._listener, selectors.EVENT_READ, "listener")
        self._selector.register(self._wake_r, selectors.EVENT_READ, "wake")
        # A plain daemon thread, never a clock participant: it blocks in select()
        # and must not hold simulated time back.
        self._thread = threading.Thread(target=self._serve, name="control-socket", daemon=True)
        self._thread.start()
        return self

    def close(self, timeout_s: float = 5.0) -> None:
        """Stop serving, drop open connections and remove our socket file."""
        if self._thread is None:
            if self._listener is not None:  # claimed, never served
                self._listener.close()
                self._listener = None
                remove_socket_file(self.path, self._bound_id)
            return
        self._closing = True
        try:
            self._wake_w.send(b"x")
        except OSError:
            pass
        self._thread.join(timeout_s)
        self._thread = None
        for conn in list(self._connections.values()):
            self._drop(conn)
        for sock in (self._listener, self._wake_r, self._wake_w):
            if sock is not None:
                sock.close()
        self._listener = None
        self._selector.close()
        remove_socket_file(self.path, self._bound_id)

    def __enter__(self) -> "ControlServer":
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def serving(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    # -- the poll loop ------------------------------------------------------
    def _serve(self) -> None:
        while not self._closing:
            try:
                events = self._selector.select(self._select_timeout_s())
            except OSError:
                log.exception("control socket: select failed")
                self._wall.sleep(0.1)
                continue
            for key, mask in events:
                if key.data == "listener":
                    self._accept()
                elif key.data == "wake":
                    self._drain_wake()
                else:
                    conn = key.data
                    try:
                        if mask & selectors.EVENT_READ:
                            self._receive(conn)
                        if mask & selectors.EVENT_WRITE and conn.sock.fileno() >= 0:
                            self._update_interest(conn)
                    except Exception:  # a bug must not take the control socket down
                        log.exception("control socket: dropping a connection after an internal error")
                        self._drop(conn)
            self._expire()

    def _select_timeout_s(self) -> float | None:
        if not self._connections:
            return None
        nearest = min(conn.deadline_s for conn in self._connections.values())
        return max(0.0, nearest - self._wall.now())

    def _drain_wake(self) -> None:
        try:
            while self._wake_r.recv(256):
                pass
        except (BlockingIOError, InterruptedError):
            pass

    def _accept(self) -> None:
        while True:
            try:
                sock, _ = self._listener.accept()
            except (BlockingIOError, InterruptedError):
                return
            except OSError as exc:
                log.warning("control socket %s: accept failed: %s", self.path, exc.strerror)
                return
            sock.setblocking(False)
            if len(self._connections) >= self.max_connections:
                try:
                    sock.send(encode_line(error_reply(BUSY, f"too many control connections (limit {self.max_connections}); try again")))
                except OSError:
                    pass
                sock.close()
                continue
            conn = _Connection(sock, self._wall.now() + self.read_timeout_s)
            self._connections[sock.fileno()] = conn
            self._selector.register(sock, selectors.EVENT_READ, conn)

    def _receive(self, conn: _Connection) -> None:
        try:
            data = conn.sock.recv(65536)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            self._drop(conn)
            return
        if not data:
            if conn.inbuf.strip():
                self._reply(conn, error_reply(BAD_REQUEST, "the connection closed in the middle of a request line"))
            conn.inbuf.clear()
            self._finish(conn)
            return
        conn.inbuf += data
        while not conn.closing:
            end = conn.inbuf.find(b"\n")
            if end < 0:
                break
            line = bytes(conn.inbuf[:end])
            del conn.inbuf[: end + 1]
            if len(line) > self.max_request_bytes:
                self._refuse_oversized(conn)
                break
            if line.strip():
                self._reply(conn, self.answer(line))
                conn.deadline_s = self._wall.now() + self.read_timeout_s
        if not conn.closing and len(conn.inbuf) > self.max_request_bytes:
            self._refuse_oversized(conn)
        self._update_interest(conn)

    def _refuse_oversized(self, conn: _Connection) -> None:
        self._reply(conn, error_reply(BAD_REQUEST, f"request longer than {self.max_request_bytes} bytes"))
        conn.inbuf.clear()
        self._finish(conn)

    def _reply(self, conn: _Connection, reply: dict) -> None:
        conn.outbuf += encode_line(reply)

    def _finish(self, conn: _Connection) -> None:
        """No more requests from this client: send what we owe it, then close."""
        conn.closing = True
        self._update_interest(conn)

    def _update_interest(self, conn: _Connection) -> None:
        """Send what we owe at once (most replies fit the socket buffer), then wait
        for more input, for room to send the rest, or close."""
        if conn.sock.fileno() < 0:
            return
        if conn.outbuf:
            self._send(conn)
        if conn.sock.fileno() < 0:
            return
        if conn.closing and not conn.outbuf:
            self._drop(conn)
            return
        mask = (0 if conn.closing else selectors.EVENT_READ) | (selectors.EVENT_WRITE if conn.outbuf else 0)
        self._selector.modify(conn.sock, mask, conn)

    def _send(self, conn: _Connection) -> None:
        try:
            sent = conn.sock.send(conn.outbuf)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            self._drop(conn)
            return
        del conn.outbuf[:sent]

    def _expire(self) -> None:
        now = self._wall.now()
        for conn in list(self._connections.values()):
            if conn.deadline_s > now:
                continue
            if conn.closing or not conn.inbuf.strip():
                self._drop(conn)
                continue
            self._reply(conn, error_reply(BAD_REQUEST, f"no complete request line within {self.read_timeout_s:g} s"))
            conn.inbuf.clear()
            conn.deadline_s = now + self.read_timeout_s  # time to take the reply, then it goes
            self._finish(conn)

    def _drop(self, conn: _Connection) -> None:
        fileno = conn.sock.fileno()
        if fileno >= 0:
            self._connections.pop(fileno, None)
            try:
                self._selector.unregister(conn.sock)
            except (KeyError, ValueError):
                pass
            conn.sock.close()

    # -- one request --------------------------------------------------------
    def answer(self, line: bytes) -> dict:
        """The reply to one request line (without its newline)."""
        try:
            text = line.decode("utf-8")
        except UnicodeDecodeError:
            return error_reply(BAD_REQUEST, "a request line is UTF-8 JSON text; got binary bytes")
        try:
            parsed = json.loads(text)
        except RecursionError:
            return error_reply(BAD_REQUEST, "not JSON: nested too deeply")
        except ValueError as exc:
            return error_reply(BAD_REQUEST, f"not JSON: {exc}")
        try:
            request = validate_request(parsed)
        except RequestError as exc:
            return error_reply(exc.code, str(exc))
        try:
            reply = checked_reply(self.handler(request))
            encode_line(reply)
        except CommandRefused as exc:
            reply = error_reply(exc.code, str(exc))
        except Exception as exc:
            log.exception("control socket: %s failed", request["command"])
            reply = error_reply(FAILED, f"{request['command']} failed: {type(exc).__name__}: {exc}")
        finally:
            self.requests_served += 1
            if self.clock is not None:
                self.clock.notify()
        return reply
