"""The robot's memory: named, timestamped values every part of the brain can read.

Thesis 4.2: the sensor integrator places processed sensory data (pose, sonar, the
camera frame and its features, the localization) and the behaviours their status in
the Memory; every object has a name and a timestamp, and everything stored during a
run is saved. Here the edge threads (serial reader, camera reader) ``put`` values and
the synchronous decision logic reads ``latest`` / ``history`` or waits for something
newer; a ``MemoryLog`` given to the store keeps every value on disk.

Concurrency: one short lock guards the per-name timelines. A writer holds it only to
append a reference; a reader holds it only to copy references out (copy-on-read), and
filters the copy after releasing it. No I/O, no callback and no clock wait ever runs
under the lock. Values are shared, not copied: whoever puts a value must not mutate
it afterwards (put a new one instead).
"""

from __future__ import annotations

import bisect
import threading
from collections import deque
from typing import Any, Callable, Mapping, Protocol

from memory.clock import Clock

DEFAULT_HISTORY_S = 60.0  # [s] how far back history() reaches, per name
DEFAULT_MAX_ENTRIES = 1000  # per name: bounds the RAM a fast stream can take


class Deferred:
    """A value made when it is first looked at, then kept.

    A simulated picture is a pure function of where the robot was and when; a
    camera reading two frames a second puts thousands nobody looks at, so the
    simulated camera puts a ``Deferred`` render and only the pictures somebody
    reads are ever rendered. ``Entry.value`` resolves it, on whichever thread reads."""

    __slots__ = ("_make", "_value", "_lock")

    def __init__(self, make: Callable[[], Any]) -> None:
        self._make: Callable[[], Any] | None = make
        self._value: Any = None
        self._lock = threading.Lock()

    @property
    def resolved(self) -> bool:
        return self._make is None

    def resolve(self) -> Any:
        with self._lock:
            if self._make is not None:
                self._value = self._make()
                self._make = None
            return self._value


class Entry:
    """One value as it was stored: its name, its time [s, on the memory's clock].
    Immutable; a ``Deferred`` value is made on the first read of ``value``."""

    __slots__ = ("name", "timestamp", "_value")

    def __init__(self, name: str, timestamp: float, value: Any) -> None:
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "timestamp", timestamp)
        object.__setattr__(self, "_value", value)

    @property
    def value(self) -> Any:
        value = self._value
        return value.resolve() if isinstance(value, Deferred) else value

    @property
    def deferred_value(self) -> Any:
        """The value as it was put: a ``Deferred`` still unmade stays so (for a
        consumer that makes it elsewhere, off the thread that reads the entry)."""
        return self._value

    def __setattr__(self, key: str, value: Any) -> None:
        raise AttributeError(f"an Entry is immutable (tried to set {key})")

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Entry):
            return NotImplemented
        return (self.name, self.timestamp, self.value) == (other.name, other.timestamp, other.value)

    def __hash__(self) -> int:
        return hash((self.name, self.timestamp))

    def __repr__(self) -> str:
        return f"Entry(name={self.name!r}, timestamp={self.timestamp!r}, value={self._value!r})"


class EntrySink(Protocol):
    """Where the memory saves a copy of every entry (a ``MemoryLog``)."""

    def append(self, entry: Entry) -> None: ...


class _Timeline:
    """The recent entries of one name, oldest first, sorted by timestamp.

    Bounded twice: entries older than ``history_s`` before the newest are dropped,
    and at most ``max_entries`` are kept. Only touched under the memory's lock.
    """

    def __init__(self, history_s: float, max_entries: int) -> None:
        self.history_s = history_s
        self.entries: deque[Entry] = deque(maxlen=max_entries)

    def add(self, entry: Entry) -> None:
        entries = self.entries
        if not entries or entry.timestamp >= entries[-1].timestamp:
            entries.append(entry)
        else:
            self._insert_late(entry)
        horizon = entries[-1].timestamp - self.history_s
        while entries[0].timestamp < horizon:
            entries.popleft()

    def _insert_late(self, entry: Entry) -> None:
        # A value stamped earlier than the newest (two writers of one name racing, or
        # a stamp taken at capture time): keep the timeline sorted.
        entries = self.entries
        if len(entries) == entries.maxlen:
            if entry.timestamp < entries[0].timestamp:
                return
            entries.popleft()
        index = len(entries)
        while index > 0 and entries[index - 1].timestamp > entry.timestamp:
            index -= 1
        entries.insert(index, entry)


