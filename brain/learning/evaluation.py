"""How well states match hand-labelled places (thesis 5.3, tables 2 and 3).

The quantization error says how tightly clusters fit the vectors, not whether
pictures of one place share a state. The thesis therefore labels pictures by place
and scores a clustering by its *weighted success rate*: a picture counts as a
success when its place holds the majority (more than 50 %) of the pictures in its
cluster. A place's success rate is its share of successful pictures (a place split
over several clusters scores the share that lands in clusters it dominates); the
total is the mean of the places' rates weighted by their number of pictures, which
is the share of successful pictures over all labelled pictures.

Purity (the share of pictures that belong to their cluster's most common place)
and the adjusted Rand index (Hubert & Arabie 1985; 1 = the same partition, about 0
= chance) are given next to it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy.special import comb

from brain.learning.errors import LearningError


@dataclass(frozen=True)
class ContingencyTable:
    places: list  # place labels, sorted
    clusters: np.ndarray  # (C,) cluster ids (usually state numbers), sorted
    counts: np.ndarray  # (P, C) int64: pictures of place p in cluster c


@dataclass(frozen=True)
class ClusterReport:
    cluster: int  # the cluster id as given (a state number)
    size: int
    places: dict  # place -> number of its pictures in this cluster, most first
    majority_fraction: float  # share of the cluster's most common place


def contingency_table(labels_true: Sequence, clusters: Sequence[int]) -> ContingencyTable:
    places_in = np.asarray(labels_true)
    clusters_in = np.asarray(clusters)
    if places_in.ndim != 1 or clusters_in.ndim != 1 or places_in.shape != clusters_in.shape:
        raise LearningError(
            f"place labels and clusters must be two lists of the same length, not {places_in.shape} and {clusters_in.shape}"
        )
    if places_in.size == 0:
        raise LearningError("no labelled pictures to evaluate; label some pictures of the dataset first")
    places, place_index = np.unique(places_in, return_inverse=True)
    cluster_ids, cluster_index = np.unique(clusters_in, return_inverse=True)
    counts = np.zeros((places.size, cluster_ids.size), dtype=np.int64)
    np.add.at(counts, (place_index, cluster_index), 1)
    return ContingencyTable(places=places.tolist(), clusters=cluster_ids, counts=counts)


def weighted_success_rate(labels_true: Sequence, clusters: Sequence[int]) -> tuple[float, dict]:
    """(total, {place: rate}) as in thesis 5.3 (module docstring)."""
    table = contingency_table(labels_true, clusters)
    cluster_sizes = table.counts.sum(axis=0)
    dominant = 2 * table.counts > cluster_sizes[None, :]
    successes = np.where(dominant, table.counts, 0).sum(axis=1)
    place_sizes = table.counts.sum(axis=1)
    per_place = {place: float(successes[i] / place_sizes[i]) for i, place in enumerate(table.places)}
    return float(successes.sum() / place_sizes.sum()), per_place


def purity(labels_true: Sequence, clusters: Sequence[int]) -> float:
    table = contingency_table(labels_true, clusters)
    return float(table.counts.max(axis=0).sum() / table.counts.sum())


def adjusted_rand_index(labels_true: Sequence, clusters: Sequence[int]) -> float:
    """Agreement of two partitions corrected for chance, from the contingency table.
    When both partitions are trivial in the same way (one block each, or every
    item alone) the index is undefined by its formula and taken as 1."""
    table = contingency_table(labels_true, clusters)
    n = int(table.counts.sum())
    pairs_joint = float(comb(table.counts, 2).sum())
    pairs_true = float(comb(table.counts.sum(axis=1), 2).sum())
    pairs_found = float(comb(table.counts.sum(axis=0), 2).sum())
    pairs_all = float(comb(n, 2))
    expected = pairs_true * pairs_found / pairs_all if pairs_all > 0 else 0.0
    maximum = 0.5 * (pairs_true + pairs_found)
    if maximum == expected:
        return 1.0
    return float((pairs_joint - expected) / (maximum - expected))


def worst_clusters(labels_true: Sequence, clusters: Sequence[int], count: int = 6) -> list[ClusterReport]:
    """The ``count`` clusters that mix places most (lowest majority share first,
    larger clusters first among equals): the ones worth looking at."""
    table = contingency_table(labels_true, clusters)
    sizes = table.counts.sum(axis=0)
    majority = table.counts.max(axis=0) / sizes
    order = np.lexsort((table.clusters, -sizes, majority))[: max(0, count)]
    reports = []
    for column in order:
        present = np.flatnonzero(table.counts[:, column])
        present = present[np.argsort(-table.counts[present, column], kind="stable")]
        reports.append(
            ClusterReport(
                cluster=table.clusters[column].item(),
                size=int(sizes[column]),
                places={table.places[p]: int(table.counts[p, column]) for p in present},
                majority_fraction=float(majority[column]),
            )
        )
    return reports
