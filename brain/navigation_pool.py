"""The benchmark's navigation runs, in this process or spread over worker processes.

Every (start, run) has its own seeded world (``navigate_once`` with ``run_seed``:
the motion, sonar and camera noise, the people's walks, odometry and the
navigator's draws start anew), so a run's result does not depend on which runs
went before it in the same simulator. The runs can therefore go to several
processes, each with a simulator of its own, in any order, and the table is the
same as one process prints (``tests/test_demo_cli.py`` checks it). The GIL keeps
one process's simulator to one core; two processes use two.
"""

from __future__ import annotations

import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from brain.config import BrainConfig
from brain.navigation_run import OracleNavigator, RunResult, navigate_once
from brain.session import RobotSession


@dataclass(frozen=True)
class PlannedRun:
    scenario: str
    start: str
    goal: str
    method: str
    run: int
    seed: tuple  # the run's world: (benchmark seed, start index, run)


@dataclass(frozen=True)
class RunSetting:
    """What every run shares: the configs, the model, the map's frame in the world."""

    config: BrainConfig  # the training config (the navigators' settings)
    navigation_config: BrainConfig  # the same in the test world
    model_folder: Path
    goal_tolerance: float
    pose_options: dict
    map_to_world: object  # the pose map's frame in the world (3x3), or None


def _navigate(session: RobotSession, setting: RunSetting, planned: PlannedRun) -> tuple[RunResult, float]:
    from brain.learning.pose_graph import inverse
    from brain.navigators import open_navigator

    def factory():
        rng = np.random.default_rng(list(planned.seed))
        if planned.method in ("pose-map", "oracle"):
            pose_config = setting.config.with_overrides(navigation={"navigator": "pose-map"})
            navigator = open_navigator(pose_config, setting.model_folder, "value-iteration", rng,
                                       **setting.pose_options)
            if planned.method == "oracle":
                return OracleNavigator(navigator, session.arena.body, setting.map_to_world)
            return navigator
        cluster_config = setting.config.with_overrides(navigation={"navigator": "clusters"})
        return open_navigator(cluster_config, setting.model_folder, planned.method, rng)

    w2m = setting.map_to_world
    tracked = inverse(w2m) if (w2m is not None and planned.method == "pose-map") else None
    began = time.perf_counter()
    result = navigate_once(session, factory, planned.scenario, planned.start, planned.goal, planned.method,
                           planned.run, setting.goal_tolerance, tracked, run_seed=list(planned.seed))
    return result, time.perf_counter() - began


_worker: tuple[RobotSession, RunSetting] | None = None  # a worker process's simulator and setting


def _start_worker(setting: RunSetting) -> None:
    global _worker
    session = RobotSession(setting.navigation_config)
    session.__enter__()  # lives as long as the worker process
    _worker = (session, setting)


def _navigate_in_worker(index: int, planned: PlannedRun) -> tuple[int, RunResult, float]:
    session, setting = _worker
    result, wall_s = _navigate(session, setting, planned)
    return index, result, wall_s


def run_plan(setting: RunSetting, plan: Sequence[PlannedRun], workers: int, session: RobotSession | None,
             advance: Callable) -> tuple[list[RunResult], dict[str, float]]:
    """Every planned run, its result in plan order, and the wall time per method
    (summed over the runs). ``workers`` 1 runs them in ``session``; more start that
    many processes (each its own simulator), which take the runs as they come
    free. ``advance(1, line)`` after each run."""
    results: list[RunResult | None] = [None] * len(plan)
    wall_s: dict[str, float] = {}

    def done(index: int, result: RunResult, seconds: float) -> None:
        results[index] = result
        wall_s[result.method] = wall_s.get(result.method, 0.0) + seconds
        planned = plan[index]
        advance(1, f"{planned.scenario} {planned.start} {planned.method} run {planned.run + 1}")

    if workers <= 1:
        for index, planned in enumerate(plan):
            done(index, *_navigate(session, setting, planned))
        return results, wall_s
    context = multiprocessing.get_context("spawn")  # no forked copies of this process's threads
    with ProcessPoolExecutor(workers, mp_context=context, initializer=_start_worker, initargs=(setting,)) as pool:
        futures = [pool.submit(_navigate_in_worker, index, planned) for index, planned in enumerate(plan)]
        for future in as_completed(futures):
            done(*future.result())
    return results, wall_s
