"""The body's one angle convention: a heading in (-180, 180] degrees, as a SIP
reports it. The client's pose algebra, the controller's turn tracking and the fake
robot's odometry and heading servo all fold angles with ``normalize_deg``, so the
robot and its client cannot disagree at exactly 180 deg."""

from __future__ import annotations

import math


def normalize_deg(angle_deg: float) -> float:
    """The same angle in (-180, 180] [deg]."""
    wrapped = math.fmod(angle_deg, 360.0)
    if wrapped > 180.0:
        wrapped -= 360.0
    elif wrapped <= -180.0:
        wrapped += 360.0
    return wrapped
