import json

import numpy as np
import pytest

from brain.learning.errors import LearningError, ModelMismatchError
from brain.model_store import (MODEL_FILE, QUANTIZER_FILE, TRANSITIONS_FILE, Model,
                                        load_model, save_model)
from brain.learning.phog import PhogSettings
from brain.learning.states import cluster_states
from brain.learning.transitions import TransitionCounts


def small_model(settings=PhogSettings(), pca=None):
    rng = np.random.default_rng(0)
    X = rng.random((60, settings.descriptor_length)).astype(np.float32)
    quantizer = cluster_states(X, method="kmeans", k=5, pca=pca, seed=1)
    labels = quantizer.assign(X)
    actions = ["ahead", "spin", "obstacle"]
    counts = TransitionCounts.from_episodes(5, actions, [(labels.tolist(),
                                                          [actions[i % 3] for i in range(60)])])
    return Model(settings=settings, quantizer=quantizer, counts=counts,
                 clustering={"method": "kmeans", "clusters": 5, "pca": pca, "seed": 1},
                 enforced_actions=("obstacle",),
                 provenance={"datasets": [{"folder": "day1", "rows": 60}]}), X


@pytest.mark.parametrize("pca", [None, 4])
def test_round_trip(tmp_path, pca):
    model, X = small_model(pca=pca)
    save_model(tmp_path / "model", model)
    again = load_model(tmp_path / "model", expected_settings=PhogSettings())
    assert again.settings == model.settings
    assert again.actions == ["ahead", "spin", "obstacle"]
    assert again.selectable_actions == ["ahead", "spin"]
    assert again.clustering == model.clustering
    assert again.provenance == model.provenance
    assert np.array_equal(again.quantizer.assign(X), model.quantizer.assign(X))
    assert (again.counts.stacked_counts() != model.counts.stacked_counts()).nnz == 0
    description = json.loads((tmp_path / "model" / MODEL_FILE).read_text())
    assert description["format_version"] == 1
    assert description["feature_settings"]["canny_high"] == 128


def test_other_feature_settings_raise_a_mismatch_naming_them(tmp_path):
    model, _ = small_model()
    save_model(tmp_path, model)
    with pytest.raises(ModelMismatchError) as caught:
        load_model(tmp_path, expected_settings=PhogSettings(canny_low=30, blur_sigma=2.0))
    message = str(caught.value)
    assert "canny_low=1" in message and "canny_low=30" in message
    assert "blur_sigma" in message and "bins" not in message
    assert "\n" not in message


def test_missing_and_corrupt_files_name_the_file(tmp_path):
    with pytest.raises(LearningError, match="model.json: no model here"):
        load_model(tmp_path / "nothing")
    model, _ = small_model()
    save_model(tmp_path, model)
    (tmp_path / TRANSITIONS_FILE).write_bytes(b"PK\x03\x04 not really a zip")
    with pytest.raises(LearningError, match=f"{TRANSITIONS_FILE}: corrupt"):
        load_model(tmp_path)
    (tmp_path / QUANTIZER_FILE).unlink()
    with pytest.raises(LearningError, match=f"{QUANTIZER_FILE}: missing"):
        load_model(tmp_path)
    (tmp_path / MODEL_FILE).write_text("{ half a json")
    with pytest.raises(LearningError, match=f"{MODEL_FILE}: corrupt"):
        load_model(tmp_path)
    (tmp_path / MODEL_FILE).write_text(json.dumps({"format_version": 99}))
    with pytest.raises(LearningError, match="format version 99"):
        load_model(tmp_path)


def test_inconsistent_pieces_are_refused(tmp_path):
    model, _ = small_model()
    with pytest.raises(LearningError, match="not model actions"):
        Model(settings=model.settings, quantizer=model.quantizer, counts=model.counts,
              enforced_actions=("bump",))
    with pytest.raises(LearningError, match="5 states but the transition counts 6"):
        Model(settings=model.settings, quantizer=model.quantizer,
              counts=TransitionCounts(6, ["ahead"]))


@pytest.mark.parametrize("pca", [None, 4])
def test_feature_settings_changed_after_processing_name_the_folder_and_the_settings(tmp_path, pca):
    model, _ = small_model(pca=pca)
    save_model(tmp_path / "model", model)
    path = tmp_path / "model" / MODEL_FILE
    description = json.loads(path.read_text())
    description["feature_settings"]["bins"] = 9
    path.write_text(json.dumps(description))
    with pytest.raises(ModelMismatchError) as caught:
        load_model(tmp_path / "model")
    message = str(caught.value)
    assert message.startswith(f"{tmp_path / 'model'}: model.json says feature settings bins=9")
    assert "(189 numbers a picture)" in message and "learnt from 168-number vectors" in message
    assert "the vectors fit bins=8" in message and "dimensional" not in message
