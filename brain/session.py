"""One running robot brain: the clock, Memory, the body, the camera and the Brain loop,
built from a ``BrainConfig``.

The same session drives the real Pioneer (a serial port, a USB camera, wall-clock
time) and the built-in simulator (``fakepioneer://`` with the simulated arena and
camera on a virtual clock); the only branch on which it is happens here, where the
parts are chosen.
"""

from __future__ import annotations

import logging
import os
import threading
from concurrent.futures import Future
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from behaviors.avoid import AvoidObstacles
from behaviors.base import ActionSet, Behaviour, Status
from behaviors.escape import BodyShape
from behaviors.explore import Explore
from behaviors.navigate import NavigateToGoal
from behaviors.teleop import Teleop
from body.client import PioneerClient
from body.controller import BodyController
from body.fakerobot import fake_robot, register_fake_robot, unregister_fake_robot
from brain.config import BrainConfig, ConfigError
from brain.errors import TrainingError
from brain.ground_truth import write_ground_truth
from brain.loop import Brain
from memory import names
from memory.clock import Clock, RealClock, VirtualClock
from memory.dataset import DatasetWriter
from memory.staleness import Staleness
from memory.store import Memory
from sensors.camera import Camera
from sensors.integrator import CameraReader, RobotStateWriter

log = logging.getLogger("brain.session")


@dataclass(frozen=True)
class NavigationStart:
    behaviour: NavigateToGoal
    model_folder: Path
    notice: str | None  # about the goal picture (scaled down), or None


@dataclass
class SimulatedArena:
    """The built-in world: a sim body the fake Pioneer drives, and its camera."""

    world: object
    body: object
    renderer: object
    robot_name: str
    cameras: list = field(default_factory=list)  # the simulated cameras opened on this arena

    @classmethod
    def build(cls, world_name: str, start: str, seed: int, clock: Clock, robot_name: str,
              width_px: int, height_px: int, record_truth: bool = True) -> "SimulatedArena":
        from sim.motion import SimBody
        from sim.render import Renderer
        from sim.world import load_world

        world = load_world(world_name)
        if start not in world.places:
            raise ConfigError(f"sim.start: no place {start!r} in world {world.name!r} (places: {', '.join(world.places)})")
        body = SimBody(world, start=start, seed=seed, clock=clock, record_truth=record_truth)
        renderer = Renderer(world, width_px, height_px, seed=seed)
        register_fake_robot(robot_name, world=body, clock=clock, seed=seed)
        return cls(world, body, renderer, robot_name)

    def camera(self, clock: Clock, seed: int) -> Camera:
        from sensors.simcamera import SimulatedCamera

        camera = SimulatedCamera(self.renderer, self.body, clock, seed=seed)
        self.cameras.append(camera)
        return camera

    def place_robot(self, pose) -> None:
        """The experimenter's hand: put the robot down at a pose."""
        self.body.place_at(pose)

    def begin_run(self, seed) -> None:
        """A trial of its own: the body's motion and sonar noise, the camera's
        noise and the people's walks start anew from ``seed``, so what one run
        meets does not depend on the runs before it."""
        self.body.begin_run(seed)
        for camera in self.cameras:
            camera.begin_run(seed)
        robot = fake_robot(self.robot_name)
        if robot is not None:
            robot.reset_odometry()

    def close(self) -> None:
        unregister_fake_robot(self.robot_name)


def open_camera(source: str, clock: Clock, arena: SimulatedArena | None, seed: int) -> Camera:
    if source == "sim":
        if arena is None:
            raise ConfigError("camera.source: sim needs robot.port fakepioneer://... (the simulator)")
        return arena.camera(clock, seed)
    if source.startswith("folder:"):
        from sensors.folder_camera import FolderCamera

        return FolderCamera(source[len("folder:"):], clock)
    from sensors.opencv_camera import OpenCVCamera

    return OpenCVCamera(int(source) if source.isdigit() else source, clock=clock)


