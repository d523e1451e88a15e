"""The control socket: the protocol, every malformed request, permissions, stale sockets."""

from __future__ import annotations

import json
import os
import random
import shutil
import socket
import stat
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import pytest

from brain.control import (
    BAD_REQUEST,
    BUSY,
    FAILED,
    UNKNOWN_COMMAND,
    CommandRefused,
    CommandRejected,
    ControlClient,
    ControlError,
    ControlProtocolError,
    ControlServer,
    DaemonNotRunning,
    RequestError,
    SocketInUse,
    error_reply,
    ok_reply,
    validate_request,
)
from memory.clock import ManualClock


@pytest.fixture
def short_dir():
    """A short folder: a unix socket path must stay under 108 bytes, pytest's tmp_path may not."""
    folder = Path(tempfile.mkdtemp(prefix="rb-ctl-"))
    yield folder
    shutil.rmtree(folder, ignore_errors=True)


class RecordingHandler:
    """Answers like a daemon would: echoes status, refuses train while 'training'."""

    def __init__(self) -> None:
        self.requests: list[dict] = []
        self.training = False

    def __call__(self, request: dict):
        self.requests.append(request)
        command = request["command"]
        if command == "status":
            return ok_reply({"mode": "training" if self.training else "idle", "sonar": [float("inf"), 512.0]})
        if command == "train":
            if self.training:
                return error_reply(BUSY, "already training; send stop first")
            self.training = True
            return ok_reply({"started": request["mode"]})
        if command == "navigate":
            raise CommandRefused(FAILED, f"cannot read the goal picture {request['goal']}")
        if command == "teleop":
            raise RuntimeError("the body is gone")
        return ok_reply(None)


@pytest.fixture
def served(short_dir):
    handler = RecordingHandler()
    path = short_dir / "run" / "brain.sock"
    server = ControlServer(path, handler, read_timeout_s=0.5)
    server.start()
    yield server, handler, ControlClient(path, timeout_s=3.0)
    server.close()


def raw_exchange(path: Path, payload: bytes, half_close: bool = False, timeout_s: float = 3.0) -> list[dict]:
    """Send raw bytes and collect every reply line until the server closes or goes quiet."""
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    sock.settimeout(timeout_s)
    sock.connect(os.fspath(path))
    try:
        try:
            sock.sendall(payload)
        except BrokenPipeError:
            pass
        if half_close:
            sock.shutdown(socket.SHUT_WR)
        received = b""
        while True:
            try:
                chunk = sock.recv(65536)
            except socket.timeout:
                break
            except ConnectionResetError:
                break
            if not chunk:
                break
            received += chunk
            if half_close is False and received.endswith(b"\n") and payload.count(b"\n") <= received.count(b"\n"):
                break
    finally:
        sock.close()
    return [json.loads(line) for line in received.splitlines()]


# -- validate_request ---------------------------------------------------------------


@pytest.mark.parametrize(
    "request_",
    [
        {"command": "status"},
        {"command": "train", "mode": "auto", "steps": 200},
        {"command": "train", "mode": "auto"},
        {"command": "train", "mode": "manual"},
        {"command": "train", "mode": "manual", "steps": 100, "dataset": "/data/datasets/monday"},
        {"command": "navigate", "goal": "/data/goals/door.png"},
        {"command": "navigate", "goal": "door.png", "model": "/data/models/current", "planner": "random"},
        {"command": "stop"},
        *({"command": "teleop", "key": key} for key in ("move", "left", "right", "stop", "record")),
    ],
)
def test_valid_requests_pass_unchanged(request_):
    assert validate_request(dict(request_)) == request_


