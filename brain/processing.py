"""From recorded datasets to a model: the work behind ``brain process``.

The thesis's training pipeline (4.3.1) after data gathering: every picture's PHOG
vector (parallel, cached), clustering into states, and the transition counts
C(s, a, s') from consecutive log rows -- the row's picture state, the row's action,
the next row's picture state -- within each dataset (a transition never crosses
from one day's run into another's, nor over a picture left out as bad or a gap in
the sequence numbers left by a crash). Enforced actions ("obstacle") are counted
like chosen ones; the navigator just never chooses them.

``build_model`` is plain synchronous work with a progress callback, so the CLI
shows progress bars and the brain daemon can run it off its loop and poll.
"""

from __future__ import annotations

import hashlib
import os
from contextlib import nullcontext
from dataclasses import dataclass, field
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Callable, ContextManager, Sequence

import numpy as np

from brain.extraction import FeatureExtractor, content_key
from brain.learning.errors import LearningError
from brain.learning.model_store import Model
from brain.learning.phog import PhogSettings
from brain.learning.states import METHODS, cluster_states, estimate_cluster_count
from brain.learning.transitions import TransitionCounts
from memory.dataset import Dataset, DatasetError

# progress(label, total) -> a context manager whose value is advance(n).
Progress = Callable[[str, int], ContextManager[Callable[[int], None]]]
Report = Callable[[str], None]


@dataclass(frozen=True)
class ProcessOptions:
    """What ``brain process`` was asked: clustering method, state count (None =
    estimate from ``area_m2`` and ``step_mm``, thesis 4.3.1), PCA components (None =
    no PCA), what to do with bad pictures, the seed, the feature settings and cache,
    and which actions the robot suffers rather than chooses."""

    method: str = "neural-gas"
    clusters: int | None = None
    pca: int | None = None
    area_m2: float | None = None  # [m^2] explored floor area, for clusters=None
    step_mm: float | None = None  # [mm] the exploration's step length, for clusters=None
    headings: int = 4  # distinct views per place (four 90 deg turns)
    on_bad: str = "stop"
    seed: int = 0
    settings: PhogSettings = field(default_factory=PhogSettings)
    cache_dir: Path | None = None
    workers: int = 2
    enforced_actions: tuple[str, ...] = ("obstacle",)

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise LearningError(f"clustering method must be one of {', '.join(METHODS)}, "
                                f"not {self.method!r}")
        if self.on_bad not in ("stop", "skip"):
            raise LearningError(f"on_bad must be 'stop' or 'skip', not {self.on_bad!r}")
        if self.clusters is not None and self.clusters < 1:
            raise LearningError(f"the number of clusters must be at least 1, got {self.clusters}")
        if self.clusters is None and (self.area_m2 is None or self.step_mm is None):
            raise LearningError("--clusters auto needs --area-m2 and --step-mm (the explored "
                                "area and the exploration step), or give --clusters N")
        if self.pca is not None and self.pca < 1:
            raise LearningError(f"--pca needs at least 1 component, got {self.pca}")

    def cluster_count(self) -> int:
        if self.clusters is not None:
            return self.clusters
        return estimate_cluster_count(self.area_m2 * 1e6, self.step_mm, self.headings)


@dataclass(frozen=True)
class ProcessSummary:
    """What came out, for the CLI's last lines."""

    pictures: int  # described and clustered
    skipped: int  # left out as bad (on_bad="skip")
    states: int
    empty_states: int  # states no training picture is nearest to
    transitions: int
    actions: tuple[str, ...]

    @classmethod
    def of(cls, model: Model) -> "ProcessSummary":
        training = model.provenance.get("training", {})
        return cls(pictures=int(training.get("pictures", 0)),
                   skipped=int(training.get("skipped", 0)),
                   states=model.n_states, empty_states=int(training.get("empty_states", 0)),
                   transitions=int(model.counts.total_transitions()),
                   actions=tuple(model.actions))


def no_progress(label: str, total: int) -> ContextManager[Callable[[int], None]]:
    return nullcontext(lambda n: None)


