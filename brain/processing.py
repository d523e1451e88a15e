"""From recorded datasets to a model: the work behind ``brain process``.

The thesis's training pipeline (4.3.1) after data gathering: every picture's PHOG
vector (parallel, cached), clustering into states, and the transition counts
C(s, a, s') from consecutive log rows -- the row's picture state, the row's action,
the next row's picture state -- within each dataset (a transition never crosses
from one day's run into another's, nor from one writer session into the next (a
restart), nor over a picture left out as bad or a gap in the sequence numbers left
by a crash). Enforced actions ("obstacle") are counted
like chosen ones; the navigator just never chooses them.

``build_pose_model`` is the other learner over the same datasets: appearances
(PHOG and a thumbnail, cached), odometry segments and the relaxed pose map
(``brain.learning.pose_map``) that the pose navigator localizes and plans on.

Both are plain synchronous work with a progress callback, so the CLI shows
progress bars and the brain daemon can run them off its loop and poll.
"""

from __future__ import annotations

import hashlib
import math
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
from brain.learning.model import Model
from brain.learning.phog import PhogSettings
from brain.learning.place_recognition import AppearanceSettings, phog_part, same_spot_distance, thumbnail_part
from brain.learning.pose_map import MapInput, MapSettings, PoseMapResult, build_pose_map
from brain.learning.pose_segments import action_motions, dead_reckoning, segments_of
from brain.learning.pose_model import PoseModel
from brain.learning.states import METHODS, cluster_states, count_lattice_poses, estimate_cluster_count
from brain.learning.transitions import TransitionCounts
from memory.dataset import Dataset, DatasetError, Record, load_picture, next_row_follows
from memory.outcome import BLOCKED_OUTCOMES

# progress(label, total) -> a context manager whose value is advance(n).
Progress = Callable[[str, int], ContextManager[Callable[[int], None]]]
Report = Callable[[str], None]


@dataclass(frozen=True)
class ProcessOptions:
    """What ``brain process`` was asked: clustering method, state count (None =
    ``explored_poses``, the lattice poses the data stands on (``explored_lattice_poses``),
    or, given ``area_m2``, the thesis's area / step^2 x headings), PCA components (None =
    no PCA), what to do with bad pictures, the seed, the feature settings and cache,
    and which actions the robot suffers rather than chooses."""

    method: str = "neural-gas"
    clusters: int | None = None
    pca: int | None = None
    area_m2: float | None = None  # [m^2] explored floor area, for clusters=None (the thesis's estimate)
    step_mm: float | None = None  # [mm] the exploration's step length, for clusters=None
    explored_poses: int | None = None  # lattice poses the data covers, for clusters=None without area_m2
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
        if self.area_m2 is not None and self.step_mm is None:
            raise LearningError("--area-m2 needs --step-mm (the exploration step), or give --clusters N")
        if self.pca is not None and self.pca < 1:
            raise LearningError(f"--pca needs at least 1 component, got {self.pca}")

    def cluster_count(self) -> int:
        if self.clusters is not None:
            return self.clusters
        if self.area_m2 is not None:
            return estimate_cluster_count(self.area_m2 * 1e6, self.step_mm, self.headings)
        if self.explored_poses is not None:
            return max(1, self.explored_poses)
        raise LearningError("--clusters auto needs the explored extent (explored_lattice_poses) or "
                            "--area-m2 and --step-mm, or give --clusters N")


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
    records, features, kept = _described(datasets, options.settings, "features", options, progress, report)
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
            steps = (states[:-1] >= 0) & (states[1:] >= 0) & next_row_follows(dataset.records)
            taken = np.array([action_index[r.action] for r in dataset.records[:-1]],
                             dtype=np.int64)
            counts.add_many(states[:-1][steps], taken[steps], states[1:][steps])
            provenance_rows.append(_dataset_provenance(dataset, states, int(steps.sum())))
            offset += n
            advance(1)

    used = np.bincount(labels[labels >= 0], minlength=k)
    enforced = _enforced(options, actions)
    provenance = {
        "created_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "software": f"robot-brain {_version()}",
        "datasets": provenance_rows,
        "pictures_digest": hashlib.blake2b(
            "".join(row["pictures_digest"] for row in provenance_rows).encode(),
            digest_size=16).hexdigest(),
        "training": {"pictures": int(len(kept)), "skipped": int(len(records) - len(kept)),
                     "empty_states": int(np.count_nonzero(used == 0))},
        "picture_size_px": _picture_size(records[kept[0]]),
    }
    clustering = {"method": options.method, "clusters": k,
                  "clusters_from": "given" if options.clusters is not None else
                  {"area_m2": options.area_m2, "step_mm": options.step_mm,
                   "headings": options.headings} if options.area_m2 is not None else
                  {"explored_poses": options.explored_poses, "step_mm": options.step_mm,
                   "headings": options.headings},
                  "pca": options.pca, "seed": options.seed}
    return Model(settings=options.settings, quantizer=quantizer, counts=counts,
                 clustering=clustering, enforced_actions=enforced, provenance=provenance)


