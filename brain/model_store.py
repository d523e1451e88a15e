"""The model folder on disk: everything the navigator needs, versioned and checked on load.

    MODEL/
      model.json        format_version, PHOG settings, clustering method and
                        parameters, action names, enforced actions, dataset
                        provenance (folders, rows, picture digest), creation time
      quantizer.npz     the states: cluster centres and radii (and PCA projection)
      transitions.npz   the transition counts C(s, a, s'), C(s, a), reward sums

A model only makes sense with the feature settings it was built with: a descriptor
made with other Canny thresholds lands in the wrong cluster without any error. So
``load_model(folder, expected_settings)`` compares the saved PHOG settings with the
caller's and raises ModelMismatchError naming each differing setting. Files are
written to a temporary name and renamed, so a crash never leaves half a model.
"""

from __future__ import annotations

import json
import os
import zipfile
from pathlib import Path

import numpy as np

from brain.learning.errors import LearningError, ModelMismatchError
from brain.learning.model import Model
from brain.learning.phog import PhogSettings
from brain.learning.states import StateQuantizer
from brain.learning.transitions import TransitionCounts

FORMAT_VERSION = 1
MODEL_FILE = "model.json"
QUANTIZER_FILE = "quantizer.npz"
TRANSITIONS_FILE = "transitions.npz"


