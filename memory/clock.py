"""One injectable clock for every wait, timeout and pace in the process.

Three implementations share one small interface:

* ``RealClock``: wall-clock time, for the real Pioneer and real-time teleop.
* ``VirtualClock``: discrete-event simulated time. Time stands still while a
  *participant* thread is running and jumps to the next deadline as soon as every
  participant is waiting on the clock. Participants take turns: one runs at a
  time, and the next is the first by registration rank whose wait is over (its
  predicate holds or its deadline came), so the order of events within one
  instant is the same on every run, on any machine and under any load (deadlines
  fall on whole microseconds, so float rounding cannot reorder an instant). The
  simulator therefore runs as fast as one core allows, the same way every time,
  and a 100 ms SIP cycle costs no real sleeping.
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
4. Never wait on the clock while holding a lock another participant needs, and
   never let a participant block on anything but the clock (an ``Event``, a
   queue) for what another participant does: only one runs at a time.
5. Predicates are evaluated by whichever thread hands the turn on: they must be
   quick, side-effect free and must not wait.
"""

from __future__ import annotations

import math
import threading
import time
from contextlib import contextmanager
from typing import Callable, Iterator, Protocol

from memory.one_cpu import PROCESS_CPUS, current_cpu, run_anywhere, set_cpus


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

    def on_one_cpu(self): ...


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

    @contextmanager
    def on_one_cpu(self) -> Iterator[None]:
        yield  # real time: the threads wait on the hardware, not on each other


class _Participant:
    """One participant thread's place in the run order and what it waits for."""

    __slots__ = ("order", "depth", "gate", "predicate", "deadline", "waiting", "result", "native_id", "pinned")

    def __init__(self, order: int) -> None:
        self.order = order  # registration rank: among threads due at one instant, lower runs first
        self.depth = 0  # participant() nesting
        self.gate = threading.Lock()  # held while the thread may not run; released to hand it the turn
        self.gate.acquire()
        self.predicate: Callable[[], bool] = _always
        self.deadline = math.inf  # [s] of the clock
        self.waiting = True  # a new participant waits for its first turn
        self.result: bool | None = True
        self.native_id = 0  # the thread's id for the scheduler (``memory.one_cpu``), once it runs
        self.pinned = False  # kept on the clock's one CPU


TICKS_PER_S = 1_000_000  # a virtual deadline's resolution: 1 us


def _on_tick(t_s: float) -> float:
    """``t_s`` moved up to the next whole microsecond (within float error). Two
    deadlines meant for the same instant, summed along different paths (15.8 as
    15.799999999999974 or 15.800000000000225), become the same number, so which
    comes first goes by rank, not by rounding."""
    return math.ceil(t_s * TICKS_PER_S - 1e-3) / TICKS_PER_S if math.isfinite(t_s) else t_s


def _always() -> bool:
    return True


def _never() -> bool:
    return False


