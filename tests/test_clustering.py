"""K-means, neural gas, PCA and the state quantizer on data whose answer is known."""

from __future__ import annotations

import numpy as np
import pytest

from brain.learning.errors import LearningError
from brain.learning.evaluation import adjusted_rand_index
from brain.learning.kmeans import (
    fit_kmeans,
    lloyd_iterations,
    nearest_centres,
    quantization_error,
    reseed_empty_clusters,
    squared_distances,
)
from brain.learning.neural_gas import (
    fit_neural_gas,
    lambda_schedule,
    neighbour_count,
    neural_gas_epoch,
    relocate_dead_units,
)
from brain.learning.pca import PCAProjection
from brain.learning.states import StateQuantizer, cluster_states, estimate_cluster_count


def blobs(seed: int = 3, n_per: int = 40, k: int = 5, dims: int = 8, spread: float = 0.2):
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-10, 10, size=(k, dims))
    labels = np.repeat(np.arange(k), n_per)
    X = centres[labels] + spread * rng.standard_normal((labels.size, dims))
    return X.astype(np.float32), centres, labels


def assert_recovers(found_centres, found_labels, centres, labels, tolerance=0.15):
    assert adjusted_rand_index(labels, found_labels) == pytest.approx(1.0)
    match = np.argmin(squared_distances(centres, found_centres), axis=1)
    assert sorted(match.tolist()) == list(range(len(centres)))
    assert np.abs(found_centres[match] - centres).max() < tolerance


def test_kmeans_plus_plus_recovers_separated_blobs():
    X, centres, labels = blobs()
    for seed in range(3):
        result = fit_kmeans(X, 5, seed=seed, init="k-means++")
        assert_recovers(result.centres, result.labels, centres, labels)
        assert result.error == pytest.approx(quantization_error(X, result.centres), rel=1e-6)


def test_kmeans_from_data_points_recovers_blobs_at_its_best_start():
    # two random data points can start in one blob (thesis 3.6.1, dependence on
    # initialization); among a few seeds the lowest-error run is the true partition
    X, centres, labels = blobs()
    runs = [fit_kmeans(X, 5, seed=seed, init="points") for seed in range(6)]
    best = min(runs, key=lambda run: run.error)
    assert_recovers(best.centres, best.labels, centres, labels)


def test_neural_gas_recovers_separated_blobs():
    X, centres, labels = blobs()
    for seed in range(3):  # neural gas does not depend on a lucky start
        result = fit_neural_gas(X, 5, seed=seed, epochs=20)
        assert_recovers(result.centres, result.labels, centres, labels)


def test_same_seed_same_result_and_seeds_matter():
    X, _, _ = blobs(n_per=30, k=12, spread=3.0)
    a, b = fit_kmeans(X, 12, seed=7), fit_kmeans(X, 12, seed=7)
    np.testing.assert_array_equal(a.centres, b.centres)
    np.testing.assert_array_equal(a.labels, b.labels)
    c, d = fit_neural_gas(X, 12, seed=7, epochs=10), fit_neural_gas(X, 12, seed=7, epochs=10)
    np.testing.assert_array_equal(c.centres, d.centres)
    other = fit_kmeans(X, 12, seed=8, online_epochs=0, max_iter=1)
    assert not np.array_equal(other.centres, fit_kmeans(X, 12, seed=7, online_epochs=0, max_iter=1).centres)


def test_dead_centre_is_reseeded_and_no_cluster_ends_empty():
    X, centres, labels = blobs()
    start = centres[:5].astype(np.float32).copy()
    start[4] = 1e4  # far from every point: a dead unit for plain Lloyd
    start[3] = centres[0] + 0.01  # two centres in blob 0, none in blob 4
    refined, found, _ = lloyd_iterations(X, start, max_iter=100)
    assert np.bincount(found, minlength=5).min() > 0
    assert np.abs(refined).max() < 100


def test_reseed_takes_worst_fitted_points_of_clusters_that_can_spare_them():
    labels = np.array([0, 0, 0, 1])
    nearest_sq = np.array([1.0, 9.0, 4.0, 100.0], dtype=np.float32)
    counts = np.array([3, 1, 0, 0])
    assert reseed_empty_clusters(labels, nearest_sq, counts) == 2
    # point 3 is worst but is cluster 1's only point; points 1 then 2 are taken
    assert labels.tolist() == [0, 2, 3, 1]
    assert counts.tolist() == [1, 1, 1, 1]


