"""scripts/bench_train.py's two halves on a few actions: the whole-stack training and
the render + describe floor of the same pictures (figures only, no timing asserted)."""

import importlib.util
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parent.parent / "scripts" / "bench_train.py"


@pytest.mark.timeout(300)
def test_bench_train_measures_a_training_and_its_floor(tmp_path):
    spec = importlib.util.spec_from_file_location("bench_train", SCRIPT)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    training = bench.train_once(6, 2, tmp_path / "dataset")
    assert training["actions"] == 6 and training["pictures"] >= 6
    assert training["wall_s"] > 0 and training["robot_s"] > 0
    floor = bench.floor_once(tmp_path / "dataset", 2)
    assert floor["pictures"] == training["pictures"]
    assert floor["render_describe_s"] > 0 and floor["floor_s"] >= floor["render_describe_s"]
