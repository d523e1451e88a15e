"""``fakepioneer://NAME?seed=1&subclass=p2dx``: a serial port wired to a FakePioneer.

Modelled on pyserial's ``protocol_loop``: a ``SerialBase`` subclass whose bytes go to
and come from an emulator instead of a UART. The robot behind ``NAME`` is looked up
in ``body.fakerobot``'s registry; a name nobody registered gets a robot built from the
URL's query options on first open (see ``body.fakerobot.robot_for_url``), and every
later open of the same name reaches the same robot, as a device node would.

Reads wait through the robot's clock, so with a ``VirtualClock`` a read timeout costs
no real time. Once the robot is unplugged every read and write raises
``serial.SerialException``, as an unplugged USB adapter does.
"""

from __future__ import annotations

import numbers

from serial.serialutil import PortNotOpenError, SerialBase, SerialException, to_bytes

SCHEME = "fakepioneer"


class Serial(SerialBase):
    """One open end of the fake robot's serial cable."""

    BAUDRATES = (9600, 19200, 38400, 57600, 115200)

    def __init__(self, *args, **kwargs) -> None:
        self._robot = None
        self._link = None
        super().__init__(*args, **kwargs)

    def open(self) -> None:
        from body.fakerobot import robot_for_url

        if self.is_open:
            raise SerialException("Port is already open.")
        if self._port is None:
            raise SerialException("Port must be configured before it can be used.")
        try:
            self._robot = robot_for_url(self._port)
        except ValueError as exc:
            raise SerialException(f"could not open port {self._port}: {exc}") from None
        self._link = self._robot.plug(self._port)
        self._reconfigure_port()
        self.is_open = True

    def close(self) -> None:
        if self.is_open and self._link is not None:
            self._link.hang_up()
        self.is_open = False
        super().close()

    def _reconfigure_port(self) -> None:
        if not isinstance(self._baudrate, numbers.Integral) or not 0 < self._baudrate < 2**32:
            raise ValueError(f"invalid baudrate: {self._baudrate!r}")
        if self._link is not None:
            self._link.baudrate = int(self._baudrate)

    @property
    def in_waiting(self) -> int:
        self._check_open()
        return self._link.bytes_waiting()

    def read(self, size: int = 1) -> bytes:
        self._check_open()
        if size <= 0:
            return b""
        return self._link.read(size, self._timeout)

    def write(self, data) -> int:
        self._check_open()
        data = to_bytes(data)
        self._link.write(data)
        return len(data)

    def reset_input_buffer(self) -> None:
        self._check_open()
        self._link.discard_input()

    def reset_output_buffer(self) -> None:
        self._check_open()

    @property
    def out_waiting(self) -> int:
        self._check_open()
        return 0

    def cancel_read(self) -> None:
        if self._link is not None:
            self._link.cancel_read()

    def _update_break_state(self) -> None:
        pass

    def _update_rts_state(self) -> None:
        pass

    def _update_dtr_state(self) -> None:
        pass

    @property
    def cts(self) -> bool:
        self._check_open()
        return True

    @property
    def dsr(self) -> bool:
        self._check_open()
        return True

    @property
    def ri(self) -> bool:
        self._check_open()
        return False

    @property
    def cd(self) -> bool:
        self._check_open()
        return True

    def _check_open(self) -> None:
        if not self.is_open:
            raise PortNotOpenError()
