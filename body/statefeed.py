"""The latest robot state and who hears of each new one: the link thread stores
every state the SIPs give and tells the listeners; anyone reads the latest."""

from __future__ import annotations

import logging
import threading
from typing import Callable

from body.robotstate import RobotState

_log = logging.getLogger(__name__)


class StateFeed:
    """The newest ``RobotState`` (None before the first SIP) and its listeners."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._latest: RobotState | None = None
        self._listeners: list[Callable[[RobotState], None]] = []

    @property
    def latest(self) -> RobotState | None:
        with self._lock:
            return self._latest

    def store(self, state: RobotState) -> None:
        with self._lock:
            self._latest = state

    def add_listener(self, listener: Callable[[RobotState], None]) -> Callable[[], None]:
        """Add ``listener``; returns the function that removes it."""
        self._listeners.append(listener)
        return lambda: self._listeners.remove(listener) if listener in self._listeners else None

    def tell_listeners(self, state: RobotState) -> None:
        for listener in list(self._listeners):
            try:
                listener(state)
            except Exception:  # a listener's bug must not kill the link
                _log.exception("robot state listener %r failed", listener)
