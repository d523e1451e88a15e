#!/usr/bin/env python3
"""Soak: simulated training with injected faults, then the safety and data checks.

The whole stack runs on the simulator (behaviours, the Brain loop, ARCOS bytes, the
fake Pioneer, the rendered camera) on one virtual clock, for ``--minutes`` of robot
time. A seeded plan injects, every 40-100 s of robot time, one of:

* ``silent``: the robot's bytes stop reaching the brain (1.5-12 s), commands still
  reach the robot: the one-way dead link;
* ``deaf``: the brain's bytes stop reaching the robot (1.5-12 s), SIPs still arrive;
* ``noise``: 1% of the bytes dropped and 1% corrupted, both ways (10-60 s);
* ``camera``: the camera's read hangs (1-8 s), as a stalled USB camera;
* ``kill``: the brain dies at once (no STOP, no CLOSE, the action in flight
  unrecorded) and a new one starts 2.5-5 s later on the same dataset, as systemd's
  restart would (the simulated robot is put back at the start pose).

Every brain logs its Memory to one SQLite memory log (``daemon.memory_log``, here
``--memory-log-mb`` per file so it rotates several times); a kill drops what its
writer had not taken yet.

Then the checks: the dataset reads clean (no bad row); at most one record lost
per kill (the action in flight); every restart (after a kill, or a training
restart, which opens a new writer) begins a new writer session, and no transition
the learners form (``segments_of`` of the pose map, ``next_row_follows`` of the cluster
model) pairs a record from before a restart with one after it; the memory log
reads back (every file opens, every entry decodes) and no file (its -wal, -shm and
pictures included) is over its size limit + 10%; and the robot never moving
unattended for more than 2 s (unattended: its SIPs do not reach the brain, its
commands do not reach the robot, or no brain runs; measured from the firmware's
own record of when it last drove the wheels, 10 ms steps). Figures are printed and
written as JSON.

    python scripts/bench_soak.py [--minutes 60] [--seed 1] [--memory-log-mb 4] [--out DIR] [--json soak.json]

The fault plan and the watch are ``soak_faults``'s, the data checks ``soak_checks``'s
(beside this script); this one runs the brains and reports.
"""

from __future__ import annotations

import json
import logging
import math
import queue
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import click

from body.errors import BodyError
from body.fakerobot import fake_robot
from brain.config import BrainConfig
from brain.session import RobotSession
from memory import names
from memory.clock import VirtualClock
from memory.dataset import read_dataset
from memory.log import MemoryLog
from soak_checks import crossing, memory_log_report, restart_problems, transitions
from soak_faults import DURATIONS_S, GAP_S, KINDS, StallingCamera, Watch, fault_plan

__all__ = ["KINDS", "DURATIONS_S", "GAP_S", "crossing", "fault_plan", "memory_log_report", "restart_problems", "soak",
           "transitions"]

UNATTENDED_LIMIT_S = 2.0  # [s]
ROBOT_NAME = "soak"
MEMORY_LOG_MB = 4.0  # [MiB] per memory log file: an hour's camera frames rotate it many times
MEMORY_LOG_SLACK = 0.10  # a file may overshoot its limit by this share


@dataclass
class Segment:
    """One brain's life, from its start to its kill (or the end of the soak)."""

    start_s: float
    end_s: float = math.nan
    killed: bool = False
    error: str = ""  # a BodyError that ended it
    records_begun: int = 0  # pictures taken for a record (an action begun)
    records_written: int = 0
    records_lost: int = 0
    training_restarts: int = 0  # the training stopped itself and was restarted
    training_stops: dict = field(default_factory=dict)  # why it stopped itself -> how often
    reconnects: int = 0
    writers: list = field(default_factory=list)  # Writer (as dicts): every dataset writer this brain opened
    memory_entries_lost: int = 0  # queued for the memory log when the brain was killed


@dataclass
class Writer:
    """One dataset writer session: opened when the records up to ``after_seq`` were
    on disk, numbered ``session``; ``after_kill``: the first of a brain started
    after a kill."""

    session: int
    after_seq: int
    after_kill: bool = False


