"""PHOG vectors of a whole dataset: in parallel, cached, with bad pictures reported.

Why a cache: a dataset is processed again and again (new clustering settings, one
more exploration day merged in), while its pictures never change. A descriptor is
stored under the hash of the picture file's bytes and the hash of the PHOG settings,
so an unchanged picture is decoded and described once, whatever it is called and in
whichever dataset it lies; changing any setting starts a new cache folder.

Why processes with one OpenCV thread each: OpenCV's own worker threads, on a
two-core machine that also runs the brain and the simulator, make Canny slower, not
faster (``scripts/bench_features.py`` measures it); two processes that each use one
core scale cleanly.

A bad picture (missing, corrupt, or of another size than the first good one, whose
cells would cover other parts of the view) is one line naming the log file, row and
picture. With ``on_bad="stop"`` the first one raises DatasetError; with "skip" each
goes to ``report`` and is left out.
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable, Iterator, Sequence

import cv2
import numpy as np

from brain.learning.errors import LearningError
from brain.learning.phog import PhogSettings, phog_descriptor
from memory.dataset import DatasetError, Record

# Bump when the descriptor's arithmetic changes, so old cache entries are not reused.
DESCRIPTOR_VERSION = 1
ON_BAD = ("stop", "skip")


@dataclass(frozen=True)
class _Picture:
    """One picture to describe and how to name it in a message."""

    index: int
    path: Path
    where: str  # "log.csv:row: picture PATH" for a record, "PATH: picture" for a bare path


@dataclass(frozen=True)
class _Described:
    """What became of one picture: a descriptor and its size, or why there is none."""

    index: int
    descriptor: np.ndarray | None
    size: tuple[int, int] | None  # (width, height) [px]
    problem: str | None  # "missing" or "corrupt"


class DescriptorCache:
    """One .npy file per (picture content, PHOG settings): the descriptor and the
    picture's size, so a cached picture can still be checked against the others."""

    def __init__(self, cache_dir: str | os.PathLike, settings: PhogSettings) -> None:
        kind = _descriptor_kind(settings)
        fingerprint = json.dumps({kind: settings.to_dict(), "version": DESCRIPTOR_VERSION}, sort_keys=True)
        settings_hash = hashlib.sha256(fingerprint.encode()).hexdigest()[:16]
        self.folder = Path(cache_dir) / f"{kind}-{settings_hash}"
        self._dtype = np.dtype(
            [("width", "<i4"), ("height", "<i4"), ("descriptor", "<f4", (settings.descriptor_length,))]
        )
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            settings_file = self.folder / "settings.json"
            if not settings_file.exists():
                settings_file.write_text(fingerprint + "\n", encoding="utf-8")
        except OSError as exc:
            raise LearningError(f"{self.folder}: cannot create the feature cache folder ({exc.strerror}); pass another cache folder") from exc

    def path(self, content_key: str) -> Path:
        return self.folder / f"{content_key}.npy"

    def load(self, content_key: str) -> tuple[np.ndarray, tuple[int, int]] | None:
        """(descriptor, (width, height)) or None if absent or unreadable (then the
        picture is simply described again and the entry rewritten)."""
        try:
            entry = np.load(self.path(content_key), allow_pickle=False)
        except (OSError, ValueError, EOFError):
            return None
        if entry.dtype != self._dtype or entry.shape != (1,):
            return None
        return entry["descriptor"][0].copy(), (int(entry["width"][0]), int(entry["height"][0]))

    def store(self, content_key: str, descriptor: np.ndarray, size: tuple[int, int]) -> None:
        entry = np.zeros(1, dtype=self._dtype)
        entry["width"], entry["height"] = size
        entry["descriptor"][0] = descriptor
        final = self.path(content_key)
        partial = final.with_name(f"{final.stem}.{os.getpid()}.partial.npy")
        try:
            np.save(partial, entry, allow_pickle=False)
            os.replace(partial, final)
        except OSError as exc:
            raise LearningError(f"{final}: cannot write to the feature cache ({exc.strerror}); free disk space or pass another cache folder") from exc