def save_model(folder: str | os.PathLike, model: Model) -> Path:
    """Write ``model`` into ``folder`` (created if needed); returns the folder."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise LearningError(f"{folder}: cannot create the model folder ({exc.strerror})") from exc
    description = {
        "format_version": FORMAT_VERSION,
        "feature_settings": model.settings.to_dict(),
        "clustering": model.clustering,
        "n_states": model.n_states,
        "actions": model.actions,
        "enforced_actions": list(model.enforced_actions),
        "provenance": model.provenance,
        "files": {"quantizer": QUANTIZER_FILE, "transitions": TRANSITIONS_FILE},
    }
    _write_npz(folder / QUANTIZER_FILE, model.quantizer.to_arrays())
    _write_npz(folder / TRANSITIONS_FILE, model.counts.to_arrays())
    _write_atomically(folder / MODEL_FILE,
                      (json.dumps(description, indent=2, sort_keys=True) + "\n").encode())
    return folder


def load_model(folder: str | os.PathLike, expected_settings: PhogSettings | None = None) -> Model:
    """Read a model folder; ModelMismatchError if it was built with other PHOG
    settings than ``expected_settings``, LearningError naming the file if a file is
    missing or corrupt."""
    folder = Path(folder)
    description_path = folder / MODEL_FILE
    try:
        description = json.loads(description_path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise LearningError(f"{description_path}: no model here; build one with "
                            f"'brain process DATASET -o {folder}'") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise LearningError(f"{description_path}: corrupt model description ({exc}); "
                            f"rebuild it with 'brain process'") from None
    if not isinstance(description, dict):
        raise LearningError(f"{description_path}: corrupt model description (not a JSON object); "
                            f"rebuild it with 'brain process'")
    version = description.get("format_version")
    if version != FORMAT_VERSION:
        raise LearningError(f"{description_path}: model format version {version!r}, this "
                            f"program reads version {FORMAT_VERSION}; rebuild it with 'brain process'")
    try:
        settings = PhogSettings.from_dict(description["feature_settings"])
        actions = [str(a) for a in description["actions"]]
        enforced = tuple(str(a) for a in description.get("enforced_actions", []))
        clustering = dict(description.get("clustering", {}))
        provenance = dict(description.get("provenance", {}))
    except (KeyError, TypeError, ValueError, LearningError) as exc:
        raise LearningError(f"{description_path}: corrupt model description (bad or missing "
                            f"{exc}); rebuild it with 'brain process'") from None
    if expected_settings is not None:
        _check_settings(folder, settings, expected_settings)

    quantizer_arrays = _read_npz(folder / QUANTIZER_FILE)
    transition_arrays = _read_npz(folder / TRANSITIONS_FILE)
    try:
        quantizer = StateQuantizer.from_arrays(quantizer_arrays)
    except (LearningError, KeyError, ValueError, TypeError) as exc:
        raise LearningError(f"{folder / QUANTIZER_FILE}: corrupt state quantizer ({exc}); "
                            f"rebuild the model with 'brain process'") from None
    try:
        counts = TransitionCounts.from_arrays(transition_arrays)
    except LearningError as exc:
        raise LearningError(f"{folder / TRANSITIONS_FILE}: {exc}; rebuild the model with "
                            f"'brain process'") from None
    _check_vector_length(folder, description_path.name, settings, quantizer.input_dimension, "its states were")
    if counts.actions != actions:
        raise LearningError(f"{folder / TRANSITIONS_FILE}: actions {counts.actions} differ from "
                            f"{MODEL_FILE}'s {actions}; rebuild the model with 'brain process'")
    try:
        return Model(settings=settings, quantizer=quantizer, counts=counts, clustering=clustering,
                     enforced_actions=enforced, provenance=provenance)
    except LearningError as exc:
        raise LearningError(f"{folder}: inconsistent model ({exc}); rebuild it with "
                            f"'brain process'") from None


def _check_settings(folder: Path, saved: PhogSettings, expected: PhogSettings) -> None:
    saved_values, expected_values = saved.to_dict(), expected.to_dict()
    differing = [name for name in sorted(set(saved_values) | set(expected_values))
                 if saved_values.get(name) != expected_values.get(name)]
    if differing:
        model_side = ", ".join(f"{n}={saved_values.get(n)!r}" for n in differing)
        caller_side = ", ".join(f"{n}={expected_values.get(n)!r}" for n in differing)
        raise ModelMismatchError(
            f"{folder}: model built with feature settings {model_side} but these features use "
            f"{caller_side}; rebuild the model with 'brain process' or use its settings")


def _check_vector_length(folder: Path, file_name: str, settings: PhogSettings, learnt_length: int,
                         learnt: str, extra: int = 0) -> None:
    """ModelMismatchError naming the folder and the differing settings when the saved
    feature settings do not make vectors of the length the model was learnt from
    (``extra`` numbers beside PHOG, e.g. the pose map's thumbnail and compass strip)."""
    length = settings.descriptor_length + extra
    if length == learnt_length:
        return
    values = settings.to_dict()
    shape = ", ".join(f"{name}={values[name]!r}" for name in ("bins", "pyramid_levels", "grid"))
    fitting = _settings_of_length(settings, learnt_length - extra)
    hint = f"; the vectors fit {fitting}" if fitting else ""
    raise ModelMismatchError(
        f"{folder}: {file_name} says feature settings {shape} ({length} numbers a picture), but "
        f"{learnt} learnt from {learnt_length}-number vectors{hint}; the settings were changed after "
        f"'brain process': rebuild the model with it, or put the settings it was built with back")


def _settings_of_length(settings: PhogSettings, length: int) -> str:
    """The one-setting change (bins or pyramid_levels) that makes ``length``, if any."""
    cells = settings.descriptor_length // settings.bins
    if length > 0 and length % cells == 0 and 2 <= length // cells <= 360:
        return f"bins={length // cells}"
    if settings.grid is None:
        for levels in range(1, 9):
            if settings.bins * sum(4**level for level in range(levels)) == length:
                return f"pyramid_levels={levels}"
    return ""


def _write_npz(path: Path, arrays: dict[str, np.ndarray]) -> None:
    temporary = path.with_name(path.name + ".tmp")
    try:
        with open(temporary, "wb") as handle:
            np.savez(handle, **arrays)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(temporary, path)
    except OSError as exc:
        raise LearningError(f"{path}: cannot write ({exc.strerror})") from exc


def _write_atomically(path: Path, data: bytes) -> None:
    temporary = path.with_name(path.name + ".tmp")
    try:
        with open(temporary, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(temporary, path)
    except OSError as exc:
        raise LearningError(f"{path}: cannot write ({exc.strerror})") from exc


def _read_npz(path: Path) -> dict[str, np.ndarray]:
    try:
        with np.load(path, allow_pickle=False) as archive:
            return {name: archive[name] for name in archive.files}
    except FileNotFoundError:
        raise LearningError(f"{path}: missing model file; rebuild the model with "
                            f"'brain process'") from None
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise LearningError(f"{path}: corrupt model file ({exc}); rebuild the model with "
                            f"'brain process'") from None


POSE_MODEL_FILE = "posemap.json"
POSE_ARRAYS_FILE = "posemap.npz"


def save_pose_model(folder: str | os.PathLike, model) -> Path:
    """Write a ``PoseModel`` beside (or without) the cluster model: posemap.json
    (settings, lattice, provenance) and posemap.npz (poses, appearances, states,
    counts)."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise LearningError(f"{folder}: cannot create the model folder ({exc.strerror})") from exc
    description = {"format_version": FORMAT_VERSION, **model.description()}
    _write_npz(folder / POSE_ARRAYS_FILE, model.to_arrays())
    _write_atomically(folder / POSE_MODEL_FILE, (json.dumps(description, indent=2, sort_keys=True) + "\n").encode())
    return folder


def has_pose_model(folder: str | os.PathLike) -> bool:
    return (Path(folder) / POSE_MODEL_FILE).is_file()


def load_pose_model(folder: str | os.PathLike):
    """Read a folder's ``PoseModel``; LearningError naming the file if it is missing or corrupt."""
    from brain.learning.pose_model import PoseModel

    folder = Path(folder)
    path = folder / POSE_MODEL_FILE
    try:
        description = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise LearningError(f"{path}: no pose map here; build one with 'brain process DATASET -o {folder}'") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise LearningError(f"{path}: corrupt pose map description ({exc}); rebuild it with 'brain process'") from None
    if not isinstance(description, dict) or description.get("format_version") != FORMAT_VERSION:
        raise LearningError(f"{path}: not a pose map of format version {FORMAT_VERSION}; rebuild it with 'brain process'")
    arrays = _read_npz(folder / POSE_ARRAYS_FILE)
    try:
        model = PoseModel.from_parts(description, arrays)
    except (KeyError, TypeError, ValueError, LearningError) as exc:
        raise LearningError(f"{folder}: inconsistent pose map ({exc}); rebuild it with 'brain process'") from None
    appearance = model.appearance
    _check_vector_length(folder, POSE_MODEL_FILE, appearance.phog, int(model.appearances.shape[1]),
                         "its map's pictures were", extra=appearance.descriptor_length - appearance.phog.descriptor_length)
    return model
