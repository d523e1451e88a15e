"""The simulated Pioneer's measurements and error models: its footprint (what
collides), its actuation noise (how far true motion strays from the commanded),
its sonar beam (how an echo is heard), and which faces of the world each meets
(by height above the floor). ``motion.SimBody`` is built from them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from sim.errors import SimError
from sim.geometry import as_segments, rectangle_footprint
from sim.world import Face

SONAR_MAX_RANGE_MM = 5000.0  # the Pioneer's sonar reports nothing beyond this


@dataclass(frozen=True)
class Footprint:
    """The robot body seen from above, about its centre of rotation [mm].

    Defaults are ARIA's Pioneer 2-DX parameters (RobotLengthFront 210,
    RobotLengthRear 301, RobotWidth 425)."""

    front_mm: float = 210.0
    rear_mm: float = 301.0
    width_mm: float = 425.0
    height_mm: float = 450.0  # top of the camera; faces whose bottom is higher pass overhead

    def polygon(self, pose: Sequence[float]) -> np.ndarray:
        return rectangle_footprint(pose, self.front_mm, self.rear_mm, self.width_mm)

    @property
    def reach_mm(self) -> float:
        """Radius of the circle about the centre of rotation that holds the body."""
        return math.hypot(max(self.front_mm, self.rear_mm), self.width_mm / 2.0)

    @property
    def half_diagonal_mm(self) -> float:
        """Radius of the circle about the body's own centre (the mean of its corners)
        that holds it: smaller than ``reach_mm`` when front and rear differ."""
        return math.hypot((self.front_mm + self.rear_mm) / 2.0, self.width_mm / 2.0)


PIONEER_2DX = Footprint()


@dataclass(frozen=True)
class ActuationNoise:
    """How far the true motion strays from the commanded one, per motion.

    * ``distance_slip_sigma``: sd of the fraction of a drive actually travelled
      (0.02 = a 500 mm move ends within about +-10 mm, one sigma).
    * ``heading_slip_deg_per_m``: sd of the heading error a straight drive picks up
      per metre [deg/m].
    * ``rotation_slip_sigma``: sd of the fraction of a turn actually turned
      (0.03 = a 90 deg turn ends within about +-2.7 deg, one sigma).
    * ``correlation_mm`` / ``correlation_deg``: how long one slip lasts: a new one is
      drawn after this much driving [mm] or turning [deg], or when the motion changes
      between driving and turning or changes direction.
    """

    distance_slip_sigma: float = 0.02
    heading_slip_deg_per_m: float = 1.5
    rotation_slip_sigma: float = 0.03
    correlation_mm: float = 500.0
    correlation_deg: float = 90.0

    def __post_init__(self) -> None:
        if min(self.distance_slip_sigma, self.heading_slip_deg_per_m, self.rotation_slip_sigma) < 0:
            raise SimError(f"actuation noise sigmas must be >= 0, got {self}")
        if self.correlation_mm <= 0 or self.correlation_deg <= 0:
            raise SimError(f"actuation noise correlation lengths must be > 0, got {self}")


NO_NOISE = ActuationNoise(0.0, 0.0, 0.0)


@dataclass(frozen=True)
class SonarModel:
    """A sonar transducer's beam and error.

    The beam is a cone ``beam_width_deg`` wide sampled by ``rays_per_beam`` rays; the
    sonar reports the nearest echo among them, plus gaussian noise."""

    beam_width_deg: float = 20.0
    rays_per_beam: int = 5
    range_sigma_mm: float = 10.0
    max_range_mm: float = SONAR_MAX_RANGE_MM
    height_mm: float = 210.0  # above the floor: lower faces do not echo

    def __post_init__(self) -> None:
        if self.rays_per_beam < 1 or self.beam_width_deg < 0 or self.range_sigma_mm < 0 or self.max_range_mm <= 0:
            raise SimError(f"sonar model needs rays_per_beam >= 1 and non-negative widths/sigmas, got {self}")

    def ray_offsets_rad(self) -> np.ndarray:
        if self.rays_per_beam == 1:
            return np.zeros(1)
        half = math.radians(self.beam_width_deg) / 2.0
        return np.linspace(-half, half, self.rays_per_beam)


def faces_at_height(faces: Sequence[Face], height_mm: float) -> np.ndarray:
    """Segments (S, 4) of the faces that span ``height_mm`` above the floor."""
    return as_segments([(*f.p0, *f.p1) for f in faces if f.bottom_mm <= height_mm <= f.top_mm])


def faces_below(faces: Sequence[Face], height_mm: float) -> np.ndarray:
    """Segments (S, 4) of the faces that reach lower than ``height_mm``."""
    return as_segments([(*f.p0, *f.p1) for f in faces if f.bottom_mm < height_mm and f.top_mm > 0])