def test_online_refinement_never_raises_the_error():
    X, _, _ = blobs(n_per=25, k=10, spread=4.0, seed=11)
    batch = fit_kmeans(X, 10, seed=2, online_epochs=0)
    refined = fit_kmeans(X, 10, seed=2, online_epochs=20)
    assert refined.error <= batch.error + 1e-9


def test_too_few_distinct_vectors_is_a_learning_error():
    X = np.repeat(np.eye(3, dtype=np.float32), 10, axis=0)
    with pytest.raises(LearningError, match="only 3 of the 30 vectors differ"):
        fit_kmeans(X, 4, seed=0)
    with pytest.raises(LearningError, match="cannot make 40 clusters"):
        fit_neural_gas(X, 40, seed=0)
    with pytest.raises(LearningError, match="NaN"):
        fit_kmeans(np.full((5, 2), np.nan), 2, seed=0)


def naive_neural_gas_epoch(X, centres, lambda_, cutoff):
    d = ((X[:, None, :].astype(np.float64) - centres[None]) ** 2).sum(-1)
    ranks = np.argsort(np.argsort(d, axis=1), axis=1)
    h = np.exp(-ranks / lambda_)
    h[ranks >= neighbour_count(lambda_, len(centres), cutoff)] = 0.0
    return (h.T @ X) / h.sum(axis=0)[:, None]


@pytest.mark.parametrize("lambda_", [40.0, 6.0, 1.5, 0.01])
def test_neural_gas_epoch_equals_the_textbook_step(lambda_):
    rng = np.random.default_rng(5)
    X = rng.standard_normal((700, 6)).astype(np.float32)
    centres = X[rng.choice(700, 80, replace=False)]
    new, totals = neural_gas_epoch(X, centres, lambda_, cutoff=1e-4, chunk_rows=256)
    np.testing.assert_allclose(new, naive_neural_gas_epoch(X, centres, lambda_, 1e-4), atol=2e-4)
    assert totals.shape == (80,)


def test_lambda_schedule_falls_geometrically_from_start_to_end():
    schedule = lambda_schedule(150.0, 0.01, 5)
    assert schedule[0] == pytest.approx(150.0) and schedule[-1] == pytest.approx(0.01)
    np.testing.assert_allclose(schedule[1:] / schedule[:-1], (0.01 / 150.0) ** 0.25)


def test_nearest_centres_agrees_with_direct_distances():
    rng = np.random.default_rng(2)
    X = rng.standard_normal((300, 5)).astype(np.float32)
    C = rng.standard_normal((7, 5)).astype(np.float32)
    labels, sq = nearest_centres(X, C, chunk_rows=64)
    direct = ((X[:, None, :] - C[None]) ** 2).sum(-1)
    np.testing.assert_array_equal(labels, direct.argmin(axis=1))
    np.testing.assert_allclose(sq, direct.min(axis=1), rtol=1e-4, atol=1e-4)


def test_pca_reconstructs_low_rank_data():
    rng = np.random.default_rng(4)
    basis = np.linalg.qr(rng.standard_normal((12, 3)))[0].T  # 3 orthonormal directions in 12-D
    X = (rng.standard_normal((200, 3)) * [5.0, 2.0, 1.0]) @ basis + 7.0
    pca = PCAProjection.fit(X, 3)
    assert pca.project(X).shape == (200, 3)
    np.testing.assert_allclose(pca.reconstruct(pca.project(X)), X, atol=1e-3)
    assert pca.explained_variance_ratio.sum() == pytest.approx(1.0, abs=1e-6)
    assert list(pca.explained_variance) == sorted(pca.explained_variance, reverse=True)
    again = PCAProjection.from_arrays(pca.to_arrays())
    np.testing.assert_array_equal(again.project(X), pca.project(X))
    with pytest.raises(LearningError, match="components from 1 to 12"):
        PCAProjection.fit(X, 13)


