"""The body controller: the one owner of the motors.

Behaviours ask for a *motion* (move 500 mm, turn 90 degrees, back off) and get a
``MotionResult`` saying how it ended and how far odometry says the robot went. The
endings are the thesis's (section 4.3.1):

* ``done``: odometry reached the goal and the robot stands still;
* ``timeout``: the X-second rule: the action did not finish in ``timeout_s`` and is
  marked finished anyway;
* ``stalled``: the firmware reports a wheel stall (the robot pushes against
  something);
* ``obstacle``: the obstacle check (a callable, or the nearest front sonar closer
  than a threshold [mm]) fired during a forward move: the robot stops at once
  (E_STOP) and the brain runs the enforced "obstacle" action (``behaviors.avoid``);
* ``stopped``: ``stop()`` ended it (the Brain pre-empting or halting).

A result is reported once the wheels stand still after the stop, so its distance
includes the braking and the next motion starts from rest.

The distance and rotation travelled are judged from SIPs only, never from the
command. The motion is non-blocking at heart (``start_move``/``start_turn`` then
``poll()`` once per brain cycle); ``move``/``turn`` block on top of it. The rotation
is summed from the headings seen at each poll, so poll at least every half turn's
worth of time (the brain's 100 ms cycle is plenty). Every exit
(any outcome, an exception, ``stop()``, the client's atexit hook) sends STOP.

``start_action``/``poll_action``/``stop`` are the Brain's ``ActionBody``: the
controller is the only code that commands the motors.

If the link drops and comes back during a motion, the remaining part is commanded
again in the new session; if the link gives up, ``poll`` raises ``LinkLostError``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

from body.arcos import commands as cmd
from body.arcos.sip import normalize_deg
from body.client import PioneerClient, RobotState
from body.errors import BodyError, LinkLostError, MotorsError
from memory.clock import Clock
from memory.outcome import BODY_OUTCOMES, Outcome

OUTCOMES = (*BODY_OUTCOMES, Outcome.STOPPED)

MOVE_TIMEOUT_S = 10.0  # [s] the thesis's X seconds for a step, by default
TURN_TIMEOUT_S = 10.0  # [s]
_MAX_DHEAD_DEG = 170.0  # [deg] one DHEAD stays below 180 so its sense is unambiguous
_REISSUE_AFTER_S = 0.5  # [s] a robot standing short of the goal this long is re-commanded
_SIPS_TO_SEE_COMMAND = 2  # SIPs after a command before its effect is trusted
_SETTLE_TIMEOUT_S = 3.0  # [s] longest wait for the wheels to stand after a stop


@dataclass(frozen=True)
class MotionResult:
    outcome: Outcome  # one of OUTCOMES
    distance_mm: float  # travelled along the start heading, by odometry, + forward
    rotation_deg: float  # turned, by odometry, + counter-clockwise (not wrapped)
    duration_s: float  # [s, clock] from the command to the end

    def __post_init__(self) -> None:
        if self.outcome not in OUTCOMES:
            raise ValueError(f"motion outcome {self.outcome!r} is not one of {', '.join(OUTCOMES)}")


ObstacleCheck = Callable[[RobotState], bool]


@dataclass(frozen=True)
class MotionLimits:
    """Speeds and accelerations asked of the firmware (SETV, SETA, SETRV, SETRA) at the
    start of every connection session; None keeps the firmware's own setting."""

    trans_vel_max_mm_s: float | None = None  # [mm/s]
    trans_accel_mm_s2: float | None = None  # [mm/s^2]
    trans_decel_mm_s2: float | None = None  # [mm/s^2]
    rot_vel_max_deg_s: float | None = None  # [deg/s]
    rot_accel_deg_s2: float | None = None  # [deg/s^2]
    rot_decel_deg_s2: float | None = None  # [deg/s^2]

    def commands(self) -> list[bytes]:
        for name, value in vars(self).items():
            if value is not None and value <= 0:
                raise BodyError(f"motion limit {name} = {value} must be positive")
        pairs = [
            (self.trans_vel_max_mm_s, cmd.setv),
            (self.trans_accel_mm_s2, cmd.seta),
            (None if self.trans_decel_mm_s2 is None else -self.trans_decel_mm_s2, cmd.seta),
            (self.rot_vel_max_deg_s, cmd.setrv),
            (self.rot_accel_deg_s2, cmd.setra),
            (None if self.rot_decel_deg_s2 is None else -self.rot_decel_deg_s2, cmd.setra),
        ]
        return [encode(value) for value, encode in pairs if value is not None]


