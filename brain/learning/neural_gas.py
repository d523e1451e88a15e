"""Batch neural gas: vector quantization that avoids K-means' dead units and poor
local minima (thesis 3.6.2 and 4.3; Martinetz & Schulten 1991; the batch form of
Cottrell, Hammer, Hasenfuss & Villmann 2006).

Every epoch ranks, for every point x_i, all centres by distance (rank 0 = nearest)
and moves every centre to the mean of all points weighted by
``h = exp(-rank / lambda)``::

    m_j = sum_i h(rank_ij) x_i / sum_i h(rank_ij)

The neighbourhood range ``lambda`` starts at k / 2 (the thesis' choice), so early on
every centre feels every point and the centres spread over the data as a whole, and
shrinks geometrically to a small final value, where only the winner counts and the
step is a K-means step. Centres start at k distinct data points.

Dead-unit fix (not in the thesis; ``relocate_dead_units``). On data with many
well-separated modes, two centres that reach the same mode both settle on its mean
(its points rank them 0 and 1 in turn), so by the end one of them is the winner of
no point while some other mode has no centre of its own. ``scripts/bench_clustering.py``
found 45 of 300 such dead units on its ``isotropic`` mixture and 23 on ``places``,
which left the error 7-25 % above scikit-learn's KMeans; more or slower annealing
epochs made it worse, not better. So after the annealing each dead unit moves to the
worst-fitted point of a different cluster, taken in order of the clusters' summed
squared error (the merged modes), and batch K-means runs until no point changes
cluster; this repeats while a round leaves dead units. Then a few rounds move the
5 % least useful centres (those whose removal costs least, Fritzke's utility) onto
the worst clusters and re-run batch K-means, each kept only if the error falls
(``relocate_useless_units``). Last, K-means' online refinement
(``kmeans.online_refinement``) runs, as in the thesis' K-means recipe, so the result
is a K-means fixed point without empty clusters that no single-point move improves.
With this finish the error is 0.5-1.5 % below KMeans' on ``places`` and 5-8 %
below on ``isotropic``, at 1.1-1.6 times its time.

Speed (``scripts/bench_clustering.py``: on 10 000 and 50 000 x 168 vectors into 300
centres, one epoch costs 1.8 to 3.4 float32 BLAS distance computations of the same
size, 2.3 to 2.8 on average over the 30-epoch schedule; the epochs that weight all
ranks, lambda > k / 9, are the dearest):

* Points go through in chunks of ``chunk_rows`` so the distance block stays in cache.
* Ranking sorts one int32 key per (point, centre): the bit pattern of the
  non-negative float32 squared distance (which orders like the distance) with its
  lowest ceil(log2 k) bits replaced by the centre's index. One SIMD sort of plain
  integers then yields the centres in rank order, about 4 times cheaper than
  ``argsort``. Two centres whose distances agree to a relative 2**(ceil(log2 k)-23)
  (6e-5 for k <= 512) are ranked by index; for k > 1024 the key is an int64 with
  the full float32 distance, so the ranks are exact.
* Ranks whose weight is below ``cutoff`` (1e-4) are dropped: only the nearest
  ``m = lambda * ln(1 / cutoff) + 1`` centres of each point get a weight. While m is
  small the weighted sums are a sparse (points x centres) matrix times the chunk;
  otherwise a dense weight block and one BLAS product.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sparse

from brain.learning.errors import LearningError
from brain.learning.kmeans import (
    as_feature_matrix,
    check_cluster_count,
    INITIALISATIONS,
    distinct_points,
    kmeans_plus_plus,
    lloyd_iterations,
    nearest_centres,
    online_refinement,
    quantization_error,
    squared_distances,
    squared_norms,
)

CHUNK_ROWS = 1024  # points per block: 1024 x 300 keys = 1.2 MB
SPARSE_MAX_NEIGHBOURS = 24  # up to this many weighted centres per point, sparse sums win
_PACKED32_MAX_CENTRES = 1024
_SMALLEST_ROW_MAX = 1e-28  # keeps the per-row key scale (<= 2**32 / this) a finite float32


@dataclass(frozen=True)
class NeuralGasResult:
    centres: np.ndarray  # (k, D) float32
    labels: np.ndarray  # (N,) int64: index of each point's nearest centre
    error: float  # quantization error: mean squared distance of a point to its centre
    epochs: int = 0
    kmeans_iterations: int = 0  # batch K-means iterations after the annealing
    relocated_units: int = 0  # dead units moved by the dead-unit fix
    kept_swaps: int = 0  # rounds of useless-unit moves that lowered the error


def lambda_schedule(lambda_start: float, lambda_end: float, epochs: int) -> np.ndarray:
    """Neighbourhood ranges per epoch, falling geometrically from start to end."""
    if epochs == 1:
        return np.array([lambda_end])
    return lambda_start * (lambda_end / lambda_start) ** (np.arange(epochs) / (epochs - 1))


def neighbour_count(lambda_: float, k: int, cutoff: float) -> int:
    """How many nearest centres get a weight exp(-rank / lambda) of at least ``cutoff``."""
    return int(min(k, math.floor(lambda_ * math.log(1.0 / cutoff)) + 1))


def neural_gas_epoch(
    X: np.ndarray,
    centres: np.ndarray,
    lambda_: float,
    cutoff: float = 1e-4,
    chunk_rows: int = CHUNK_ROWS,
    x_norms: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """One batch neural gas step: the rank-weighted means of ``X`` (N, D) float32
    for ``centres`` (k, D). Returns the new centres (k, D) float32 and each
    centre's total weight (k,); a centre with no weight keeps its place."""
    k = centres.shape[0]
    centres = np.asarray(centres, dtype=np.float32)
    xx = squared_norms(X) if x_norms is None else x_norms
    cc = squared_norms(centres)
    minus_2c = -2.0 * centres
    m = neighbour_count(lambda_, k, cutoff)
    weights = np.exp(-np.arange(m, dtype=np.float64) / lambda_).astype(np.float32)
    index_bits = max(1, math.ceil(math.log2(k)))
    packed32 = k <= _PACKED32_MAX_CENTRES
    key_type = np.uint32 if packed32 else np.int64
    centre_index = np.arange(k, dtype=key_type)
    index_mask = key_type((1 << index_bits) - 1) if packed32 else np.int64(0xFFFFFFFF)
    distance_levels = 0.999 * 2.0 ** (32 - index_bits)  # headroom against rounding up
    row_starts = np.arange(0, chunk_rows * m + 1, m, dtype=np.int32)
    flat_weights = np.tile(weights, chunk_rows)
    sums = np.zeros((k, X.shape[1]), dtype=np.float64)
    totals = np.zeros(k, dtype=np.float64)
    rows = min(chunk_rows, X.shape[0])
    block = np.empty((rows, k), dtype=np.float32)
    key_block = np.empty((rows, k), dtype=key_type)
    dense = np.zeros((rows, k), dtype=np.float32) if m > SPARSE_MAX_NEIGHBOURS else None
    for start in range(0, X.shape[0], chunk_rows):
        chunk = X[start : start + chunk_rows]
        n = chunk.shape[0]
        g = block[:n]
        np.matmul(chunk, minus_2c.T, out=g)
        g += cc
        g += xx[start : start + n, None]
        np.maximum(g, 0.0, out=g)
        keys = key_block[:n]
        if packed32:
            scale = distance_levels / np.maximum(g.max(axis=1), _SMALLEST_ROW_MAX)
            np.multiply(g, scale.astype(np.float32)[:, None], out=keys, casting="unsafe")
            keys <<= key_type(index_bits)
        else:
            keys[:] = g.view(np.int32)
            keys <<= 32
        keys |= centre_index
        keys.sort(axis=1)
        ranked = (keys[:, :m] & index_mask).astype(np.int32)
        weight_matrix = sparse.csr_matrix(
            (flat_weights[: n * m], ranked.ravel(), row_starts[: n + 1]), shape=(n, k)
        )
        if dense is None:
            sums += weight_matrix.T @ chunk
            totals += np.asarray(weight_matrix.sum(axis=0)).ravel()
        else:
            h = weight_matrix.toarray(out=dense[:n])
            sums += h.T @ chunk
            totals += h.sum(axis=0)
    new_centres = centres.astype(np.float64)
    alive = totals > 0
    new_centres[alive] = sums[alive] / totals[alive, None]
    return new_centres.astype(np.float32), totals


