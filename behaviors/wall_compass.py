"""Odometry whose heading drift the walls beside the robot take out.

A Pioneer's odometry heading drifts with every turn (a few degrees; the
simulator draws 3% of each turn), so after a hundred turns the frontier
explorer's lattice, anchored where training started, no longer lies where the
robot drives. Indoors, walls run along the building's axes, and those are the
lattice's axes: the explorer already takes the building to be a lattice of
steps and quarter turns from its start heading.

Standing beside a flat wall, the sonars on that side (at 90, 50 and 30 deg on a
Pioneer; or those ahead, facing one) hear it at ranges that fix the robot's
angle to it: a sonar reports the nearest echo in its cone, on a flat wall the
one along the cone's edge nearest to the perpendicular, so each range puts the
wall at a perpendicular offset that depends on the angle, and only at the true
angle do all the offsets agree. Three sonars or more must hear the wall and the
offsets must agree within ``flat_mm``: a doorway, a chair or a wall ending
beside the robot do not count. The wall's
direction is taken to be the lattice axis nearest to (corrected heading - angle)
when it lies within ``gate_deg`` of one, and the corrected heading moves ``gain``
of the way to (axis + angle). Walls off the lattice's axes are seldom within the
gate of one and are averaged out by the gain; a building without walls along its
start heading's axes gets no correction, only odometry.

The position is dead-reckoned from odometry's own increments, turned by the
corrected heading. Nothing here reads the simulator's truth.
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np

from body.arcos.angles import normalize_deg
from body.robotstate import compose, relative

Pose = tuple[float, float, float]  # (x_mm, y_mm, theta_deg)


class WallCompass:
    """Corrected odometry, fed one (odometry, sonar) reading per standstill."""

    def __init__(self, sonar_poses: Sequence[Sequence[float]], axis_deg: float = 90.0, gate_deg: float = 30.0,
                 gain: float = 0.3, max_range_mm: float = 2500.0, flat_mm: float = 20.0, beam_half_deg: float = 10.0) -> None:
        """``sonar_poses``: (x_mm, y_mm, heading_deg) per sonar number, robot frame;
        ``axis_deg``: the lattice's turn (walls run along multiples of it from the
        start heading); ``gate_deg``: how far off a lattice axis a wall may run
        and still correct the heading; ``flat_mm``: how far apart the wall's
        offsets by each sonar may lie; ``beam_half_deg``: half the sonar cone (a
        sonar reports the nearest echo in its cone: on a flat wall, along the
        cone's edge nearest to the wall's perpendicular)."""
        self.sonar_poses = [tuple(float(v) for v in p) for p in sonar_poses]
        self.axis_deg = float(axis_deg)
        self.gate_deg = float(gate_deg)
        self.gain = float(gain)
        self.max_range_mm = float(max_range_mm)
        self.flat_mm = float(flat_mm)
        self.beam_half_deg = float(beam_half_deg)
        # Per side (the wall's normal, robot frame: left, right, ahead): the sonars that can hear that wall.
        self._sides = [(side, [n for n, (_, _, h) in enumerate(self.sonar_poses) if abs(normalize_deg(h - side)) <= 70.0])
                       for side in (90.0, -90.0, 0.0)]
        self._alphas = np.arange(-self.gate_deg, self.gate_deg + 1e-9, 0.25)
        self.pose: Pose | None = None
        self.readings = 0  # standstills seen
        self.corrections = 0  # standstills that moved the heading
        self._odom: Pose | None = None

    def update(self, odom: Sequence[float], sonar: Mapping[int, float] | None) -> Pose:
        """The corrected pose at ``odom``, the robot standing still with these sonar
        ranges [mm] by sonar number."""
        odom = (float(odom[0]), float(odom[1]), float(odom[2]))
        sonar = dict(sonar or {})
        self.readings += 1
        x, y, theta = odom if self._odom is None else compose(self.pose, relative(self._odom, odom))
        correction = self._correction(sonar, theta)
        if correction is not None:
            theta = normalize_deg(theta + self.gain * correction)
            self.corrections += 1
        self.pose, self._odom = (x, y, theta), odom
        return self.pose

    def _correction(self, ranges: Mapping[int, float], heading_deg: float) -> float | None:
        """[deg] to add to ``heading_deg``: the mean over the sides whose sonars hear
        one flat wall along a lattice axis; None when none does."""
        found = []
        for side, sonars in self._sides:
            alpha = self.wall_angle(ranges, side, sonars)
            if alpha is None:
                continue
            wall = heading_deg - alpha
            error = normalize_deg(wall - self.axis_deg * round(wall / self.axis_deg))
            if abs(error) < self.gate_deg:
                found.append(-error)
        return sum(found) / len(found) if found else None

    def wall_angle(self, ranges: Mapping[int, float], side_deg: float, sonars: Sequence[int]) -> float | None:
        """[deg] the robot's heading relative to a flat wall whose normal points
        ``side_deg`` (robot frame: 90 left, -90 right, 0 ahead) when the robot is
        square to it, heard by at least three of ``sonars``, or None. Each sonar's
        range, along its cone's edge nearest to the wall's perpendicular, puts the
        wall at a perpendicular offset; the angle is the one at which the offsets
        agree best, and they must agree within ``flat_mm``."""
        heard = [n for n in sonars if ranges.get(n, math.inf) <= self.max_range_mm]
        if len(heard) < 3:
            return None
        x, y, heading = (np.array([self.sonar_poses[n][k] for n in heard]) for k in range(3))
        r = np.array([ranges[n] for n in heard])
        alphas = self._alphas[:, None]
        normal_deg = side_deg - alphas
        nx, ny = np.cos(np.radians(normal_deg)), np.sin(np.radians(normal_deg))
        slant = np.maximum(0.0, np.abs((heading[None, :] - normal_deg + 180.0) % 360.0 - 180.0) - self.beam_half_deg)
        offsets = r[None, :] * np.cos(np.radians(np.minimum(slant, 89.0))) + nx * x[None, :] + ny * y[None, :]
        spread = offsets.max(axis=1) - offsets.min(axis=1)
        best = int(np.argmin(spread))
        if spread[best] > self.flat_mm:
            return None
        return float(self._alphas[best])
