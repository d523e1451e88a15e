"""The control socket's file: bound owner-and-group only (0660 from birth, created
under a umask) in a 0750 folder, a stale one left by a dead daemon replaced, a live
one refused, and only our own file removed at the end."""

from __future__ import annotations

import errno
import logging
import os
import socket
import stat
import threading
from pathlib import Path

from brain.control.protocol import ControlError, SocketInUse

log = logging.getLogger("brain.control")

LISTEN_BACKLOG = 128  # connections the kernel queues before the accept loop takes them
SOCKET_MODE = 0o660
SOCKET_DIR_MODE = 0o750
MAX_SOCKET_PATH_BYTES = 107  # sun_path is 108 bytes including the terminating NUL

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


def bind_control_socket(path: Path) -> tuple[socket.socket, tuple[int, int]]:
    """A non-blocking socket listening at ``path``, 0660 from birth (its missing
    folders 0750), and the (st_dev, st_ino) of the socket file it made. A file left by
    a dead daemon is replaced; one a live daemon answers on is refused."""
    if len(os.fsencode(path)) > MAX_SOCKET_PATH_BYTES:
        raise ControlError(
            f"control socket path {path} is longer than the {MAX_SOCKET_PATH_BYTES} bytes "
            "a unix socket allows: set daemon.socket to a shorter path"
        )
    _make_parent(path.parent)
    _clear_stale(path)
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
    return listener, (info.st_dev, info.st_ino)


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


def remove_socket_file(path: Path, bound_id: tuple[int, int] | None) -> None:
    """Unlink the socket only if it is still the one we bound (a successor may own the path)."""
    try:
        info = os.lstat(path)
    except OSError:
        return
    if (info.st_dev, info.st_ino) == bound_id:
        try:
            os.unlink(path)
        except OSError:
            pass
