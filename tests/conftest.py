"""Suite-wide checks."""

import threading
import time

import pytest


@pytest.fixture(autouse=True)
def no_thread_outlives_its_test():
    """A thread left running (a fake robot, a camera, a heartbeat) would keep a
    simulated clock racing and eat the CPU of every later test."""
    before = set(threading.enumerate())
    yield
    deadline = time.monotonic() + 5.0
    while True:
        leaked = [t for t in threading.enumerate() if t not in before and t.is_alive()]
        if not leaked or time.monotonic() > deadline:
            break
        time.sleep(0.05)
    assert not leaked, f"threads still running after the test: {[t.name for t in leaked]}"
