"""The daemon's control socket: one JSON object per line, over a unix stream socket.

A running ``brain run`` daemon listens on a unix socket (``daemon.socket`` in the
config). ``brain status`` / ``train`` / ``navigate`` / ``stop`` and the teleop console
are thin clients: each opens a connection, writes one request line and reads one
reply line.

Requests::

    {"command": "status"}
    {"command": "train", "mode": "auto", "steps": 200}      # steps, dataset optional
    {"command": "train", "mode": "manual", "dataset": "/path/folder"}
    {"command": "navigate", "goal": "/path/pic.png"}         # model, planner optional
    {"command": "stop"}
    {"command": "teleop", "key": "move" | "left" | "right" | "stop" | "record"}

Replies::

    {"ok": true, "result": ...}
    {"ok": false, "error": "one line", "code": "bad_request" | "unknown_command" | "busy" | "failed"}

The server is an edge thread (like the serial and camera readers): a single
``selectors`` poll loop that accepts, reads lines with a size limit and a read
timeout, validates them and passes each to the handler, which returns the reply
(``ok_reply(result)`` or ``error_reply(code, message)``). Whatever a client sends (garbage,
half a line, megabytes without a newline) it gets an error reply if its socket is
still open, and the server goes on serving everyone else. The handler runs on the
server thread, so it should only enqueue work for the Brain loop and return.

The socket is owner-and-group only (0660 from birth, created under a umask), so
membership of the daemon's group is what lets a user drive the robot.
"""

from __future__ import annotations

import errno
import json
import logging
import math
import os
import selectors
import socket
import stat
import threading
from pathlib import Path
from typing import Any, Callable, Mapping

from memory.clock import Clock, RealClock

log = logging.getLogger("brain.control")

MAX_REQUEST_BYTES = 64 * 1024  # a longer line is refused and the connection closed
MAX_REPLY_BYTES = 16 * 1024 * 1024  # the client refuses longer replies
READ_TIMEOUT_S = 5.0  # a connection without a complete request for this long is closed
MAX_CONNECTIONS = 32  # more at once get a "busy" reply
LISTEN_BACKLOG = 128  # connections the kernel queues before the accept loop takes them
CONNECT_RETRY_S = (0.01, 0.02, 0.05, 0.1, 0.2, 0.4)  # [s] waits before the connect retries on a full queue
SOCKET_MODE = 0o660
SOCKET_DIR_MODE = 0o750
MAX_SOCKET_PATH_BYTES = 107  # sun_path is 108 bytes including the terminating NUL

BAD_REQUEST = "bad_request"
UNKNOWN_COMMAND = "unknown_command"
BUSY = "busy"
FAILED = "failed"
FAULT_CODES = (BAD_REQUEST, UNKNOWN_COMMAND, BUSY, FAILED)

TRAIN_MODES = ("auto", "manual")
TELEOP_KEYS = ("move", "left", "right", "stop", "record")


class ControlError(Exception):
    """Base of every control-socket failure; the message names the socket path."""


class DaemonNotRunning(ControlError):
    def __init__(self, path: str | Path) -> None:
        super().__init__(
            f"no robot-brain daemon at {path}: start it with `brain run --config FILE` or use --standalone"
        )
        self.path = Path(path)


class SocketInUse(ControlError):
    """Another live process already answers on the socket path."""


class ControlProtocolError(ControlError):
    """The daemon answered with something that is not a well-formed reply."""


class CommandRejected(ControlError):
    """The daemon answered ``ok: false``; ``code`` is one of ``FAULT_CODES``."""

    def __init__(self, path: str | Path, command: str, code: str, error: str) -> None:
        super().__init__(f"the daemon at {path} refused {command!r}: {error} ({code})")
        self.path = Path(path)
        self.command = command
        self.code = code
        self.error = error


class RequestError(ValueError):
    """A request that breaks the protocol; ``code`` is ``bad_request`` or ``unknown_command``."""

    def __init__(self, code: str, message: str) -> None:
        super().__init__(message)
        self.code = code


class CommandRefused(Exception):
    """Raised by a handler to refuse a valid request: ``busy`` (e.g. already training)
    or ``failed`` (e.g. the goal picture cannot be read)."""

    def __init__(self, code: str, message: str) -> None:
        if code not in (BUSY, FAILED):
            raise ValueError(f"a handler refuses with {BUSY!r} or {FAILED!r}, not {code!r}")
        super().__init__(message)
        self.code = code


# -- requests ---------------------------------------------------------------------------


def _positive_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value > 0