@pytest.mark.parametrize(
    "request_, code, words",
    [
        ([1, 2], BAD_REQUEST, "JSON object"),
        ("status", BAD_REQUEST, "JSON object"),
        (None, BAD_REQUEST, "JSON object"),
        ({}, BAD_REQUEST, 'missing "command"'),
        ({"command": 7}, BAD_REQUEST, "string"),
        ({"command": "dance"}, UNKNOWN_COMMAND, "dance"),
        ({"command": "status", "verbose": True}, BAD_REQUEST, "verbose"),
        ({"command": "train"}, BAD_REQUEST, '"mode"'),
        ({"command": "train", "mode": "sideways"}, BAD_REQUEST, "auto, manual"),
        ({"command": "train", "mode": "auto", "steps": "200"}, BAD_REQUEST, "steps"),
        ({"command": "train", "mode": "auto", "steps": 0}, BAD_REQUEST, "steps"),
        ({"command": "train", "mode": "auto", "steps": 2.5}, BAD_REQUEST, "steps"),
        ({"command": "train", "mode": "auto", "steps": True}, BAD_REQUEST, "steps"),
        ({"command": "train", "mode": "auto", "dataset": ""}, BAD_REQUEST, "dataset"),
        ({"command": "navigate", "goal": "g.png", "model": ["m"]}, BAD_REQUEST, "model"),
        ({"command": "navigate", "goal": "g.png", "planner": 1}, BAD_REQUEST, "planner"),
        ({"command": "navigate", "goal": "g.png", "speed": 1}, BAD_REQUEST, "speed"),
        ({"command": "navigate"}, BAD_REQUEST, '"goal"'),
        ({"command": "navigate", "goal": ""}, BAD_REQUEST, "goal"),
        ({"command": "navigate", "goal": 3}, BAD_REQUEST, "goal"),
        ({"command": "navigate", "goal": "a\x00b"}, BAD_REQUEST, "goal"),
        ({"command": "teleop", "key": "jump"}, BAD_REQUEST, "move, left, right, stop, record"),
        ({"command": "teleop"}, BAD_REQUEST, '"key"'),
    ],
)
def test_malformed_requests_are_named(request_, code, words):
    with pytest.raises(RequestError) as caught:
        validate_request(request_)
    assert caught.value.code == code
    assert words in str(caught.value)
    assert "\n" not in str(caught.value)


def test_validate_drops_nothing_it_was_not_given():
    checked = validate_request({"command": "train", "mode": "auto"})
    assert "steps" not in checked


# -- the server ---------------------------------------------------------------------


def test_requests_and_replies(served):
    server, handler, client = served
    reply = client.request({"command": "status"})
    assert reply == {"ok": True, "result": {"mode": "idle", "sonar": [None, 512.0]}}
    assert client.call("train", mode="auto", steps=20) == {"started": "auto"}
    busy = client.request({"command": "train", "mode": "manual"})
    assert busy["ok"] is False and busy["code"] == BUSY and "already training" in busy["error"]
    failed = client.request({"command": "navigate", "goal": "/nope.png"})
    assert failed["code"] == FAILED and "/nope.png" in failed["error"]
    crashed = client.request({"command": "teleop", "key": "move"})
    assert crashed["code"] == FAILED and "the body is gone" in crashed["error"]
    assert client.call("stop") is None
    assert [r["command"] for r in handler.requests] == ["status", "train", "train", "navigate", "teleop", "stop"]
    assert server.serving


def test_call_raises_command_rejected_with_the_code(served):
    _, handler, client = served
    handler.training = True
    with pytest.raises(CommandRejected) as caught:
        client.call("train", mode="auto")
    assert caught.value.code == BUSY
    assert isinstance(caught.value, ControlError)


def test_invalid_requests_never_reach_the_handler(served):
    server, handler, client = served
    assert client.request({"command": "dance"})["code"] == UNKNOWN_COMMAND
    assert client.request({"command": "train", "mode": "auto", "steps": -1})["code"] == BAD_REQUEST
    assert handler.requests == []


def test_unserialisable_result_is_a_failed_reply(short_dir):
    path = short_dir / "brain.sock"
    with ControlServer(path, lambda request: ok_reply({"thing": object()})):
        reply = ControlClient(path).request({"command": "status"})
    assert reply["ok"] is False and reply["code"] == FAILED


