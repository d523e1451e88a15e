"""Planar poses and a robust pose-graph relaxation (2-D SLAM's back end).

A pose is ``(x_mm, y_mm, theta_rad)``, theta counter-clockwise from +x, the
dataset's odometry convention. Arrays of poses are ``(N, 3)``.

Every constraint is one kind of factor, ``between(a, b, z, sigma)``: the pose of
``b`` seen from ``a`` should be ``z``, each of its three components with its own
standard deviation. Odometry is such a factor between consecutive pictures; a
place recognition ("these two pictures were taken at the same spot") is one with
``z = 0`` and a larger sigma across the viewing direction than along it: stepping
sideways in front of a wall shifts the view much as turning does, which the
compass takes for a turn, while stepping towards the wall changes the view.

``relax`` is Gauss-Newton on the sparse normal equations with Cauchy weights
(iteratively reweighted least squares), the way GTSAM and g2o solve the same
problem; a false place match far from the others' consensus gets a weight near
zero instead of bending the map. Each step is a sparse Cholesky solve
(``brain.learning.sparse_cholesky``), ordered once per relaxation.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from brain.learning.errors import LearningError
from brain.learning.sparse_cholesky import SpdSolver


def wrap(angle_rad):
    """Angles to [-pi, pi)."""
    return (np.asarray(angle_rad) + np.pi) % (2.0 * np.pi) - np.pi


def compose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a (+) b: pose ``b`` given in ``a``'s frame, expressed in the world frame."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    return np.stack([a[..., 0] + c * b[..., 0] - s * b[..., 1],
                     a[..., 1] + s * b[..., 0] + c * b[..., 1],
                     wrap(a[..., 2] + b[..., 2])], axis=-1)


def inverse(a: np.ndarray) -> np.ndarray:
    a = np.asarray(a, dtype=np.float64)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    return np.stack([-c * a[..., 0] - s * a[..., 1], s * a[..., 0] - c * a[..., 1], wrap(-a[..., 2])], axis=-1)


def relative(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(-a) (+) b: pose ``b`` seen from pose ``a``."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    dx, dy = b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]
    return np.stack([c * dx + s * dy, -s * dx + c * dy, wrap(b[..., 2] - a[..., 2])], axis=-1)


@dataclass
class Factors:
    """``between`` factors in arrays: indices a, b, measurements z (K, 3) and
    standard deviations sigma (K, 3) [mm, mm, rad]."""

    a: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    b: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    z: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    sigma: np.ndarray = field(default_factory=lambda: np.ones((0, 3)))
    robust: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))  # Cauchy-weighted?

    def add(self, a, b, z, sigma, robust: bool) -> None:
        a = np.atleast_1d(np.asarray(a, dtype=np.int64))
        b = np.atleast_1d(np.asarray(b, dtype=np.int64))
        z = np.broadcast_to(np.asarray(z, dtype=np.float64), (len(a), 3))
        sigma = np.broadcast_to(np.asarray(sigma, dtype=np.float64), (len(a), 3))
        if np.any(sigma <= 0):
            raise LearningError("pose-graph factors need positive standard deviations")
        self.a = np.concatenate([self.a, a])
        self.b = np.concatenate([self.b, b])
        self.z = np.concatenate([self.z, z])
        self.sigma = np.concatenate([self.sigma, sigma])
        self.robust = np.concatenate([self.robust, np.full(len(a), robust)])

    def __len__(self) -> int:
        return len(self.a)

    def whitened_errors(self, poses: np.ndarray) -> np.ndarray:
        """(K, 3) errors in standard deviations."""
        error = relative(poses[self.a], poses[self.b]) - self.z
        error[:, 2] = wrap(error[:, 2])
        return error / self.sigma


@dataclass(frozen=True)
class RelaxResult:
    poses: np.ndarray
    iterations: int
    cost_before: float
    cost_after: float
    inlier: np.ndarray  # per robust factor: its Cauchy weight > 0.5 at the end


GAUSS_NEWTON_STEPS = 30  # at most, per relaxation, unless told otherwise


def relax(poses: np.ndarray, factors: Factors, fixed=(0,), cauchy_scale: float = 3.0,
          iterations: int = GAUSS_NEWTON_STEPS, tolerance: float = 1e-4) -> RelaxResult:
    """The poses that best explain every factor, robust ones Cauchy-weighted with
    ``cauchy_scale`` standard deviations; poses in ``fixed`` stay where they are
    (at least one, to pin the frame)."""
    poses = np.array(poses, dtype=np.float64)
    n = len(poses)
    free = np.ones(n, dtype=bool)
    free[list(fixed)] = False
    if free.all():
        raise LearningError("relax needs at least one fixed pose to pin the map's frame")
    column = np.full(n, -1, dtype=np.int64)
    column[free] = np.arange(int(free.sum()))
    if len(factors) == 0 or not free.any():
        return RelaxResult(poses, 0, 0.0, 0.0, np.ones(int(factors.robust.sum()), dtype=bool))

    def cost(p: np.ndarray) -> tuple[float, np.ndarray]:
        e = factors.whitened_errors(p)
        squared = np.sum(e ** 2, axis=1)
        weights = np.ones(len(e))
        r = factors.robust
        weights[r] = 1.0 / (1.0 + squared[r] / cauchy_scale ** 2)
        rho = squared.copy()
        rho[r] = cauchy_scale ** 2 * np.log1p(squared[r] / cauchy_scale ** 2)
        return float(rho.sum()), weights

    before, weights = cost(poses)
    current = before
    done = 0
    solver = SpdSolver()
    for done in range(1, iterations + 1):
        J, e = _jacobian(poses, factors, column)
        w = np.repeat(weights, 3)
        JtW = J.T.multiply(w).tocsr()
        H = (JtW @ J).tocsc()
        g = JtW @ e.ravel()
        H = H + sp.identity(H.shape[0], format="csc") * 1e-9
        step = solver.solve(H, -g)
        candidate = poses.copy()
        scale = 1.0
        accepted = False
        for _ in range(8):  # backtracking: a full Gauss-Newton step can overshoot with robust weights
            candidate[free] = poses[free] + scale * step.reshape(-1, 3)
            candidate[:, 2] = wrap(candidate[:, 2])
            trial, trial_weights = cost(candidate)
            if trial <= current:
                accepted = True
                break
            scale *= 0.5
        if not accepted:
            break
        improvement = (current - trial) / max(current, 1e-12)
        poses, current, weights = candidate, trial, trial_weights
        if improvement < tolerance:
            break
    return RelaxResult(poses, done, before, current, weights[factors.robust] > 0.5)


def _jacobian(poses: np.ndarray, factors: Factors, column: np.ndarray) -> tuple[sp.csr_matrix, np.ndarray]:
    """Whitened errors (K, 3) and their sparse Jacobian over the free poses."""
    a, b = factors.a, factors.b
    pa, pb = poses[a], poses[b]
    c, s = np.cos(pa[:, 2]), np.sin(pa[:, 2])
    dx, dy = pb[:, 0] - pa[:, 0], pb[:, 1] - pa[:, 1]
    rx, ry = c * dx + s * dy, -s * dx + c * dy
    e = factors.whitened_errors(poses)
    k = len(a)
    zero, one = np.zeros(k), np.ones(k)
    # d(rx, ry, rtheta) / d(xa, ya, ta) and / d(xb, yb, tb), rows x columns per factor
    da = np.stack([np.stack([-c, -s, ry], 1), np.stack([s, -c, -rx], 1), np.stack([zero, zero, -one], 1)], 1)
    db = np.stack([np.stack([c, s, zero], 1), np.stack([-s, c, zero], 1), np.stack([zero, zero, one], 1)], 1)
    da /= factors.sigma[:, :, None]
    db /= factors.sigma[:, :, None]
    rows, cols, values = [], [], []
    row_index = (np.arange(k) * 3)[:, None, None] + np.arange(3)[None, :, None]
    for index, block in ((a, da), (b, db)):
        free = column[index] >= 0
        col_index = (column[index] * 3)[:, None, None] + np.arange(3)[None, None, :]
        r = np.broadcast_to(row_index, block.shape)[free]
        q = np.broadcast_to(col_index, block.shape)[free]
        rows.append(r.ravel())
        cols.append(q.ravel())
        values.append(block[free].ravel())
    n_free = int((column >= 0).sum()) * 3
    J = sp.csr_matrix((np.concatenate(values), (np.concatenate(rows), np.concatenate(cols))), shape=(3 * k, n_free))
    return J, e
