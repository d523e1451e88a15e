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

Where each part lives: ``protocol`` (requests, replies, fault codes, errors),
``server``, ``socketfile`` (binding and removing the socket file) and ``client``;
everything is importable from here.
"""

from brain.control.client import CONNECT_RETRY_S, ControlClient
from brain.control.protocol import (
    BAD_REQUEST,
    BUSY,
    COMMANDS,
    FAILED,
    FAULT_CODES,
    MAX_REPLY_BYTES,
    MAX_REQUEST_BYTES,
    TELEOP_KEYS,
    TRAIN_MODES,
    UNKNOWN_COMMAND,
    CommandRefused,
    CommandRejected,
    ControlError,
    ControlProtocolError,
    DaemonNotRunning,
    RequestError,
    SocketInUse,
    encode_line,
    error_reply,
    ok_reply,
    validate_request,
)
from brain.control.server import MAX_CONNECTIONS, READ_TIMEOUT_S, ControlServer
from brain.control.socketfile import MAX_SOCKET_PATH_BYTES, SOCKET_DIR_MODE, SOCKET_MODE, daemon_listening

__all__ = [
    "BAD_REQUEST", "BUSY", "COMMANDS", "CONNECT_RETRY_S", "FAILED", "FAULT_CODES", "MAX_CONNECTIONS",
    "MAX_REPLY_BYTES", "MAX_REQUEST_BYTES", "MAX_SOCKET_PATH_BYTES", "READ_TIMEOUT_S", "SOCKET_DIR_MODE",
    "SOCKET_MODE", "TELEOP_KEYS", "TRAIN_MODES", "UNKNOWN_COMMAND",
    "CommandRefused", "CommandRejected", "ControlClient", "ControlError", "ControlProtocolError",
    "ControlServer", "DaemonNotRunning", "RequestError", "SocketInUse",
    "daemon_listening", "encode_line", "error_reply", "ok_reply", "validate_request",
]
