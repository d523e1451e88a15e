"""Sensor integrator: one reader thread per sensor module, writing into Memory.

The threads are the only place that waits on hardware. Each reading is stored
with the time it was taken; a reader that stops delivering is reported as stale
under its status name, and behaviours that need it see the stale age in Memory.
"""

from __future__ import annotations

import logging
import threading

from memory import names
from memory.clock import Clock
from memory.staleness import Staleness
from memory.store import Memory
from sensors.camera import Camera, CameraError

log = logging.getLogger("brain.sensors")


class CameraReader:
    """Reads the camera at ``fps`` frames per second of the clock."""

    def __init__(self, camera: Camera, memory: Memory, clock: Clock, fps: float,
                 staleness: Staleness | None = None, retry_s: float = 1.0) -> None:
        self.camera = camera
        self.memory = memory
        self.clock = clock
        self.period_s = 1.0 / fps
        self.staleness = staleness or Staleness.of_camera(memory, clock)
        self.retry_s = retry_s
        self.frames = 0
        self.errors = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> "CameraReader":
        self._thread = self.clock.start_thread(self._run, "camera-reader")
        return self

    def _run(self) -> None:
        # A camera that can defer its picture (the simulator's) puts it unrendered:
        # only the frames somebody looks at are ever made.
        read = getattr(self.camera, "read_deferred", None) or self.camera.read
        while not self._stop.is_set():
            try:
                timestamp, image = read()
            except CameraError as exc:
                self.errors += 1
                if self.staleness.is_stale():
                    self.memory.put(names.CAMERA_STATUS, f"stale: {exc}")
                    log.warning("camera: %s", exc)
                self.clock.wait_for(self._stop.is_set, self.retry_s)
                continue
            self.memory.put(names.CAMERA_FRAME, image, timestamp)
            if self.frames == 0 or self.errors:
                self.memory.put(names.CAMERA_STATUS, "ok")
                self.errors = 0
            self.frames += 1
            self.clock.wait_for(self._stop.is_set, self.period_s)

    def stop(self) -> None:
        self._stop.set()
        self.clock.notify()
        if self._thread is not None:
            self.clock.join(self._thread, timeout=5.0)
        self.camera.close()


class RobotStateWriter:
    """A listener for the body's SIP reader: writes odometry, sonar and the robot's
    flags into Memory, stamped with the SIP's arrival time."""

    def __init__(self, memory: Memory) -> None:
        self.memory = memory

    def __call__(self, state) -> None:
        self.memory.put(names.ROBOT_POSE, state.pose, state.time_s)
        self.memory.put(names.ROBOT_SONAR, {n: r.range_mm for n, r in state.sonar.items()}, state.time_s)
        self.memory.put(names.ROBOT_STATUS, {
            "battery_v": state.battery_v,
            "stalled": state.stalled,
            "motors_enabled": state.motors_enabled,
            "moving": state.moving,
        }, state.time_s)
