"""K-means vector quantization of feature vectors into places (thesis 3.6.1 and 4.3).

The thesis' recipe (its MATLAB program): centres start at k randomly chosen data
points, batch (Lloyd) iterations run until no point changes its cluster, then an
online pass refines the same partition "until clusters are stable or a maximum
number of iterations has passed".

* Batch step: every point goes to its nearest centre, every centre becomes the mean
  of its points. A cluster left empty is re-seeded with the worst-fitted point (the
  point farthest from its own centre) of a cluster that can spare one, so no centre
  is ever a dead unit.
* Online step (MacQueen's incremental means): points are visited one at a time in
  a seeded order; a point moves from its cluster a (n_a points) to cluster b when
  that lowers the total squared error, i.e. when
  ``n_b / (n_b + 1) * |x - m_b|^2 < n_a / (n_a - 1) * |x - m_a|^2``, and both means
  are updated at once. Lloyd's fixed point can still be improved this way: the mean
  moves with the point, which the batch step ignores.

Distances use the BLAS identity |x - m|^2 = |x|^2 - 2 x.m + |m|^2 in float32,
``chunk_rows`` points at a time, so a 50 000 x 300 problem never holds more than
one chunk of the distance matrix. ``squared_distances``, ``nearest_centres`` and
``lloyd_iterations`` are shared with the neural gas and the state quantizer.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sparse

from brain.learning.errors import LearningError

CHUNK_ROWS = 2048  # points per distance block: 2048 x 300 float32 = 2.4 MB
INITIALISATIONS = ("points", "k-means++")


@dataclass(frozen=True)
class KMeansResult:
    centres: np.ndarray  # (k, D) float32
    labels: np.ndarray  # (N,) int64: index of each point's nearest centre
    error: float  # quantization error: mean squared distance of a point to its centre
    batch_iterations: int = 0
    online_moves: int = 0  # points moved by the online refinement


def as_feature_matrix(X: np.ndarray, what: str = "feature vectors") -> np.ndarray:
    """``X`` as a C-contiguous float32 (N, D) array, or a LearningError saying why not."""
    array = np.asarray(X)
    if array.ndim != 2 or array.shape[0] == 0 or array.shape[1] == 0:
        raise LearningError(f"{what} must be a non-empty 2-D array (points x dimensions), not shape {array.shape}")
    if not np.issubdtype(array.dtype, np.number) or np.iscomplexobj(array):
        raise LearningError(f"{what} must be real numbers, not {array.dtype}")
    array = np.ascontiguousarray(array, dtype=np.float32)
    if not np.isfinite(array).all():
        raise LearningError(f"{what} contain NaN or infinite values; re-extract the features")
    return array


def check_cluster_count(k: int, n_points: int) -> int:
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 1:
        raise LearningError(f"number of clusters must be a whole number >= 1, not {k!r}")
    if k > n_points:
        raise LearningError(f"cannot make {k} clusters from {n_points} vectors; use at most {n_points} clusters")
    return int(k)


def squared_norms(X: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", X, X)


def squared_distances(
    X: np.ndarray, centres: np.ndarray, chunk_rows: int = CHUNK_ROWS, x_norms: np.ndarray | None = None
) -> np.ndarray:
    """(N, k) float32 squared Euclidean distances, clipped at 0 against rounding."""
    X = np.asarray(X, dtype=np.float32)
    centres = np.asarray(centres, dtype=np.float32)
    xx = squared_norms(X) if x_norms is None else x_norms
    cc = squared_norms(centres)
    minus_2c = -2.0 * centres
    out = np.empty((X.shape[0], centres.shape[0]), dtype=np.float32)
    for start in range(0, X.shape[0], chunk_rows):
        block = out[start : start + chunk_rows]
        np.matmul(X[start : start + chunk_rows], minus_2c.T, out=block)
        block += cc
        block += xx[start : start + chunk_rows, None]
        np.maximum(block, 0.0, out=block)
    return out


def nearest_centres(
    X: np.ndarray, centres: np.ndarray, chunk_rows: int = CHUNK_ROWS, x_norms: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Each point's nearest centre and its squared distance, one chunk at a time."""
    X = np.asarray(X, dtype=np.float32)
    centres = np.asarray(centres, dtype=np.float32)
    xx = squared_norms(X) if x_norms is None else x_norms
    cc = squared_norms(centres)
    minus_2c = -2.0 * centres
    labels = np.empty(X.shape[0], dtype=np.int64)
    nearest_sq = np.empty(X.shape[0], dtype=np.float32)
    rows = min(chunk_rows, X.shape[0])
    block = np.empty((rows, centres.shape[0]), dtype=np.float32)
    for start in range(0, X.shape[0], chunk_rows):
        chunk = X[start : start + chunk_rows]
        g = block[: chunk.shape[0]]
        np.matmul(chunk, minus_2c.T, out=g)
        g += cc
        best = np.argmin(g, axis=1)
        labels[start : start + chunk.shape[0]] = best
        nearest_sq[start : start + chunk.shape[0]] = g[np.arange(chunk.shape[0]), best]
    nearest_sq += xx
    np.maximum(nearest_sq, 0.0, out=nearest_sq)
    return labels, nearest_sq


