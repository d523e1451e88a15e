"""The benchmark's navigation runs, in this process or spread over worker processes.

Every (start, run) has its own seeded world (``navigate_once`` with ``run_seed``:
the motion, sonar and camera noise, the people's walks, odometry and the
navigator's draws start anew), so a run's result hardly depends on which runs
went before it in the same simulator. The runs can therefore go to several
processes, each with a simulator of its own, and the results are nearly those
one process gives: a few long runs come out a few mm or ms apart (measured on
the default world: the scoreboard's counts the same but for one; the simulated
clock's growing time is the likely cause, not yet confirmed). Each process
takes a fixed share of the plan, so a given number of workers gives the same
table on one machine under any load (another CPU may round float32 sums
otherwise, and a few runs then differ). The GIL keeps one process's simulator
to one core; two processes use two.
"""

from __future__ import annotations

import multiprocessing
import os
import pickle
import time
from queue import Empty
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
    """What every run shares: the configs, the model, the simulator's truth carried into the map."""

    config: BrainConfig  # the training config (the navigators' settings)
    navigation_config: BrainConfig  # the same in the test world
    model_folder: Path
    goal_tolerance: float
    pose_options: dict
    truth_frame: object  # ``TruthFrame``: the world into the pose map's frame and back, or None


def _navigate(session: RobotSession, setting: RunSetting, planned: PlannedRun) -> tuple[RunResult, float]:
    from brain.navigators import open_navigator

    def factory():
        rng = np.random.default_rng(list(planned.seed))
        if planned.method in ("pose-map", "oracle"):
            pose_config = setting.config.with_overrides(navigation={"navigator": "pose-map"})
            navigator = open_navigator(pose_config, setting.model_folder, "value-iteration", rng,
                                       **setting.pose_options)
            if planned.method == "oracle":
                return OracleNavigator(navigator, session.arena.body, setting.truth_frame)
            return navigator
        cluster_config = setting.config.with_overrides(navigation={"navigator": "clusters"})
        return open_navigator(cluster_config, setting.model_folder, planned.method, rng)

    tracked = setting.truth_frame if planned.method == "pose-map" else None
    began = time.perf_counter()
    result = navigate_once(session, factory, planned.scenario, planned.start, planned.goal, planned.method,
                           planned.run, setting.goal_tolerance, tracked, run_seed=list(planned.seed))
    return result, time.perf_counter() - began


def _navigate_share(setting: RunSetting, share: list[tuple[int, PlannedRun]], results, parent_pid: int) -> None:
    """A worker process: its share of the runs, in order, in a simulator of its own;
    each result onto the ``results`` queue as (index, result, seconds), then
    (None, None, None); (None, the exception, None) if it fails. It stops before
    its next run once ``parent_pid`` is no longer its parent: a parent killed
    outright cannot end its daemon workers, which would run on for nobody. Nor
    would they end then: the other worker holds the queue's pipe open, no one
    reads it, and a process waits at exit until its queued results are written
    (seen: two such workers hung for 40 minutes, 300 MB each), so they are dropped."""
    try:
        with RobotSession(setting.navigation_config) as session:
            for index, planned in share:
                if os.getppid() != parent_pid:
                    results.cancel_join_thread()
                    return
                results.put((index, *_navigate(session, setting, planned)))
        results.put((None, None, None))
    except Exception as exc:  # the parent raises it: a worker has no console
        try:
            pickle.dumps(exc)
        except Exception:
            exc = RuntimeError(f"a navigation worker failed: {type(exc).__name__}: {exc}")
        results.put((None, exc, None))


def run_plan(setting: RunSetting, plan: Sequence[PlannedRun], workers: int, session: RobotSession | None,
             advance: Callable) -> tuple[list[RunResult], dict[str, float]]:
    """Every planned run, its result in plan order, and the wall time per method
    (summed over the runs). ``workers`` 1 runs them in ``session``; more start that
    many processes, each with a simulator of its own and a fixed share of the plan
    (every ``workers``-th run), so which process runs what, and in what order,
    never depends on timing. ``advance(1, line)`` after each run."""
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
    queue = context.Queue()
    indexed = list(enumerate(plan))
    processes = [context.Process(target=_navigate_share, args=(setting, indexed[k::workers], queue, os.getpid()),
                                 daemon=True)
                 for k in range(workers)]
    for process in processes:
        process.start()
    try:
        collect(queue, processes, done)
    finally:
        for process in processes:
            process.join(timeout=5)
            if process.is_alive():
                process.terminate()
    return results, wall_s


def collect(results, processes: Sequence, done: Callable, poll_s: float = 1.0) -> None:
    """Hand each (index, result, seconds) on the ``results`` queue to ``done``
    until every process has said it is finished; raise a worker's exception as
    itself. A process that ends without a word (killed, out of memory) would
    leave the queue empty for ever: once every process has ended and the queue
    stays empty for two polls of ``poll_s`` (what an ended process sent is
    already in its pipe), that is an error."""
    finished = 0
    quiet_polls = 0
    while finished < len(processes):
        try:
            index, result, seconds = results.get(timeout=poll_s)
        except Empty:
            quiet_polls = quiet_polls + 1 if not any(p.is_alive() for p in processes) else 0
            if quiet_polls >= 2:
                codes = ", ".join(str(p.exitcode) for p in processes)
                raise RuntimeError(f"a navigation worker ended without its results (exit codes {codes}); "
                                   f"run again with --workers 1 to see why") from None
            continue
        quiet_polls = 0
        if index is not None:
            done(index, result, seconds)
        elif result is not None:
            raise result
        else:
            finished += 1
