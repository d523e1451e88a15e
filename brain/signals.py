"""SIGTERM and SIGINT only record that a shutdown was asked for; the loop acts.

A handler that stopped motors or flushed files itself would run at an arbitrary
point of the main thread, in the middle of whatever it interrupted. Instead (as in
Supervisor's daemon) the handler writes down which signal came and wakes the loop;
the loop sees ``requested``, stops the motors, flushes the dataset and exits 0.

The wake callable (typically ``clock.notify``) runs on a short thread of its own:
the signal may have interrupted the main thread inside that very clock, and
re-entering the clock's lock from the handler could corrupt its bookkeeping.
"""

from __future__ import annotations

import signal
import threading
from types import FrameType
from typing import Callable, Iterable

SHUTDOWN_SIGNALS = (signal.SIGTERM, signal.SIGINT)


class ShutdownSignals:
    """A context manager: installs the handlers on entry, restores the old ones on exit.

    Signal handlers can only be installed from the main thread (a Python rule), so
    enter it there, around the daemon's loop.
    """

    def __init__(self, signals: Iterable[int] = SHUTDOWN_SIGNALS, wake: Callable[[], None] | None = None) -> None:
        self.signals = tuple(signals)
        self.wake = wake
        self.received: list[int] = []  # every signal, in order of arrival
        self._previous: dict[int, object] = {}

    @property
    def requested(self) -> bool:
        return bool(self.received)

    @property
    def signal_name(self) -> str | None:
        """The first shutdown signal's name ("SIGTERM"), for the log and the exit status."""
        if not self.received:
            return None
        return signal.Signals(self.received[0]).name

    @property
    def repeated(self) -> bool:
        """A second signal came: the user insists (a loop may cut a slow shutdown short)."""
        return len(self.received) > 1

    def __enter__(self) -> "ShutdownSignals":
        if threading.current_thread() is not threading.main_thread():
            raise RuntimeError("ShutdownSignals must be entered on the main thread (Python installs signal handlers only there)")
        for signum in self.signals:
            self._previous[signum] = signal.signal(signum, self._record)
        return self

    def __exit__(self, *exc: object) -> None:
        for signum, previous in self._previous.items():
            signal.signal(signum, previous if previous is not None else signal.SIG_DFL)
        self._previous.clear()

    def _record(self, signum: int, frame: FrameType | None) -> None:
        self.received.append(signum)
        if self.wake is not None:
            threading.Thread(target=self.wake, name="shutdown-wake", daemon=True).start()