class FrontSonarCheck:
    """Obstacle when any of the forward-looking sonars, heard within ``max_age_s``,
    reports less than ``threshold_mm``. Side sonars are left out on purpose: a wall
    alongside is not in the movement trajectory."""

    def __init__(self, threshold_mm: float, sonar_numbers: Sequence[int], max_age_s: float = 0.5) -> None:
        if threshold_mm <= 0:
            raise ValueError(f"obstacle threshold {threshold_mm} mm must be positive")
        self.threshold_mm = float(threshold_mm)
        self.sonar_numbers = tuple(sonar_numbers)
        self.max_age_s = float(max_age_s)

    def __call__(self, state: RobotState) -> bool:
        ranges = state.sonar_ranges_mm(self.sonar_numbers, self.max_age_s)
        return bool(ranges) and min(ranges.values()) < self.threshold_mm


@dataclass
class _Motion:
    kind: str  # "move" or "turn"
    goal: float  # [mm] or [deg]
    start: RobotState
    start_s: float
    deadline_s: float
    check_obstacle: bool
    session: int
    command_mark: int  # sip_count when the last command went out
    commanded_s: float
    standing_at_command: bool = False  # the robot stood still when the last command went out
    rotation_deg: float = 0.0
    last_theta_deg: float = 0.0
    last_sip: int = 0
    outcome: Outcome | None = None  # decided; the wheels are being stopped
    ended_s: float = 0.0  # [s, clock] when the outcome was decided


