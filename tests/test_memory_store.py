import threading

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from memory.clock import ManualClock, RealClock, VirtualClock
from memory.store import Entry, Memory


class RecordingSink:
    """An EntrySink that keeps what it is given, as a MemoryLog would save it."""

    def __init__(self):
        self.lock = threading.Lock()
        self.entries = []

    def append(self, entry):
        with self.lock:
            self.entries.append(entry)


def test_concurrent_writers_and_readers_lose_nothing_and_keep_time_order():
    clock = RealClock()
    sink = RecordingSink()
    memory = Memory(clock, log=sink, history_s=3600.0, max_entries=100_000)
    writers, per_writer = 4, 2000
    start = threading.Barrier(writers + 2)
    done = threading.Event()
    failures = []

    def write(index):
        start.wait()
        for value in range(per_writer):
            memory.put(f"writer.{index}", value)
            memory.put("shared", (index, value))

    def read():
        start.wait()
        try:
            while not done.is_set():
                for name in memory.names():
                    latest = memory.latest(name)
                    entries = memory.history(name)
                    stamps = [entry.timestamp for entry in entries]
                    assert stamps == sorted(stamps)
                    assert latest is not None and latest.timestamp >= stamps[0]
                    memory.history(name, since_s=stamps[len(stamps) // 2])
        except BaseException as exc:  # reported to the main thread below
            failures.append(exc)

    threads = [threading.Thread(target=write, args=(i,)) for i in range(writers)]
    threads += [threading.Thread(target=read) for _ in range(2)]
    for thread in threads:
        thread.start()
    for thread in threads[:writers]:
        thread.join()
    done.set()
    for thread in threads[writers:]:
        thread.join()

    assert failures == []
    for index in range(writers):
        entries = memory.history(f"writer.{index}")
        assert [entry.value for entry in entries] == list(range(per_writer))
        assert memory.latest(f"writer.{index}").value == per_writer - 1
    shared = memory.history("shared")
    assert len(shared) == writers * per_writer
    stamps = [entry.timestamp for entry in shared]
    assert stamps == sorted(stamps)
    for index in range(writers):
        mine = [value for who, value in (entry.value for entry in shared) if who == index]
        assert mine == list(range(per_writer))
    assert len(sink.entries) == 2 * writers * per_writer
    assert memory.names() == ["shared"] + [f"writer.{i}" for i in range(writers)]


def test_wait_newer_follows_virtual_time():
    clock = VirtualClock()
    memory = Memory(clock)

    def camera():
        for frame in range(3):
            clock.sleep(0.5)
            memory.put("camera.frame", frame)

    with clock.participant():
        clock.start_thread(camera, "camera")
        first = memory.wait_newer("camera.frame", None, timeout_s=10.0)
        assert first.value == 0 and first.timestamp == pytest.approx(0.5)
        second = memory.wait_newer("camera.frame", first.timestamp, timeout_s=10.0)
        assert second.value == 1 and clock.now() == pytest.approx(1.0)
        third = memory.wait_newer("camera.frame", second.timestamp, timeout_s=10.0)
        assert third.value == 2
        before = clock.now()
        assert memory.wait_newer("camera.frame", third.timestamp, timeout_s=2.0) is None
        assert clock.now() == pytest.approx(before + 2.0)


def test_wait_newer_returns_at_once_when_something_newer_is_there():
    clock = ManualClock(start=5.0)
    memory = Memory(clock)
    memory.put("pose", (1.0, 2.0, 0.0))
    found = memory.wait_newer("pose", 4.0, timeout_s=0.0)
    assert found.value == (1.0, 2.0, 0.0)
    assert memory.wait_newer("pose", 5.0, timeout_s=0.0) is None
    assert memory.wait_newer("sonar", None, timeout_s=0.0) is None


def test_wait_newer_with_the_real_clock():
    clock = RealClock()
    memory = Memory(clock)
    started = clock.now()

    def late_writer():
        clock.sleep(0.05)
        memory.put("sonar", [500.0])

    thread = threading.Thread(target=late_writer)
    thread.start()
    entry = memory.wait_newer("sonar", started, timeout_s=5.0)
    thread.join()
    assert entry is not None and entry.value == [500.0]
    assert entry.timestamp > started
    assert memory.wait_newer("sonar", entry.timestamp, timeout_s=0.05) is None


def test_history_keeps_the_window_behind_the_newest_entry():
    clock = ManualClock()
    memory = Memory(clock, history_s=10.0)
    for second in range(101):
        memory.put("pose", second, timestamp=float(second))
    assert [e.value for e in memory.history("pose")] == list(range(90, 101))
    assert [e.value for e in memory.history("pose", since_s=95.0)] == list(range(95, 101))
    assert [e.value for e in memory.history("pose", until_s=92.0)] == [90, 91, 92]
    assert [e.value for e in memory.history("pose", since_s=93.5, until_s=95.0)] == [94, 95]
    assert memory.history("pose", since_s=200.0) == []
    assert memory.history("never put") == []
    assert memory.latest("never put") is None


def test_history_is_bounded_in_count_per_name():
    clock = ManualClock()
    memory = Memory(clock, max_entries=50, max_entries_by_name={"camera.frame": 3})
    for i in range(200):
        memory.put("sonar", i)
        memory.put("camera.frame", i)
    assert [e.value for e in memory.history("sonar")] == list(range(150, 200))
    assert [e.value for e in memory.history("camera.frame")] == [197, 198, 199]


def test_late_stamps_are_kept_in_time_order():
    memory = Memory(ManualClock())
    memory.put("features", "b", timestamp=2.0)
    memory.put("features", "d", timestamp=4.0)
    memory.put("features", "a", timestamp=1.0)
    memory.put("features", "c", timestamp=3.0)
    assert [e.value for e in memory.history("features")] == ["a", "b", "c", "d"]
    assert memory.latest("features").value == "d"


@settings(max_examples=60, deadline=None)
@given(
    stamps=st.lists(st.integers(min_value=0, max_value=40), max_size=60),
    history_s=st.integers(min_value=0, max_value=20),
    max_entries=st.integers(min_value=1, max_value=12),
)
def test_history_is_the_newest_stamps_within_the_window(stamps, history_s, max_entries):
    memory = Memory(ManualClock(), history_s=float(history_s), max_entries=max_entries)
    for order, stamp in enumerate(stamps):
        memory.put("x", order, timestamp=float(stamp))
    expected = sorted(enumerate(stamps), key=lambda pair: pair[1])  # stable: puts of one stamp keep their order
    if expected:
        newest = expected[-1][1]
        expected = [pair for pair in expected if pair[1] >= newest - history_s][-max_entries:]
    assert [(e.value, e.timestamp) for e in memory.history("x")] == [(o, float(s)) for o, s in expected]


def test_age_tells_how_stale_a_reading_is():
    clock = ManualClock(start=100.0)
    memory = Memory(clock)
    assert memory.age("sonar") is None
    memory.put("sonar", [1200.0])
    assert memory.age("sonar") == 0.0
    clock.advance(2.5)
    assert memory.age("sonar") == pytest.approx(2.5)
    memory.put("sonar", [1100.0], timestamp=99.0)
    assert memory.age("sonar") == pytest.approx(2.5)  # the late stamp is not the newest


def test_put_stamps_with_the_clock_and_returns_the_entry():
    clock = ManualClock(start=3.0)
    memory = Memory(clock)
    entry = memory.put("behaviour.status", "RUNNING")
    assert entry == Entry("behaviour.status", 3.0, "RUNNING")
    assert memory.put("pose", (0, 0, 0), timestamp=1.25).timestamp == 1.25
    with pytest.raises(ValueError):
        memory.put("", 1)


def test_subscribers_see_each_put_until_they_unsubscribe():
    memory = Memory(ManualClock())
    seen, other = [], []
    unsubscribe = memory.subscribe("pose", seen.append)
    memory.subscribe("sonar", other.append)
    memory.put("pose", 1)
    memory.put("sonar", 2)
    unsubscribe()
    memory.put("pose", 3)
    assert [e.value for e in seen] == [1]
    assert [e.value for e in other] == [2]
