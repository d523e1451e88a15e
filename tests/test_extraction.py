"""Dataset feature extraction: cache, parallel workers, bad pictures."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

import brain.extraction as extraction
from brain.extraction import FeatureExtractor
from brain.learning.phog import PhogSettings, phog_descriptor
from memory.dataset import DatasetError, DatasetWriter, load_picture, read_dataset

W, H = 64, 48


def scene(seed: int, width: int = W, height: int = H) -> np.ndarray:
    rng = np.random.default_rng(seed)
    image = np.full((height, width, 3), 90, np.uint8)
    for _ in range(4):
        x, y = int(rng.integers(0, width - 10)), int(rng.integers(0, height - 10))
        colour = tuple(int(c) for c in rng.integers(0, 256, 3))
        cv2.rectangle(image, (x, y), (x + 10 + int(rng.integers(0, 20)), y + 8 + int(rng.integers(0, 15))), colour, -1)
    return image


@pytest.fixture
def dataset(tmp_path):
    folder = tmp_path / "run1"
    with DatasetWriter(folder) as writer:
        for seq in range(6):
            writer.record(scene(seq), float(seq), (100.0 * seq, 0.0, 0.0), "forward", "done")
    return read_dataset(folder)


@pytest.fixture
def counted(monkeypatch):
    """Count the pictures this process describes."""
    calls = []

    def counting_descriptor(image, settings):
        calls.append(image.shape)
        return phog_descriptor(image, settings)

    monkeypatch.setattr(extraction, "phog_descriptor", counting_descriptor)
    return calls


def test_descriptors_come_in_record_order(dataset, tmp_path):
    features = FeatureExtractor(cache_dir=tmp_path / "cache", workers=1).extract(dataset.records)
    assert features.shape == (6, 168) and features.dtype == np.float32
    for row, record in zip(features, dataset.records):
        np.testing.assert_array_equal(row, phog_descriptor(load_picture(record)))


def test_a_cached_picture_is_never_described_again(dataset, tmp_path, counted):
    extractor = FeatureExtractor(cache_dir=tmp_path / "cache", workers=1)
    first = extractor.extract(dataset.records)
    assert len(counted) == 6
    again = FeatureExtractor(cache_dir=tmp_path / "cache", workers=1).extract(dataset.records)
    assert len(counted) == 6
    np.testing.assert_array_equal(first, again)
    cv2.imwrite(str(dataset.records[2].picture_path), scene(99))
    changed = extractor.extract(dataset.records)
    assert len(counted) == 7
    np.testing.assert_array_equal(changed[2], phog_descriptor(scene(99)))


def test_other_settings_do_not_reuse_the_cache(dataset, tmp_path, counted):
    FeatureExtractor(cache_dir=tmp_path / "cache", workers=1).extract(dataset.records)
    FeatureExtractor(PhogSettings(canny_low=30, canny_high=250), cache_dir=tmp_path / "cache", workers=1).extract(dataset.records)
    assert len(counted) == 12


def test_equal_pictures_share_one_cache_entry(tmp_path):
    for name in ("a.png", "b.png"):
        cv2.imwrite(str(tmp_path / name), scene(1))
    extractor = FeatureExtractor(cache_dir=tmp_path / "cache", workers=1)
    features = extractor.extract([tmp_path / "a.png", str(tmp_path / "b.png")])
    np.testing.assert_array_equal(features[0], features[1])
    assert len(list(extractor._cache.folder.glob("*.npy"))) == 1


def test_an_unreadable_cache_entry_is_described_again(dataset, tmp_path, counted):
    extractor = FeatureExtractor(cache_dir=tmp_path / "cache", workers=1)
    first = extractor.extract(dataset.records)
    for entry in extractor._cache.folder.glob("*.npy"):
        entry.write_bytes(b"\x93NUMPY garbage")
    np.testing.assert_array_equal(extractor.extract(dataset.records), first)
    assert len(counted) == 12


def test_worker_processes_give_the_same_vectors_and_fill_the_cache(dataset, tmp_path):
    cache = tmp_path / "cache"
    parallel = FeatureExtractor(cache_dir=cache, workers=2, pool_min_pictures=1)
    done = []
    features = parallel.extract(dataset.records, progress=done.append)
    assert sum(done) == 6
    np.testing.assert_array_equal(features, FeatureExtractor(workers=1).extract(dataset.records))
    entries = sorted(parallel._cache.folder.glob("*.npy"))
    assert len(entries) == 6
    written = [entry.stat().st_mtime_ns for entry in entries]
    np.testing.assert_array_equal(parallel.extract(dataset.records), features)
    assert [entry.stat().st_mtime_ns for entry in entries] == written


def break_pictures(dataset):
    records = dataset.records
    records[1].picture_path.unlink()
    records[3].picture_path.write_bytes(b"this is not a png")
    cv2.imwrite(str(records[4].picture_path), scene(4, width=80, height=60))
    return records


@pytest.mark.parametrize("cache", [True, False])
def test_skip_reports_each_bad_picture_with_file_and_row_and_leaves_it_out(dataset, tmp_path, cache):
    records = break_pictures(dataset)
    lines = []
    extractor = FeatureExtractor(cache_dir=tmp_path / "cache" if cache else None, workers=1, on_bad="skip", report=lines.append)
    features, kept = extractor.extract(records)
    assert kept.tolist() == [0, 2, 5]
    assert features.shape == (3, 168)
    np.testing.assert_array_equal(features[1], phog_descriptor(load_picture(records[2])))
    assert len(lines) == 3 and all("\n" not in line for line in lines)
    for line, record, what in zip(lines, [records[1], records[3], records[4]], ["missing", "corrupt", "80 x 60 px"]):
        assert f"log.csv:{record.row}" in line and str(record.picture_path) in line and what in line
    assert f"{W} x {H} px" in lines[2]


@pytest.mark.parametrize("broken, what", [(1, "missing"), (3, "corrupt"), (4, "80 x 60 px")])
def test_stop_raises_on_a_bad_picture_naming_file_and_row(dataset, broken, what):
    records = break_pictures(dataset)
    keep = [r for i, r in enumerate(records) if i in (0, 2, 5, broken)]
    with pytest.raises(DatasetError) as caught:
        FeatureExtractor(workers=1).extract(keep)
    message = str(caught.value)
    assert "\n" not in message and what in message
    assert f"log.csv:{records[broken].row}" in message and str(records[broken].picture_path) in message


def test_bare_paths_are_named_in_reports(tmp_path):
    good, bad = tmp_path / "good.png", tmp_path / "bad.png"
    cv2.imwrite(str(good), scene(2))
    bad.write_bytes(b"")
    lines = []
    features, kept = FeatureExtractor(workers=1).extract([good, bad], on_bad="skip", report=lines.append)
    assert kept.tolist() == [0] and features.shape == (1, 168)
    assert lines == [f"{bad}: picture is corrupt or not an image"]


def test_an_unknown_on_bad_choice_is_rejected():
    with pytest.raises(ValueError):
        FeatureExtractor(on_bad="ignore")


def test_describing_in_this_process_gives_back_the_opencv_thread_count(dataset):
    before = cv2.getNumThreads()
    cv2.setNumThreads(2)
    try:
        FeatureExtractor(workers=1).extract(dataset.records)
        assert cv2.getNumThreads() == 2
    finally:
        cv2.setNumThreads(before)