@pytest.mark.parametrize(
    "reply",
    [
        {"mode": "idle"},  # a bare result, not a reply
        None,
        {"ok": "yes"},
        {"ok": False, "error": "x", "code": "exploded"},
        {"ok": False, "code": BUSY},
    ],
)
def test_malformed_handler_reply_is_a_failed_reply(short_dir, reply):
    path = short_dir / "brain.sock"
    with ControlServer(path, lambda request: reply) as server:
        answer = ControlClient(path).request({"command": "status"})
        assert answer["ok"] is False and answer["code"] == FAILED and "handler returned" in answer["error"]
        assert ControlClient(path).request({"command": "stop"})["code"] == FAILED
        assert server.serving


def test_handler_reply_without_result_means_null(short_dir):
    path = short_dir / "brain.sock"
    with ControlServer(path, lambda request: {"ok": True}):
        assert ControlClient(path).request({"command": "stop"}) == {"ok": True, "result": None}


def test_numpy_values_in_a_result_become_json(short_dir):
    np = pytest.importorskip("numpy")
    path = short_dir / "brain.sock"
    result = {"pose": np.array([1.5, -2.0, 90.0]), "dataset_size": np.int64(12), "range": np.float32(np.inf)}
    with ControlServer(path, lambda request: ok_reply(result)):
        reply = ControlClient(path).call("status")
    assert reply == {"pose": [1.5, -2.0, 90.0], "dataset_size": 12, "range": None}


@pytest.mark.parametrize(
    "payload, words",
    [
        (b"this is not json\n", "not JSON"),
        (b"[1, 2, 3]\n", "JSON object"),
        (b'"status"\n', "JSON object"),
        (b'{"command": "status"\n', "not JSON"),
        (b"\xff\xfe\x00\x81garbage\n", "UTF-8"),
        (b"[" * 50000 + b"\n", "not JSON"),
        (b'{"command": "train", "mode": "auto", "steps": ' + b"9" * 5000 + b"}\n", "not JSON"),
        (b'{"command": "train", "mode": "auto", "steps": 1e999}\n', "steps"),
        (b'{"command": "navigate", "goal": NaN}\n', "goal"),
    ],
)
def test_malformed_lines_get_an_error_reply(served, payload, words):
    server, handler, client = served
    replies = raw_exchange(server.path, payload)
    assert len(replies) == 1
    assert replies[0]["ok"] is False and replies[0]["code"] == BAD_REQUEST
    assert words in replies[0]["error"]
    assert client.request({"command": "status"})["ok"] is True
    assert [r["command"] for r in handler.requests] == ["status"]


def test_several_lines_on_one_connection_each_get_a_reply(served):
    server, _, _ = served
    replies = raw_exchange(server.path, b'{"command": "status"}\r\n\n  \nnope\n{"command": "stop"}\n')
    assert [r["ok"] for r in replies] == [True, False, True]


def test_oversized_request_is_refused_and_closed(served):
    server, _, client = served
    replies = raw_exchange(server.path, b'{"command": "navigate", "goal": "' + b"x" * 70000, timeout_s=3.0)
    assert replies and replies[0]["code"] == BAD_REQUEST and "longer than" in replies[0]["error"]
    assert client.request({"command": "status"})["ok"] is True


def test_oversized_line_with_newline_is_refused(served):
    server, _, client = served
    replies = raw_exchange(server.path, b'{"goal": "' + b"y" * 66000 + b'"}\n{"command": "status"}\n')
    assert replies[0]["code"] == BAD_REQUEST and "longer than" in replies[0]["error"]
    assert client.request({"command": "status"})["ok"] is True


def test_client_that_half_closes_mid_line_gets_an_error(served):
    server, handler, client = served
    replies = raw_exchange(server.path, b'{"command": "sta', half_close=True)
    assert len(replies) == 1 and "middle of a request" in replies[0]["error"]
    assert handler.requests == []
    assert client.request({"command": "status"})["ok"] is True


def test_client_that_vanishes_mid_line_does_not_disturb_the_server(served):
    server, _, client = served
    for _ in range(5):
        sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        sock.connect(os.fspath(server.path))
        sock.sendall(b'{"command": "train", "mo')
        sock.close()
    assert client.request({"command": "status"})["ok"] is True