def test_quantizer_tells_a_familiar_scene_from_an_unfamiliar_one():
    X, centres, labels = blobs()
    quantizer = cluster_states(X, method="kmeans", k=5, seed=1)
    state = quantizer.assign(X[:1])[0]
    on_centre = quantizer.localize(quantizer.centres[state])
    assert on_centre.state == state and on_centre.distance == pytest.approx(0.0, abs=1e-3)
    assert on_centre.confidence > 0.95
    typical = quantizer.localize(X[0])
    assert typical.state == state and typical.confidence > 0.9
    far = quantizer.localize(np.full(8, 500.0, dtype=np.float32))
    assert far.confidence < 0.01
    a, b = quantizer.centres[0], quantizer.centres[1]
    between = quantizer.localize((a + b) / 2)
    assert between.confidence < 0.05
    assert between.distances.shape == (5,)


def test_quantizer_with_pca_round_trips_through_arrays():
    X, _, labels = blobs()
    quantizer = cluster_states(X, method="neural-gas", k=5, pca=3, seed=0, epochs=15)
    assert quantizer.centres.shape == (5, 3) and quantizer.input_dimension == 8
    assert adjusted_rand_index(labels, quantizer.assign(X)) == pytest.approx(1.0)
    again = StateQuantizer.from_arrays(quantizer.to_arrays())
    np.testing.assert_array_equal(again.assign(X), quantizer.assign(X))
    assert again.localize(X[3]).confidence == pytest.approx(quantizer.localize(X[3]).confidence)
    with pytest.raises(LearningError, match="8-dimensional"):
        quantizer.localize(np.zeros(5))


def test_cluster_count_follows_the_arena():
    assert estimate_cluster_count(4000 * 4000, 500) == 256
    assert estimate_cluster_count(4000 * 4000, 500, headings=8) == 512
    with pytest.raises(LearningError, match="step size"):
        estimate_cluster_count(1e6, 0)
    with pytest.raises(LearningError, match="clustering method"):
        cluster_states(np.zeros((3, 2)), method="dbscan", k=2)


def test_neural_gas_error_is_no_worse_than_kmeans_from_the_same_data_point_seeds():
    # 40 well-separated blobs into 40 clusters: random data points often start two
    # centres in one blob, which Lloyd cannot undo; neural gas with its dead-unit fix
    # reaches the true partition
    X, centres, labels = blobs(seed=9, n_per=25, k=40, dims=12, spread=0.5)
    for seed in range(3):
        kmeans = fit_kmeans(X, 40, seed=seed, init="points")
        gas = fit_neural_gas(X, 40, seed=seed)
        assert gas.error <= kmeans.error * (1 + 1e-6)
        assert adjusted_rand_index(labels, gas.labels) == pytest.approx(1.0)


def test_dead_units_move_to_the_worst_clusters_and_the_fix_can_be_switched_off():
    X, centres, labels = blobs(seed=4, n_per=30, k=6, dims=5, spread=0.3)
    start = np.repeat(centres[:3], 2, axis=0).astype(np.float32)  # pairs on blobs 0-2, none on 3-5
    found, nearest_sq = nearest_centres(X, start)
    moved, count = relocate_dead_units(X, start, found, nearest_sq)
    assert count == 3
    dead = [1, 3, 5]  # the second of each pair is nobody's nearest (ties go to the lower index)
    np.testing.assert_array_equal(moved[[0, 2, 4]], start[[0, 2, 4]])
    taken = [int(np.flatnonzero((X == moved[unit]).all(axis=1))[0]) for unit in dead]
    assert sorted(found[taken].tolist()) == [0, 2, 4]  # one worst-fitted point from each live cluster
    for point in taken:
        assert nearest_sq[point] == nearest_sq[found == found[point]].max()
    before = quantization_error(X, lloyd_iterations(X, start, 100)[0].astype(np.float32))
    after = quantization_error(X, lloyd_iterations(X, moved, 100)[0].astype(np.float32))
    assert after < before  # Lloyd alone re-seeds the empty clusters all at the globally worst points
    with pytest.raises(LearningError, match="dead_unit_rounds"):
        fit_neural_gas(X, 6, seed=0, dead_unit_rounds=-1)