class VirtualClock:
    """Simulated time that advances only when every participant waits on it, and
    participants that run one at a time, in a fixed order."""

    _auto_advance = True

    def __init__(self, start: float = 0.0) -> None:
        self._now = float(start)
        self._lock = threading.RLock()
        self._cond = threading.Condition(self._lock)  # non-participant waiters
        self._by_thread: dict[int, _Participant] = {}
        self._order: list[_Participant] = []  # every participant, by registration rank
        self._next_rank = 0
        self._runner: _Participant | None = None  # the one participant running now
        self._outside: dict[int, float] = {}  # non-participant waiter -> deadline [s]
        self._cpu: int | None = None  # while ``on_one_cpu``: the CPU every participant runs on
        self._one_cpu_depth = 0

    def now(self) -> float:
        return self._now

    def sleep(self, seconds: float) -> None:
        self.wait_for(_never, max(0.0, seconds))

    def wait_for(self, predicate: Callable[[], bool], timeout: float | None) -> bool:
        me = threading.get_ident()
        with self._lock:
            deadline = math.inf if timeout is None else _on_tick(self._now + timeout)
            if predicate():
                return True
            if self._now >= deadline:
                return False
            record = self._by_thread.get(me)
            if record is None:
                return self._wait_outside(me, predicate, deadline)
            record.predicate, record.deadline, record.waiting = predicate, deadline, True
            self._runner = None
            self._dispatch()
        record.gate.acquire()  # until the turn comes back
        if record.result is None:
            return predicate()
        return bool(record.result)

    def notify(self) -> None:
        with self._lock:
            self._cond.notify_all()
            if self._runner is None:
                self._dispatch()

    @contextmanager
    def participant(self) -> Iterator[None]:
        me = threading.get_ident()
        with self._lock:
            record = self._by_thread.get(me)
            fresh = record is None
            if fresh:
                record = self._register()
                self._by_thread[me] = record
                self._pin_me(record)
                if self._runner is None:
                    self._dispatch()
        if fresh:
            record.gate.acquire()  # our first turn
        record.depth += 1
        try:
            yield
        finally:
            record.depth -= 1
            if not record.depth:
                with self._lock:
                    self._retire(me, record)

    def start_thread(self, target: Callable[[], None], name: str) -> threading.Thread:
        """Start ``target`` as a participant. It is registered now, by the caller, so
        its rank does not depend on when the OS starts it and time cannot pass its
        first step; a participant caller hands it the turn at once and goes on when
        the new thread first waits on the clock (as if the new thread were quick)."""
        finished = threading.Event()
        me = threading.get_ident()
        with self._lock:
            record = self._register()
            caller = self._by_thread.get(me)
            hand_over = caller is not None and self._runner is caller
            if hand_over:
                caller.predicate, caller.deadline, caller.waiting = _always, math.inf, True
                self._grant(record, True)

        def run() -> None:
            ident = threading.get_ident()
            with self._lock:
                self._by_thread[ident] = record
                record.depth = 1
                self._pin_me(record)
            record.gate.acquire()  # our first turn
            try:
                target()
            finally:
                finished.set()
                with self._lock:
                    self._retire(ident, record)

        thread = threading.Thread(target=run, name=name, daemon=True)
        thread.finished = finished  # type: ignore[attr-defined]
        thread.start()
        if hand_over:
            caller.gate.acquire()  # back when the new thread first waits
        else:
            with self._lock:
                if self._runner is None:
                    self._dispatch()
        return thread

    def join(self, thread: threading.Thread, timeout: float | None = None) -> bool:
        finished = getattr(thread, "finished", None)
        if finished is None:
            return self.wait_for(lambda: not thread.is_alive(), timeout)
        return self.wait_for(finished.is_set, timeout)

    @contextmanager
    def on_one_cpu(self) -> Iterator[None]:
        """While the block runs, every participant (and every one that joins) runs on the
        CPU the caller runs on now: they take turns anyway, and a hand-over within one
        core costs a third of one across cores (``memory.one_cpu``). Afterwards they may
        run anywhere again. Nothing is pinned with fewer than two CPUs to choose from."""
        with self._lock:
            self._one_cpu_depth += 1
            if self._one_cpu_depth == 1 and PROCESS_CPUS is not None and len(PROCESS_CPUS) > 1:
                self._cpu = current_cpu()
            if self._one_cpu_depth == 1 and self._cpu is not None:
                for record in self._order:
                    if record.native_id:
                        set_cpus(record.native_id, {self._cpu})
                        record.pinned = True
        try:
            yield
        finally:
            with self._lock:
                self._one_cpu_depth -= 1
                if not self._one_cpu_depth:
                    self._cpu = None
                    for record in self._order:
                        if record.pinned:
                            set_cpus(record.native_id, PROCESS_CPUS)
                            record.pinned = False

    # -- the scheduler (all under self._lock) ----------------------------------------
    def _pin_me(self, record: _Participant) -> None:
        """A thread becoming a participant: known by its id, on the one CPU if there is one."""
        record.native_id = threading.get_native_id()
        if self._cpu is not None:
            set_cpus(0, {self._cpu})
            record.pinned = True

    def _register(self) -> _Participant:
        record = _Participant(self._next_rank)
        self._next_rank += 1
        self._order.append(record)
        return record

    def _retire(self, me: int, record: _Participant) -> None:
        if self._by_thread.get(me) is record:
            del self._by_thread[me]
        if record.pinned:  # this thread lives on, no participant: anywhere again
            run_anywhere()
            record.pinned = False
        if record in self._order:
            self._order.remove(record)
        if self._runner is record:
            self._runner = None
        self._cond.notify_all()
        if self._runner is None:
            self._dispatch()

    def _wait_outside(self, me: int, predicate: Callable[[], bool], deadline: float) -> bool:
        """A thread that is no participant waits beside the schedule: woken on every
        notify and every step of time, it never holds time back."""
        try:
            while True:
                self._outside[me] = deadline
                if self._runner is None:
                    self._dispatch()
                if predicate():
                    return True
                if self._now >= deadline:
                    return False
                self._cond.wait()
        finally:
            self._outside.pop(me, None)

    def _dispatch(self) -> None:
        """Hand the turn to the first waiting participant (by rank) whose predicate
        holds or whose deadline has come; when none can go, move time to the next
        deadline. Who runs next depends only on ranks, predicates and deadlines,
        never on which thread the OS woke first."""
        while True:
            for record in self._order:
                if not record.waiting:
                    continue
                try:
                    ready = record.predicate()
                except Exception:  # the waiter re-checks on its own thread and raises there
                    self._grant(record, None)
                    return
                if ready:
                    self._grant(record, True)
                    return
                if self._now >= record.deadline:
                    self._grant(record, False)
                    return
            if not self._auto_advance or any(not r.waiting for r in self._order):
                return
            upcoming = [r.deadline for r in self._order]
            upcoming += [d for d in self._outside.values() if d > self._now]
            next_deadline = min(upcoming, default=math.inf)
            if math.isinf(next_deadline):
                return
            self._now = max(self._now, next_deadline)
            if self._outside:
                self._cond.notify_all()

    def _grant(self, record: _Participant, result: bool | None) -> None:
        record.waiting = False
        record.result = result
        record.predicate = _always
        self._runner = record
        record.gate.release()


class ManualClock(VirtualClock):
    """Time moves only through ``advance()``: for tests that step time by hand."""

    _auto_advance = False

    def advance(self, seconds: float) -> None:
        with self._lock:
            self._now += seconds
            self._cond.notify_all()
            if self._runner is None:
                self._dispatch()
