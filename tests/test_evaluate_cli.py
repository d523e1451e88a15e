"""``brain evaluate clusters`` on a small dataset of three clearly different places."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from brain.commands.evaluate import evaluate
from memory.dataset import DatasetWriter, write_labels

# each place is a picture of stripes at its own angle [deg]; PHOG tells them apart
PLACE_ANGLES_DEG = {"door": 0.0, "window": 60.0, "shelf": 120.0}


def striped_picture(angle_deg: float, rng: np.random.Generator) -> np.ndarray:
    ys, xs = np.mgrid[0:60, 0:80]
    direction = np.deg2rad(angle_deg + rng.uniform(-4, 4))
    phase = (xs * np.cos(direction) + ys * np.sin(direction)) / 7.0 + rng.uniform(0, 2 * np.pi)
    grey = (np.sin(phase) > 0).astype(np.float32) * 180 + 40 + rng.normal(0, 6, size=xs.shape)
    return cv2.cvtColor(np.clip(grey, 0, 255).astype(np.uint8), cv2.COLOR_GRAY2BGR)


@pytest.fixture()
def dataset(tmp_path):
    rng = np.random.default_rng(0)
    folder = tmp_path / "day1"
    labels = {}
    with DatasetWriter(folder) as writer:
        for i in range(24):
            place = list(PLACE_ANGLES_DEG)[i % 3]
            record = writer.record(striped_picture(PLACE_ANGLES_DEG[place], rng), float(i), (0.0, 0.0, 0.0), "forward", "done")
            if i < 18:
                labels[record.picture] = place
    write_labels(folder, labels)
    return folder


def test_clustering_a_dataset_on_the_spot_scores_every_place(dataset, tmp_path):
    montage = tmp_path / "worst.png"
    result = CliRunner().invoke(
        evaluate, ["clusters", str(dataset), "--method", "kmeans", "-o", str(montage), "--worst", "2"]
    )
    assert result.exit_code == 0, result.output
    assert "clustering 18 pictures into 3 states with kmeans" in result.output
    assert "total weighted success rate 100.00%  purity 100.00%  ARI 1.000" in result.output
    for place in PLACE_ANGLES_DEG:
        assert place in result.output
    image = cv2.imread(str(montage))
    assert image is not None and image.shape[0] > 2 * 96


def test_too_few_clusters_lowers_the_score(dataset):
    result = CliRunner().invoke(
        evaluate, ["clusters", str(dataset), "--clusters", "1", "--all-pictures", "--method", "neural-gas"]
    )
    assert result.exit_code == 0, result.output
    assert "clustering 24 pictures into 1 states" in result.output
    # one state holds all 18 labelled pictures, 6 per place: no place has a majority
    assert "total weighted success rate 0.00%" in result.output


def test_a_missing_picture_is_one_line_naming_it(dataset):
    (dataset / "pictures" / "000002.png").unlink()
    result = CliRunner().invoke(evaluate, ["clusters", str(dataset)])
    assert result.exit_code != 0
    assert "000002.png" in str(result.exception)
    skipped = CliRunner().invoke(evaluate, ["clusters", str(dataset), "--on-bad", "skip", "--method", "kmeans"])
    assert skipped.exit_code == 0, skipped.output
    assert "clustering 17 pictures" in skipped.output


def test_a_model_source_needs_labels(tmp_path):
    result = CliRunner().invoke(evaluate, ["clusters", str(tmp_path)])
    assert result.exit_code == 2 and "needs --labels" in result.output


def test_a_saved_model_is_scored_with_its_own_states(dataset, tmp_path):
    from brain.extraction import FeatureExtractor
    from brain.model_store import Model, save_model
    from brain.learning.phog import PhogSettings
    from brain.learning.states import cluster_states
    from brain.learning.transitions import TransitionCounts
    from memory.dataset import read_dataset

    records = read_dataset(dataset).records
    settings = PhogSettings()
    features = FeatureExtractor(settings, workers=1).extract(records)
    quantizer = cluster_states(features, method="kmeans", k=3, seed=0)
    model_folder = save_model(
        tmp_path / "model", Model(settings=settings, quantizer=quantizer, counts=TransitionCounts(3, ["forward"]))
    )
    result = CliRunner().invoke(
        evaluate, ["clusters", str(model_folder), "--labels", str(dataset / "labels.csv")]
    )
    assert result.exit_code == 0, result.output
    assert "total weighted success rate 100.00%" in result.output
    assert "(18 pictures, 3 of 3 states used)" in result.output


def test_place_recognition_precision_recall_and_its_curve(dataset, tmp_path):
    result = CliRunner().invoke(evaluate, ["places", str(dataset), "-o", str(tmp_path / "pr.png")],
                                catch_exceptions=False)
    assert result.exit_code == 0, result.output
    auc = {line.split(" AUC ")[0].strip(): float(line.split(" AUC ")[1].split()[0])
           for line in result.output.splitlines() if " AUC " in line}
    assert auc["PHOG alone"] > 0.9  # the stripes' angles tell the places apart
    assert 0.0 < auc["appearance (PHOG + thumbnail)"] <= 1.0
    assert cv2.imread(str(tmp_path / "pr.png")) is not None


def test_precision_recall_needs_two_places(tmp_path):
    folder = tmp_path / "one-place"
    rng = np.random.default_rng(1)
    with DatasetWriter(folder) as writer:
        labels = {writer.record(striped_picture(0.0, rng), float(i), (0.0, 0.0, 0.0), "forward", "done").picture: "door"
                  for i in range(4)}
    write_labels(folder, labels)
    result = CliRunner().invoke(evaluate, ["places", str(folder)])
    assert result.exit_code != 0 and "at least two places" in str(result.exception or result.output)