class Memory:
    """A thread-safe store of named, timestamped values with a bounded history.

    ``clock`` stamps values put without a timestamp, measures ``age`` and paces
    ``wait_newer`` (so waiting works in simulated time too). ``log`` (a
    ``MemoryLog``) receives every entry after it is stored; its ``append`` only
    queues the entry, so a put never waits for the disk.
    """

    def __init__(
        self,
        clock: Clock,
        log: EntrySink | None = None,
        history_s: float = DEFAULT_HISTORY_S,
        max_entries: int = DEFAULT_MAX_ENTRIES,
        max_entries_by_name: Mapping[str, int] | None = None,
    ) -> None:
        if history_s < 0:
            raise ValueError(f"history_s must be >= 0, got {history_s}")
        if max_entries < 1:
            raise ValueError(f"max_entries must be >= 1, got {max_entries}")
        self._clock = clock
        self._log = log
        self.history_s = float(history_s)  # [s]
        self._max_entries = int(max_entries)
        # e.g. {"camera.frame": 30}: big values get a shorter history.
        self._max_entries_by_name = dict(max_entries_by_name or {})
        self._lock = threading.Lock()
        self._timelines: dict[str, _Timeline] = {}
        self._subscribers: dict[str, tuple[Callable[[Entry], None], ...]] = {}

    def put(self, name: str, value: Any, timestamp: float | None = None) -> Entry:
        """Store ``value`` under ``name`` stamped ``timestamp`` [s] (default: now).

        Then hand it to the log, wake every ``wait_newer`` and call the name's
        subscribers on this thread. A subscriber that raises propagates here, after
        the entry is stored; so does a ``MemoryStoreError`` from a failed log.
        """
        if not isinstance(name, str) or not name:
            raise ValueError(f"a memory name must be a non-empty string, got {name!r}")
        stamp = self._clock.now() if timestamp is None else float(timestamp)
        entry = Entry(name, stamp, value)
        with self._lock:
            timeline = self._timelines.get(name)
            if timeline is None:
                limit = self._max_entries_by_name.get(name, self._max_entries)
                timeline = self._timelines[name] = _Timeline(self.history_s, limit)
            timeline.add(entry)
            subscribers = self._subscribers.get(name, ())
        self._clock.notify()
        if self._log is not None:
            self._log.append(entry)
        for callback in subscribers:
            callback(entry)
        return entry

    def latest(self, name: str) -> Entry | None:
        """The entry of ``name`` with the newest timestamp, or None if never put."""
        with self._lock:
            timeline = self._timelines.get(name)
            return timeline.entries[-1] if timeline is not None else None

    def history(
        self, name: str, since_s: float | None = None, until_s: float | None = None
    ) -> list[Entry]:
        """Entries of ``name`` with ``since_s <= timestamp <= until_s`` [s], oldest
        first, from the retained window (``history_s`` back from the newest, at
        most ``max_entries``)."""
        with self._lock:
            timeline = self._timelines.get(name)
            entries = list(timeline.entries) if timeline is not None else []
        if not entries or (since_s is None and until_s is None):
            return entries
        stamps = [entry.timestamp for entry in entries]
        start = 0 if since_s is None else bisect.bisect_left(stamps, since_s)
        stop = len(entries) if until_s is None else bisect.bisect_right(stamps, until_s)
        return entries[start:stop]

    def wait_newer(self, name: str, after_timestamp: float | None, timeout_s: float | None) -> Entry | None:
        """Block until ``name`` holds an entry stamped later than
        ``after_timestamp`` [s] (None: any entry) and return the newest; None after
        ``timeout_s`` seconds of the clock without one. Must not be called while
        holding a lock a writer needs (the clock's rule 4)."""
        found: list[Entry] = []

        def newer_present() -> bool:
            entry = self.latest(name)
            if entry is None or (after_timestamp is not None and entry.timestamp <= after_timestamp):
                return False
            found.append(entry)
            return True

        if self._clock.wait_for(newer_present, timeout_s):
            return found[-1]
        return None

    def names(self) -> list[str]:
        """Every name ever put, sorted."""
        with self._lock:
            return sorted(self._timelines)

    def age(self, name: str) -> float | None:
        """Seconds [s] since the newest entry of ``name`` was stamped, or None if
        never put: a stale reading (a sonar that stopped, a frozen camera) shows as
        a growing age."""
        entry = self.latest(name)
        return None if entry is None else self._clock.now() - entry.timestamp

    def subscribe(self, name: str, callback: Callable[[Entry], None]) -> Callable[[], None]:
        """Call ``callback(entry)`` after every put of ``name``, on the putting
        thread (so keep it short). Returns a function that unsubscribes."""
        with self._lock:
            self._subscribers[name] = self._subscribers.get(name, ()) + (callback,)

        def unsubscribe() -> None:
            with self._lock:
                remaining = list(self._subscribers.get(name, ()))
                if callback in remaining:
                    remaining.remove(callback)
                if remaining:
                    self._subscribers[name] = tuple(remaining)
                else:
                    self._subscribers.pop(name, None)

        return unsubscribe
