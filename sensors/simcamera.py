"""The simulated webcam: pictures of the sim arena from where the robot really is.

The fake robot's world (``sim``'s SimBody) knows the true pose; the brain only ever
sees the pictures. ``read()`` renders at the clock's current time, so people in the
world walk on in simulated time (the body world's ``people_time_s`` where it has
one) and the timestamps match the rest of the process.
"""

from __future__ import annotations

import math
import threading

import numpy as np

from memory.clock import Clock
from memory.store import Deferred
from sensors.camera import CameraError


class SimulatedCamera:
    """``Camera`` over a ``sim.render.Renderer``.

    ``body_world`` is any object with ``true_pose`` (x_mm, y_mm, theta_deg) and,
    optionally, ``speed_mm_s`` (the forward speed, for motion blur). ``seed`` starts
    the camera's own noise sequence, so two runs with the same seed see the same
    noise (frame ``k``'s noise comes from ``(seed, k)``, so it does not depend on
    which frames were rendered before). ``frame_period_s``, if given, makes ``read()`` wait on the clock for the
    next frame time like a real webcam (30 fps is 1/30)."""

    def __init__(self, renderer, body_world, clock: Clock, seed: int = 0, frame_period_s: float | None = None) -> None:
        self._renderer = renderer
        self._body = body_world
        self._clock = clock
        self._seed = [int(seed) & 0xFFFFFFFF]
        self._frames = 0
        self._period_s = frame_period_s
        self._next_frame_s: float | None = None
        self._lock = threading.Lock()
        self._closed = False

    def read(self) -> tuple[float, np.ndarray]:
        stamp, picture = self.read_deferred()
        return stamp, picture.resolve()

    def read_deferred(self) -> tuple[float, Deferred]:
        """Take the frame now (the pose, the speed, the time) and render it when it
        is first looked at: the same picture as ``read()``, for a fraction of the
        cost when most frames are never looked at."""
        if self._closed:
            raise CameraError("simulated camera: read after close; open a new SimulatedCamera")
        if self._period_s:
            now = self._clock.now()
            if self._next_frame_s is not None and now < self._next_frame_s:
                self._clock.sleep(self._next_frame_s - now)
            self._next_frame_s = max(self._clock.now(), self._next_frame_s or 0.0) + self._period_s
        pose = tuple(float(v) for v in self._body.true_pose)
        speed = float(getattr(self._body, "speed_mm_s", 0.0) or 0.0)
        if len(pose) != 3 or not all(math.isfinite(v) for v in pose):
            raise CameraError(f"simulated camera: the body world's true pose {pose!r} is not (x_mm, y_mm, theta_deg)")
        stamp = self._clock.now()
        world_t_s = float(getattr(self._body, "people_time_s", stamp))
        with self._lock:
            noise_seed = [*self._seed, self._frames]
            self._frames += 1

        def render() -> np.ndarray:
            with self._lock:  # one renderer, its scratch buffers shared
                return self._renderer.render(pose, world_t_s, speed, rng=np.random.default_rng(noise_seed))

        return stamp, Deferred(render)

    def begin_run(self, seed) -> None:
        """Start the noise sequence anew from ``seed`` (an int or a list of ints):
        frame ``k`` from now on gets its noise from ``(seed..., k)``."""
        words = [seed] if isinstance(seed, int) else list(seed)
        with self._lock:
            self._seed = [int(w) & 0xFFFFFFFF for w in words]
            self._frames = 0

    def close(self) -> None:
        self._closed = True