def _path_text(value: Any) -> bool:
    return isinstance(value, str) and value.strip() != "" and "\x00" not in value


# command -> field -> (required, check, what the field must be)
_FIELDS: dict[str, dict[str, tuple[bool, Callable[[Any], bool], str]]] = {
    "status": {},
    "train": {
        "mode": (True, lambda v: v in TRAIN_MODES, f"one of {', '.join(TRAIN_MODES)}"),
        "steps": (False, _positive_int, "a positive whole number of actions (auto)"),
        "dataset": (False, _path_text, "the path of a dataset folder"),
    },
    "navigate": {
        "goal": (True, _path_text, "the path of the goal picture"),
        "model": (False, _path_text, "the path of a model folder"),
        "planner": (False, lambda v: isinstance(v, str) and v.strip() != "", "a planner name"),
    },
    "stop": {},
    "teleop": {
        "key": (True, lambda v: v in TELEOP_KEYS, f"one of {', '.join(TELEOP_KEYS)}"),
    },
}
COMMANDS = tuple(sorted(_FIELDS))


def validate_request(request: Any) -> dict:
    """The request, checked against the protocol, as a new dict of known fields.

    Raises ``RequestError`` (code ``bad_request`` or ``unknown_command``) with a
    one-line message saying what is wrong.
    """
    if not isinstance(request, dict):
        raise RequestError(BAD_REQUEST, f"a request is a JSON object, got {_json_kind(request)}")
    if "command" not in request:
        raise RequestError(BAD_REQUEST, f'missing "command" (one of {", ".join(COMMANDS)})')
    command = request["command"]
    if not isinstance(command, str):
        raise RequestError(BAD_REQUEST, f'"command" is a string, got {_json_kind(command)}')
    fields = _FIELDS.get(command)
    if fields is None:
        raise RequestError(UNKNOWN_COMMAND, f"unknown command {_short(command)} (known: {', '.join(COMMANDS)})")
    for name in request:
        if name != "command" and name not in fields:
            known = ", ".join(fields) or "none"
            raise RequestError(BAD_REQUEST, f"{command}: unknown field {_short(name)} (known: {known})")
    checked: dict[str, Any] = {"command": command}
    for name, (required, is_valid, expected) in fields.items():
        if name not in request:
            if required:
                raise RequestError(BAD_REQUEST, f'{command}: missing "{name}" ({expected})')
            continue
        value = request[name]
        if not is_valid(value):
            raise RequestError(BAD_REQUEST, f'{command}: "{name}" must be {expected}, got {_short(value)}')
        checked[name] = value
    return checked


def _json_kind(value: Any) -> str:
    kinds = {dict: "an object", list: "an array", str: "a string", bool: "a boolean", type(None): "null"}
    for kind, name in kinds.items():
        if isinstance(value, kind):
            return name
    return "a number" if isinstance(value, (int, float)) else type(value).__name__