def worst_point_of_each_cluster(labels: np.ndarray, nearest_sq: np.ndarray, k: int) -> np.ndarray:
    """(k,) index of each cluster's worst-fitted point (its largest squared
    distance to its centre); entries of empty clusters are undefined."""
    worst_first = np.argsort(-nearest_sq, kind="stable")
    clusters, first = np.unique(labels[worst_first], return_index=True)
    worst_point = np.empty(k, dtype=np.int64)
    worst_point[clusters] = worst_first[first]
    return worst_point


def relocate_dead_units(
    X: np.ndarray, centres: np.ndarray, labels: np.ndarray, nearest_sq: np.ndarray
) -> tuple[np.ndarray, int]:
    """Move every centre that is no point's nearest (``labels`` (N,), with the
    points' squared distances ``nearest_sq`` to it) onto the worst-fitted point of
    a different cluster, the clusters with the largest summed squared error first.
    Only clusters of two or more points give one away. Returns the new centres
    (a copy) and how many moved."""
    k = centres.shape[0]
    wins = np.bincount(labels, minlength=k)
    dead = np.flatnonzero(wins == 0)
    cluster_error = np.bincount(labels, weights=nearest_sq.astype(np.float64), minlength=k)
    cluster_error[wins < 2] = -np.inf
    givers = np.argsort(-cluster_error, kind="stable")[: min(dead.size, int((wins >= 2).sum()))]
    if givers.size == 0:
        return centres, 0
    worst_point = worst_point_of_each_cluster(labels, nearest_sq, k)
    moved = np.array(centres, copy=True)
    moved[dead[: givers.size]] = X[worst_point[givers]]
    return moved, int(givers.size)


