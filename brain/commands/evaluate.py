"""``brain evaluate``: how well learnt states match hand-labelled places.

``brain evaluate clusters SOURCE --labels labels.csv`` scores a clustering the way
the thesis does in section 5.3 (tables 2 and 3): per labelled place the weighted
success rate, then the total, with purity and the adjusted Rand index next to it,
and draws the pictures of the clusters that mix places most, one row per cluster.

SOURCE is either

* a model folder (``brain process`` output): the labelled pictures are described
  with the model's PHOG settings and localized with its states; or
* a dataset folder (it holds ``log.csv``): the thesis experiment, clustering on the
  spot with ``--method``, ``--clusters`` (default: one per labelled place) and
  ``--pca``. Only the labelled pictures are clustered unless ``--all-pictures``.

Picture names in the labels file are relative to the folder holding that file
(``labels.csv`` normally lives in its dataset folder, where it is looked for when
``--labels`` is not given).
"""

from __future__ import annotations

import sys
from collections import Counter
from pathlib import Path

import click
import cv2
import numpy as np

from brain.extraction import FeatureExtractor, default_cache_dir
from brain.learning.errors import LearningError
from brain.learning.evaluation import adjusted_rand_index, purity, weighted_success_rate, worst_clusters
from brain.learning.phog import PhogSettings
from brain.learning.states import METHODS, StateQuantizer, cluster_states
from memory.dataset import LABELS_FILE, LOG_FILE, load_picture, read_dataset, read_labels

THUMBNAIL_PX = 96  # [px] height of a picture in the montage
CAPTION_PX = 18  # [px] caption band under each thumbnail
ROW_TITLE_PX = 22  # [px] band above each cluster's row
_BACKGROUND = (40, 40, 40)  # BGR
_TEXT = (235, 235, 235)
_WRONG = (60, 60, 230)  # BGR red: a picture of another place than the cluster's majority


def _extraction_options(command):
    """--cache, --workers and --on-bad: how the labelled pictures are described."""
    for option in reversed([
        click.option("--cache", "cache_dir", type=click.Path(file_okay=False, path_type=Path), default=None,
                     help="Feature cache folder [default: features-cache beside the dataset]."),
        click.option("--no-cache", is_flag=True, help="Describe every picture again; read and write no cache."),
        click.option("--workers", type=click.IntRange(min=1), default=2, show_default=True,
                     help="Feature extraction processes."),
        click.option("--on-bad", type=click.Choice(["stop", "skip"]), default="stop", show_default=True,
                     help="A missing or corrupt picture stops the command, or is reported and left out."),
    ]):
        command = option(command)
    return command


@click.group("evaluate")
def evaluate() -> None:
    """Score learnt states against hand-labelled places (thesis 5.3)."""