class RobotSession:
    """Owns every part of one running brain; ``close()`` stops the motors first."""

    def __init__(self, config: BrainConfig, clock: Clock | None = None, log_memory: bool = False,
                 record_truth: bool = True) -> None:
        """``log_memory``: also save everything Memory holds to the SQLite log of
        ``daemon.memory_log`` (camera frames at most once a second)."""
        self.config = config
        if clock is None:
            clock = VirtualClock() if config.uses_simulator and not config.sim.realtime else RealClock()
        self.clock = clock
        self.memory_log = None
        if log_memory:
            from memory.log import MemoryLog

            self.memory_log = MemoryLog(config.daemon.memory_log, clock=clock,
                                        max_bytes=int(config.daemon.memory_log_max_mb * 2**20),
                                        min_interval_s={names.CAMERA_FRAME: 1.0})
        self.memory = Memory(clock, log=self.memory_log, max_entries_by_name={names.CAMERA_FRAME: 8})
        self.camera_staleness = Staleness.of_camera(self.memory, clock, config.camera.stale_after_s)
        self.actions = ActionSet.thesis(config.training.step_mm, config.training.turn_deg)
        self.arena: SimulatedArena | None = None
        self.client: PioneerClient | None = None
        self.camera_reader: CameraReader | None = None
        self.brain: Brain | None = None
        self.avoid: AvoidObstacles | None = None
        self.recorder: DatasetWriter | None = None
        self.teleop: Teleop | None = None
        self._workers: list[threading.Thread] = []  # slow work off the loop thread
        self._record_truth = record_truth
        self._closers: list[Callable[[], None]] = []
        self._owner = None  # the opening thread's clock participation

    # -- life cycle --------------------------------------------------------------
    def open(self) -> "RobotSession":
        """Connect everything. The opening thread stays a clock participant until
        ``close()``: on simulated time the world stands still while the thread that
        owns the session computes between two modes (building a navigator, placing
        the robot), so what happens does not depend on how long that takes."""
        if self._owner is None:
            self._owner = self.clock.participant()
            self._owner.__enter__()
        try:
            self._open_parts()
        except BaseException:
            owner, self._owner = self._owner, None
            owner.__exit__(None, None, None)
            raise
        return self

    def _open_parts(self) -> None:
        config = self.config
        with self.clock.participant():
            if config.uses_simulator:
                name = config.robot.port[len("fakepioneer://"):].split("?")[0] or "sim"
                self.arena = SimulatedArena.build(config.sim.world, config.sim.start, config.sim.seed, self.clock,
                                                  name, config.camera.width_px, config.camera.height_px,
                                                  self._record_truth)
                self._closers.append(self.arena.close)
            self.client = PioneerClient(config.robot.port, self.clock, config.robot.params, config.robot.baud,
                                        config.robot.sip_timeout_s,
                                        max_reconnect_attempts=config.robot.reconnect_attempts,
                                        sip_stale_s=config.robot.sip_stale_s)
            self.client.connect()
            self._closers.append(self.client.close)
            writer = RobotStateWriter(self.memory)
            self._closers.append(self.client.add_state_listener(writer))
            controller = BodyController(self.client, self.clock, obstacle=config.training.obstacle_range_mm,
                                        move_timeout_s=config.training.action_timeout_s,
                                        turn_timeout_s=config.training.action_timeout_s)
            camera = open_camera(config.camera.source, self.clock, self.arena, config.sim.seed)
            self.camera_reader = CameraReader(camera, self.memory, self.clock, config.camera.fps,
                                              self.camera_staleness).start()
            self._closers.append(self.camera_reader.stop)
            self.avoid = AvoidObstacles(self.memory, config.training.obstacle_range_mm,
                                        config.training.obstacle_backoff_mm, config.training.action_timeout_s,
                                        front_sonars=self.client.params.forward_sonars, shape=self.body_shape())
            self.brain = Brain(self.clock, self.memory, controller,
                               safety=[self.avoid], period_s=config.daemon.cycle_period_s,
                               settle_s=min(0.3, 0.5 / config.camera.fps),
                               camera_staleness=self.camera_staleness)
            self.memory.wait_newer(names.ROBOT_POSE, None, 5.0)

    def close(self) -> None:
        """Motors stopped, dataset flushed, camera released, port closed, Memory's log
        flushed: in that order."""
        with self.clock.participant():
            if self.brain is not None:
                self.brain.shutdown()
            self._close_recorder()
            self.recorder = None
            while self._closers:
                closer = self._closers.pop()
                try:
                    closer()
                except Exception as exc:  # keep closing the rest
                    log.warning("while closing: %s", exc)
        while self._workers:  # a model half loaded is waited for, then dropped
            self.clock.join(self._workers.pop(), timeout=60.0)
        if self.memory_log is not None:
            self.memory_log.close()
        owner, self._owner = self._owner, None
        if owner is not None:
            owner.__exit__(None, None, None)

    def __enter__(self) -> "RobotSession":
        return self.open()

    def __exit__(self, *exc) -> None:
        self.close()

    # -- modes -------------------------------------------------------------------
    def _open_recorder(self, dataset: str | Path | None) -> DatasetWriter:
        self._close_recorder()
        self.recorder = DatasetWriter(dataset or self.config.training.dataset, write_behind=True)
        self.memory.put(names.DATASET_SIZE, len(self.recorder))
        return self.recorder

    def _close_recorder(self) -> None:
        """Close the dataset being recorded (if open) and, on the simulator, write beside
        it where each picture this session recorded was really taken (``truth.csv``)."""
        recorder = self.recorder
        if recorder is None or recorder.closed:
            return
        recorder.close()
        if self.arena is not None and self.arena.body.truth_log is not None:
            write_ground_truth(recorder.folder, self.arena.body.truth_log, recorder.session)

    def finish_recording(self) -> None:
        """Stop recording and close the dataset; not while the Brain loop runs (it may write)."""
        self.set_recording(False)
        self._close_recorder()

    def body_shape(self) -> BodyShape | None:
        """The robot's footprint and sonar ring, from its parameters (what the
        escapes and the frontier's sonar check test actions against)."""
        params = self.client.params if self.client is not None else None
        if params is None:
            return None
        return BodyShape(params.robot_length_front_mm, params.robot_length_rear_mm, params.robot_width_mm,
                         tuple(tuple(p) for p in params.sonar_poses))

    def start_training(self, steps: int, dataset: str | Path | None = None, seed: int | None = None,
                       strategy: str | None = None) -> Explore:
        training = self.config.training
        explore = Explore(self.actions, steps, training.seed if seed is None else seed, training.action_timeout_s,
                          memory=self.memory, strategy=training.explore if strategy is None else strategy,
                          escape_after=training.escape_after, shape=self.body_shape(),
                          step_mm=training.step_mm, turn_deg=training.turn_deg)
        self.brain.set_mode("training", [explore], recorder=self._open_recorder(dataset))
        return explore

    def check_training(self, explore: Explore) -> None:
        """Raise ``TrainingError`` unless ``explore`` recorded every action it was asked
        for; what it did record stays in the dataset."""
        if explore.status is Status.SUCCESS:
            return
        folder = self.recorder.folder if self.recorder is not None else self.config.training.dataset
        reason = explore.reason or "interrupted"
        raise TrainingError(f"{folder}: training stopped after {explore.done_steps} of {explore.steps} actions "
                            f"({reason}); what it recorded stays in the dataset")

    def start_teleop(self, record: bool, dataset: str | Path | None = None) -> Teleop:
        self.teleop = Teleop(self.actions, self.config.training.action_timeout_s)
        self.brain.set_mode("teleop", [self.teleop], recorder=self._open_recorder(dataset) if record else None)
        return self.teleop

    def set_recording(self, record: bool, dataset: str | Path | None = None) -> None:
        self.brain.recorder = self._open_recorder(dataset) if record else None

    def teleop_key(self, key: str, dataset: str | Path | None = None) -> dict:
        """One key of the teleop console, from the daemon's socket or this process's
        console alike: ``record`` toggles recording (into ``dataset``), any other key
        is a teleop command; teleop starts (not recording) unless it drives already."""
        if self.teleop is None or self.brain.mode != "teleop":
            self.start_teleop(record=False)
        if key == "record":
            self.set_recording(not self.brain.recorder, dataset)
            return {"recording": bool(self.brain.recorder)}
        self.teleop.command(key)
        return {"key": key}

    def start_navigation(self, navigator=None, prepare: Callable[[], object] | None = None,
                         seed=None) -> NavigateToGoal:
        """Testing mode towards the goal already set on ``navigator``; or, given
        ``prepare`` instead, on the navigator it returns, prepared on a worker thread
        while the Brain cycles on (the behaviour waits for it). ``seed``: the wedge
        escapes' draws (default: the training seed's)."""
        nav = self.config.navigation
        rng = np.random.default_rng(self.config.training.seed if seed is None else seed)
        behaviour = NavigateToGoal(self.memory, self.clock, navigator, self.actions, nav.max_actions,
                                   nav.max_time_s, self.config.training.action_timeout_s,
                                   self.camera_staleness, settle_s=self.brain.settle_s, prepare=prepare,
                                   background=None if prepare is None else self.in_background,
                                   escape_after=nav.escape_after, shape=self.body_shape(), rng=rng)
        self.brain.set_mode("testing", [behaviour])
        return behaviour

    def navigate(self, goal: str | os.PathLike | None, model: str | os.PathLike | None = None,
                 planner: str | None = None, in_background: bool = False) -> "NavigationStart":
        """``brain navigate``'s one path, standalone and in the daemon: testing mode
        towards the goal picture file ``goal`` (None: a picture the camera takes now)
        with the navigator of ``model`` (default: the config's). The goal picture is
        checked here (a wrong size raises ``GoalPictureError``); loading the model and
        planning the goal can take long: ``in_background`` (the daemon) does them off
        the loop thread."""
        from brain.navigators import fit_goal_picture, load_goal_picture, model_folder_of, open_navigator

        folder = model_folder_of(self.config, model)
        if goal is None:
            picture, notice = fit_goal_picture(self.take_picture(), f"camera {self.config.camera.source}", folder)
        else:
            picture, notice = load_goal_picture(goal, folder)

        def prepare():
            navigator = open_navigator(self.config, folder, planner)
            navigator.set_goal_picture(picture)
            return navigator

        behaviour = self.start_navigation(prepare=prepare) if in_background else self.start_navigation(prepare())
        return NavigationStart(behaviour, folder, notice)

    def in_background(self, work: Callable[[], object]) -> Future:
        """Run ``work`` on a worker thread of the clock; its future holds the result.
        On wall-clock time the loop cycles on meanwhile; on simulated time the world
        stands still while it computes (a clock participant), so a run does not
        depend on how long the work takes."""
        future: Future = Future()

        def run() -> None:
            if not future.set_running_or_notify_cancel():
                return
            try:
                future.set_result(work())
            except BaseException as exc:  # handed to whoever waits for the result
                future.set_exception(exc)

        self._workers = [t for t in self._workers if t.is_alive()]
        self._workers.append(self.clock.start_thread(run, "brain-worker"))
        return future

    def stop_mode(self) -> None:
        self.brain.set_mode("idle", [])

    def run_mode(self, on_cycle: Callable[[], None] | None = None, max_cycles: int | None = None) -> list[Behaviour]:
        """Run the Brain until the current mode's behaviours finished."""
        with self.clock.participant(), self.clock.on_one_cpu():
            self.brain.run(until=self.brain.mode_finished, on_cycle=on_cycle, max_cycles=max_cycles)
        return self.brain.mode_behaviours

    def take_picture(self):
        """A picture newer than now (for "take a picture of the goal now")."""
        with self.clock.participant():
            entry = self.memory.wait_newer(names.CAMERA_FRAME, self.clock.now(), 5.0)
        if entry is None:
            from sensors.camera import CameraError

            raise CameraError(f"camera {self.config.camera.source}: no picture within 5 s")
        return entry.value

    def status(self) -> dict:
        def latest(name):
            entry = self.memory.latest(name)
            return None if entry is None else entry.value

        last = latest(names.BODY_RESULT)
        mode = self.brain.mode if self.brain else "closed"
        behaviours = self.brain.mode_behaviours if self.brain else []
        return {
            "mode": mode,
            "behaviours": {b.name: {"status": b.status.value, "reason": b.reason} for b in behaviours},
            "pose": latest(names.ROBOT_POSE),
            "sonar": latest(names.ROBOT_SONAR),
            "robot": latest(names.ROBOT_STATUS),
            "camera": latest(names.CAMERA_STATUS),
            "last_action": last.request.action if last else None,
            "last_outcome": last.outcome if last else None,
            "dataset_size": latest(names.DATASET_SIZE),
            "recording": bool(self.brain and self.brain.recorder),
            "avoid": self.avoid.state if self.avoid else None,
            "link": self.client.link.reason if self.client else "closed",
            "time_s": self.clock.now(),
        }