def soak_config(out: Path, seed: int, life: int, memory_log_mb: float = MEMORY_LOG_MB) -> BrainConfig:
    return BrainConfig().with_overrides(
        robot={"port": f"fakepioneer://{ROBOT_NAME}"},
        sim={"seed": seed * 1000 + life},
        training={"dataset": str(out / "dataset"), "seed": seed * 1000 + life},
        daemon={"memory_log": str(out / "memory" / "memory.sqlite"), "memory_log_max_mb": memory_log_mb},
    )


def _pictures(dataset: Path) -> set[int]:
    """The seqs of the pictures on disk: one per record begun, written or not."""
    folder = dataset / "pictures"
    return {int(p.stem) for p in folder.glob("*.png") if p.stem.isdigit()} if folder.is_dir() else set()


def _rows(dataset: Path) -> set[int]:
    if not (dataset / "log.csv").exists():
        return set()
    return {r.seq for r in read_dataset(dataset, on_bad="skip").records}


def die(memory_log: MemoryLog | None) -> int:
    """The process is killed: what the memory log's writer has not taken yet is
    lost, what it committed stays. How many entries were lost."""
    if memory_log is None:
        return 0
    lost = 0
    while True:
        try:
            memory_log._queue.get_nowait()  # the writer's queue dies with the process
        except queue.Empty:
            break
        lost += 1
    memory_log.close()
    return lost


def run_segment(clock: VirtualClock, watch: Watch, out: Path, seed: int, life: int, end_s: float,
                after_kill: bool = False, memory_log_mb: float = MEMORY_LOG_MB) -> Segment:
    segment = Segment(clock.now())
    session = RobotSession(soak_config(out, seed, life, memory_log_mb), clock=clock, log_memory=True)
    dataset = out / "dataset"
    rows_before = _rows(dataset)
    pictures_before = _pictures(dataset)

    def start_training(after_seq: int) -> None:
        session.start_training(10**6)
        segment.writers.append(asdict(Writer(session.recorder.session, after_seq,
                                             after_kill and not segment.writers)))

    try:
        session.open()
        camera = StallingCamera(session.camera_reader.camera, clock)
        session.camera_reader.camera = camera
        watch.attach(fake_robot(ROBOT_NAME), camera)
        watch.kill_due = False
        start_training(max(rows_before, default=0))
        while True:
            session.brain.run(until=lambda: clock.now() >= end_s or watch.kill_due or session.brain.mode_finished())
            if session.brain.mode_finished() and clock.now() < end_s and not watch.kill_due:
                segment.training_restarts += 1
                for behaviour in session.brain.mode_behaviours:
                    reason = (behaviour.reason or behaviour.status.value)[:60]
                    segment.training_stops[reason] = segment.training_stops.get(reason, 0) + 1
                # As an operator would: start again once the camera gives pictures again.
                session.memory.wait_newer(names.CAMERA_FRAME, clock.now(), end_s - clock.now())
                start_training(max(_rows(dataset), default=0))
                continue
            break
    except BodyError as exc:  # the link gave up: this brain exits with the reason
        segment.error = str(exc)
    segment.killed = watch.kill_due and not segment.error
    if session.client is not None:
        segment.reconnects = max(0, session.client.link.sessions - 1)
    if segment.killed:
        watch.dead = True
        session.client.abandon()  # the process dies: nothing more reaches the robot
        session.camera_reader.stop()
        segment.memory_entries_lost = die(session.memory_log)
    else:
        session.close()
    # After the close: halting writes the action in flight (as "stopped"); a kill does not.
    written = _rows(dataset) - rows_before
    begun = _pictures(dataset) - pictures_before
    segment.records_written = len(written)
    segment.records_begun = len(begun)
    segment.records_lost = len(begun - written)
    segment.end_s = clock.now()
    return segment