def build_model(datasets: Sequence[Dataset], options: ProcessOptions,
                progress: Progress | None = None, report: Report | None = None) -> Model:
    """Features, states and transition counts of ``datasets`` as one Model."""
    progress = progress or no_progress
    records = [record for dataset in datasets for record in dataset.records]
    if not records:
        names = ", ".join(str(d.folder) for d in datasets)
        raise DatasetError(f"{names}: no usable rows to learn from; record a dataset first")

    extractor = FeatureExtractor(options.settings, cache_dir=options.cache_dir,
                                 workers=options.workers, on_bad=options.on_bad, report=report)
    with progress("features", len(records)) as advance:
        extracted = extractor.extract(records, progress=advance)
    if options.on_bad == "skip":
        features, kept = extracted
    else:
        features, kept = extracted, np.arange(len(records))
    k = options.cluster_count()
    if len(kept) < k:
        raise LearningError(f"{k} states asked for but only {len(kept)} usable pictures; "
                            f"record more or use --clusters N with N <= {len(kept)}")

    with progress(f"clustering ({options.method}, {k} states)", 1) as advance:
        quantizer = cluster_states(features, method=options.method, k=k, pca=options.pca,
                                   seed=options.seed)
        advance(1)
    labels = np.full(len(records), -1, dtype=np.int64)
    labels[kept] = quantizer.assign(features)

    actions = _action_names(datasets)
    counts = TransitionCounts(k, actions)
    action_index = {name: i for i, name in enumerate(actions)}
    provenance_rows = []
    offset = 0
    with progress("transitions", len(datasets)) as advance:
        for dataset in datasets:
            n = len(dataset.records)
            states = labels[offset:offset + n]
            seqs = np.array([r.seq for r in dataset.records], dtype=np.int64)
            steps = (states[:-1] >= 0) & (states[1:] >= 0) & (np.diff(seqs) == 1)
            taken = np.array([action_index[r.action] for r in dataset.records[:-1]],
                             dtype=np.int64)
            counts.add_many(states[:-1][steps], taken[steps], states[1:][steps])
            provenance_rows.append(_dataset_provenance(dataset, states, int(steps.sum())))
            offset += n
            advance(1)

    used = np.bincount(labels[labels >= 0], minlength=k)
    enforced = tuple(a for a in options.enforced_actions if a in actions)
    if enforced and len(enforced) == len(actions):
        raise LearningError(f"the datasets hold only enforced actions ({', '.join(enforced)}); "
                            f"nothing the robot could choose was recorded")
    provenance = {
        "created_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "software": f"robot-brain {_version()}",
        "datasets": provenance_rows,
        "pictures_digest": hashlib.blake2b(
            "".join(row["pictures_digest"] for row in provenance_rows).encode(),
            digest_size=16).hexdigest(),
        "training": {"pictures": int(len(kept)), "skipped": int(len(records) - len(kept)),
                     "empty_states": int(np.count_nonzero(used == 0))},
    }
    clustering = {"method": options.method, "clusters": k,
                  "clusters_from": "given" if options.clusters is not None else
                  {"area_m2": options.area_m2, "step_mm": options.step_mm,
                   "headings": options.headings},
                  "pca": options.pca, "seed": options.seed}
    return Model(settings=options.settings, quantizer=quantizer, counts=counts,
                 clustering=clustering, enforced_actions=enforced, provenance=provenance)


def _action_names(datasets: Sequence[Dataset]) -> list[str]:
    """Every action name in the logs, in order of first appearance."""
    names: dict[str, None] = {}
    for dataset in datasets:
        for record in dataset.records:
            names.setdefault(record.action, None)
    return list(names)


def _dataset_provenance(dataset: Dataset, states: np.ndarray, transitions: int) -> dict:
    """Rows, pictures and a digest of the used pictures' contents, so a model can be
    traced to -- and checked against -- the exact pictures it was learnt from."""
    digest = hashlib.blake2b(digest_size=16)
    for record, state in zip(dataset.records, states):
        if state < 0:
            continue
        try:
            digest.update(content_key(Path(record.picture_path).read_bytes()).encode())
        except OSError as exc:
            raise DatasetError(f"{record.where}: cannot read picture {record.picture_path} "
                               f"({exc.strerror})") from exc
    return {"folder": os.fspath(dataset.folder), "rows": len(dataset.records),
            "problems": len(dataset.problems), "pictures": int(np.count_nonzero(states >= 0)),
            "transitions": transitions, "pictures_digest": digest.hexdigest()}


def _version() -> str:
    try:
        return metadata.version("robot-brain")
    except metadata.PackageNotFoundError:
        return "unknown"
