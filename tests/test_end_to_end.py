"""Train, process and navigate on the simulator, through every layer: behaviours,
the Brain loop, the body controller, ARCOS bytes, the fake Pioneer in the simulated
arena, the simulated camera, PHOG, the pose map, the particle filter, the planner."""

import csv

import pytest

from behaviors.base import Status
from brain.config import BrainConfig
from brain.experiments import pose_error, train
from brain.model_store import load_pose_model, save_pose_model
from brain.learning.pose_navigator import PoseNavigator
from brain.processing import ProcessOptions, build_pose_model
from brain.session import RobotSession
from memory.dataset import read_dataset

import numpy as np


@pytest.mark.timeout(600)
def test_train_process_and_reach_a_goal(tmp_path):
    config = BrainConfig().with_overrides(
        robot={"port": "fakepioneer://e2e"},
        sim={"seed": 3, "start": "sw-corner-north"},
        navigation={"max_actions": 60, "max_time_s": 400.0},
    )
    with RobotSession(config) as session:
        recorded = train(session, 300, tmp_path / "dataset")
        assert recorded == 300
        dataset = read_dataset(tmp_path / "dataset")
        enforced = [r for r in dataset.records if r.action == "obstacle"]
        assert len(dataset.records) == 300 + len(enforced)  # back-offs are recorded too
        assert {r.action for r in dataset.records} >= {"move", "left", "right"}

        model = build_pose_model([dataset], ProcessOptions(clusters=64, cache_dir=tmp_path / "cache", workers=1))
        save_pose_model(tmp_path / "model", model)

        # start where a recorded turn began, aim at where it ended: the model has
        # seen that step, and the goal's view differs from the start's
        truth = {row["picture"]: tuple(float(row[k]) for k in ("true_x_mm", "true_y_mm", "true_theta_deg"))
                 for row in csv.DictReader(open(tmp_path / "dataset" / "truth.csv"))}
        records = dataset.records
        step = next(i for i in range(10, len(records) - 1)
                    if records[i].action in ("left", "right") and records[i].outcome == "done"
                    and records[i + 1].seq == records[i].seq + 1)
        start, goal = truth[records[step].picture], truth[records[step + 1].picture]
        session.arena.place_robot(goal)
        goal_picture = session.take_picture()
        attempts = []
        for attempt in range(5):  # epsilon-greedy runs differ: the thesis repeated each run
            session.arena.place_robot(start)
            session.take_picture()
            navigator = PoseNavigator(load_pose_model(tmp_path / "model"), epsilon=0.1,
                                      rng=np.random.default_rng(attempt))
            navigator.set_goal_picture(goal_picture)
            behaviour = session.start_navigation(navigator)
            session.run_mode()
            distance_mm, heading_deg = pose_error(session.arena.body.true_pose, goal)
            attempts.append((behaviour.status, behaviour.actions_taken, round(distance_mm), round(heading_deg),
                             behaviour.reason))
            if behaviour.status is Status.SUCCESS and distance_mm < 600.0 and heading_deg < 45.0:
                break
    status, actions, distance_mm, heading_deg, reason = attempts[-1]
    assert status is Status.SUCCESS, attempts
    assert actions >= 1
    assert distance_mm < 600.0 and heading_deg < 45.0, attempts