def _short(value: Any, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


# -- replies ----------------------------------------------------------------------------


def ok_reply(result: Any) -> dict:
    return {"ok": True, "result": result}


def error_reply(code: str, message: str) -> dict:
    return {"ok": False, "error": " ".join(str(message).split()) or code, "code": code}


def _jsonable(value: Any) -> Any:
    """Plain JSON values: numpy scalars and arrays become numbers and lists, paths
    strings, and NaN/infinity (a sonar without echo) null, so any JSON reader can parse it."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if value is None or isinstance(value, (bool, int, str)):
        return value
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    if hasattr(value, "tolist"):
        return _jsonable(value.tolist())
    raise TypeError(f"{type(value).__name__} is not JSON-serializable")


def encode_line(message: dict) -> bytes:
    return (json.dumps(_jsonable(message), allow_nan=False, separators=(",", ":")) + "\n").encode("utf-8")


# -- the server -------------------------------------------------------------------------


class _Connection:
    """One client: what it has sent so far, what we still owe it, and its deadline."""

    def __init__(self, sock: socket.socket, deadline_s: float) -> None:
        self.sock = sock
        self.inbuf = bytearray()
        self.outbuf = bytearray()
        self.deadline_s = deadline_s
        self.closing = False  # no more requests; close once outbuf is sent


_UMASK_LOCK = threading.Lock()


def daemon_listening(path: str | Path) -> bool:
    """True when a live process accepts connections on the unix socket ``path``."""
    probe = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    probe.settimeout(1.0)
    try:
        probe.connect(os.fspath(path))
    except (FileNotFoundError, ConnectionRefusedError):
        return False
    except (socket.timeout, BlockingIOError):
        return True  # its backlog is full: something is listening
    except OSError as exc:
        raise ControlError(f"cannot check the control socket {path}: {exc.strerror}") from None
    finally:
        probe.close()
    return True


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
            self._listener = self._bind()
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
                self._remove_socket_file()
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
        self._remove_socket_file()

    def __enter__(self) -> "ControlServer":
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def serving(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    # -- binding ------------------------------------------------------------
    def _bind(self) -> socket.socket:
        path = self.path
        if len(os.fsencode(path)) > MAX_SOCKET_PATH_BYTES:
            raise ControlError(
                f"control socket path {path} is longer than the {MAX_SOCKET_PATH_BYTES} bytes "
                "a unix socket allows: set daemon.socket to a shorter path"
            )
        self._make_parent(path.parent)
        self._clear_stale(path)
        listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            with _UMASK_LOCK:
                old_umask = os.umask(0o777 & ~SOCKET_MODE)
                try:
                    listener.bind(os.fspath(path))
                finally:
                    os.umask(old_umask)
            os.chmod(path, SOCKET_MODE)
            listener.listen(LISTEN_BACKLOG)
            listener.setblocking(False)
            info = os.stat(path)
        except OSError as exc:
            listener.close()
            if exc.errno == errno.EADDRINUSE:
                raise SocketInUse(f"another process took the control socket {path} just now: stop it or choose another daemon.socket") from None
            raise ControlError(f"cannot listen on the control socket {path}: {exc.strerror}") from None
        self._bound_id = (info.st_dev, info.st_ino)
        return listener

    @staticmethod
    def _make_parent(folder: Path) -> None:
        missing = []
        while not folder.exists():
            missing.append(folder)
            if folder.parent == folder:
                break
            folder = folder.parent
        for created in reversed(missing):
            try:
                os.mkdir(created, SOCKET_DIR_MODE)
                os.chmod(created, SOCKET_DIR_MODE)
            except FileExistsError:
                pass
            except OSError as exc:
                raise ControlError(f"cannot create the control socket's folder {created}: {exc.strerror}") from None

    @staticmethod
    def _clear_stale(path: Path) -> None:
        """Remove a socket file left by a dead daemon; refuse one that still answers."""
        try:
            info = os.lstat(path)
        except FileNotFoundError:
            return
        except OSError as exc:
            raise ControlError(f"cannot check the control socket {path}: {exc.strerror}") from None
        if not stat.S_ISSOCK(info.st_mode):
            raise ControlError(f"{path} exists and is not a socket: remove it or set daemon.socket to another path")
        if daemon_listening(path):
            raise SocketInUse(
                f"a robot-brain daemon is already listening on {path}: stop it first or set daemon.socket to another path"
            )
        try:
            os.unlink(path)
        except FileNotFoundError:
            pass
        except OSError as exc:
            raise ControlError(f"cannot remove the stale control socket {path}: {exc.strerror}") from None
        log.info("removed a stale control socket at %s", path)

    def _remove_socket_file(self) -> None:
        """Unlink the socket only if it is still the one we bound (a successor may own the path)."""
        try:
            info = os.lstat(self.path)
        except OSError:
            return
        if (info.st_dev, info.st_ino) == self._bound_id:
            try:
                os.unlink(self.path)
            except OSError:
                pass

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
            reply = _checked_reply(self.handler(request))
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


def _checked_reply(reply: Any) -> dict:
    if not isinstance(reply, Mapping) or not isinstance(reply.get("ok"), bool):
        raise TypeError(f'the handler returned {_short(reply)}, not a reply with "ok"')
    if reply["ok"]:
        return {"ok": True, "result": reply.get("result")}
    if reply.get("code") not in FAULT_CODES or not isinstance(reply.get("error"), str):
        raise TypeError(f"the handler returned an error reply without a known code and a message: {_short(reply)}")
    return error_reply(reply["code"], reply["error"])


# -- the client -------------------------------------------------------------------------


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
            raise ControlProtocolError(f"the daemon at {self.path} sent a reply that is not JSON: {_short(raw)}") from None
        if not isinstance(reply, dict) or not isinstance(reply.get("ok"), bool):
            raise ControlProtocolError(f'the daemon at {self.path} sent a reply without "ok": {_short(reply)}')
        if not reply["ok"] and not (isinstance(reply.get("error"), str) and isinstance(reply.get("code"), str)):
            raise ControlProtocolError(f'the daemon at {self.path} sent an error reply without "error" and "code": {_short(reply)}')
        return reply