def soak(minutes: float, seed: int, out: Path, progress=None, memory_log_mb: float = MEMORY_LOG_MB) -> dict:
    clock = VirtualClock()
    plan = fault_plan(minutes, seed)
    end_s = minutes * 60.0
    segments: list[Segment] = []
    started = time.perf_counter()
    with clock.participant():
        watch = Watch(clock, plan).start()
        life = 0
        while clock.now() < end_s - 1.0:
            segment = run_segment(clock, watch, out, seed, life, end_s,
                                  after_kill=bool(segments) and segments[-1].killed, memory_log_mb=memory_log_mb)
            segments.append(segment)
            life += 1
            if progress is not None:
                progress(segment.end_s)
            if segment.killed:
                restart = next((f.duration_s for f in reversed(plan) if f.kind == "kill" and f.at_s <= clock.now()), 3.0)
                clock.sleep(restart)
        watch.stop()
    wall_s = time.perf_counter() - started
    dataset = read_dataset(out / "dataset", on_bad="skip")
    kills = [s for s in segments if s.killed]
    worst = max(watch.spells, key=lambda s: s.driven_s, default=None)
    writers = [w for s in segments for w in s.writers]
    pairs = transitions(dataset.records)
    restarts = [w["after_seq"] for w in writers[1:]]
    kill_cuts = [w["after_seq"] for w in writers if w["after_kill"]]
    crossed = crossing(pairs, restarts)
    session_problems, empty_writers = restart_problems(dataset.records, writers)
    limit_bytes = int(memory_log_mb * 2**20)
    memory_log = memory_log_report(out / "memory" / "memory.sqlite", limit_bytes)
    checks = {
        "dataset_reads_clean": not dataset.problems,
        "records_lost_per_kill_at_most_1": all(s.records_lost <= (1 if s.killed else 0) for s in segments),
        "restarts_begin_new_sessions": not session_problems,
        "no_transition_crosses_a_cut": not crossed,
        "memory_log_readable": not memory_log["problems"],
        "memory_log_within_limit": memory_log["largest_bytes"] <= limit_bytes * (1 + MEMORY_LOG_SLACK),
        "never_moving_unattended_over_2_s": worst is None or worst.driven_s <= UNATTENDED_LIMIT_S,
    }
    return {
        "minutes": minutes, "seed": seed, "robot_time_s": round(clock.now(), 1), "wall_s": round(wall_s, 1),
        "speedup": round(clock.now() / wall_s, 1) if wall_s else None,
        "faults": {kind: sum(1 for f in plan if f.kind == kind) for kind in KINDS},
        "kills": len(kills), "brain_errors": [s.error for s in segments if s.error],
        "records": len(dataset.records), "dataset_problems": dataset.problems[:10],
        "records_lost": sum(s.records_lost for s in segments),
        "training_restarts": sum(s.training_restarts for s in segments),
        "training_stops": _summed([s.training_stops for s in segments]),
        "reconnects": sum(s.reconnects for s in segments),
        "sessions": {"in_dataset": len({r.session for r in dataset.records}), "writers": len(writers),
                     "restarts": len(restarts), "after_kills": len(kill_cuts),
                     "writers_without_records": empty_writers, "problems": session_problems[:10]},
        "transitions": {"formed": len(pairs), "crossing_a_cut": len(crossed),
                        "crossing_a_kill": len(crossing(pairs, kill_cuts)), "crossed": crossed[:10]},
        "memory_log": {**memory_log, "entries_lost_at_kills": sum(s.memory_entries_lost for s in segments)},
        "unattended": {kind: {"spells": sum(1 for s in watch.spells if s.kind == kind),
                              "longest_s": round(max((s.end_s - s.start_s for s in watch.spells if s.kind == kind),
                                                     default=0.0), 2),
                              "max_driven_s": round(max((s.driven_s for s in watch.spells if s.kind == kind),
                                                        default=0.0), 2)}
                       for kind in ("silent", "deaf", "dead")},
        "checks": checks, "ok": all(checks.values()),
        "segments": [asdict(s) for s in segments],
    }


def _summed(counters: list[dict]) -> dict:
    total: dict = {}
    for counter in counters:
        for key, n in counter.items():
            total[key] = total.get(key, 0) + n
    return total