def _descriptor_kind(settings) -> str:
    """The cache folder's prefix: "phog" for PhogSettings, "appearance" for the
    pose map's AppearanceSettings (PHOG beside a thumbnail)."""
    return "phog" if isinstance(settings, PhogSettings) else "appearance"


def content_key(data: bytes) -> str:
    """Hash of a picture file's bytes: equal files share one cache entry."""
    return hashlib.blake2b(data, digest_size=16).hexdigest()


@dataclass(frozen=True)
class _DescribeJob:
    """Decode and describe one picture; picklable, so pool workers can run it."""

    settings: PhogSettings
    cache: DescriptorCache | None

    def __call__(self, picture: _Picture) -> _Described:
        try:
            data = picture.path.read_bytes()
        except OSError:
            return _Described(picture.index, None, None, "missing")
        image = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_COLOR) if data else None
        if image is None:
            return _Described(picture.index, None, None, "corrupt")
        descriptor = self.settings.describe(image) if hasattr(self.settings, "describe") else \
            phog_descriptor(image, self.settings)
        size = (image.shape[1], image.shape[0])
        if self.cache is not None:
            self.cache.store(content_key(data), descriptor, size)
        return _Described(picture.index, descriptor, size, None)


def _init_worker() -> None:
    cv2.setNumThreads(1)


@contextmanager
def _one_opencv_thread() -> Iterator[None]:
    """Describe in this process with one OpenCV thread too (see the module
    docstring), giving the caller its thread count back afterwards."""
    before = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        yield
    finally:
        cv2.setNumThreads(before)


