"""Where along its view a picture was taken, from how its keypoints grow against
training pictures taken facing its way.

Stepping towards what the camera sees spreads the keypoints apart: the log of
the scale from today's picture to a training picture taken ``a`` mm ahead is
about ``a / D``, ``D`` the depth of what both see (``KeypointHoming``). The
training pictures' own positions along the view are known, so over several of
them ``a_i = a_today + D * log(scale_i)`` is a line whose intercept is today's
position and whose slope the depth: no depth to assume. A step aside hardly
changes the scale, so the pictures need not lie on one line of view.

Measured on the default arena's seed-1 map, 80 fresh pictures at random free
poses, each against its verified candidates facing within 25 deg of its
verified place: the error along the view 51 mm in the median against 94 mm for
the verified place (90th percentile 140 against 218) on the same day; on
another day 79 against 113 (234 against 375). The fitted depth was 3.1-3.3 m.
Pure: arrays in, numbers out.
"""

from __future__ import annotations

import numpy as np


def along_view(positions_mm: np.ndarray, log_scales: np.ndarray, weights: np.ndarray, least: int = 3,
               tolerance_mm: float = 150.0, depths_mm: tuple[float, float] = (300.0, 20000.0),
               least_spread: float = 0.02) -> tuple[float, float] | None:
    """Today's position along the view [mm] and the depth [mm] of what it sees, from the
    training pictures' ``positions_mm`` along the same view, the ``log_scales`` of how
    today's keypoints grow to each and ``weights`` (their shared keypoints, say): a
    weighted line fit, refitted twice without the pictures farther than
    ``tolerance_mm`` (or 2.5 median residuals) from it. None with fewer than ``least``
    pictures, log scales spread less than ``least_spread``, or a depth outside
    ``depths_mm``."""
    a = np.asarray(positions_mm, dtype=np.float64)
    scale = np.asarray(log_scales, dtype=np.float64)
    w = np.sqrt(np.asarray(weights, dtype=np.float64))
    kept = np.isfinite(a) & np.isfinite(scale) & (w > 0)
    fit = None
    for _ in range(3):
        if kept.sum() < least or np.ptp(scale[kept]) < least_spread:
            break
        design = np.column_stack([np.ones(kept.sum()), scale[kept]]) * w[kept, None]
        fit, *_ = np.linalg.lstsq(design, a[kept] * w[kept], rcond=None)
        residuals = np.abs(a - (fit[0] + fit[1] * scale))
        kept = kept & (residuals <= max(tolerance_mm, 2.5 * float(np.median(residuals[kept]))))
    if fit is None or not depths_mm[0] < fit[1] < depths_mm[1]:
        return None
    return float(fit[0]), float(fit[1])


def along_likelihood(particles: np.ndarray, heading_rad: float, position_mm: float, sigma_mm: float,
                     floor: float = 0.1) -> np.ndarray:
    """How well each particle (N, 3) agrees with a position ``position_mm`` along the view
    ``heading_rad`` (its coordinate along that direction), within ``sigma_mm``; ``floor``
    keeps a wrong fit from emptying the belief."""
    along = particles[:, 0] * np.cos(heading_rad) + particles[:, 1] * np.sin(heading_rad)
    return floor + np.exp(-0.5 * ((along - position_mm) / sigma_mm) ** 2)
