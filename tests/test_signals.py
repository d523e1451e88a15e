"""Shutdown signals are recorded, wake the loop, and the old handlers come back."""

from __future__ import annotations

import os
import signal
import threading

import pytest

from brain.signals import ShutdownSignals
from memory.clock import RealClock


def test_sigterm_is_recorded_not_acted_on():
    with ShutdownSignals() as shutdown:
        assert not shutdown.requested
        os.kill(os.getpid(), signal.SIGTERM)
        assert shutdown.requested
        assert shutdown.signal_name == "SIGTERM"
        assert not shutdown.repeated


def test_sigint_does_not_raise_keyboard_interrupt():
    with ShutdownSignals() as shutdown:
        os.kill(os.getpid(), signal.SIGINT)
        assert shutdown.signal_name == "SIGINT"


def test_a_second_signal_is_noted():
    with ShutdownSignals() as shutdown:
        os.kill(os.getpid(), signal.SIGINT)
        os.kill(os.getpid(), signal.SIGTERM)
        assert shutdown.repeated
        assert shutdown.received == [signal.SIGINT, signal.SIGTERM]
        assert shutdown.signal_name == "SIGINT"


def test_old_handlers_are_restored():
    seen = []

    def previous(signum, frame):
        seen.append(signum)

    interrupt_before = signal.getsignal(signal.SIGINT)  # SIG_IGN when started in the background
    old = signal.signal(signal.SIGTERM, previous)
    try:
        with ShutdownSignals() as shutdown:
            assert signal.getsignal(signal.SIGTERM) is not previous
            os.kill(os.getpid(), signal.SIGTERM)
        assert shutdown.requested and seen == []
        assert signal.getsignal(signal.SIGTERM) is previous
        assert signal.getsignal(signal.SIGINT) is interrupt_before
        os.kill(os.getpid(), signal.SIGTERM)
        assert seen == [signal.SIGTERM]
    finally:
        signal.signal(signal.SIGTERM, old)


def test_only_the_chosen_signals_are_taken():
    terminate_before = signal.getsignal(signal.SIGTERM)
    interrupt_before = signal.getsignal(signal.SIGINT)
    with ShutdownSignals(signals=[signal.SIGUSR1]) as shutdown:
        assert signal.getsignal(signal.SIGTERM) is terminate_before
        assert signal.getsignal(signal.SIGINT) is interrupt_before
        assert signal.getsignal(signal.SIGUSR1) == shutdown._record  # a bound method: equal, never identical
        os.kill(os.getpid(), signal.SIGUSR1)
        assert shutdown.signal_name == "SIGUSR1"


def test_must_be_entered_on_the_main_thread():
    failures = []
    terminate_before = signal.getsignal(signal.SIGTERM)
    interrupt_before = signal.getsignal(signal.SIGINT)
    shutdown = ShutdownSignals()  # built on the main thread, entered on another

    def enter() -> None:
        try:
            with shutdown:
                pass
        except RuntimeError as exc:
            failures.append(str(exc))

    thread = threading.Thread(target=enter)
    thread.start()
    thread.join()
    assert failures and "main thread" in failures[0]
    # the refused entry left every handler as it was
    assert signal.getsignal(signal.SIGTERM) is terminate_before
    assert signal.getsignal(signal.SIGINT) is interrupt_before


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_the_wake_callable_cuts_the_loops_clock_wait_short(signum):
    clock = RealClock()
    with ShutdownSignals(wake=clock.notify) as shutdown:
        threading.Timer(0.05, os.kill, (os.getpid(), signum)).start()
        # The loop's wait: a generous timeout that the signal must cut short.
        assert clock.wait_for(lambda: shutdown.requested, timeout=20.0) is True
        assert shutdown.received == [signum]