def two_nearest(
    X: np.ndarray, centres: np.ndarray, x_norms: np.ndarray, chunk_rows: int = CHUNK_ROWS
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each point's nearest centre (N,) int64 and its squared distances to the
    nearest and to the second-nearest centre (N,) float32, one chunk at a time."""
    n = X.shape[0]
    labels = np.empty(n, dtype=np.int64)
    first = np.empty(n, dtype=np.float32)
    second = np.empty(n, dtype=np.float32)
    for start in range(0, n, chunk_rows):
        stop = min(start + chunk_rows, n)
        d = squared_distances(X[start:stop], centres, x_norms=x_norms[start:stop])
        pair = np.argpartition(d, 1, axis=1)[:, :2]
        rows = np.arange(stop - start)
        a, b = d[rows, pair[:, 0]], d[rows, pair[:, 1]]
        swapped = a > b
        labels[start:stop] = np.where(swapped, pair[:, 1], pair[:, 0])
        first[start:stop] = np.minimum(a, b)
        second[start:stop] = np.maximum(a, b)
    return labels, first, second


def relocate_useless_units(
    X: np.ndarray, centres: np.ndarray, x_norms: np.ndarray, count: int
) -> np.ndarray:
    """Move the ``count`` centres whose removal would raise the squared error least
    (their utility: the summed extra distance of their points to their second
    nearest centre) onto the worst-fitted points of the ``count`` clusters with the
    largest summed squared error. Returns the new centres (a copy)."""
    k = centres.shape[0]
    labels, nearest_sq, second_sq = two_nearest(X, centres, x_norms)
    wins = np.bincount(labels, minlength=k)
    utility = np.bincount(labels, weights=(second_sq - nearest_sq).astype(np.float64), minlength=k)
    donors = np.argsort(utility, kind="stable")[:count]
    cluster_error = np.bincount(labels, weights=nearest_sq.astype(np.float64), minlength=k)
    cluster_error[donors] = -np.inf
    cluster_error[wins < 2] = -np.inf
    givers = np.argsort(-cluster_error, kind="stable")[:count]
    givers = givers[np.isfinite(cluster_error[givers])]
    worst_point = worst_point_of_each_cluster(labels, nearest_sq, k)
    moved = np.array(centres, copy=True)
    moved[donors[: givers.size]] = X[worst_point[givers]]
    return moved


def fit_neural_gas(
    X: np.ndarray,
    k: int,
    seed: int,
    epochs: int = 30,
    lambda_start: float | None = None,
    lambda_end: float = 0.01,
    cutoff: float = 1e-4,
    kmeans_iterations: int = 100,
    init: str = "points",
    online_epochs: int = 20,
    dead_unit_rounds: int = 10,
    swap_rounds: int = 3,
    swap_fraction: float = 0.05,
) -> NeuralGasResult:
    """Cluster the rows of ``X`` (N, D) into ``k`` clusters with batch neural gas.

    ``lambda_start`` defaults to k / 2; ``epochs`` annealing epochs take lambda down
    to ``lambda_end``; then at most ``kmeans_iterations`` batch K-means iterations
    (0 = none), each run preceded by the dead-unit fix, for at most
    ``dead_unit_rounds`` rounds while dead units remain (0 = no fix; the module
    docstring says why it is there). Then ``swap_rounds`` rounds each try moving
    the ``swap_fraction`` * k least useful centres to the worst clusters
    (``relocate_useless_units``) followed by batch K-means, kept only when the
    error falls. ``init``: "points" (the thesis: k distinct
    random data points) or "k-means++" seeds; k-means++ seeds are only kept by a
    small ``lambda_start`` (1 to 2), a large one first pulls every centre to the
    middle of the data. ``online_epochs`` > 0 (default 20, as ``fit_kmeans``)
    finishes with K-means' online refinement (single-point moves that lower the
    squared error, ``kmeans.online_refinement``).
    The same seed and data give the same result."""
    X = as_feature_matrix(X)
    k = check_cluster_count(k, X.shape[0])
    if isinstance(epochs, bool) or not isinstance(epochs, (int, np.integer)) or epochs < 1:
        raise LearningError(f"neural gas needs a whole number of epochs >= 1, not {epochs!r}")
    start = k / 2.0 if lambda_start is None else float(lambda_start)
    if not (start > 0 and lambda_end > 0 and lambda_end <= start):
        raise LearningError(
            f"neural gas needs lambda_start >= lambda_end > 0, not {start!r} and {lambda_end!r}"
        )
    if init not in INITIALISATIONS:
        raise LearningError(f"neural gas initialisation must be one of {', '.join(INITIALISATIONS)}, not {init!r}")
    for name, count in (("kmeans_iterations", kmeans_iterations), ("online_epochs", online_epochs),
                        ("dead_unit_rounds", dead_unit_rounds)):
        if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 0:
            raise LearningError(f"neural gas needs {name} to be a whole number >= 0, not {count!r}")
    if not 0 < swap_fraction <= 1:
        raise LearningError(f"neural gas swap_fraction must lie in (0, 1], not {swap_fraction!r}")
    if not 0 < cutoff < 1:
        raise LearningError(f"neural gas weight cutoff must lie between 0 and 1, not {cutoff!r}")
    rng = np.random.default_rng(seed)
    xx = squared_norms(X)
    seeds = distinct_points(X, k, rng) if init == "points" else kmeans_plus_plus(X, k, rng, x_norms=xx)
    centres = X[seeds]
    for lambda_ in lambda_schedule(start, float(lambda_end), int(epochs)):
        centres, _ = neural_gas_epoch(X, centres, float(lambda_), cutoff=cutoff, x_norms=xx)
    iterations = 0
    relocated = 0
    swaps = 0
    labels, nearest_sq = nearest_centres(X, centres, x_norms=xx)
    for _ in range(dead_unit_rounds if kmeans_iterations > 0 else 0):
        centres, moved = relocate_dead_units(X, centres, labels, nearest_sq)
        if moved == 0:
            break
        relocated += moved
        refined, _, run = lloyd_iterations(X, centres, kmeans_iterations, x_norms=xx)
        iterations += run
        centres = refined.astype(np.float32)
        labels, nearest_sq = nearest_centres(X, centres, x_norms=xx)
    if kmeans_iterations > 0 or online_epochs > 0:
        means, mean_labels, run = lloyd_iterations(X, centres, kmeans_iterations, x_norms=xx)
        iterations += run
        error = quantization_error(X, means.astype(np.float32), mean_labels)
        swap_count = max(1, int(swap_fraction * k))
        for _ in range(swap_rounds if kmeans_iterations > 0 and k > 2 else 0):
            moved = relocate_useless_units(X, means.astype(np.float32), xx, swap_count)
            tried, tried_labels, run = lloyd_iterations(X, moved, kmeans_iterations, x_norms=xx)
            iterations += run
            tried_error = quantization_error(X, tried.astype(np.float32), tried_labels)
            if tried_error < error:
                means, mean_labels, error = tried, tried_labels, tried_error
                swaps += 1
            else:
                swap_count = max(1, swap_count // 2)
        if online_epochs > 0:
            means, _, _ = online_refinement(X, means, mean_labels, online_epochs, rng, x_norms=xx)
        centres = means.astype(np.float32)
        labels, _ = nearest_centres(X, centres, x_norms=xx)
    return NeuralGasResult(
        centres=centres,
        labels=labels,
        error=quantization_error(X, centres, labels),
        epochs=int(epochs),
        kmeans_iterations=iterations,
        relocated_units=relocated,
        kept_swaps=swaps,
    )