def explored_lattice_poses(datasets: Sequence[Dataset], step_mm: float, headings: int = 4,
                           pose_model: PoseModel | None = None) -> tuple[int, str]:
    """How many step-sized cells x headings the data covers, and from what: the
    pose map's relaxed poses when given (one frame for every dataset), else each
    segment's own odometry (sessions restart it), the largest segment's count (a
    day's run over the same building does not count twice). Odometry's heading
    drifts a few degrees a turn, so over a long run its count is high (about 1.7x
    the truth over 2500 actions of the default arena)."""
    if pose_model is not None and len(pose_model.poses):
        return count_lattice_poses(pose_model.poses, step_mm, headings), "pose map"
    best = 0
    for dataset in datasets:
        records = dataset.records
        if not records:
            continue
        seqs = np.array([r.seq for r in records], dtype=np.int64)
        sessions = np.array([r.session for r in records], dtype=np.int64)
        segment = np.concatenate([[0], np.cumsum(~((np.diff(seqs) == 1) & (sessions[1:] == sessions[:-1])))])
        poses = np.array([(r.odom_x_mm, r.odom_y_mm, math.radians(r.odom_theta_deg)) for r in records])
        for s in np.unique(segment):
            best = max(best, count_lattice_poses(poses[segment == s], step_mm, headings))
    return best, "odometry"


def _described(datasets: Sequence[Dataset], settings, label: str, options: ProcessOptions, progress: Progress,
               report: Report | None) -> tuple[list, np.ndarray, np.ndarray]:
    """Every record of ``datasets``, the descriptors (``settings``: PHOG or
    appearance) of the usable ones, and those records' indices."""
    records = [record for dataset in datasets for record in dataset.records]
    if not records:
        names = ", ".join(str(d.folder) for d in datasets)
        raise DatasetError(f"{names}: no usable rows to learn from; record a dataset first")
    extractor = FeatureExtractor(settings, cache_dir=options.cache_dir, workers=options.workers,
                                 on_bad=options.on_bad, report=report)
    with progress(label, len(records)) as advance:
        extracted = extractor.extract(records, progress=advance)
    if options.on_bad == "skip":
        return (records, *extracted)
    return records, extracted, np.arange(len(records))


def _picture_size(record: Record) -> list[int]:
    """[width, height] [px] of the training pictures (feature extraction made them
    all one size), so a goal picture can be checked against them."""
    height, width = load_picture(record).shape[:2]
    return [int(width), int(height)]


def _enforced(options: ProcessOptions, actions: Sequence[str]) -> tuple[str, ...]:
    """The enforced actions among ``actions``; an error if they are all there is."""
    enforced = tuple(a for a in options.enforced_actions if a in actions)
    if enforced and len(enforced) == len(actions):
        raise LearningError(f"the datasets hold only enforced actions ({', '.join(enforced)}); "
                            f"nothing the robot could choose was recorded")
    return enforced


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


# The thesis robot's nominal motions [mm, mm, deg], for datasets that carry no
# odometry and actions no other dataset shows with odometry.
NOMINAL_MOTIONS = (("move", 500.0, 0.0, 0.0), ("left", 0.0, 0.0, 90.0), ("right", 0.0, 0.0, -90.0),
                   ("obstacle", -300.0, 0.0, 0.0))


@dataclass(frozen=True)
class PoseMapOptions:
    """What the pose map is built with (see ``brain.learning.pose_map``)."""

    appearance: AppearanceSettings = field(default_factory=AppearanceSettings)
    map_settings: MapSettings = field(default_factory=MapSettings)
    nominal_motions: tuple[tuple[str, float, float, float], ...] = NOMINAL_MOTIONS


