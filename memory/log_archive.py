"""The memory log's read side: its files (the current one and the rotated ones),
their format check, and queries and summaries across them (``MemoryLogArchive``).
The layout and the tables are described in ``memory.log``.
"""

from __future__ import annotations

import json
import math
import os
import re
import sqlite3
import time
from contextlib import closing
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator

from memory.errors import MemoryStoreError
from memory.log_values import decode_value

LOG_FORMAT = "robot-brain memory log 1"
DEFAULT_LOG_PATH = Path("robot-brain-data") / "memory" / "memory.sqlite"


def rotated_path(path: Path, index: int) -> Path:
    """``memory.sqlite`` -> ``memory.<index>.sqlite``."""
    return path.with_name(f"{path.stem}.{index}{path.suffix}")



@dataclass(frozen=True)
class LogRow:
    """One stored entry as read back from a log file."""

    file: Path  # the SQLite file holding the row
    run: int
    id: int
    name: str
    timestamp: float  # [s] on the run's clock
    kind: str
    type: str  # Python type name of the value that was put
    text: str  # the stored JSON text
    wall_offset_s: float | None  # [s] of the run; None for simulated time

    @property
    def wall_time_s(self) -> float | None:
        """Unix time [s] of the entry, when the run used the real clock."""
        return None if self.wall_offset_s is None else self.timestamp + self.wall_offset_s

    @property
    def picture_path(self) -> Path | None:
        return self.file.parent / json.loads(self.text) if self.kind == "picture" else None

    def value(self) -> Any:
        return decode_value(self.kind, self.text, self.file.parent)


@dataclass(frozen=True)
class NameSummary:
    name: str
    count: int
    first_s: float  # [s] oldest timestamp
    last_s: float  # [s] newest timestamp


@dataclass(frozen=True)
class LogRun:
    run: int
    started_wall_s: float  # [s] Unix time the writer opened the log
    wall_offset_s: float | None
    clock: str  # class name of the clock that stamped the entries
    count: int
    first_s: float | None
    last_s: float | None


def _log_error(path: Path, exc: BaseException) -> MemoryStoreError:
    reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return MemoryStoreError(
        f"{path}: not a readable memory log ({reason}); move it aside or give another log path"
    )


