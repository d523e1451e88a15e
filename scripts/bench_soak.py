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
the learners form (``segments_of`` of the pose map, ``_follows`` of the cluster
model) pairs a record from before a restart with one after it; the memory log
reads back (every file opens, every entry decodes) and no file (its -wal, -shm and
pictures included) is over its size limit + 10%; and the robot never moving
unattended for more than 2 s (unattended: its SIPs do not reach the brain, its
commands do not reach the robot, or no brain runs; measured from the firmware's
own record of when it last drove the wheels, 10 ms steps). Figures are printed and
written as JSON.

    python scripts/bench_soak.py [--minutes 60] [--seed 1] [--memory-log-mb 4] [--out DIR] [--json soak.json]
"""

from __future__ import annotations

import json
import logging
import math
import queue
import random
import sqlite3
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import click
import numpy as np

from body.errors import BodyError
from body.fakerobot import FakePioneer, fake_robot
from brain.config import BrainConfig
from brain.learning.pose_map import segments_of
from brain.processing import _follows
from brain.session import RobotSession
from memory import names
from memory.clock import Clock, VirtualClock
from memory.dataset import Record, read_dataset
from memory.errors import MemoryStoreError
from memory.log import PICTURES_DIR, MemoryLog, MemoryLogArchive

KINDS = ("silent", "deaf", "noise", "camera", "kill")
DURATIONS_S = {"silent": (1.5, 12.0), "deaf": (1.5, 12.0), "noise": (10.0, 60.0), "camera": (1.0, 8.0),
               "kill": (2.5, 5.0)}  # [s] kill: the wait before the restart
GAP_S = (40.0, 100.0)  # [s] robot time between two faults
NOISE = 0.01  # fraction of bytes dropped, and again of bytes corrupted
WATCH_PERIOD_S = 0.05  # [s] how often the watch looks at the robot
UNATTENDED_LIMIT_S = 2.0  # [s]
ROBOT_NAME = "soak"
MEMORY_LOG_MB = 4.0  # [MiB] per memory log file: an hour's camera frames rotate it many times
MEMORY_LOG_SLACK = 0.10  # a file may overshoot its limit by this share


@dataclass
class Fault:
    at_s: float  # [s, robot time]
    kind: str
    duration_s: float


def fault_plan(minutes: float, seed: int) -> list[Fault]:
    """Faults at seeded times, the kinds in shuffled rounds so each comes up evenly."""
    rng = random.Random(seed)
    plan, t, kinds = [], 0.0, []
    while True:
        t += rng.uniform(*GAP_S)
        if t >= minutes * 60.0 - 20.0:
            return plan
        if not kinds:
            kinds = list(KINDS)
            rng.shuffle(kinds)
        kind = kinds.pop()
        plan.append(Fault(round(t, 2), kind, round(rng.uniform(*DURATIONS_S[kind]), 2)))


class StallingCamera:
    """The session's camera, with reads that hang until ``stalled_until_s``."""

    def __init__(self, camera, clock: Clock) -> None:
        self.camera = camera
        self.clock = clock
        self.stalled_until_s = -math.inf

    def read(self):
        wait_s = self.stalled_until_s - self.clock.now()
        if wait_s > 0:
            self.clock.sleep(wait_s)
        return self.camera.read()

    def close(self) -> None:
        self.camera.close()


@dataclass
class Spell:
    kind: str  # silent, deaf, dead (between a kill and the next brain's connect)
    start_s: float
    end_s: float = math.nan
    driven_s: float = 0.0  # [s] how long after the start the firmware still drove the wheels


@dataclass
class Watch:
    """A clock participant that applies the link and camera faults when due and
    measures every spell in which nobody attends the robot."""

    clock: Clock
    plan: list[Fault]
    spells: list[Spell] = field(default_factory=list)
    robot: FakePioneer | None = None
    camera: StallingCamera | None = None
    dead: bool = False  # no brain connected: from a kill to the next brain's connect
    kill_due: bool = False
    _ends: list = field(default_factory=list)  # (time, undo)
    _next: int = 0
    _spell: Spell | None = None
    _spell_robot: FakePioneer | None = None
    _stop: bool = False

    def start(self) -> "Watch":
        self._thread = self.clock.start_thread(self._run, "soak-watch")
        return self

    def stop(self) -> None:
        self._stop = True
        self.clock.notify()
        self.clock.join(self._thread, 5.0)

    def attach(self, robot: FakePioneer, camera: StallingCamera) -> None:
        self.robot, self.camera, self.dead = robot, camera, False

    def _run(self) -> None:
        while not self._stop:
            self.clock.wait_for(lambda: self._stop, WATCH_PERIOD_S)
            now = self.clock.now()
            for end in [e for e in self._ends if e[0] <= now]:
                self._ends.remove(end)
                end[1]()
            while self._next < len(self.plan) and self.plan[self._next].at_s <= now:
                self._begin(self.plan[self._next])
                self._next += 1
            self._observe(now)

    def _begin(self, fault: Fault) -> None:
        robot, until = self.robot, self.clock.now() + fault.duration_s
        if fault.kind == "kill":
            self.kill_due = True
        elif robot is None or self.dead:
            return
        elif fault.kind == "silent":
            robot.go_silent()
            self._ends.append((until, robot.speak_again))
        elif fault.kind == "deaf":
            robot.go_deaf()
            self._ends.append((until, robot.hear_again))
        elif fault.kind == "noise":
            robot.drop = robot.corrupt = NOISE
            self._ends.append((until, lambda: setattr(robot, "drop", 0.0) or setattr(robot, "corrupt", 0.0)))
        elif fault.kind == "camera" and self.camera is not None:
            self.camera.stalled_until_s = until

    def _observe(self, now: float) -> None:
        robot = self.robot
        kind = "dead" if self.dead else "silent" if robot and robot.silent else "deaf" if robot and robot.deaf else None
        spell = self._spell
        if spell is not None and (kind is None or kind != spell.kind):
            spell.end_s = now
            self.spells.append(spell)
            self._spell = spell = None
        if kind is not None and spell is None:
            self._spell = spell = Spell(kind, now)
            self._spell_robot = robot
        if spell is not None and self._spell_robot is not None:
            driven = self._spell_robot.last_driven_s
            if driven is not None and driven >= spell.start_s:
                spell.driven_s = max(spell.driven_s, driven - spell.start_s)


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


