import threading

from memory.clock import ManualClock, RealClock, VirtualClock


def test_virtual_time_jumps_to_the_next_deadline_in_order():
    clock = VirtualClock()
    log = []

    def ticker(name, period, count):
        def run():
            for _ in range(count):
                clock.sleep(period)
                log.append((round(clock.now(), 6), name))
        return run

    with clock.participant():  # hold time until both tickers run
        fast = clock.start_thread(ticker("fast", 0.1, 100), "fast")
        slow = clock.start_thread(ticker("slow", 0.25, 40), "slow")
        assert clock.join(fast) and clock.join(slow)
    assert abs(clock.now() - 10.0) < 1e-9
    assert [t for t, _ in log] == sorted(t for t, _ in log)
    assert len(log) == 140


def test_time_stands_still_while_a_participant_computes():
    clock = VirtualClock()
    ticks = []
    stop = []

    def ticker():
        while not stop:
            clock.sleep(0.1)
            ticks.append(clock.now())

    with clock.participant():
        thread = clock.start_thread(ticker, "ticker")
        start = clock.now()
        sum(range(200_000))  # compute: no clock wait, so no time passes
        assert clock.now() == start
        flag = []

        def setter():
            clock.sleep(5.0)
            flag.append(True)
            clock.notify()

        clock.start_thread(setter, "setter")
        assert clock.wait_for(lambda: bool(flag), timeout=50.0)
        assert abs(clock.now() - start - 5.0) < 1e-9
        assert not clock.wait_for(lambda: False, timeout=1.0)
        stop.append(True)
        clock.join(thread)


def test_manual_clock_moves_only_when_advanced():
    clock = ManualClock()
    woke = threading.Event()

    def sleeper():
        clock.sleep(2.0)
        woke.set()

    thread = threading.Thread(target=sleeper)
    thread.start()
    clock.advance(1.0)
    assert not woke.wait(0.05)
    clock.advance(1.0)
    assert woke.wait(2.0)
    thread.join()


def test_real_clock_wait_for_wakes_on_notify():
    clock = RealClock()
    flag = []
    timer = threading.Timer(0.02, lambda: (flag.append(1), clock.notify()))
    timer.start()
    assert clock.wait_for(lambda: bool(flag), timeout=5.0)
    assert not clock.wait_for(lambda: False, timeout=0.01)


def test_participants_share_one_cpu_while_on_one_cpu_and_no_other_thread_does():
    import os

    import pytest

    from memory.one_cpu import PROCESS_CPUS, run_anywhere

    if PROCESS_CPUS is None or len(PROCESS_CPUS) < 2:
        pytest.skip("needs two CPUs and Linux's sched_setaffinity")
    clock = VirtualClock()
    seen = {}
    stop = threading.Event()

    def worker():  # a participant that lives on after the block
        seen["worker"] = os.sched_getaffinity(0)
        seen["worker_id"] = threading.get_native_id()
        clock.wait_for(stop.is_set, None)

    def helper():  # no participant, started by one: it undoes the pin it inherited
        run_anywhere()
        seen["helper"] = os.sched_getaffinity(0)

    with clock.participant():
        early = clock.start_thread(lambda: clock.wait_for(stop.is_set, None), "early")
        with clock.on_one_cpu():
            seen["main"] = os.sched_getaffinity(0)
            late = clock.start_thread(worker, "late")
            clock.sleep(1.0)
            plain = threading.Thread(target=helper)
            plain.start()
            plain.join()
            seen["early"] = os.sched_getaffinity(early.native_id)
        seen["after"] = os.sched_getaffinity(0)
        seen["worker_after"] = os.sched_getaffinity(seen["worker_id"])
        stop.set()
        clock.notify()
        clock.join(early, 5.0)
        clock.join(late, 5.0)
    assert len(seen["main"]) == 1 and seen["worker"] == seen["main"] == seen["early"]
    assert seen["helper"] == seen["after"] == seen["worker_after"] == set(PROCESS_CPUS)
