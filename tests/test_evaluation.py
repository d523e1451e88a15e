"""Weighted success rate (thesis 5.3), purity and ARI on labellings worked out by hand."""

from __future__ import annotations

import pytest

from brain.learning.errors import LearningError
from brain.learning.evaluation import (
    adjusted_rand_index,
    contingency_table,
    purity,
    weighted_success_rate,
    worst_clusters,
)

# cluster 0: A A A       -> A holds 3/3, dominant
# cluster 1: A B B       -> B holds 2/3, dominant; the A there fails
# cluster 2: B C C C     -> C holds 3/4, dominant; the B there fails
PLACES = ["A", "A", "A", "A", "B", "B", "B", "C", "C", "C"]
CLUSTERS = [0, 0, 0, 1, 1, 1, 2, 2, 2, 2]


def test_weighted_success_rate_worked_by_hand():
    total, per_place = weighted_success_rate(PLACES, CLUSTERS)
    assert per_place == pytest.approx({"A": 3 / 4, "B": 2 / 3, "C": 1.0})
    # weighted by place size: 0.4 * 0.75 + 0.3 * 2/3 + 0.3 * 1 = 0.8 = (3 + 2 + 3) / 10
    assert total == pytest.approx(0.8)


def test_a_place_split_over_clusters_scores_its_dominated_share():
    places = ["A"] * 6 + ["B"] * 2
    clusters = [0, 0, 0, 1, 1, 2, 2, 2]  # A split 3/2/1; cluster 2 is A 1 : B 2
    total, per_place = weighted_success_rate(places, clusters)
    assert per_place == pytest.approx({"A": 5 / 6, "B": 1.0})
    assert total == pytest.approx(7 / 8)


def test_exactly_half_is_not_a_majority():
    total, per_place = weighted_success_rate(["A", "B", "A", "A"], [5, 5, 6, 6])
    assert per_place == pytest.approx({"A": 2 / 3, "B": 0.0})
    assert total == pytest.approx(0.5)


def test_purity_worked_by_hand():
    assert purity(PLACES, CLUSTERS) == pytest.approx((3 + 2 + 3) / 10)
    assert purity(["A", "B"], [0, 1]) == 1.0


def test_adjusted_rand_index_known_values():
    assert adjusted_rand_index([0, 0, 1, 1, 2], ["x", "x", "y", "y", "z"]) == pytest.approx(1.0)
    # pairs together in both: 1 of the 6; expected 2 * 1 / 6; max (2 + 1) / 2 -> (1 - 1/3) / (3/2 - 1/3) = 4/7
    assert adjusted_rand_index([0, 0, 1, 1], [0, 0, 1, 2]) == pytest.approx(4 / 7)
    # contingency [[2, 1, 0], [0, 1, 2]]: joint 2, rows 6, columns 3, all 15 -> (2 - 1.2) / (4.5 - 1.2)
    assert adjusted_rand_index([0, 0, 0, 1, 1, 1], [0, 0, 1, 1, 2, 2]) == pytest.approx(0.8 / 3.3)
    # worse than chance: no pair kept together
    assert adjusted_rand_index([0, 0, 1, 1], [0, 1, 0, 1]) == pytest.approx(-0.5)
    assert adjusted_rand_index([1, 1, 1], [4, 4, 4]) == 1.0


def test_worst_clusters_lists_the_most_mixed_first():
    reports = worst_clusters(PLACES, CLUSTERS, count=2)
    assert [r.cluster for r in reports] == [1, 2]
    assert reports[0].places == {"B": 2, "A": 1}
    assert reports[0].size == 3 and reports[0].majority_fraction == pytest.approx(2 / 3)
    assert len(worst_clusters(PLACES, CLUSTERS, count=10)) == 3


def test_contingency_table_and_bad_input():
    table = contingency_table(PLACES, CLUSTERS)
    assert table.places == ["A", "B", "C"]
    assert table.counts.tolist() == [[3, 1, 0], [0, 2, 1], [0, 0, 3]]
    with pytest.raises(LearningError, match="same length"):
        weighted_success_rate(["A"], [0, 1])
    with pytest.raises(LearningError, match="no labelled pictures"):
        purity([], [])