def transitions(records: list[Record]) -> list[tuple[int, int]]:
    """The (seq, next seq) pairs the learners take as transitions in one dataset's
    records (log order): the pose map's (``segments_of``) and the cluster model's
    (``_follows``), together."""
    if len(records) < 2:
        return []
    seqs = np.array([r.seq for r in records], dtype=np.int64)
    sessions = np.array([r.session for r in records], dtype=np.int64)
    segment = segments_of(np.zeros(len(records), dtype=np.int64), seqs, sessions)
    steps = (segment[1:] == segment[:-1]) | _follows(records)
    return [(records[i].seq, records[i + 1].seq) for i in np.flatnonzero(steps)]


def crossing(pairs: list[tuple[int, int]], cuts: list[int]) -> list[tuple[int, int]]:
    """The pairs that join a record up to a cut (a seq: the last record before a
    restart) with one after it."""
    cuts = sorted(set(cuts))
    return [(a, b) for a, b in pairs
            if any(min(a, b) <= cut < max(a, b) for cut in cuts)]


def restart_problems(records: list[Record], writers: list[dict]) -> tuple[list[str], int]:
    """Whether each writer's first record (after ``after_seq``, before the next
    writer's) carries that writer's session, newer than every session before it.
    The problems, and how many writers wrote no record to check."""
    problems, empty = [], 0
    for k, writer in enumerate(writers):
        until = writers[k + 1]["after_seq"] if k + 1 < len(writers) else math.inf
        mine = [r for r in records if writer["after_seq"] < r.seq <= until]
        if not mine:
            empty += 1
            continue
        first = min(mine, key=lambda r: r.seq)
        before = [r.session for r in records if r.seq <= writer["after_seq"]]
        if first.session != writer["session"]:
            problems.append(f"writer {k + 1}: first record seq {first.seq} carries session {first.session}, "
                            f"its writer's is {writer['session']}")
        elif before and first.session <= max(before):
            problems.append(f"writer {k + 1}: first record seq {first.seq} carries session {first.session}, "
                            f"not newer than session {max(before)} before it")
    return problems, empty


def memory_log_report(path: Path, limit_bytes: int) -> dict:
    """Every file of the memory log at ``path``: opened on its own (integrity
    check, format, entry count) and measured as its writer counts it (the file, its
    -wal and -shm, its pictures folder); then every entry read back and decoded
    through the archive, as ``brain memory`` reads it."""
    archive = MemoryLogArchive(path)
    files, problems, stored = [], [], 0
    for file in archive.files():
        size = sum(Path(f"{file}{suffix}").stat().st_size for suffix in ("", "-wal", "-shm")
                   if Path(f"{file}{suffix}").exists())
        entries = None
        try:
            conn = sqlite3.connect(f"{file.resolve().as_uri()}?mode=ro", uri=True)
            try:
                (integrity,) = conn.execute("PRAGMA integrity_check").fetchone()
                meta = dict(conn.execute("SELECT key, value FROM meta").fetchall())
                (entries,) = conn.execute("SELECT count(*) FROM entries").fetchone()
            finally:
                conn.close()
            if integrity != "ok":
                problems.append(f"{file.name}: integrity check says {integrity!r}")
            pictures = path.parent / PICTURES_DIR / f"{path.stem}-{int(meta['generation']):06d}"
            if pictures.is_dir():
                size += sum(item.stat().st_size for item in pictures.iterdir() if item.is_file())
            stored += entries
        except (sqlite3.Error, KeyError, ValueError) as exc:
            problems.append(f"{file.name}: does not open ({exc})")
        files.append({"file": file.name, "bytes": size, "entries": entries})
    decoded = 0
    try:
        for row in archive.query():
            try:
                row.value()
                decoded += 1
            except (MemoryStoreError, ValueError, TypeError) as exc:
                if len(problems) < 10:
                    problems.append(f"{row.file.name} entry {row.id} ({row.name}): does not decode ({exc})")
        runs = len(archive.runs())
    except MemoryStoreError as exc:
        problems.append(str(exc))
        runs = 0
    if not files:
        problems.append(f"{path}: no memory log written")
    elif decoded != stored:
        problems.append(f"{decoded} entries decoded of {stored} stored")
    folder_bytes = sum(item.stat().st_size for item in path.parent.rglob("*") if item.is_file()) \
        if path.parent.is_dir() else 0
    largest = max(files, key=lambda f: f["bytes"], default={"file": None, "bytes": 0})
    return {"files": files, "entries": decoded, "runs": runs, "limit_bytes": limit_bytes,
            "largest_file": largest["file"], "largest_bytes": largest["bytes"],
            "largest_share_of_limit": round(largest["bytes"] / limit_bytes, 3),
            "folder_bytes": folder_bytes, "problems": problems}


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
