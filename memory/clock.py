"""One injectable clock for every wait, timeout and pace in the process.

Three implementations share one small interface:

* ``RealClock``: wall-clock time, for the real Pioneer and real-time teleop.
* ``VirtualClock``: discrete-event simulated time. Time stands still while any
  *participant* thread is running and jumps to the next deadline as soon as every
  participant is waiting on the clock. The simulator therefore runs as fast as the
  CPU allows, deterministically, and a 100 ms SIP cycle costs no real sleeping.
* ``ManualClock``: a ``VirtualClock`` whose time moves only when a test calls
  ``advance()``.

Rules that keep a ``VirtualClock`` from stalling:

1. Every thread that waits (serial reader, heartbeat, fake robot, brain loop) waits
   through the clock: ``sleep()`` or ``wait_for()``, never ``time.sleep`` nor a bare
   ``threading.Event.wait``.
2. Whoever changes state that another thread may be waiting for calls ``notify()``.
3. Threads that should hold time back while they compute are participants: start
   them with ``start_thread()`` or wrap the body in ``with clock.participant():``.
   Threads that are not participants never hold time back.
4. Never wait on the clock while holding a lock another participant needs.
"""

from __future__ import annotations

import math
import threading
import time
from contextlib import contextmanager
from typing import Callable, Iterator, Protocol


class Clock(Protocol):
    def now(self) -> float:
        """Seconds since an arbitrary epoch (monotonic)."""

    def sleep(self, seconds: float) -> None: ...

    def wait_for(self, predicate: Callable[[], bool], timeout: float | None) -> bool:
        """Block until ``predicate()`` is true (re-checked on every ``notify()``) or
        ``timeout`` seconds of this clock have passed; return the predicate's value."""

    def notify(self) -> None:
        """Wake waiters so they re-check their predicates."""

    def participant(self): ...

    def start_thread(self, target: Callable[[], None], name: str) -> threading.Thread: ...

    def join(self, thread: threading.Thread, timeout: float | None = None) -> bool: ...


class RealClock:
    """Wall-clock time (``time.monotonic``)."""

    def __init__(self) -> None:
        self._cond = threading.Condition()

    def now(self) -> float:
        return time.monotonic()

    def sleep(self, seconds: float) -> None:
        if seconds > 0:
            time.sleep(seconds)

    def wait_for(self, predicate: Callable[[], bool], timeout: float | None) -> bool:
        with self._cond:
            return self._cond.wait_for(predicate, timeout)

    def notify(self) -> None:
        with self._cond:
            self._cond.notify_all()

    @contextmanager
    def participant(self) -> Iterator[None]:
        yield

    def start_thread(self, target: Callable[[], None], name: str) -> threading.Thread:
        thread = threading.Thread(target=target, name=name, daemon=True)
        thread.start()
        return thread

    def join(self, thread: threading.Thread, timeout: float | None = None) -> bool:
        thread.join(timeout)
        return not thread.is_alive()


class VirtualClock:
    """Simulated time that advances only when every participant waits on it."""

    def __init__(self, start: float = 0.0) -> None:
        self._now = float(start)
        self._cond = threading.Condition()
        self._participants: dict[int, int] = {}  # thread ident -> nesting depth
        self._waiting: dict[int, float] = {}  # thread ident -> deadline [s]

    def now(self) -> float:
        return self._now

    def sleep(self, seconds: float) -> None:
        self.wait_for(lambda: False, max(0.0, seconds))

    def wait_for(self, predicate: Callable[[], bool], timeout: float | None) -> bool:
        me = threading.get_ident()
        with self._cond:
            deadline = math.inf if timeout is None else self._now + timeout
            while True:
                if predicate():
                    return True
                if self._now >= deadline:
                    return False
                self._waiting[me] = deadline
                self._advance_if_all_waiting()
                if me in self._waiting:
                    self._cond.wait()
                self._waiting.pop(me, None)

    def notify(self) -> None:
        with self._cond:
            self._wake_all()

    @contextmanager
    def participant(self) -> Iterator[None]:
        me = threading.get_ident()
        with self._cond:
            self._participants[me] = self._participants.get(me, 0) + 1
        try:
            yield
        finally:
            with self._cond:
                depth = self._participants.pop(me) - 1
                if depth:
                    self._participants[me] = depth
                self._advance_if_all_waiting()

    def start_thread(self, target: Callable[[], None], name: str) -> threading.Thread:
        registered = threading.Event()
        finished = threading.Event()

        def run() -> None:
            try:
                with self.participant():
                    registered.set()
                    target()
            finally:
                finished.set()
                self.notify()

        thread = threading.Thread(target=run, name=name, daemon=True)
        thread.finished = finished  # type: ignore[attr-defined]
        thread.start()
        # The new thread must count as a participant before the caller goes on,
        # or time could jump past the new thread's first step.
        registered.wait()
        return thread

    def join(self, thread: threading.Thread, timeout: float | None = None) -> bool:
        finished = getattr(thread, "finished", None)
        if finished is None:
            return self.wait_for(lambda: not thread.is_alive(), timeout)
        return self.wait_for(finished.is_set, timeout)

    def _wake_all(self) -> None:
        # Every waiter re-checks and re-registers, so nobody is counted as
        # "waiting" while it has a reason to run.
        self._waiting.clear()
        self._cond.notify_all()

    def _advance_if_all_waiting(self) -> None:
        if not self._waiting:
            return
        if any(p not in self._waiting for p in self._participants):
            return
        next_deadline = min(self._waiting.values())
        if math.isinf(next_deadline):
            return
        if next_deadline > self._now:
            self._now = next_deadline
        self._wake_all()


class ManualClock(VirtualClock):
    """Time moves only through ``advance()``: for tests that step time by hand."""

    def _advance_if_all_waiting(self) -> None:
        return

    def advance(self, seconds: float) -> None:
        with self._cond:
            self._now += seconds
            self._wake_all()