class FeatureExtractor:
    """PHOG vectors (or, given AppearanceSettings, appearance vectors) of many pictures, in ``workers`` processes, through the cache.

    ``cache_dir`` None disables the cache. Fewer than ``pool_min_pictures``
    uncached pictures are described in this process: starting workers costs
    ~0.25 s, the time of ~80 pictures; with two workers that pays from ~160 on.
    """

    def __init__(
        self,
        settings: PhogSettings = PhogSettings(),
        cache_dir: str | os.PathLike | None = None,
        workers: int = 2,
        on_bad: str = "stop",
        report: Callable[[str], None] | None = None,
        pool_min_pictures: int = 160,
    ) -> None:
        if on_bad not in ON_BAD:
            raise ValueError(f"on_bad must be 'stop' or 'skip', not {on_bad!r}")
        self.settings = settings
        self.workers = max(1, int(workers))
        self.on_bad = on_bad
        self.report = report
        self.pool_min_pictures = pool_min_pictures
        self._cache = DescriptorCache(cache_dir, settings) if cache_dir is not None else None

    def extract(
        self,
        records_or_paths: Iterable[Record | str | os.PathLike],
        progress: Callable[[int], None] | None = None,
        on_bad: str | None = None,
        report: Callable[[str], None] | None = None,
    ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """(N, D) float32 descriptors in input order.

        ``progress(n)`` is told of every n pictures done (``click.progressbar``'s
        ``update``). With ``on_bad="skip"`` the answer is ``(descriptors, kept)``,
        ``kept`` being the input indices of the rows, bad pictures left out.
        """
        on_bad = on_bad or self.on_bad
        report = report or self.report
        if on_bad not in ON_BAD:
            raise ValueError(f"on_bad must be 'stop' or 'skip', not {on_bad!r}")
        pictures = [_as_picture(i, item) for i, item in enumerate(records_or_paths)]
        described = self._describe_all(pictures, progress, report, stop_at_missing=(on_bad == "stop"))
        kept, problems = _check(pictures, described)
        if problems and on_bad == "stop":
            raise DatasetError(problems[0] + " (use --on-bad skip to leave such pictures out)")
        for message in problems:
            if report:
                report(message)
        features = np.zeros((len(kept), self.settings.descriptor_length), dtype=np.float32)
        for row, index in enumerate(kept):
            features[row] = described[index].descriptor
        if on_bad == "skip":
            return features, np.asarray(kept, dtype=np.intp)
        return features

    def _describe_all(
        self,
        pictures: Sequence[_Picture],
        progress: Callable[[int], None] | None,
        report: Callable[[str], None] | None,
        stop_at_missing: bool,
    ) -> list[_Described]:
        described: list[_Described | None] = [None] * len(pictures)
        pending: list[_Picture] = []
        for picture in pictures:
            found = self._cached(picture)
            if found is None:
                pending.append(picture)
                continue
            described[picture.index] = found
            if found.problem == "missing" and stop_at_missing:
                raise DatasetError(f"{picture.where} is missing (use --on-bad skip to leave such pictures out)")
            if progress:
                progress(1)
        job = _DescribeJob(self.settings, self._cache)
        for outcome in self._run(job, pending, report):
            described[outcome.index] = outcome
            if progress:
                progress(1)
        return described  # type: ignore[return-value]

    def _cached(self, picture: _Picture) -> _Described | None:
        """The cached outcome, a "missing" outcome, or None if it must be described."""
        if self._cache is None:
            return None if picture.path.is_file() else _Described(picture.index, None, None, "missing")
        try:
            data = picture.path.read_bytes()
        except OSError:
            return _Described(picture.index, None, None, "missing")
        hit = self._cache.load(content_key(data))
        if hit is None:
            return None
        return _Described(picture.index, hit[0], hit[1], None)

    def _run(self, job: _DescribeJob, pending: list[_Picture], report: Callable[[str], None] | None) -> Iterable[_Described]:
        if self.workers == 1 or len(pending) < self.pool_min_pictures:
            with _one_opencv_thread():
                yield from map(job, pending)
            return
        chunk = max(1, min(16, len(pending) // (self.workers * 8)))
        done: set[int] = set()
        context = multiprocessing.get_context("spawn")
        pool = ProcessPoolExecutor(self.workers, mp_context=context, initializer=_init_worker)
        try:
            for outcome in pool.map(job, pending, chunksize=chunk):
                done.add(outcome.index)
                yield outcome
        except BrokenProcessPool as exc:
            # A worker died or could not start (e.g. a main script it cannot
            # re-import): finish in this process rather than fail the whole run.
            if report:
                report(f"feature worker processes failed ({exc}); describing the remaining pictures in this process")
            with _one_opencv_thread():
                yield from map(job, [p for p in pending if p.index not in done])
        finally:
            # On an error or Ctrl-C in the caller, drop the queued pictures at once.
            pool.shutdown(wait=True, cancel_futures=True)


def _as_picture(index: int, item: Record | str | os.PathLike) -> _Picture:
    if isinstance(item, Record):
        return _Picture(index, item.picture_path, f"{item.where}: picture {item.picture_path}")
    path = Path(item)
    return _Picture(index, path, f"{path}: picture")


def _check(pictures: Sequence[_Picture], described: Sequence[_Described]) -> tuple[list[int], list[str]]:
    """Indices of the good pictures and one message per bad one, in input order."""
    kept: list[int] = []
    problems: list[str] = []
    reference: tuple[int, int] | None = None
    reference_where = ""
    for picture, outcome in zip(pictures, described):
        if outcome.problem == "missing":
            problems.append(f"{picture.where} is missing")
        elif outcome.problem == "corrupt":
            problems.append(f"{picture.where} is corrupt or not an image")
        elif reference is not None and outcome.size != reference:
            width, height = outcome.size
            problems.append(
                f"{picture.where} is {width} x {height} px, unlike the {reference[0]} x {reference[1]} px of {reference_where}"
            )
        else:
            if reference is None:
                reference, reference_where = outcome.size, str(picture.path)
            kept.append(picture.index)
    return kept, problems


def default_cache_dir(beside: Path) -> Path:
    """The feature cache used unless --cache or --no-cache says otherwise: one
    ``features-cache`` folder beside the model or dataset folder. Entries are keyed
    by the picture's bytes and the settings, so models and datasets side by side
    share it safely."""
    return Path(beside).resolve().parent / "features-cache"
