"""Same seed, same run: a simulated training gives the same dataset byte for byte,
whatever else the machine is doing (STYLE.md, habit 11)."""

import threading
from pathlib import Path

import pytest

from brain.config import BrainConfig
from brain.training import train
from brain.session import RobotSession
from memory.clock import VirtualClock


def _record(folder: Path, steps: int, seed: int) -> dict:
    config = BrainConfig().with_overrides(robot={"port": "fakepioneer://determinism"},
                                          sim={"seed": seed, "start": "sw-corner-north"},
                                          training={"seed": seed})
    with RobotSession(config) as session:
        assert train(session, steps, folder) == steps
        robot_time_s = session.clock.now()
    return {
        "log": (folder / "log.csv").read_text().splitlines(),
        "truth": (folder / "truth.csv").read_text().splitlines(),
        "pictures": {p.name: p.read_bytes() for p in sorted((folder / "pictures").iterdir())},
        "robot_time_s": robot_time_s,
    }


class _Burner:
    """Pure-Python work on another thread: it takes the GIL and the cores from the
    simulator's threads at moments no test controls."""

    def __init__(self) -> None:
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.is_set():
            sum(i * i for i in range(5000))

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()


@pytest.mark.timeout(300)
def test_the_same_seed_records_the_same_dataset_under_load(tmp_path):
    quiet = _record(tmp_path / "quiet", 40, seed=5)
    with _Burner():
        loaded = _record(tmp_path / "loaded", 40, seed=5)
    assert len(quiet["log"]) > 40  # a header and a row per action, back-offs too
    assert loaded["log"] == quiet["log"]
    assert loaded["truth"] == quiet["truth"]
    assert loaded["pictures"].keys() == quiet["pictures"].keys()
    differing = [name for name in quiet["pictures"] if loaded["pictures"][name] != quiet["pictures"][name]]
    assert not differing
    assert loaded["robot_time_s"] == quiet["robot_time_s"]


@pytest.mark.timeout(300)
def test_another_seed_records_another_dataset(tmp_path):
    one = _record(tmp_path / "one", 12, seed=5)
    other = _record(tmp_path / "other", 12, seed=6)
    assert one["log"] != other["log"] or one["pictures"] != other["pictures"]


def test_participants_due_together_run_in_the_order_they_were_started():
    clock = VirtualClock()
    order = []

    def worker(name):
        def run():
            for _ in range(50):
                clock.sleep(0.1)
                order.append(name)
                sum(range(2000 if name == "a" else 10))  # one is slow: it still goes first
        return run

    with _Burner(), clock.participant():
        threads = [clock.start_thread(worker(name), name) for name in "abc"]
        for thread in threads:
            assert clock.join(thread, timeout=100.0)
    assert order == list("abc") * 50


def test_a_started_thread_takes_its_first_step_before_its_starter_goes_on():
    clock = VirtualClock()
    events = []
    with clock.participant():
        thread = clock.start_thread(lambda: (events.append("child"), clock.sleep(1.0), events.append("child late")),
                                    "child")
        events.append("parent")
        clock.join(thread)
    assert events == ["child", "parent", "child late"]
