"""scripts/bench_train.py's two halves on a few actions: the whole-stack training and
the render + describe floor of the same pictures (figures only, no timing asserted)."""

import pytest

from tests.scripts import loaded_script


@pytest.mark.timeout(300)
def test_bench_train_measures_a_training_and_its_floor(tmp_path):
    with loaded_script("bench_train") as bench:
        training = bench.train_once(6, 2, tmp_path / "dataset")
        floor = bench.floor_once(tmp_path / "dataset", 2)
    assert training["actions"] == 6 and training["pictures"] >= 6
    assert training["wall_s"] > 0 and training["robot_s"] > 0
    assert floor["pictures"] == training["pictures"]
    assert floor["render_describe_s"] > 0 and floor["floor_s"] >= floor["render_describe_s"]