def build_pose_model(datasets: Sequence[Dataset], options: ProcessOptions,
                     pose_options: PoseMapOptions = PoseMapOptions(),
                     progress: Progress | None = None, report: Report | None = None,
                     map_from: Callable[[MapInput, list[str]], PoseMapResult] | None = None) -> PoseModel:
    """Appearances, odometry segments and the relaxed pose map of ``datasets``;
    ``map_from(data, picture paths)``, if given, makes the map instead (the
    experimenter's ``map_report.truth_as_map``)."""
    progress = progress or no_progress
    records, appearances, kept = _described(datasets, pose_options.appearance, "appearances", options,
                                            progress, report)
    kept_records = [records[i] for i in kept]
    dataset_of = np.concatenate([np.full(len(d.records), k) for k, d in enumerate(datasets)])[kept]
    actions = _action_names(datasets)
    enforced = _enforced(options, actions)
    action_index = {name: i for i, name in enumerate(actions)}
    seqs = np.array([r.seq for r in kept_records], dtype=np.int64)
    odometry = np.array([(r.odom_x_mm, r.odom_y_mm, np.radians(r.odom_theta_deg)) for r in kept_records])
    taken = np.array([action_index[r.action] for r in kept_records], dtype=np.int64)
    blocked = np.array([r.outcome in BLOCKED_OUTCOMES for r in kept_records])
    sessions = np.array([r.session for r in kept_records], dtype=np.int64)
    segment = segments_of(dataset_of, seqs, sessions)
    moving = np.zeros(len(segment), dtype=bool)
    for s in np.unique(segment):
        rows = segment == s
        moving[rows] = bool(np.any(odometry[rows] != 0.0))
    motions = action_motions(odometry, segment, taken, blocked, len(actions), moving)
    for name, dx, dy, dtheta in pose_options.nominal_motions:
        if name in action_index and not np.all(np.isfinite(motions[action_index[name]])):
            motions[action_index[name]] = (dx, dy, np.radians(dtheta))
    unknown = [a for a in actions if not np.all(np.isfinite(motions[action_index[a]]))]
    blind = np.unique(segment[~moving])
    for s in blind:
        rows = np.flatnonzero(segment == s)
        odometry[rows] = dead_reckoning(rows, taken, blocked, np.nan_to_num(motions))
    if len(blind) and report:
        report(f"{int(np.count_nonzero(~moving))} pictures come without odometry: placed by the actions' "
               f"typical motions" + (f" (unknown for {', '.join(unknown)}: taken as no motion)" if unknown else ""))
    data = MapInput(appearances, odometry, segment, taken, blocked | ~moving, pose_options.appearance)
    pictures = [os.fspath(r.picture_path) for r in kept_records]
    if map_from is not None:
        result = map_from(data, pictures)
    else:
        with progress("pose map (place recognition, placement, relaxation)", len(segment)) as advance:
            result = build_pose_map(data, pose_options.map_settings, report=report, progress=advance)
    placed = result.placed
    closures = result.loop_closures
    looks = pose_options.appearance
    step = np.nanmax(np.hypot(motions[:, 0], motions[:, 1])) if np.isfinite(motions).any() else 500.0
    spot_mm, spot_rad = 0.5 * float(step), math.radians(15.0)
    match_scales = (same_spot_distance(phog_part(appearances[placed], looks), result.poses[placed], spot_mm, spot_rad),
                    same_spot_distance(thumbnail_part(appearances[placed], looks), result.poses[placed], spot_mm,
                                       spot_rad))
    rows = np.flatnonzero(placed)
    provenance = {
        "created_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "software": f"robot-brain {_version()}",
        "datasets": [{"folder": os.fspath(d.folder), "rows": len(d.records)} for d in datasets],
        "pictures": int(len(kept_records)), "placed": int(placed.sum()), "segments": int(segment.max() + 1),
        "without_odometry": int(np.count_nonzero(~moving)),
        "candidate_matches": int(result.candidate_matches), "loop_closures": int(len(closures)),
        "loops_closed": int(result.loops_closed), "loops_refused": int(result.loops_refused),
        "map_from": "pictures" if map_from is None else "truth",
        "picture_size_px": _picture_size(kept_records[0]),
    }
    return PoseModel(appearance=pose_options.appearance, map_settings=pose_options.map_settings,
                     poses=result.poses[rows], appearances=appearances[rows],
                     pictures=[pictures[i] for i in rows],
                     segments=segment[rows], taken=taken[rows], blocked=blocked[rows], actions=actions,
                     motions=motions, match_scales=match_scales, enforced_actions=enforced,
                     provenance=provenance)