def test_silent_client_times_out_without_blocking_others(served):
    server, _, client = served
    silent = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    silent.connect(os.fspath(server.path))
    silent.sendall(b'{"command": ')
    try:
        assert client.request({"command": "status"})["ok"] is True  # served while the silent one waits
        silent.settimeout(3.0)
        reply = json.loads(silent.recv(65536).splitlines()[0])
        assert reply["code"] == BAD_REQUEST and "within 0.5 s" in reply["error"]
        assert silent.recv(65536) == b""  # and then closed
    finally:
        silent.close()


def test_fuzz_random_bytes_then_a_valid_request(served):
    server, handler, client = served
    rng = random.Random(20240501)
    alphabet = b'{}[]":,\\ \n\t0123456789abcdefghijklmnopqrstuvwxyz-.eE\x00\xff'
    for _ in range(150):
        size = rng.randrange(0, 400)
        if rng.random() < 0.5:
            payload = bytes(rng.randrange(256) for _ in range(size))
        else:
            payload = bytes(rng.choice(alphabet) for _ in range(size))
        sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        sock.settimeout(2.0)
        sock.connect(os.fspath(server.path))
        try:
            sock.sendall(payload)
            if rng.random() < 0.5:
                sock.shutdown(socket.SHUT_WR)
                while sock.recv(65536):
                    pass
        except (BrokenPipeError, ConnectionResetError):
            pass
        finally:
            sock.close()
    assert server.serving
    assert client.request({"command": "status"})["ok"] is True
    for request in handler.requests:
        assert validate_request(request) == request


def test_too_many_connections_get_busy(short_dir):
    path = short_dir / "brain.sock"
    with ControlServer(path, lambda request: ok_reply("fine"), max_connections=2, read_timeout_s=2.0) as server:
        idle = [socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) for _ in range(2)]
        try:
            for sock in idle:
                sock.connect(os.fspath(path))
            time.sleep(0.2)  # let the server accept both before the third arrives
            reply = ControlClient(path).request({"command": "status"})
            assert reply["code"] == BUSY
        finally:
            for sock in idle:
                sock.close()
        time.sleep(0.2)
        assert ControlClient(path).call("status") == "fine"
        assert server.serving


def test_the_clock_is_notified_after_each_request(short_dir):
    clock = ManualClock()
    woken = threading.Event()
    waiter = threading.Thread(target=lambda: clock.wait_for(lambda: bool(queue), None) and woken.set(), daemon=True)
    queue: list[dict] = []
    path = short_dir / "brain.sock"
    with ControlServer(path, lambda request: ok_reply(queue.append(request)), clock=clock):
        waiter.start()
        ControlClient(path).call("stop")
        assert woken.wait(3.0)
    assert queue == [{"command": "stop"}]


# -- the socket file ----------------------------------------------------------------


def test_socket_is_0660_and_its_new_folder_0750(short_dir):
    path = short_dir / "a" / "b" / "brain.sock"
    old_umask = os.umask(0)  # even a permissive umask must not widen the socket
    try:
        server = ControlServer(path, lambda request: ok_reply(None)).start()
    finally:
        os.umask(old_umask)
    try:
        mode = os.stat(path).st_mode
        assert stat.S_ISSOCK(mode)
        assert stat.S_IMODE(mode) == 0o660
        assert stat.S_IMODE(os.stat(path.parent).st_mode) == 0o750
        assert stat.S_IMODE(os.stat(path.parent.parent).st_mode) == 0o750
    finally:
        server.close()
    assert not path.exists()


def test_stale_socket_is_replaced(short_dir):
    path = short_dir / "brain.sock"
    dead = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    dead.bind(os.fspath(path))
    dead.close()  # the file stays, nobody listens: a daemon that died
    assert path.exists()
    with ControlServer(path, lambda request: ok_reply("alive")):
        assert ControlClient(path).call("status") == "alive"


