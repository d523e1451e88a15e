"""The soak's data checks, on what the brains left behind: the transitions the
learners form from a dataset and those that cross a restart, whether every
writer session begins where it should, and the memory log read back file by file
and entry by entry. ``bench_soak`` runs them after the soak.
"""

from __future__ import annotations

import math
import sqlite3
from pathlib import Path

import numpy as np

from brain.learning.pose_segments import segments_of
from memory.dataset import Record, next_row_follows
from memory.errors import MemoryStoreError
from memory.log import PICTURES_DIR, MemoryLogArchive


def transitions(records: list[Record]) -> list[tuple[int, int]]:
    """The (seq, next seq) pairs the learners take as transitions in one dataset's
    records (log order): the pose map's (``segments_of``) and the cluster model's
    (``next_row_follows``), together."""
    if len(records) < 2:
        return []
    seqs = np.array([r.seq for r in records], dtype=np.int64)
    sessions = np.array([r.session for r in records], dtype=np.int64)
    segment = segments_of(np.zeros(len(records), dtype=np.int64), seqs, sessions)
    steps = (segment[1:] == segment[:-1]) | next_row_follows(records)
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
