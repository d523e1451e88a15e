"""The render benchmark's tour and its --world (scripts/bench_sim.py): free poses
only, every world of a run measured beside the default one (no timing asserted)."""

from __future__ import annotations

from dataclasses import replace

import pytest

from sim.motion import NO_NOISE, SimBody
from sim.world import load_world
from tests.scripts import loaded_script


@pytest.fixture(scope="module")
def bench_sim():
    with loaded_script("bench_sim") as module:
        yield module


def test_the_tour_stands_only_where_the_robot_can(bench_sim):
    world = load_world("office")
    poses = bench_sim.tour(world)
    body = SimBody(replace(world, people=()), noise=NO_NOISE)
    assert len(poses) > 100 and not any(body.collides(p, t_s=0.0) for p in poses)
    assert poses == bench_sim.tour(world)


def test_a_run_measures_each_world_in_one_interleaved_pass(bench_sim):
    rows = bench_sim.bench_worlds(["default", "office"], (64, 48), rounds=1)
    assert [r["world"] for r in rows] == ["default", "office"]
    assert all(r["size"] == "64x48" and r["fps_median"] > 0 and r["faces"] > 0 for r in rows)