@evaluate.command("clusters")
@click.argument("source", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.option("--labels", "labels_path", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help=f"picture,label CSV [default: SOURCE/{LABELS_FILE} for a dataset].")
@click.option("-o", "--output", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Write a montage of the worst clusters' pictures here (.png).")
@click.option("--worst", type=click.IntRange(min=0), default=6, show_default=True, help="Clusters in the montage.")
@click.option("--per-row", type=click.IntRange(min=1), default=10, show_default=True, help="Pictures per montage row.")
@click.option("--method", type=click.Choice(METHODS), default="neural-gas", show_default=True,
              help="Dataset SOURCE: clustering method.")
@click.option("--clusters", "n_clusters", type=click.IntRange(min=1), default=None,
              help="Dataset SOURCE: number of clusters [default: number of labelled places].")
@click.option("--pca", type=click.IntRange(min=1), default=None, help="Dataset SOURCE: project on this many principal components first.")
@click.option("--seed", type=int, default=0, show_default=True, help="Dataset SOURCE: clustering seed.")
@click.option("--all-pictures", is_flag=True, help="Dataset SOURCE: cluster every picture of the log, not only the labelled ones.")
@_extraction_options
def clusters(source, labels_path, output, worst, per_row, method, n_clusters, pca, seed, all_pictures,
             cache_dir, no_cache, workers, on_bad) -> None:
    """Weighted success rate, purity and ARI of SOURCE's states against labelled places."""
    is_dataset = (source / LOG_FILE).is_file()
    if labels_path is None:
        if not is_dataset:
            raise click.UsageError("a model SOURCE needs --labels (the labels.csv of a dataset)")
        labels_path = source / LABELS_FILE
    labels = read_labels(labels_path)
    if not labels:
        raise LearningError(f"{labels_path}: no labelled pictures; label some pictures first")
    label_root = labels_path.parent
    cache_dir = None if no_cache else (cache_dir or default_cache_dir(label_root))
    labelled_paths = [label_root / picture for picture in labels]
    places = list(labels.values())

    def report(message: str) -> None:
        click.echo(f"warning: {message}", err=True)

    if is_dataset:
        settings = PhogSettings()
        extra_paths: list[Path] = []
        if all_pictures:
            known = {path.resolve() for path in labelled_paths}
            dataset = read_dataset(source, on_bad=on_bad, report=report)
            extra_paths = [r.picture_path for r in dataset.records if r.picture_path.resolve() not in known]
        features, kept = _extract(labelled_paths + extra_paths, settings, cache_dir, workers, on_bad, report)
        k = n_clusters if n_clusters is not None else len(set(places))
        click.echo(f"clustering {features.shape[0]} pictures into {k} states with {method}"
                   + (f" on {pca} principal components" if pca else ""))
        quantizer = cluster_states(features, method=method, k=k, pca=pca, seed=seed)
    else:
        model = _load_model(source)
        quantizer, settings = model
        features, kept = _extract(labelled_paths, settings, cache_dir, workers, on_bad, report)
    states = quantizer.assign(features)
    labelled_rows = np.flatnonzero(kept < len(labelled_paths))
    picture_index = kept[labelled_rows]
    found = states[labelled_rows]
    truth = [places[i] for i in picture_index]
    if not truth:
        raise LearningError(f"{labels_path}: none of the labelled pictures could be read")

    total, per_place = weighted_success_rate(truth, found)
    counts = Counter(truth)
    click.echo(f"{'place':24s} {'pictures':>8s} {'success':>8s}")
    for place in sorted(per_place):
        click.echo(f"{str(place):24s} {counts[place]:8d} {per_place[place]:8.2%}")
    click.echo(f"total weighted success rate {total:.2%}  purity {purity(truth, found):.2%}  "
               f"ARI {adjusted_rand_index(truth, found):.3f}  ({len(truth)} pictures, "
               f"{len(set(found.tolist()))} of {quantizer.n_states} states used)")

    if output is not None and worst > 0:
        reports = worst_clusters(truth, found, count=worst)
        rows = []
        for cluster_report in reports:
            members = np.flatnonzero(found == cluster_report.cluster)[:per_row]
            majority = next(iter(cluster_report.places))
            title = f"state {cluster_report.cluster}: " + ", ".join(f"{p} {n}" for p, n in cluster_report.places.items())
            pictures = [(load_picture(labelled_paths[picture_index[m]]), truth[m], truth[m] != majority) for m in members]
            rows.append((title, pictures))
        _write_png(output, draw_montage(rows, per_row))
        click.echo(f"wrote {output} ({len(rows)} clusters)")


def _extract(paths, settings, cache_dir, workers, on_bad, report) -> tuple[np.ndarray, np.ndarray]:
    extractor = FeatureExtractor(settings, cache_dir=cache_dir, workers=workers, on_bad=on_bad, report=report)
    with click.progressbar(length=len(paths), label="features", file=sys.stderr) as bar:
        result = extractor.extract(paths, progress=bar.update, on_bad="skip" if on_bad == "skip" else "stop")
    if on_bad == "skip":
        return result
    return result, np.arange(len(paths))


def _load_model(folder: Path) -> tuple[StateQuantizer, PhogSettings]:
    try:
        from brain.model_store import load_model
    except ImportError:
        raise LearningError(
            f"{folder}: not a dataset (no {LOG_FILE}) and model folders cannot be read by this build; "
            "pass a dataset folder to cluster on the spot"
        ) from None
    model = load_model(folder)
    quantizer = getattr(model, "quantizer", None)
    settings = getattr(model, "settings", None) or getattr(model, "phog_settings", None)
    if not isinstance(quantizer, StateQuantizer) or not isinstance(settings, PhogSettings):
        raise LearningError(f"{folder}: the model holds no states or no PHOG settings; rebuild it with brain process")
    return quantizer, settings


def draw_montage(rows: list[tuple[str, list[tuple[np.ndarray, str, bool]]]], per_row: int) -> np.ndarray:
    """One band per cluster: its title, then its pictures as thumbnails with their
    place under each (in red when it is not the cluster's majority place)."""
    thumbs = [[(_thumbnail(image), caption, wrong) for image, caption, wrong in pictures] for _, pictures in rows]
    cell_w = max((t.shape[1] for row in thumbs for t, _, _ in row), default=THUMBNAIL_PX)
    width = max(cell_w * per_row, 480)
    band_h = ROW_TITLE_PX + THUMBNAIL_PX + CAPTION_PX
    canvas = np.full((max(band_h * len(rows), band_h), width, 3), _BACKGROUND, dtype=np.uint8)
    for r, ((title, _), row) in enumerate(zip(rows, thumbs)):
        top = r * band_h
        cv2.putText(canvas, title[:120], (4, top + ROW_TITLE_PX - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.5, _TEXT, 1, cv2.LINE_AA)
        for c, (thumb, caption, wrong) in enumerate(row):
            left = c * cell_w
            y = top + ROW_TITLE_PX
            canvas[y : y + thumb.shape[0], left : left + thumb.shape[1]] = thumb
            colour = _WRONG if wrong else _TEXT
            cv2.putText(canvas, str(caption)[:14], (left + 2, y + THUMBNAIL_PX + CAPTION_PX - 5),
                        cv2.FONT_HERSHEY_SIMPLEX, 0.4, colour, 1, cv2.LINE_AA)
    return canvas


def _thumbnail(image: np.ndarray) -> np.ndarray:
    if image.ndim == 2:
        image = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    scale = THUMBNAIL_PX / image.shape[0]
    width = max(1, round(image.shape[1] * scale))
    return cv2.resize(image, (width, THUMBNAIL_PX), interpolation=cv2.INTER_AREA)


def _write_png(path: Path, image: np.ndarray) -> None:
    if not path.parent.is_dir():
        raise click.ClickException(f"{path}: folder {path.parent} does not exist; create it or choose another -o")
    if not cv2.imwrite(str(path), image):
        raise click.ClickException(f"{path}: cannot write the picture; use a .png name in a writable folder")


@evaluate.command("places")
@click.argument("dataset", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.option("--labels", "labels_path", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help=f"picture,label CSV [default: DATASET/{LABELS_FILE}].")
@click.option("-o", "--output", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Write the precision-recall curve here (.png).")
@_extraction_options
def places(dataset, labels_path, output, cache_dir, no_cache, workers, on_bad) -> None:
    """Place recognition precision-recall on labelled places: every pair of
    labelled pictures ranked by appearance distance (the pose map's PHOG +
    thumbnail, and PHOG alone), a pair correct when both show the same place."""
    from brain.learning.map_quality import precision_recall
    from brain.learning.place_recognition import AppearanceSettings, matching_part, phog_part

    labels_path = labels_path or dataset / LABELS_FILE
    cache_dir = None if no_cache else (cache_dir or default_cache_dir(dataset))
    labels = read_labels(labels_path)
    if len(set(labels.values())) < 2:
        raise LearningError(f"{labels_path}: precision-recall needs pictures of at least two places")
    paths = [labels_path.parent / picture for picture in labels]
    settings = AppearanceSettings()

    def report(message: str) -> None:
        click.echo(f"warning: {message}", err=True)

    appearances, kept = _extract(paths, settings, cache_dir, workers, on_bad, report)
    place = np.array(list(labels.values()))[kept]
    first, second = np.triu_indices(len(kept), k=1)
    correct = place[first] == place[second]
    curves = {}
    for name, vectors in (("appearance (PHOG + thumbnail)", matching_part(appearances, settings)),
                          ("PHOG alone", phog_part(appearances, settings))):
        distances = np.linalg.norm(vectors[first] - vectors[second], axis=1)
        _, precision, recall, auc = precision_recall(distances, correct)
        curves[name] = (precision, recall, auc)
        click.echo(f"{name:32s} AUC {auc:.3f}  ({len(kept)} pictures, {int(correct.sum())} same-place pairs "
                   f"of {len(correct)})")
    if output is not None:
        _write_png(output, draw_precision_recall(curves))
        click.echo(f"wrote {output}")


def draw_precision_recall(curves: dict, size_px: int = 480) -> np.ndarray:
    """Precision (up) against recall (right), one coloured curve per entry."""
    margin = 50
    image = np.full((size_px, size_px, 3), 255, dtype=np.uint8)
    inner = size_px - 2 * margin
    cv2.rectangle(image, (margin, margin), (margin + inner, margin + inner), (0, 0, 0), 1)
    colours = [(200, 90, 20), (40, 140, 40), (40, 40, 200)]
    for index, (name, (precision, recall, auc)) in enumerate(curves.items()):
        step = max(1, len(recall) // 2000)
        points = np.column_stack([margin + recall[::step] * inner, margin + (1.0 - precision[::step]) * inner])
        cv2.polylines(image, [points.astype(np.int32).reshape(-1, 1, 2)], False, colours[index % 3], 2, cv2.LINE_AA)
        cv2.putText(image, f"{name}: AUC {auc:.3f}", (margin + 8, margin + 20 + 18 * index),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.45, colours[index % 3], 1, cv2.LINE_AA)
    cv2.putText(image, "recall", (size_px // 2 - 20, size_px - 15), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1)
    cv2.putText(image, "precision", (5, margin - 10), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1)
    return image
