"""Opening a robot's serial port by URL, and saying in one line why it did not open.

Every port is opened with ``serial.serial_for_url``, so a real robot on
``/dev/ttyS0``, MobileSim on ``socket://localhost:8101`` and the fake robot on
``fakepioneer://NAME`` (``body.urlhandler``) are the same to the client.
"""

from __future__ import annotations

import errno

import serial

from body.errors import PortError

URL_HANDLER_PACKAGE = "body.urlhandler"
if URL_HANDLER_PACKAGE not in serial.protocol_handler_packages:
    serial.protocol_handler_packages.append(URL_HANDLER_PACKAGE)


def open_port(url: str, baud: int, read_timeout_s: float):
    """The open pyserial port; ``PortError`` saying what to check if it does not open."""
    try:
        return serial.serial_for_url(url, baudrate=baud, timeout=read_timeout_s)
    except ValueError as exc:
        raise PortError(
            f"port {url}: {exc}; use a device (/dev/ttyS0), socket://HOST:8101 (MobileSim) "
            "or fakepioneer://NAME"
        ) from None
    except (serial.SerialException, OSError) as exc:
        raise PortError(port_problem(url, exc)) from None


def port_problem(url: str, exc: BaseException) -> str:
    """A one-line explanation of why ``url`` did not open, with what to check."""
    text = str(exc)
    code = getattr(exc, "errno", None)
    lowered = text.lower()
    if code == errno.ENOENT or "no such file" in lowered:
        return f"serial port {url} does not exist: check the cable and the device name (ls /dev/tty*)"
    if code == errno.EACCES or "permission denied" in lowered:
        return (
            f"permission denied on serial port {url}: "
            "add your user to the 'dialout' group, then log in again"
        )
    if code == errno.EBUSY or "busy" in lowered:
        return f"serial port {url} is busy: another program (MobileSim client, minicom?) holds it"
    if "connection refused" in lowered:
        return f"nothing listens at {url}: is MobileSim (TCP port 8101) or the robot's server running?"
    return f"cannot open port {url}: {text.strip() or type(exc).__name__}"


def set_timeout(port, timeout_s: float) -> None:
    # Setting pyserial's timeout reconfigures the port: only when it changes.
    if port.timeout != timeout_s:
        port.timeout = timeout_s


def close_quietly(port) -> None:
    """Close a port that may already be broken; its errors no longer matter."""
    try:
        port.close()
    except (serial.SerialException, OSError):
        pass