def quantization_error(X: np.ndarray, centres: np.ndarray, labels: np.ndarray | None = None) -> float:
    """Mean squared distance of each point to its centre (its nearest one unless
    ``labels`` are given), summed in float64 from the differences themselves so it
    is exact enough to compare two clusterings of the same data."""
    X = np.asarray(X, dtype=np.float32)
    centres = np.asarray(centres, dtype=np.float32)
    if labels is None:
        labels, _ = nearest_centres(X, centres)
    total = 0.0
    for start in range(0, X.shape[0], CHUNK_ROWS):
        diff = X[start : start + CHUNK_ROWS].astype(np.float64) - centres[labels[start : start + CHUNK_ROWS]]
        total += float(np.einsum("ij,ij->", diff, diff))
    return total / X.shape[0]


def distinct_points(X: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of k randomly chosen data points that are pairwise different, so no
    two centres start on top of each other."""
    order = rng.permutation(X.shape[0])
    chosen: list[int] = []
    seen: set[bytes] = set()
    for start in range(0, order.size, max(2 * k, 256)):
        for index in order[start : start + max(2 * k, 256)]:
            key = X[index].tobytes()
            if key not in seen:
                seen.add(key)
                chosen.append(int(index))
                if len(chosen) == k:
                    return np.asarray(chosen, dtype=np.int64)
    raise LearningError(
        f"only {len(chosen)} of the {X.shape[0]} vectors differ from each other, fewer than the "
        f"{k} clusters asked for; use fewer clusters or more pictures"
    )


def kmeans_plus_plus(X: np.ndarray, k: int, rng: np.random.Generator, x_norms: np.ndarray | None = None) -> np.ndarray:
    """Indices of k seeds drawn by k-means++ (Arthur & Vassilvitskii 2007): each new
    seed is drawn with probability proportional to its squared distance to the
    nearest seed so far; of 2 + ln k such candidates the one that lowers the total
    squared distance most is kept."""
    xx = squared_norms(X) if x_norms is None else x_norms
    trials = 2 + int(np.log(k))
    first = int(rng.integers(X.shape[0]))
    chosen = [first]
    closest = squared_distances(X, X[first : first + 1], x_norms=xx)[:, 0].astype(np.float64)
    for _ in range(1, k):
        total = closest.sum()
        if total <= 0.0:
            break
        candidates = np.searchsorted(np.cumsum(closest), rng.random(trials) * total)
        candidates = np.minimum(candidates, X.shape[0] - 1)
        to_candidates = squared_distances(X, X[candidates], x_norms=xx).astype(np.float64)
        np.minimum(to_candidates, closest[:, None], out=to_candidates)
        best = int(np.argmin(to_candidates.sum(axis=0)))
        chosen.append(int(candidates[best]))
        closest = to_candidates[:, best]
    if len(chosen) < k:
        raise LearningError(
            f"only {len(chosen)} of the {X.shape[0]} vectors differ from each other, fewer than the "
            f"{k} clusters asked for; use fewer clusters or more pictures"
        )
    return np.asarray(chosen, dtype=np.int64)


def cluster_sums(X: np.ndarray, labels: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-cluster sums of the points (k, D) float64 and point counts (k,)."""
    counts = np.bincount(labels, minlength=k)
    one_hot = sparse.csr_matrix(
        (np.ones(labels.size, dtype=np.float32), (labels, np.arange(labels.size))), shape=(k, labels.size)
    )
    return np.asarray(one_hot @ X, dtype=np.float64), counts


def reseed_empty_clusters(labels: np.ndarray, nearest_sq: np.ndarray, counts: np.ndarray) -> int:
    """Give every empty cluster the worst-fitted point of a cluster with more than
    one point (in place); return how many clusters were re-seeded."""
    empty = np.flatnonzero(counts == 0)
    if empty.size == 0:
        return 0
    worst_first = np.argsort(nearest_sq, kind="stable")[::-1]
    position = 0
    for cluster in empty:
        while counts[labels[worst_first[position]]] <= 1:
            position += 1
        point = worst_first[position]
        counts[labels[point]] -= 1
        labels[point] = cluster
        counts[cluster] = 1
        nearest_sq[point] = 0.0
        position += 1
    return int(empty.size)


def cluster_means(
    X: np.ndarray, labels: np.ndarray, nearest_sq: np.ndarray, k: int
) -> tuple[np.ndarray, np.ndarray]:
    """Means (k, D) float64 of the clusters in ``labels``, after re-seeding empty
    clusters (``labels`` and ``nearest_sq`` are updated in place)."""
    reseed_empty_clusters(labels, nearest_sq, np.bincount(labels, minlength=k))
    sums, counts = cluster_sums(X, labels, k)
    return sums / counts[:, None], labels


def lloyd_iterations(
    X: np.ndarray, centres: np.ndarray, max_iter: int, x_norms: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, int]:
    """Batch K-means from ``centres`` until no point changes cluster (or
    ``max_iter``); empty clusters are re-seeded. Returns float64 centres that are
    the means of the returned labels, and the number of iterations run."""
    k = centres.shape[0]
    xx = squared_norms(X) if x_norms is None else x_norms
    labels, nearest_sq = nearest_centres(X, centres, x_norms=xx)
    iterations = 0
    while True:
        centres, labels = cluster_means(X, labels, nearest_sq, k)
        if iterations == max_iter:
            break
        iterations += 1
        new_labels, nearest_sq = nearest_centres(X, centres, x_norms=xx)
        if np.array_equal(new_labels, labels):
            break
        labels = new_labels
    return centres, labels, iterations


def online_refinement(
    X: np.ndarray,
    centres: np.ndarray,
    labels: np.ndarray,
    epochs: int,
    rng: np.random.Generator,
    x_norms: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, int]:
    """MacQueen incremental-mean moves of single points that lower the total squared
    error, epoch after epoch until none is left (or ``epochs``). ``centres`` must be
    the means of ``labels``. Returns centres, labels and the number of moves.

    Each epoch first screens all points at once with float32 BLAS distances (a
    point is a candidate when moving could pay off, with slack for rounding), then
    re-checks the candidates one by one in float64 against the current means."""
    k = centres.shape[0]
    xx = squared_norms(X) if x_norms is None else x_norms
    centres = np.array(centres, dtype=np.float64)
    labels = labels.copy()
    counts = np.bincount(labels, minlength=k).astype(np.float64)
    moves = 0
    for _ in range(epochs):
        candidates = _move_candidates(X, centres, labels, counts, xx)
        moved = 0
        for point in candidates[rng.permutation(candidates.size)]:
            source = labels[point]
            if counts[source] <= 1:
                continue
            x = X[point].astype(np.float64)
            diff = centres - x
            sq = np.einsum("ij,ij->i", diff, diff)
            leave = sq[source] * counts[source] / (counts[source] - 1)
            join = sq * counts / (counts + 1)
            join[source] = np.inf
            target = int(np.argmin(join))
            if join[target] >= leave * (1.0 - 1e-9):
                continue
            centres[source] = (centres[source] * counts[source] - x) / (counts[source] - 1)
            centres[target] = (centres[target] * counts[target] + x) / (counts[target] + 1)
            counts[source] -= 1
            counts[target] += 1
            labels[point] = target
            moved += 1
        moves += moved
        if moved == 0:
            break
    return centres, labels, moves


def _move_candidates(
    X: np.ndarray, centres: np.ndarray, labels: np.ndarray, counts: np.ndarray, xx: np.ndarray
) -> np.ndarray:
    found = []
    join_factor = (counts / (counts + 1)).astype(np.float32)
    can_leave = counts > 1
    leave_factor = np.where(can_leave, counts / np.maximum(counts - 1, 1), 0.0).astype(np.float32)
    centres32 = centres.astype(np.float32)
    cc = squared_norms(centres32)
    for start in range(0, X.shape[0], CHUNK_ROWS):
        stop = min(start + CHUNK_ROWS, X.shape[0])
        d = squared_distances(X[start:stop], centres32, x_norms=xx[start:stop])
        own = labels[start:stop]
        rows = np.arange(stop - start)
        leave = d[rows, own] * leave_factor[own]
        d *= join_factor
        d[rows, own] = np.inf
        slack = 1e-5 * (xx[start:stop] + cc[own])
        movable = can_leave[own] & (d.min(axis=1) < leave + slack)
        found.append(start + np.flatnonzero(movable))
    return np.concatenate(found)


def fit_kmeans(
    X: np.ndarray,
    k: int,
    seed: int,
    max_iter: int = 300,
    online_epochs: int = 20,
    init: str = "points",
) -> KMeansResult:
    """Cluster the rows of ``X`` (N, D) into ``k`` clusters.

    ``init``: "points" (the thesis: k distinct random data points) or "k-means++".
    ``max_iter`` bounds the batch iterations, ``online_epochs`` the online passes
    (0 = batch only). The same seed and data give the same result."""
    X = as_feature_matrix(X)
    k = check_cluster_count(k, X.shape[0])
    if init not in INITIALISATIONS:
        raise LearningError(f"K-means initialisation must be one of {', '.join(INITIALISATIONS)}, not {init!r}")
    if max_iter < 1 or online_epochs < 0:
        raise LearningError(f"K-means needs max_iter >= 1 and online_epochs >= 0, not {max_iter} and {online_epochs}")
    rng = np.random.default_rng(seed)
    xx = squared_norms(X)
    seeds = distinct_points(X, k, rng) if init == "points" else kmeans_plus_plus(X, k, rng, x_norms=xx)
    centres, labels, iterations = lloyd_iterations(X, X[seeds], max_iter, x_norms=xx)
    centres, labels, moves = online_refinement(X, centres, labels, online_epochs, rng, x_norms=xx)
    centres32 = centres.astype(np.float32)
    labels, _ = nearest_centres(X, centres32, x_norms=xx)
    return KMeansResult(
        centres=centres32,
        labels=labels,
        error=quantization_error(X, centres32, labels),
        batch_iterations=iterations,
        online_moves=moves,
    )
