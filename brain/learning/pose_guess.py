"""A global first guess for a pose graph: headings first, then positions.

Gauss-Newton (``pose_graph.relax``) only refines: started from a map that
long stretches of drifted odometry bent, it settles in the nearest minimum,
and its robust weights treat the true loop closures that would unbend the map
as outliers, since from there they look far off. A planar pose graph has a
structure that avoids this (LAGO, Carlone, Aragues, Castellanos & Bona 2014):
with the headings known, every factor is linear in the positions, and the
headings alone are a linear problem too. So the headings are solved first, from
every factor's turn, then the positions with those headings, each one sparse
linear least-squares problem with a single solution; no gate, no starting map.

False place matches (a corridor of repeated doors matched one door further on,
two opposite walls alike) would pull a least-squares solution. Each stage
therefore weighs its robust factors by graduated non-convexity (Yang, Antonante,
Tzoumas & Carlone 2020): a Geman-McClure kernel that starts nearly quadratic,
where every factor counts and the solution is the one of least squares, and
narrows step by step to ``scale`` standard deviations, so the factors that
disagree with the consensus lose their weight as it forms instead of the ones
the first guess happened to put far away. A factor whose turn disagrees is left
out of the positions.

The reference poses serve only to unwrap the turns (each factor's turn is read
within half a turn of the reference's) and to hold parts of the graph that no
kept factor connects to the fixed pose. Odometry alone is a poor reference
after thousands of turns (each errs by a few degrees, and the errors add up to
more than half a turn between two visits of one place): ``headings_in_order``
walks the pictures in order instead, each one's heading its predecessor's plus
odometry's turn, corrected by its matches with pictures walked before, as a
robot keeps its compass by the places it knows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from brain.learning.pose_graph import Factors, wrap
from brain.learning.sparse_cholesky import SpdSolver

GNC_START = 1e4  # the kernel's first width, in squared ``scale``s: nearly least squares


@dataclass(frozen=True)
class Guess:
    poses: np.ndarray  # (N, 3)
    inlier: np.ndarray  # per robust factor: kept by both stages


def initial_guess(reference: np.ndarray, factors: Factors, fixed=(0,), scale: float = 3.0,
                  steps: int = 8) -> Guess:
    """Poses explaining ``factors`` from headings, then positions (module
    docstring); ``fixed`` poses keep the reference's, ``steps`` narrowings of
    the robust kernel per stage."""
    reference = np.asarray(reference, dtype=np.float64)
    n = len(reference)
    free = np.ones(n, dtype=bool)
    free[list(fixed)] = False
    column = np.full(n, -1, dtype=np.int64)
    column[free] = np.arange(int(free.sum()))
    widths = list(np.geomspace(GNC_START, 1.0, steps)) + [1.0, 1.0]
    robust = factors.robust
    a, b = factors.a, factors.b
    solver = SpdSolver()  # each stage's narrowings share one pattern

    # Headings: theta_b - theta_a = z_theta, as corrections to the reference.
    turn_error = wrap(factors.z[:, 2] - (reference[b, 2] - reference[a, 2])) / factors.sigma[:, 2]
    design = _differences(a, b, column, 1.0 / factors.sigma[:, 2], 1, 0)
    weights = np.ones(len(a))
    for width in widths:
        correction = _least_squares(design, turn_error, weights, int(free.sum()), solver)
        squared = (design @ correction - turn_error) ** 2
        weights = np.where(robust, _geman_mcclure(squared, scale, width), 1.0)
    theta = reference[:, 2].copy()
    theta[free] += correction
    turn_kept = ~robust | (weights > 0.5)

    # Positions: R(theta_a)^T (p_b - p_a) = z_xy, whitened by sigma_x and sigma_y.
    c, s = np.cos(theta[a]), np.sin(theta[a])
    along = _differences(a, b, column, c / factors.sigma[:, 0], 2, 0) + \
        _differences(a, b, column, s / factors.sigma[:, 0], 2, 1)
    across = _differences(a, b, column, -s / factors.sigma[:, 1], 2, 0) + \
        _differences(a, b, column, c / factors.sigma[:, 1], 2, 1)
    design = sp.vstack([along, across]).tocsr()
    dx, dy = reference[b, 0] - reference[a, 0], reference[b, 1] - reference[a, 1]
    error = np.concatenate([(factors.z[:, 0] - (c * dx + s * dy)) / factors.sigma[:, 0],
                            (factors.z[:, 1] - (-s * dx + c * dy)) / factors.sigma[:, 1]])
    weights = turn_kept.astype(np.float64)
    for width in widths:
        correction = _least_squares(design, error, np.tile(weights, 2), 2 * int(free.sum()), solver)
        residual = (design @ correction - error).reshape(2, -1)
        squared = np.sum(residual ** 2, axis=0)
        weights = np.where(robust, _geman_mcclure(squared, scale, width), 1.0) * turn_kept
    poses = reference.copy()
    poses[free, :2] += correction.reshape(-1, 2)
    poses[:, 2] = wrap(theta)
    return Guess(poses, (weights > 0.5)[robust])


def headings_in_order(theta: np.ndarray, follows: np.ndarray, turn: np.ndarray, turn_sigma: np.ndarray,
                      a: np.ndarray, b: np.ndarray, z: np.ndarray, z_sigma: float, start_sigma: float,
                      gate: float = 3.0) -> np.ndarray:
    """Headings (N,) walked in picture order: where ``follows[k]``, picture k's
    is picture k-1's plus ``turn[k]`` (standard deviation ``turn_sigma[k]``);
    elsewhere it keeps ``theta[k]``, within ``start_sigma``. Then the matches
    (a, b, z: theta_b - theta_a = z, each within ``z_sigma``) that join picture
    k to one walked before and agree within ``gate`` standard deviations move it
    by their median disagreement, weighed as a Kalman filter weighs it."""
    n = len(theta)
    heading = np.asarray(theta, dtype=np.float64).copy()
    variance = np.full(n, start_sigma ** 2)
    later, earlier = np.maximum(a, b), np.minimum(a, b)
    # Seen from the later picture: its heading should be the earlier one's plus this.
    offset = np.where(b == later, z, -z)
    order = np.argsort(later, kind="stable")
    later, earlier, offset = later[order], earlier[order], offset[order]
    bounds = np.searchsorted(later, np.arange(n + 1))
    for k in range(n):
        if k and follows[k]:
            heading[k] = heading[k - 1] + turn[k]
            variance[k] = variance[k - 1] + turn_sigma[k] ** 2
        low, high = bounds[k], bounds[k + 1]
        if high == low:
            continue
        others = earlier[low:high]
        disagreement = wrap(heading[others] + offset[low:high] - heading[k])
        agreeing = np.abs(disagreement) <= gate * np.sqrt(variance[k] + variance[others] + z_sigma ** 2)
        if not agreeing.any():
            continue
        measured = float(np.median(variance[others][agreeing])) + z_sigma ** 2 / int(agreeing.sum())
        gain = variance[k] / (variance[k] + measured)
        heading[k] += gain * float(np.median(disagreement[agreeing]))
        variance[k] *= 1.0 - gain
    return heading


def _geman_mcclure(squared: np.ndarray, scale: float, width: float) -> np.ndarray:
    """The GNC Geman-McClure weight of whitened squared errors at kernel width ``width``."""
    spread = width * scale * scale
    return (spread / (squared + spread)) ** 2


def _differences(a, b, column, coefficient, per_pose: int, offset: int) -> sp.csr_matrix:
    """Rows ``coefficient * (u_b - u_a)`` over the free poses' unknowns (``per_pose`` each, this ``offset``)."""
    k = len(a)
    rows, cols, values = [], [], []
    for index, sign in ((b, 1.0), (a, -1.0)):
        free = column[index] >= 0
        rows.append(np.flatnonzero(free))
        cols.append(column[index][free] * per_pose + offset)
        values.append(sign * coefficient[free])
    width = int((column >= 0).sum()) * per_pose
    return sp.csr_matrix((np.concatenate(values), (np.concatenate(rows), np.concatenate(cols))), shape=(k, width))


def _least_squares(design: sp.csr_matrix, target: np.ndarray, weights: np.ndarray, unknowns: int,
                   solver: SpdSolver) -> np.ndarray:
    """argmin_x sum weights * (design x - target)^2, a little ridge keeping unconnected unknowns at zero."""
    weighted = design.T.multiply(weights).tocsr()
    normal = (weighted @ design).tocsc() + sp.identity(unknowns, format="csc") * 1e-9
    return solver.solve(normal, weighted @ target)