class BodyController:
    """Moves and turns the robot through a ``PioneerClient``, judging by SIPs."""

    def __init__(
        self,
        client: PioneerClient,
        clock: Clock,
        *,
        obstacle: float | ObstacleCheck | None = None,
        move_timeout_s: float = MOVE_TIMEOUT_S,
        turn_timeout_s: float = TURN_TIMEOUT_S,
        distance_tolerance_mm: float = 10.0,
        angle_tolerance_deg: float = 1.0,
        motors_timeout_s: float = 2.0,
        limits: MotionLimits | None = None,
    ) -> None:
        self._client = client
        self._clock = clock
        self._obstacle_setting = obstacle
        self._obstacle_check: ObstacleCheck | None = None
        self.move_timeout_s = float(move_timeout_s)
        self.turn_timeout_s = float(turn_timeout_s)
        self.distance_tolerance_mm = float(distance_tolerance_mm)
        self.angle_tolerance_deg = float(angle_tolerance_deg)
        self._motors_timeout_s = float(motors_timeout_s)
        self._motion: _Motion | None = None
        self._limit_commands = (limits or MotionLimits()).commands()
        self._limits_session = 0  # the session the limits were last sent in
        # The last SIP that reported a stall, (session, sip_count): the firmware sets
        # the flags for one SIP only, and a poll sees only the newest state, so a
        # stall between two polls would be missed (or not, by thread timing).
        self._last_stall: tuple[int, int] = (0, -1)
        client.add_state_listener(self._note_stall)

    def _note_stall(self, state: RobotState) -> None:
        if state.stalled:
            self._last_stall = (state.session, state.sip_count)

    def _stalled_since_command(self, motion: _Motion, state: RobotState) -> bool:
        """A stall reported after the command took effect: from the second SIP after
        it, or the first when the robot stood still (nothing else could stall it)."""
        session, sip = self._last_stall
        if session != motion.session or state.session != motion.session:
            return False
        first_trusted = motion.command_mark + (1 if motion.standing_at_command else _SIPS_TO_SEE_COMMAND)
        return sip >= first_trusted

    @property
    def busy(self) -> bool:
        return self._motion is not None

    # -- non-blocking
    def start_move(self, mm: float, timeout_s: float | None = None, check_obstacle: bool = True) -> None:
        """Begin translating by ``mm`` [mm] (+ forward); poll() reports the end."""
        timeout_s = self.move_timeout_s if timeout_s is None else timeout_s
        self._begin("move", float(mm), timeout_s, check_obstacle and mm > 0)

    def start_turn(self, deg: float, timeout_s: float | None = None) -> None:
        """Begin turning by ``deg`` [deg] (+ counter-clockwise)."""
        self._begin("turn", float(deg), self.turn_timeout_s if timeout_s is None else timeout_s, False)

    def poll(self) -> MotionResult | None:
        """How the current motion ended, or None while it runs (returns at once)."""
        motion = self._motion
        if motion is None:
            return None
        try:
            self._client.raise_if_lost()
        except LinkLostError:
            self._motion = None
            raise
        now = self._clock.now()
        state = self._client.state
        assert state is not None
        self._track(motion, state)
        if motion.outcome is not None:
            return self._settled(motion, state, now)
        if self._client.connected and state.session != motion.session:
            self._recommand(motion, state, now)
        seen = (
            state.session == motion.session
            and state.sip_count >= motion.command_mark + _SIPS_TO_SEE_COMMAND
        )
        if (seen and state.stalled) or self._stalled_since_command(motion, state):
            return self._finish(Outcome.STALLED, state, now)
        if motion.check_obstacle and self._obstacle_check is not None and self._obstacle_check(state):
            return self._finish(Outcome.OBSTACLE, state, now)
        remaining = motion.goal - self._achieved(motion, state)
        tolerance = self.distance_tolerance_mm if motion.kind == "move" else self.angle_tolerance_deg
        if seen and not state.moving:
            if abs(remaining) <= tolerance:
                return self._finish(Outcome.DONE, state, now)
            if not state.motors_enabled and now - motion.start_s > self._motors_timeout_s:
                self._brake(emergency=False)
                raise MotorsError(
                    f"motors of the robot on {self._client.url} stay disabled: "
                    "switch the motors on (MOTORS button) and release the e-stop"
                )
            if now - motion.commanded_s > _REISSUE_AFTER_S:
                self._recommand(motion, state, now)
        if now >= motion.deadline_s:
            return self._finish(Outcome.TIMEOUT, state, now)
        return None

    # -- blocking, built on the above
    def move(self, mm: float, timeout_s: float | None = None, check_obstacle: bool = True) -> MotionResult:
        with self._clock.participant():
            self.start_move(mm, timeout_s, check_obstacle)
            return self._run_to_end()

    def turn(self, deg: float, timeout_s: float | None = None) -> MotionResult:
        with self._clock.participant():
            self.start_turn(deg, timeout_s)
            return self._run_to_end()

    def stop(self, emergency: bool = False) -> None:
        """Stop the wheels, with E_STOP when ``emergency``. A motion under way ends as
        ``stopped``: ``poll()`` reports it, with what odometry achieved, once the
        wheels stand still (the braking included)."""
        motion, state = self._motion, self._client.state
        if motion is None or state is None:
            self._brake(emergency)
            return
        self._end(motion, Outcome.STOPPED, state, self._clock.now(), emergency)

    # -- the Brain's ActionBody: one discrete action at a time
    def start_action(self, distance_mm: float, rotation_deg: float, timeout_s: float) -> None:
        """A turn when ``rotation_deg`` is set, else a move; the controller's own
        obstacle reflex (E_STOP when a forward sonar is too near) watches forward
        moves even between two Brain cycles."""
        if rotation_deg:
            self.start_turn(rotation_deg, timeout_s)
        else:
            self.start_move(distance_mm, timeout_s, check_obstacle=distance_mm > 0)

    def poll_action(self) -> tuple[Outcome, float, float] | None:
        """(outcome, distance_mm, rotation_deg) once the action has ended."""
        result = self.poll()
        return None if result is None else (result.outcome, result.distance_mm, result.rotation_deg)

    # -- inside
    def _begin(self, kind: str, goal: float, timeout_s: float, check_obstacle: bool) -> None:
        self._client.raise_if_lost()
        state = self._client.state
        if state is None:
            state = self._client.wait_for_sips(1, 1.0)
            if state is None:
                raise LinkLostError(f"no SIP from the robot on {self._client.url} yet: is it connected?")
        if check_obstacle and self._obstacle_check is None and self._obstacle_setting is not None:
            self._obstacle_check = self._build_obstacle_check()
        now = self._clock.now()
        self._motion = _Motion(
            kind=kind,
            goal=goal,
            start=state,
            start_s=now,
            deadline_s=now + timeout_s,
            check_obstacle=check_obstacle and self._obstacle_check is not None,
            session=state.session,
            command_mark=state.sip_count,
            commanded_s=now,
            standing_at_command=not state.moving,
            last_theta_deg=state.theta_deg,
            last_sip=state.sip_count,
        )
        if not state.motors_enabled:
            self._client.send(cmd.enable(True))
        self._send_limits(state.session)
        self._client.send(self._command_for(kind, goal))

    def _send_limits(self, session: int) -> None:
        if session != self._limits_session:
            for frame in self._limit_commands:
                self._client.send(frame)
            self._limits_session = session

    def _build_obstacle_check(self) -> ObstacleCheck:
        setting = self._obstacle_setting
        if callable(setting):
            return setting
        params = self._client.params
        numbers = params.forward_sonars if params else ()
        if not numbers:
            raise BodyError(
                f"robot on {self._client.url} has no forward sonar: "
                f"pass a callable obstacle check instead of {setting} mm"
            )
        return FrontSonarCheck(float(setting), numbers)

    def _command_for(self, kind: str, remaining: float) -> bytes:
        if kind == "move":
            return cmd.move(remaining)
        return cmd.dhead(max(-_MAX_DHEAD_DEG, min(_MAX_DHEAD_DEG, remaining)))

    def _recommand(self, motion: _Motion, state: RobotState, now: float) -> None:
        remaining = motion.goal - self._achieved(motion, state)
        self._send_limits(state.session)
        if not state.motors_enabled:
            self._client.send(cmd.enable(True))
        if self._client.send(self._command_for(motion.kind, remaining)):
            motion.session = state.session
            motion.command_mark = state.sip_count
            motion.commanded_s = now
            motion.standing_at_command = not state.moving

    def _track(self, motion: _Motion, state: RobotState) -> None:
        if state.sip_count != motion.last_sip:
            motion.rotation_deg += normalize_deg(state.theta_deg - motion.last_theta_deg)
            motion.last_theta_deg = state.theta_deg
            motion.last_sip = state.sip_count

    @staticmethod
    def _distance(motion: _Motion, state: RobotState) -> float:
        start = motion.start
        heading = math.radians(start.theta_deg)
        return (state.x_mm - start.x_mm) * math.cos(heading) + (state.y_mm - start.y_mm) * math.sin(heading)

    def _achieved(self, motion: _Motion, state: RobotState) -> float:
        return self._distance(motion, state) if motion.kind == "move" else motion.rotation_deg

    def _finish(self, outcome: Outcome, state: RobotState, now: float) -> MotionResult | None:
        """The motion has its outcome: stop the wheels, and report once they stand
        still, so the result's distance includes the braking and the next motion
        starts from rest. An imminent collision brakes with E_STOP: from 400 mm/s at
        300 mm/s^2 the gentle stop alone needs ~270 mm, about the obstacle range."""
        motion = self._motion
        assert motion is not None
        self._end(motion, outcome, state, now, emergency=outcome is Outcome.OBSTACLE)
        return self._settled(motion, state, now)

    def _end(self, motion: _Motion, outcome: Outcome, state: RobotState, now: float, emergency: bool) -> None:
        motion.outcome = outcome
        motion.command_mark = state.sip_count
        motion.ended_s = now
        self._brake(emergency)

    def _settled(self, motion: _Motion, state: RobotState, now: float) -> MotionResult | None:
        # A stop's robot that already stands needs no further SIP to prove it.
        seen_since = state.sip_count >= motion.command_mark + 1 or motion.outcome is Outcome.STOPPED
        at_rest = seen_since and not state.moving
        if motion.outcome is Outcome.DONE or at_rest or now - motion.ended_s >= _SETTLE_TIMEOUT_S:
            self._motion = None
            assert motion.outcome is not None
            return MotionResult(
                motion.outcome, self._distance(motion, state), motion.rotation_deg, now - motion.start_s
            )
        return None

    def _brake(self, emergency: bool) -> None:
        self._client.send(cmd.e_stop() if emergency else cmd.stop())

    def _run_to_end(self) -> MotionResult:
        try:
            while True:
                result = self.poll()
                if result is not None:
                    return result
                self._client.wait_for_sips(1, 0.2)
        finally:
            if self._motion is not None:
                self._motion = None
                self._brake(emergency=False)