def test_live_socket_is_refused_naming_the_path(short_dir):
    path = short_dir / "brain.sock"
    with ControlServer(path, lambda request: ok_reply("first")):
        with pytest.raises(SocketInUse) as caught:
            ControlServer(path, lambda request: ok_reply("second")).start()
        assert str(path) in str(caught.value)
        assert ControlClient(path).call("status") == "first"
    assert not path.exists()


def test_a_file_that_is_not_a_socket_is_refused(short_dir):
    path = short_dir / "brain.sock"
    path.write_text("precious")
    with pytest.raises(ControlError) as caught:
        ControlServer(path, lambda request: ok_reply(None)).start()
    assert "not a socket" in str(caught.value) and str(path) in str(caught.value)
    assert path.read_text() == "precious"


def test_too_long_path_is_refused(short_dir):
    path = short_dir / ("x" * 120) / "brain.sock"
    with pytest.raises(ControlError) as caught:
        ControlServer(path, lambda request: ok_reply(None)).start()
    assert "daemon.socket" in str(caught.value)


def test_close_leaves_a_successors_socket_alone(short_dir):
    path = short_dir / "brain.sock"
    first = ControlServer(path, lambda request: ok_reply("first")).start()
    os.unlink(path)  # someone removed it, and a successor bound the same path
    with ControlServer(path, lambda request: ok_reply("second")):
        first.close()
        assert ControlClient(path).call("status") == "second"


# -- the client ---------------------------------------------------------------------


def test_client_without_daemon_says_how_to_start_one(short_dir):
    path = short_dir / "brain.sock"
    with pytest.raises(DaemonNotRunning) as caught:
        ControlClient(path).request({"command": "status"})
    message = str(caught.value)
    assert str(path) in message and "brain run --config FILE" in message and "--standalone" in message
    assert "\n" not in message


def test_client_with_a_stale_socket_says_no_daemon(short_dir):
    path = short_dir / "brain.sock"
    dead = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    dead.bind(os.fspath(path))
    dead.close()
    with pytest.raises(DaemonNotRunning):
        ControlClient(path).request({"command": "status"})


class FakeDaemon:
    """A listener that answers every connection with fixed bytes (or nothing)."""

    def __init__(self, path: Path, answer: bytes | None) -> None:
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self.sock.bind(os.fspath(path))
        self.sock.listen(1)
        self.answer = answer
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        conn, _ = self.sock.accept()
        conn.recv(65536)
        if self.answer is None:
            time.sleep(1.0)
        else:
            conn.sendall(self.answer)
        conn.close()

    def close(self) -> None:
        self.thread.join(3.0)
        self.sock.close()


@pytest.mark.parametrize(
    "answer, words",
    [
        (b"", "without a reply"),
        (b"hello\n", "not JSON"),
        (b"[true]\n", '"ok"'),
        (b'{"ok": false}\n', '"error" and "code"'),
        (b'{"ok": tr', "without a reply"),
    ],
)
def test_client_protocol_errors(short_dir, answer, words):
    path = short_dir / "brain.sock"
    daemon = FakeDaemon(path, answer)
    try:
        with pytest.raises(ControlProtocolError) as caught:
            ControlClient(path).request({"command": "status"})
        assert words in str(caught.value) and str(path) in str(caught.value)
    finally:
        daemon.close()


def test_client_times_out_on_a_silent_daemon(short_dir):
    path = short_dir / "brain.sock"
    daemon = FakeDaemon(path, None)
    try:
        with pytest.raises(ControlError) as caught:
            ControlClient(path, timeout_s=0.3).request({"command": "status"})
        assert "did not answer within 0.3 s" in str(caught.value)
    finally:
        daemon.close()