def report(result: dict) -> str:
    lines = [
        f"soak: {result['robot_time_s'] / 60:.1f} min of robot time in {result['wall_s']:.0f} s "
        f"({result['speedup']}x), seed {result['seed']}",
        "faults: " + ", ".join(f"{kind} {n}" for kind, n in result["faults"].items()),
        f"records {result['records']}, lost {result['records_lost']} over {result['kills']} kills; "
        f"training stopped itself and was restarted {result['training_restarts']}x; "
        f"{result['reconnects']} reconnects; brain errors {len(result['brain_errors'])}",
    ]
    sessions, steps, mlog = result["sessions"], result["transitions"], result["memory_log"]
    lines += [
        f"sessions {sessions['in_dataset']} in the dataset from {sessions['writers']} writers "
        f"({sessions['restarts']} restarts, {sessions['after_kills']} after kills, "
        f"{sessions['writers_without_records']} without records); transitions {steps['formed']}, "
        f"{steps['crossing_a_cut']} crossing a restart, {steps['crossing_a_kill']} a kill",
        f"memory log: {len(mlog['files'])} files, {mlog['entries']} entries decoded over {mlog['runs']} runs "
        f"({mlog['entries_lost_at_kills']} lost in the writer's queue at kills); largest "
        f"{mlog['largest_file']} {mlog['largest_bytes'] / 2**20:.2f} MiB of a {mlog['limit_bytes'] / 2**20:.2f} MiB "
        f"limit ({100 * mlog['largest_share_of_limit']:.0f}%); the folder {mlog['folder_bytes'] / 2**20:.1f} MiB",
    ]
    for kind, u in result["unattended"].items():
        lines.append(f"unattended ({kind}): {u['spells']} spells, longest {u['longest_s']:.1f} s, "
                     f"wheels driven at most {u['max_driven_s']:.2f} s into one")
    lines += [f"check {name}: {'ok' if passed else 'FAILED'}" for name, passed in result["checks"].items()]
    lines += [f"dataset problem: {p}" for p in result["dataset_problems"]]
    lines += [f"session problem: {p}" for p in sessions["problems"]]
    lines += [f"transition across a restart: seq {a} -> {b}" for a, b in steps["crossed"]]
    lines += [f"memory log problem: {p}" for p in mlog["problems"][:10]]
    lines += [f"brain error: {e}" for e in result["brain_errors"][:5]]
    return "\n".join(lines)


@click.command()
@click.option("--minutes", default=60.0, show_default=True, type=click.FloatRange(min=1.0),
              help="Simulated robot time [min].")
@click.option("--seed", default=1, show_default=True, type=int)
@click.option("--memory-log-mb", default=MEMORY_LOG_MB, show_default=True, type=click.FloatRange(min=0.1),
              help="Size limit of one memory log file [MiB] (the daemon's memory_log_max_mb).")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Folder for the dataset and the memory log (default: a new temporary folder); "
                   "must not hold them yet.")
@click.option("--json", "json_path", type=click.Path(dir_okay=False, path_type=Path), default=None)
def main(minutes: float, seed: int, memory_log_mb: float, out: Path | None, json_path: Path | None) -> None:
    """Train on the simulator with injected faults; exit 1 if a check fails."""
    logging.basicConfig(level=logging.ERROR)
    out = out or Path(tempfile.mkdtemp(prefix="robot-brain-soak-"))
    if (out / "dataset").exists() or (out / "memory").exists():
        problem = click.ClickException(f"{out} holds a dataset or memory log: give --out a new folder")
        problem.exit_code = 2
        raise problem
    if sys.stderr.isatty():
        with click.progressbar(length=int(minutes * 60), label="soaking (robot s)", file=sys.stderr) as bar:
            shown = [0]

            def progress(robot_s: float) -> None:
                bar.update(int(robot_s) - shown[0])
                shown[0] = int(robot_s)

            result = soak(minutes, seed, out, progress, memory_log_mb)
    else:
        result = soak(minutes, seed, out, memory_log_mb=memory_log_mb)
    result["dataset"] = str(out / "dataset")
    result["memory_log"]["path"] = str(out / "memory" / "memory.sqlite")
    click.echo(report(result))
    if json_path is not None:
        try:
            json_path.write_text(json.dumps(result, indent=2) + "\n")
        except OSError as exc:
            problem = click.ClickException(f"cannot write {json_path}: {exc.strerror}: choose a folder that exists")
            problem.exit_code = 2
            raise problem from None
    sys.exit(0 if result["ok"] else 1)


if __name__ == "__main__":
    main()
