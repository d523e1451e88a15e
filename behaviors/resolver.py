"""Pick the one motion wish the body executes (ARIA's priority resolver, reduced to
discrete actions): the highest priority wins; a running action is pre-empted only by
a strictly higher priority, so obstacle avoidance always wins over teleop and
navigation, and nothing interrupts avoidance."""

from __future__ import annotations

from typing import Iterable

from behaviors.base import MotionRequest


def strongest_request(requests: Iterable[MotionRequest | None]) -> MotionRequest | None:
    best = None
    for request in requests:
        if request is not None and (best is None or request.priority > best.priority):
            best = request
    return best


def preempts(candidate: MotionRequest | None, running: MotionRequest | None) -> bool:
    return candidate is not None and running is not None and candidate.request_id != running.request_id \
        and candidate.priority > running.priority
