"""The control protocol: one JSON object per line each way, the requests it knows
(checked field by field), the replies and the fault codes, and the errors of both
ends (see ``brain.control`` for the requests and replies in full)."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any, Callable, Mapping

MAX_REQUEST_BYTES = 64 * 1024  # a longer line is refused and the connection closed
MAX_REPLY_BYTES = 16 * 1024 * 1024  # the client refuses longer replies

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
        raise RequestError(UNKNOWN_COMMAND, f"unknown command {short(command)} (known: {', '.join(COMMANDS)})")
    for name in request:
        if name != "command" and name not in fields:
            known = ", ".join(fields) or "none"
            raise RequestError(BAD_REQUEST, f"{command}: unknown field {short(name)} (known: {known})")
    checked: dict[str, Any] = {"command": command}
    for name, (required, is_valid, expected) in fields.items():
        if name not in request:
            if required:
                raise RequestError(BAD_REQUEST, f'{command}: missing "{name}" ({expected})')
            continue
        value = request[name]
        if not is_valid(value):
            raise RequestError(BAD_REQUEST, f'{command}: "{name}" must be {expected}, got {short(value)}')
        checked[name] = value
    return checked


def _json_kind(value: Any) -> str:
    kinds = {dict: "an object", list: "an array", str: "a string", bool: "a boolean", type(None): "null"}
    for kind, name in kinds.items():
        if isinstance(value, kind):
            return name
    return "a number" if isinstance(value, (int, float)) else type(value).__name__


def short(value: Any, limit: int = 60) -> str:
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


def checked_reply(reply: Any) -> dict:
    """A handler's reply, rebuilt from its known fields; TypeError if it is not one."""
    if not isinstance(reply, Mapping) or not isinstance(reply.get("ok"), bool):
        raise TypeError(f'the handler returned {short(reply)}, not a reply with "ok"')
    if reply["ok"]:
        return {"ok": True, "result": reply.get("result")}
    if reply.get("code") not in FAULT_CODES or not isinstance(reply.get("error"), str):
        raise TypeError(f"the handler returned an error reply without a known code and a message: {short(reply)}")
    return error_reply(reply["code"], reply["error"])
