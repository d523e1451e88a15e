"""The parent's side of the navigation workers: collecting their results."""

from __future__ import annotations

import queue

import pytest

from brain.navigation_pool import collect


class _Ended:
    """A worker process that has ended, with its exit code."""

    def __init__(self, exitcode: int) -> None:
        self.exitcode = exitcode

    def is_alive(self) -> bool:
        return False


def _queue(*items) -> queue.Queue:
    results = queue.Queue()
    for item in items:
        results.put(item)
    return results


def test_every_result_is_handed_on_until_each_worker_has_finished():
    results = _queue((0, "a", 1.0), (None, None, None), (1, "b", 2.0), (None, None, None))
    seen = []
    collect(results, [_Ended(0), _Ended(0)], lambda *args: seen.append(args), poll_s=0.01)
    assert seen == [(0, "a", 1.0), (1, "b", 2.0)]


def test_a_worker_that_ended_without_a_word_is_an_error_not_a_wait_for_ever():
    results = _queue((0, "a", 1.0), (None, None, None))  # the second worker was killed
    with pytest.raises(RuntimeError, match=r"ended without its results \(exit codes 0, -9\)"):
        collect(results, [_Ended(0), _Ended(-9)], lambda *args: None, poll_s=0.01)


def test_a_worker_error_is_raised_as_itself():
    results = _queue((None, ValueError("no such place"), None))
    with pytest.raises(ValueError, match="no such place"):
        collect(results, [_Ended(1)], lambda *args: None, poll_s=0.01)


class _Session:
    def __init__(self, config) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        return None


def test_a_worker_whose_parent_is_gone_stops_before_its_next_run(monkeypatch):
    """A parent killed outright leaves its daemon workers running; each stops
    before its next run once its parent process is no longer its parent."""
    import brain.navigation_pool as pool

    parents = iter([100, 100, 1])  # the parent dies during the second run
    ran = []
    monkeypatch.setattr(pool, "RobotSession", _Session)
    monkeypatch.setattr(pool.os, "getppid", lambda: next(parents))
    monkeypatch.setattr(pool, "_navigate", lambda session, setting, planned: ran.append(planned) or ("r", 1.0))

    class _Setting:
        navigation_config = None

    class _Results(queue.Queue):
        dropped = False

        def cancel_join_thread(self):  # multiprocessing.Queue's: exit without writing what is queued
            self.dropped = True

    results = _Results()
    pool._navigate_share(_Setting(), [(0, "a"), (1, "b"), (2, "c"), (3, "d")], results, parent_pid=100)
    assert ran == ["a", "b"]
    assert [results.get_nowait() for _ in range(results.qsize())] == [(0, "r", 1.0), (1, "r", 1.0)]
    assert results.dropped  # nobody reads them: the worker must not wait at exit to write them