def test_client_without_permission_says_which_group(short_dir):
    path = short_dir / "brain.sock"
    with ControlServer(path, lambda request: ok_reply(None)):
        if os.geteuid() != 0:
            os.chmod(path, 0)
            try:
                with pytest.raises(ControlError) as caught:
                    ControlClient(path).request({"command": "status"})
                message = str(caught.value)
            finally:
                os.chmod(path, 0o660)
        else:  # root ignores permissions: ask as nobody, who is neither owner nor group
            os.chmod(short_dir, 0o755)
            probe = (
                "import sys\n"
                "from brain.control import ControlClient, ControlError\n"
                "try:\n"
                "    ControlClient(sys.argv[1]).request({'command': 'status'})\n"
                "except ControlError as exc:\n"
                "    print(exc)\n"
            )
            try:
                done = subprocess.run(
                    [sys.executable, "-c", probe, os.fspath(path)],
                    capture_output=True, text=True, timeout=20, user=65534, group=65534, extra_groups=[],
                )
            except (PermissionError, OSError) as exc:
                pytest.skip(f"cannot run a child as nobody here: {exc}")
            if done.returncode != 0:
                pytest.skip(f"nobody cannot run the interpreter here: {done.stderr.strip()[-200:]}")
            message = done.stdout.strip()
    assert "permission denied" in message and "robot-brain" in message and str(path) in message


def test_a_closed_server_can_start_again(short_dir):
    path = short_dir / "brain.sock"
    server = ControlServer(path, lambda request: ok_reply("again"))
    server.start()
    server.close()
    assert not path.exists()
    with server:
        assert ControlClient(path).call("status") == "again"


class FullQueue:
    """A daemon whose listen queue is full: it never accepts, so a further connect
    fails with EAGAIN at once, the moment a burst of clients outruns the accept loop."""

    def __init__(self, path: Path) -> None:
        self.listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self.listener.bind(os.fspath(path))
        self.listener.listen(0)
        self.path = path
        self.waiting: list[socket.socket] = []
        self.accepted: list[socket.socket] = []
        while True:
            sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
            sock.setblocking(False)
            try:
                sock.connect(os.fspath(path))
            except BlockingIOError:
                sock.close()
                break
            self.waiting.append(sock)

    def drain(self) -> None:
        """The accept loop catches up: everything queued is accepted and answered,
        and so is the next connection (a blocking accept on a thread of its own)."""
        self.listener.setblocking(False)
        while True:
            try:
                self._answer(self.listener.accept()[0])
            except BlockingIOError:
                break
        self.listener.setblocking(True)
        threading.Thread(target=lambda: self._answer(self.listener.accept()[0]), daemon=True).start()

    def _answer(self, conn: socket.socket) -> None:
        conn.sendall(b'{"ok": true, "result": "caught up"}\n')
        self.accepted.append(conn)

    def close(self) -> None:
        for sock in self.waiting + self.accepted:
            sock.close()
        self.listener.close()


class SteppingClock:
    """Wall time for the client that moves only when it sleeps; ``on_sleep`` runs then."""

    def __init__(self, on_sleep=lambda: None) -> None:
        self.t = 1000.0
        self.sleeps: list[float] = []
        self.on_sleep = on_sleep

    def now(self) -> float:
        return self.t

    def sleep(self, seconds: float) -> None:
        self.sleeps.append(seconds)
        self.t += seconds
        self.on_sleep()


def test_a_full_listen_queue_is_answered_busy_not_eagain(short_dir):
    queue = FullQueue(short_dir / "brain.sock")
    try:
        clock = SteppingClock()
        reply = ControlClient(queue.path, clock=clock).request({"command": "status"})
        assert reply["ok"] is False and reply["code"] == BUSY
        assert "Resource temporarily unavailable" not in reply["error"] and str(queue.path) in reply["error"]
        assert clock.sleeps, "the client gave up without retrying the connect"
        with pytest.raises(CommandRejected, match="busy"):
            ControlClient(queue.path, clock=SteppingClock()).call("status")
    finally:
        queue.close()


def test_a_connect_retried_after_a_full_queue_gets_its_reply(short_dir):
    queue = FullQueue(short_dir / "brain.sock")
    try:
        clock = SteppingClock(on_sleep=queue.drain)
        reply = ControlClient(queue.path, clock=clock).request({"command": "status"})
        assert reply == {"ok": True, "result": "caught up"}
        assert len(clock.sleeps) == 1
    finally:
        queue.close()