def _check_format(conn: sqlite3.Connection, path: Path) -> int:
    """Validate one open file; return its generation."""
    try:
        tables = {row[0] for row in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        meta = dict(conn.execute("SELECT key, value FROM meta").fetchall()) if "meta" in tables else {}
    except sqlite3.Error as exc:
        raise _log_error(path, exc) from exc
    found = meta.get("format")
    if found != LOG_FORMAT and str(found).startswith(LOG_FORMAT.rsplit(" ", 1)[0]):
        raise MemoryStoreError(f"{path}: a memory log of another format ({found!r}, this is {LOG_FORMAT!r}); use the robot-brain that wrote it")
    if found != LOG_FORMAT or not {"entries", "runs"} <= tables or not str(meta.get("generation", "")).isdigit():
        raise MemoryStoreError(f"{path}: an SQLite file but not a robot-brain memory log; give another log path")
    return int(meta["generation"])


def _connect_read(path: Path) -> tuple[sqlite3.Connection, int]:
    # Read-write (never create) when allowed: the last connection to close then
    # tidies the -wal/-shm files away, which a read-only one cannot.
    uri = path.resolve().as_uri()
    try:
        try:
            conn = sqlite3.connect(f"{uri}?mode=rw", uri=True)
        except sqlite3.OperationalError:
            conn = sqlite3.connect(f"{uri}?mode=ro", uri=True)
    except sqlite3.Error as exc:
        raise _log_error(path, exc) from exc
    try:
        return conn, _check_format(conn, path)
    except BaseException:
        conn.close()
        raise


def _fetchall(path: Path, conn: sqlite3.Connection, sql: str, args: list | tuple = ()) -> list[tuple]:
    try:
        return conn.execute(sql, args).fetchall()
    except sqlite3.Error as exc:
        raise _log_error(path, exc) from exc


_GLOB_CHARS = re.compile(r"[*?\[]")
_READ_ATTEMPTS = 4  # tries of a summary when a rotation moves the files under it


class MemoryLogArchive:
    """Read side of a log: the current file and its rotated predecessors.

    Never writes, so it can look into the log of a brain that is running (WAL mode
    lets it read what was committed while the writer goes on). A rotation can move
    files under a reader: summaries then start again on the new files; a query that
    has already returned rows stops with a ``MemoryStoreError`` saying so.
    """

    def __init__(self, path: str | os.PathLike = DEFAULT_LOG_PATH) -> None:
        self.path = Path(path)

    def rotated(self) -> dict[int, Path]:
        """Rotated files by index (1 = the newest)."""
        found: dict[int, Path] = {}
        head, tail = f"{self.path.stem}.", self.path.suffix
        try:
            names = os.listdir(self.path.parent)
        except OSError:
            names = []
        for name in names:
            if name.startswith(head) and name.endswith(tail):
                middle = name[len(head) : len(name) - len(tail)]
                if middle.isdigit():
                    found[int(middle)] = self.path.with_name(name)
        return found

    def files(self) -> list[Path]:
        """Existing files, oldest first (``memory.N.sqlite`` ... ``memory.sqlite``)."""
        rotated = self.rotated()
        ordered = [rotated[index] for index in sorted(rotated, reverse=True)]
        if self.path.exists():
            ordered.append(self.path)
        return ordered

    def _snapshot(self) -> list[tuple[Path, int]]:
        """The files with their inodes: a rotation changes these."""
        found = []
        for path in self.files():
            try:
                found.append((path, path.stat().st_ino))
            except OSError:
                pass
        return found

    def _checked_files(self) -> tuple[list[Path], list[tuple[Path, int]]]:
        for attempt in range(_READ_ATTEMPTS):
            snapshot = self._snapshot()
            if not snapshot:
                if attempt + 1 < _READ_ATTEMPTS:
                    # a rotation renames the files one by one: between two renames
                    # a listing can catch none
                    time.sleep(0.01 * (attempt + 1))
                    continue
                raise MemoryStoreError(
                    f"{self.path}: no memory log here; give the log a brain wrote with --log PATH"
                )
            try:
                for path, _ in snapshot:
                    conn, _ = _connect_read(path)
                    conn.close()
                return [path for path, _ in snapshot], snapshot
            except MemoryStoreError:
                if attempt + 1 == _READ_ATTEMPTS or self._snapshot() == snapshot:
                    raise
        raise AssertionError("unreachable")

    def _each_file(self, files: list[Path]) -> Iterator[tuple[Path, sqlite3.Connection]]:
        # A rotation during the walk can show one file under two names: its
        # generation tells them apart.
        seen: set[int] = set()
        for path in files:
            try:
                conn, generation = _connect_read(path)
            except MemoryStoreError:
                if not path.exists():
                    continue  # rotated away since listed: its rows are under the next name
                raise
            with closing(conn):
                if generation in seen:
                    continue
                seen.add(generation)
                yield path, conn

    def _summarise(self, read: Callable[[Path, sqlite3.Connection], None], reset: Callable[[], None]) -> None:
        """Run ``read`` on every file; start again (after ``reset``) if a rotation
        moved the files meanwhile."""
        for attempt in range(_READ_ATTEMPTS):
            files, snapshot = self._checked_files()
            try:
                for path, conn in self._each_file(files):
                    read(path, conn)
                return
            except MemoryStoreError:
                if attempt + 1 == _READ_ATTEMPTS or self._snapshot() == snapshot:
                    raise
                reset()

    def query(
        self,
        name: str | None = None,
        since: float | None = None,
        until: float | None = None,
        limit: int | None = None,
        run: int | None = None,
        newest: bool = False,
    ) -> Iterator[LogRow]:
        """Rows in time order, across rotated files.

        ``name``: exact, or a glob (``sonar.*``); None = every name. ``since`` /
        ``until`` [s]: inclusive bounds on the timestamp. ``run``: one run (None:
        all, in the order they were written). ``limit``: at most that many rows, the
        oldest ones, or the newest ones (still in time order) with ``newest``.
        Bad or corrupt files raise ``MemoryStoreError`` before any row is returned.
        """
        files, snapshot = self._checked_files()
        where, params = [], []
        if name is not None:
            where.append("e.name GLOB ?" if _GLOB_CHARS.search(name) else "e.name = ?")
            params.append(name)
        if since is not None:
            where.append("e.timestamp >= ?")
            params.append(float(since))
        if until is not None:
            where.append("e.timestamp <= ?")
            params.append(float(until))
        if run is not None:
            where.append("e.run = ?")
            params.append(int(run))
        if limit is not None and limit <= 0:
            return iter(())
        if newest:
            picked = list(self._rows(list(reversed(files)), snapshot, where, params, limit, "DESC"))
            return iter(reversed(picked))
        return self._rows(files, snapshot, where, params, limit, "ASC")

    def _rows(self, files, snapshot, where, params, limit, direction) -> Iterator[LogRow]:
        sql = (
            "SELECT e.run, e.id, e.name, e.timestamp, e.kind, e.type, e.value, r.wall_offset_s"
            " FROM entries e LEFT JOIN runs r ON r.run = e.run"
            + (" WHERE " + " AND ".join(where) if where else "")
            + f" ORDER BY e.run {direction}, e.timestamp {direction}, e.id {direction}"
        )
        remaining = limit
        try:
            for path, conn in self._each_file(files):
                if remaining is not None and remaining <= 0:
                    return
                bounded = sql + (" LIMIT ?" if remaining is not None else "")
                args = params + ([remaining] if remaining is not None else [])
                try:
                    cursor = conn.execute(bounded, args)
                    chunk = cursor.fetchmany(500)
                    while chunk:
                        for run, row_id, row_name, stamp, kind, type_name, text, offset in chunk:
                            yield LogRow(path, run, row_id, row_name, stamp, kind, type_name, text, offset)
                            if remaining is not None:
                                remaining -= 1
                        chunk = cursor.fetchmany(500)
                except sqlite3.Error as exc:
                    raise _log_error(path, exc) from exc
        except MemoryStoreError as exc:
            if self._snapshot() != snapshot:
                raise MemoryStoreError(f"{self.path}: the log rotated while it was read; run the query again") from exc
            raise

    def names(self, run: int | None = None) -> list[NameSummary]:
        """Every name with its count and time range [s], sorted by name."""
        merged: dict[str, list] = {}
        sql = "SELECT name, count(*), min(timestamp), max(timestamp) FROM entries"
        sql += " WHERE run = ? GROUP BY name" if run is not None else " GROUP BY name"

        def read(path: Path, conn: sqlite3.Connection) -> None:
            for name, count, first, last in _fetchall(path, conn, sql, [run] if run is not None else []):
                _merge_range(merged.setdefault(name, [0, math.inf, -math.inf]), count, first, last)

        self._summarise(read, merged.clear)
        return [NameSummary(name, *merged[name]) for name in sorted(merged)]

    def runs(self) -> list[LogRun]:
        """Every run found in the files, oldest first."""
        described: dict[int, tuple[float, float | None, str]] = {}
        counted: dict[int, list] = {}

        def read(path: Path, conn: sqlite3.Connection) -> None:
            for run, started, offset, clock in _fetchall(path, conn, "SELECT run, started_wall_s, wall_offset_s, clock FROM runs"):
                described.setdefault(run, (started, offset, clock))
            sql = "SELECT run, count(*), min(timestamp), max(timestamp) FROM entries GROUP BY run"
            for run, count, first, last in _fetchall(path, conn, sql):
                _merge_range(counted.setdefault(run, [0, math.inf, -math.inf]), count, first, last)

        def reset() -> None:
            described.clear()
            counted.clear()

        self._summarise(read, reset)
        result = []
        for run in sorted(set(described) | set(counted)):
            started, offset, clock = described.get(run, (math.nan, None, "unknown"))
            count, first, last = counted.get(run, [0, None, None])
            result.append(LogRun(run, started, offset, clock, count, first, last))
        return result

    def newest_timestamp(self, run: int | None = None) -> float | None:
        """The newest timestamp [s] in the log (of one run), or None if empty."""
        stamps: list[float] = []
        sql = "SELECT max(timestamp) FROM entries" + (" WHERE run = ?" if run is not None else "")

        def read(path: Path, conn: sqlite3.Connection) -> None:
            ((stamp,),) = _fetchall(path, conn, sql, [run] if run is not None else [])
            if stamp is not None:
                stamps.append(stamp)

        self._summarise(read, stamps.clear)
        return max(stamps, default=None)


def _merge_range(seen: list, count: int, first: float, last: float) -> None:
    seen[0] += count
    seen[1] = min(seen[1], first)
    seen[2] = max(seen[2], last)
