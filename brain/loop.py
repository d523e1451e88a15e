"""The Brain: a fixed-period cycle of named stages (thesis figure 12, ARIA's sync list).

    sensors -> behaviours -> resolve -> body [-> the caller's stage]

Sensor threads have already written their readings into Memory; each cycle the
Brain ticks the safety behaviours and the current mode's behaviours, picks the
strongest motion wish, and starts, pre-empts or polls the body's action. Nothing
here blocks: a cycle that takes longer than the period is an overrun, logged and
put in Memory (``brain.overrun``) with the stage that took longest and how long.

The Brain owns its behaviours' lifecycle: ``setup()`` when it takes one on (the
safety behaviours at once, a mode's when the mode starts), ``stop(INVALID)`` when a
new mode pre-empts a running one, ``shutdown()`` when it lets one go.

When a dataset recorder is attached (training), the picture taken before each
action is the first camera frame newer than the end of the previous action plus
the settle time (``behaviors.picture``, the rule navigation uses too); the
picture file is written when the action starts and its log row when it ends.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Callable, Protocol, Sequence

from behaviors.base import ActionResult, Behaviour, MotionRequest, Status
from behaviors.picture import picture_before_action
from behaviors.resolver import preempts, strongest_request
from memory import names
from memory.clock import Clock
from memory.dataset import DatasetWriter, PendingRecord
from memory.outcome import Outcome
from memory.staleness import Staleness
from memory.store import Memory

log = logging.getLogger("brain")


class ActionBody(Protocol):
    """What the Brain needs of the body controller."""

    def start_action(self, distance_mm: float, rotation_deg: float, timeout_s: float) -> None: ...

    def poll_action(self) -> tuple[Outcome, float, float] | None:
        """(outcome, distance_mm, rotation_deg) once the action has ended."""

    def stop(self, emergency: bool = False) -> None:
        """End the action (its outcome: ``stopped``); ``emergency``: brake as hard as
        the robot can."""


@dataclass
class RunningAction:
    request: MotionRequest
    started_s: float
    pending_record: PendingRecord | None
    preempted_by: MotionRequest | None = None


class Brain:
    def __init__(
        self,
        clock: Clock,
        memory: Memory,
        body: ActionBody,
        safety: Sequence[Behaviour] = (),
        period_s: float = 0.1,
        settle_s: float = 0.0,
        camera_staleness: Staleness | None = None,
    ) -> None:
        self.clock = clock
        self.memory = memory
        self.body = body
        self.safety = list(safety)
        self.period_s = period_s
        self.settle_s = settle_s  # wait this long after an action before the next picture counts
        self.camera_staleness = camera_staleness or Staleness.of_camera(memory, clock)  # recording modes stop
        self.mode = "idle"
        self.mode_behaviours: list[Behaviour] = []
        self.recorder: DatasetWriter | None = None
        self.running: RunningAction | None = None
        self.last_action_end_s = -1e9
        self.cycles = 0
        self.overruns = 0
        self.results: list[ActionResult] = []
        self.result_listeners: list[Callable[[ActionResult], None]] = []
        self._stop_requested = False
        for behaviour in self.safety:
            behaviour.setup()

    # -- modes ---------------------------------------------------------------
    def set_mode(self, mode: str, behaviours: Sequence[Behaviour], recorder: DatasetWriter | None = None) -> None:
        """Training, testing and teleop are exclusive: the new mode pre-empts the old
        one, whose behaviours end INVALID and are shut down before the new ones are
        set up."""
        self._let_go(f"pre-empted: mode changed to {mode}")
        if self.running is not None and not self.running.request.is_safety:
            self.body.stop()
        self.mode = mode
        self.mode_behaviours = list(behaviours)
        self.recorder = recorder
        for behaviour in self.mode_behaviours:
            behaviour.setup()

    def _let_go(self, reason: str) -> None:
        for behaviour in self.mode_behaviours:
            behaviour.stop(Status.INVALID, reason)
            behaviour.shutdown()

    def mode_finished(self) -> bool:
        return bool(self.mode_behaviours) and all(
            b.status in (Status.SUCCESS, Status.FAILURE) for b in self.mode_behaviours
        ) and self.running is None

    # -- the cycle -------------------------------------------------------------
    def cycle(self, on_cycle: Callable[[], None] | None = None) -> None:
        """One cycle of the named stages; ``on_cycle`` runs last as a stage named
        after the function (the daemon's ``control_commands``)."""
        stage_s: dict[str, float] = {}
        started = mark = self.clock.now()
        requests = self._stage_behaviours()
        mark = self._timed(stage_s, "behaviours", mark)
        chosen = strongest_request(requests)
        mark = self._timed(stage_s, "resolve", mark)
        self._stage_body(chosen)
        mark = self._timed(stage_s, "body", mark)
        self.cycles += 1
        if on_cycle is not None:
            on_cycle()
            mark = self._timed(stage_s, getattr(on_cycle, "__name__", "on_cycle"), mark)
        elapsed = mark - started
        if elapsed > self.period_s:
            self._overran(elapsed, stage_s)

    def _timed(self, stage_s: dict[str, float], stage: str, since_s: float) -> float:
        now = self.clock.now()
        stage_s[stage] = now - since_s
        return now

    def _overran(self, elapsed_s: float, stage_s: dict[str, float]) -> None:
        self.overruns += 1
        stage = max(stage_s, key=stage_s.get)
        overrun = {"cycle": self.cycles, "cycle_ms": elapsed_s * 1e3, "period_ms": self.period_s * 1e3,
                   "stage": stage, "stage_ms": stage_s[stage] * 1e3}
        self.memory.put(names.BRAIN_OVERRUN, overrun)
        log.warning("brain cycle %d overran: %.0f ms > %.0f ms; stage %s took %.0f ms", self.cycles,
                    overrun["cycle_ms"], overrun["period_ms"], stage, overrun["stage_ms"])

    def _stage_behaviours(self) -> list[MotionRequest | None]:
        statuses = {}
        for behaviour in self.safety:
            behaviour.tick()
            statuses[behaviour.name] = behaviour.status.value
        for behaviour in self.mode_behaviours:
            if behaviour.status in (Status.INVALID, Status.RUNNING):
                behaviour.tick()
            statuses[behaviour.name] = behaviour.status.value
        self.memory.put(names.BEHAVIOUR_STATUS, statuses)
        return [b.request for b in self.safety + self.mode_behaviours if b.status is Status.RUNNING]

    def _stage_body(self, chosen: MotionRequest | None) -> None:
        if self.running is not None:
            if preempts(chosen, self.running.request) and self.running.preempted_by is None:
                self.running.preempted_by = chosen
                self.body.stop(emergency=chosen.is_safety)
            ended = self.body.poll_action()
            if ended is not None:
                self._finish(*ended)
            return
        if chosen is None:
            return
        if chosen.is_stop:
            self.body.stop()
            self._deliver(ActionResult(chosen, Outcome.DONE, 0.0, 0.0, self.clock.now(), self.clock.now()))
            return
        pending = None
        if self.recorder is not None:
            frame = picture_before_action(self.memory, self.settle_s, self.last_action_end_s)
            if frame is None:
                if self.camera_staleness.is_stale(since_s=self.last_action_end_s):
                    waited = self.camera_staleness.silent_s(since_s=self.last_action_end_s)
                    reason = f"stopped: no picture from the camera for {waited:.0f} s"
                    log.warning("%s", reason)
                    for behaviour in self.mode_behaviours:
                        behaviour.stop(Status.FAILURE, reason)
                return  # wait for the picture before the action
            pose = self.memory.latest(names.ROBOT_POSE)
            pending = self.recorder.begin(frame.deferred_value, frame.timestamp, pose.value if pose else (0.0, 0.0, 0.0))
        self.running = RunningAction(chosen, self.clock.now(), pending)
        self.memory.put(names.BODY_MOTION, chosen)
        self.body.start_action(chosen.distance_mm, chosen.rotation_deg, chosen.timeout_s)

    def _finish(self, outcome: Outcome, distance_mm: float, rotation_deg: float) -> None:
        running = self.running
        assert running is not None
        outcome = Outcome(outcome)
        if running.preempted_by is not None and outcome in (Outcome.DONE, Outcome.STOPPED):
            outcome = Outcome.OBSTACLE if running.preempted_by.is_safety else Outcome.PREEMPTED
        now = self.clock.now()
        result = ActionResult(running.request, outcome, distance_mm, rotation_deg, running.started_s, now)
        if running.pending_record is not None and self.recorder is not None:
            self.recorder.finish(running.pending_record, running.request.action, outcome)
            self.memory.put(names.DATASET_SIZE, len(self.recorder))
        self.running = None
        self.last_action_end_s = now
        self.memory.put(names.BODY_MOTION, None)
        self._deliver(result)

    def _deliver(self, result: ActionResult) -> None:
        self.results.append(result)
        self.memory.put(names.BODY_RESULT, result)
        for behaviour in self.safety + self.mode_behaviours:
            behaviour.on_result(result)
        for listener in self.result_listeners:
            listener(result)

    # -- running ---------------------------------------------------------------
    def request_stop(self) -> None:
        """Safe from a signal handler: only records the wish; the loop acts."""
        self._stop_requested = True
        self.clock.notify()

    def run(self, until: Callable[[], bool] | None = None, max_cycles: int | None = None,
            on_cycle: Callable[[], None] | None = None) -> None:
        """Cycle at the fixed period until ``until()`` is true, a stop was requested,
        or ``max_cycles`` ran. A stop request or an exception stops the motors; the
        other two leave a running action running for the next ``run``."""
        next_cycle = self.clock.now()
        try:
            while not self._stop_requested:
                if until is not None and until():
                    break
                if max_cycles is not None and self.cycles >= max_cycles:
                    break
                self.cycle(on_cycle)
                next_cycle += self.period_s
                delay = next_cycle - self.clock.now()
                if delay < 0:
                    next_cycle = self.clock.now()
                    delay = 0.0
                self.clock.wait_for(lambda: self._stop_requested, delay)
        except BaseException:
            self.halt()
            raise
        if self._stop_requested:
            self.halt()

    def halt(self) -> None:
        self.body.stop()
        if self.running is not None:
            ended = self.body.poll_action()
            self._finish(*(ended or (Outcome.STOPPED, 0.0, 0.0)))

    def shutdown(self) -> None:
        """The motors stopped, then every behaviour let go (``shutdown()``): the
        Brain is done."""
        self.halt()
        self._let_go("the brain shut down")
        self.mode, self.mode_behaviours = "idle", []
        for behaviour in self.safety:
            behaviour.shutdown()
