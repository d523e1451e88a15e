"""Keeping a virtual clock's participants on one CPU while the simulator runs.

A ``VirtualClock`` runs its participants one at a time, handing the turn from
thread to thread several times per simulated 100 ms (the fake Pioneer's cycle,
the client's link, the Brain loop). Spread over cores, every hand-over wakes a
thread on another core, and the interpreter's lock follows it there: measured
on this project's 2-core machines, 26 us a hand-over across cores against 9 us
on one; a 2500-action simulated training took 28.0 s spread and 21.7-23.3 s with
the participants on one CPU (its picture writer, no participant, on any), in
the same hour. Nothing is lost by it: the participants never run at the same
time anyway.

Linux only (``os.sched_setaffinity`` on thread ids); elsewhere nothing is pinned.
A thread inherits its creator's CPUs, so a worker thread started by a pinned
participant calls ``run_anywhere()`` first (a library's own threads started
lazily from a participant, such as OpenCV's pool, stay on that CPU).
"""

from __future__ import annotations

import os

PROCESS_CPUS: frozenset[int] | None = (frozenset(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
                                       else None)  # at import, before any pin: the CPUs this process may use


def current_cpu() -> int | None:
    """The CPU the calling thread runs on now (Linux), or None."""
    try:
        with open("/proc/thread-self/stat", "rb") as handle:
            fields = handle.read().rsplit(b")", 1)[1].split()
        cpu = int(fields[36])  # field 39 of stat(5), counted after the command name's ")"
    except (OSError, IndexError, ValueError):
        return None
    return cpu if PROCESS_CPUS is not None and cpu in PROCESS_CPUS else None


def set_cpus(native_id: int, cpus) -> None:
    """Let the thread ``native_id`` (0: the calling one) run on ``cpus`` only; a thread
    that has ended, or a system that does not allow it, is left as it is."""
    if PROCESS_CPUS is None:
        return
    try:
        os.sched_setaffinity(native_id, cpus)
    except OSError:
        pass


def run_anywhere() -> None:
    """The calling thread may run on every CPU the process may (undoing an inherited pin)."""
    if PROCESS_CPUS is not None:
        set_cpus(0, PROCESS_CPUS)
