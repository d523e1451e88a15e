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
step is a K-means step. Centres start at k distinct data points; after the last
epoch, batch K-means iterations run until no point changes cluster, so the result
is a K-means fixed point without empty clusters.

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
    online_epochs: int = 0,
) -> NeuralGasResult:
    """Cluster the rows of ``X`` (N, D) into ``k`` clusters with batch neural gas.

    ``lambda_start`` defaults to k / 2; ``epochs`` annealing epochs take lambda down
    to ``lambda_end``; then at most ``kmeans_iterations`` batch K-means iterations
    (0 = none). ``init``: "points" (the thesis: k distinct random data points) or
    "k-means++" seeds; k-means++ seeds are only kept by a small ``lambda_start``
    (1 to 2), a large one first pulls every centre to the middle of the data.
    ``online_epochs`` > 0 finishes with K-means' online refinement (single-point
    moves that lower the squared error, ``kmeans.online_refinement``).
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
    if not 0 < cutoff < 1:
        raise LearningError(f"neural gas weight cutoff must lie between 0 and 1, not {cutoff!r}")
    rng = np.random.default_rng(seed)
    xx = squared_norms(X)
    seeds = distinct_points(X, k, rng) if init == "points" else kmeans_plus_plus(X, k, rng, x_norms=xx)
    centres = X[seeds]
    for lambda_ in lambda_schedule(start, float(lambda_end), int(epochs)):
        centres, _ = neural_gas_epoch(X, centres, float(lambda_), cutoff=cutoff, x_norms=xx)
    iterations = 0
    if kmeans_iterations > 0 or online_epochs > 0:
        refined, refined_labels, iterations = lloyd_iterations(X, centres, kmeans_iterations, x_norms=xx)
        if online_epochs > 0:
            refined, _, _ = online_refinement(X, refined, refined_labels, online_epochs, rng, x_norms=xx)
        centres = refined.astype(np.float32)
    labels, _ = nearest_centres(X, centres, x_norms=xx)
    return NeuralGasResult(
        centres=centres,
        labels=labels,
        error=quantization_error(X, centres, labels),
        epochs=int(epochs),
        kmeans_iterations=iterations,
    )
