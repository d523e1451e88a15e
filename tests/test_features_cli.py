"""``brain features show`` and ``table``: drawings written, bad input in one line."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from brain.commands.features import features
from brain.errors import user_facing_errors


@pytest.fixture
def picture(tmp_path):
    image = np.full((120, 160, 3), 60, np.uint8)
    cv2.rectangle(image, (20, 20), (90, 80), (200, 180, 160), -1)
    cv2.circle(image, (120, 70), 25, (30, 220, 90), -1)
    path = tmp_path / "scene.png"
    cv2.imwrite(str(path), image)
    return path


def run(args):
    return CliRunner().invoke(features, [str(a) for a in args])


def test_show_writes_a_drawing_of_stages_and_levels(picture, tmp_path):
    out = tmp_path / "show.png"
    result = run(["show", picture, "--canny", 30, 250, "--sigma", 1.5, "--ksize", 7, "--levels", 3, "-o", out])
    assert result.exit_code == 0, result.output
    drawing = cv2.imread(str(out))
    # enlarged to 240 px high, 3 columns x 2 rows (3 stages, 3 levels) with 4 px gaps
    assert drawing.shape == (2 * 240 + 4, 3 * 320 + 8, 3)
    level2 = drawing[244:, 648:]
    assert (np.abs(level2.astype(int) - (0, 215, 255)).sum(axis=2) < 60).any()  # roses are drawn
    assert "168 numbers" in result.output


def test_show_draws_a_plain_grid(picture, tmp_path):
    out = tmp_path / "grid.png"
    result = run(["show", picture, "--grid", 5, 5, "--gradients", "edges", "-o", out])
    assert result.exit_code == 0, result.output
    assert "200 numbers" in result.output
    assert cv2.imread(str(out)).shape[0] == 2 * 240 + 4


def test_table_draws_the_six_settings_of_table_1(picture, tmp_path):
    out = tmp_path / "table.png"
    result = run(["table", picture, "-o", out])
    assert result.exit_code == 0, result.output
    assert cv2.imread(str(out)).shape == (4 * 244 - 4, 2 * 324 - 4, 3)


def one_line_error(args):
    """What ``brain`` prints for an error: the exception of a user-facing class."""
    with pytest.raises(user_facing_errors()) as caught:
        features.main([str(a) for a in args], standalone_mode=False)
    message = str(caught.value)
    assert "\n" not in message
    return message


def test_a_missing_picture_is_one_line(tmp_path):
    missing = tmp_path / "nowhere.png"
    assert str(missing) in one_line_error(["show", missing, "-o", tmp_path / "out.png"])


def test_a_corrupt_picture_is_one_line(tmp_path):
    corrupt = tmp_path / "corrupt.png"
    corrupt.write_bytes(b"\x89PNG\r\n garbage")
    message = one_line_error(["table", corrupt, "-o", tmp_path / "out.png"])
    assert str(corrupt) in message and "corrupt" in message
    assert not (tmp_path / "out.png").exists()


def test_bad_settings_are_one_line(picture, tmp_path):
    assert "blur_ksize" in one_line_error(["show", picture, "--ksize", 4, "-o", tmp_path / "out.png"])
    assert "Canny" in one_line_error(["show", picture, "--canny", 200, 100, "-o", tmp_path / "out.png"])


def test_an_unwritable_output_is_reported(picture, tmp_path):
    result = run(["show", picture, "-o", tmp_path / "no" / "such" / "folder" / "out.png"])
    assert result.exit_code != 0 and "cannot write" in result.output
    result = run(["show", picture, "-o", tmp_path / "out.unknown"])
    assert result.exit_code != 0 and "png" in result.output
