"""PHOG descriptor: orientation bins of drawn shapes, cell layout, sizes, settings."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
from hypothesis import given, settings as hypothesis_settings, strategies as st

from brain.learning.errors import LearningError
from brain.learning.phog import PhogSettings, phog_descriptor, phog_stages, split_levels

H, W = 120, 160
DARK, LIGHT = 40, 200


def whole_picture_histogram(image, settings=PhogSettings()):
    """Level-0 (whole picture) histogram, summing to 1."""
    level0 = split_levels(phog_descriptor(image, settings), settings)[0].ravel()
    return level0 / level0.sum()


def half_plane(bright_side: str) -> np.ndarray:
    """A grey picture split through its middle, ``bright_side`` of the split light."""
    image = np.full((H, W), DARK, np.uint8)
    rows, cols = np.mgrid[0:H, 0:W]
    x, y = cols - W / 2, H / 2 - rows  # y up, as seen
    directions = {"right": x, "left": -x, "top": y, "bottom": -y,
                  "top-right": x + y, "top-left": y - x, "bottom-left": -x - y, "bottom-right": x - y}
    image[directions[bright_side] > 0] = LIGHT
    return image


@pytest.mark.parametrize(
    "bright_side, expected_bin",
    [("right", 0), ("top-right", 1), ("top", 2), ("top-left", 3),
     ("left", 4), ("bottom-left", 5), ("bottom", 6), ("bottom-right", 7)],
)
def test_an_edge_votes_into_the_bin_of_its_gradient_direction(bright_side, expected_bin):
    histogram = whole_picture_histogram(half_plane(bright_side))
    assert histogram.argmax() == expected_bin
    assert histogram[expected_bin] > 0.9


def test_vertical_edges_fill_bins_0_and_4_and_horizontal_edges_bins_2_and_6():
    vertical_bar = np.full((H, W), DARK, np.uint8)
    vertical_bar[:, 60:100] = LIGHT
    horizontal_bar = np.full((H, W), DARK, np.uint8)
    horizontal_bar[40:80, :] = LIGHT
    vertical = whole_picture_histogram(vertical_bar)
    horizontal = whole_picture_histogram(horizontal_bar)
    assert vertical[0] + vertical[4] > 0.95 and abs(vertical[0] - vertical[4]) < 0.05
    assert horizontal[2] + horizontal[6] > 0.95 and abs(horizontal[2] - horizontal[6]) < 0.05


def test_a_diagonal_edge_fills_odd_bins_only():
    histogram = whole_picture_histogram(half_plane("top-right"))
    assert histogram[[1, 3, 5, 7]].sum() > 0.9


def test_light_to_dark_and_dark_to_light_fall_into_opposite_bins():
    image = np.full((H, W), DARK, np.uint8)
    cv2.rectangle(image, (30, 20), (90, 70), LIGHT, -1)
    cv2.fillConvexPoly(image, np.array([[120, 60], [140, 80], [120, 100], [100, 80]]), LIGHT)
    plain = PhogSettings(equalize=False)
    settings_cells = split_levels(phog_descriptor(image, plain), plain)
    inverted_cells = split_levels(phog_descriptor(255 - image, plain), plain)
    for cells, inverted in zip(settings_cells, inverted_cells):
        np.testing.assert_allclose(np.roll(cells, 4, axis=-1), inverted, atol=0.02)


def test_the_literal_thesis_gradients_lose_the_polarity():
    histogram = whole_picture_histogram(half_plane("right"), PhogSettings(gradient_source="edges"))
    assert histogram[0] > 0.4 and histogram[4] > 0.4
    assert abs(histogram[0] - histogram[4]) < 0.05


def test_an_edge_only_counts_in_the_cells_it_crosses():
    image = np.full((H, W), DARK, np.uint8)
    image[5:25, 10:30] = LIGHT  # inside the top-left 4x4 cell (40 x 30 px)
    level0, level1, level2 = split_levels(phog_descriptor(image), PhogSettings())
    assert level2[0, 0].sum() > 0
    assert level2.sum() == pytest.approx(level2[0, 0].sum())
    assert level1.sum() == pytest.approx(level1[0, 0].sum())


def test_coarser_cells_are_the_sums_of_the_finer_ones():
    rng = np.random.default_rng(3)
    image = cv2.GaussianBlur(rng.integers(0, 256, (H, W), dtype=np.uint8), (7, 7), 2)
    settings = PhogSettings(normalise="none")
    level0, level1, level2 = split_levels(phog_descriptor(image, settings), settings)
    np.testing.assert_allclose(level2.reshape(2, 2, 2, 2, 8).sum(axis=(1, 3)), level1, rtol=1e-5)
    np.testing.assert_allclose(level1.sum(axis=(0, 1)), level0[0, 0], rtol=1e-5)


@pytest.mark.parametrize(
    "settings, length",
    [(PhogSettings(), 168), (PhogSettings(grid=(5, 5)), 200), (PhogSettings(grid=(3, 4)), 96),
     (PhogSettings(pyramid_levels=1), 8), (PhogSettings(pyramid_levels=4), 680), (PhogSettings(bins=12, pyramid_levels=2), 60)],
)
def test_descriptor_length_follows_the_cell_layout(settings, length):
    image = half_plane("top-left")
    assert settings.descriptor_length == length
    descriptor = phog_descriptor(image, settings)
    assert descriptor.shape == (length,) and descriptor.dtype == np.float32


def test_a_plain_grid_puts_an_edge_in_its_own_cell():
    settings = PhogSettings(grid=(3, 5))
    image = np.full((H, W), DARK, np.uint8)
    image[50:70, 140:150] = LIGHT  # middle row, last column (32 px wide cells)
    (cells,) = split_levels(phog_descriptor(image, settings), settings)
    assert cells.sum() == pytest.approx(cells[1, 4].sum())


@pytest.mark.parametrize("normalise, norm", [("l2", lambda v: np.linalg.norm(v)), ("l1", lambda v: v.sum())])
def test_normalised_vectors_have_unit_norm(normalise, norm):
    descriptor = phog_descriptor(half_plane("bottom-left"), PhogSettings(normalise=normalise))
    assert norm(descriptor) == pytest.approx(1.0, rel=1e-5)
    assert (descriptor >= 0).all()


def test_unnormalised_vectors_keep_the_edge_contrast():
    settings = PhogSettings(normalise="none", equalize=False)
    weak = half_plane("right") // 2
    assert phog_descriptor(half_plane("right"), settings).sum() > 1.5 * phog_descriptor(weak, settings).sum()


def test_a_picture_without_edges_gives_the_zero_vector():
    descriptor = phog_descriptor(np.full((H, W, 3), 128, np.uint8))
    assert descriptor.shape == (168,) and not descriptor.any()


def test_bgr_and_grey_pictures_agree():
    rng = np.random.default_rng(5)
    bgr = cv2.GaussianBlur(rng.integers(0, 256, (H, W, 3), dtype=np.uint8), (5, 5), 1.5)
    gray = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
    np.testing.assert_array_equal(phog_descriptor(bgr), phog_descriptor(gray))


def test_edges_are_the_thesis_canny_of_the_smoothed_picture():
    rng = np.random.default_rng(6)
    image = cv2.GaussianBlur(rng.integers(0, 256, (H, W), dtype=np.uint8), (5, 5), 1.0)
    stages = phog_stages(image)
    smoothed = cv2.GaussianBlur(cv2.equalizeHist(image), (5, 5), 1.25)
    np.testing.assert_array_equal(stages["smoothed"], smoothed)
    np.testing.assert_array_equal(stages["edges"], cv2.Canny(smoothed, 1, 128))
    np.testing.assert_array_equal(stages["descriptor"], phog_descriptor(image))
    assert stages["magnitude"][stages["edges"] == 0].max() == 0
    assert [cells.shape for cells in stages["cells"]] == [(1, 1, 8), (2, 2, 8), (4, 4, 8)]


def test_no_smoothing_with_a_one_pixel_kernel():
    image = half_plane("right")
    stages = phog_stages(image, PhogSettings(blur_ksize=1))
    np.testing.assert_array_equal(stages["smoothed"], stages["equalized"])


def test_settings_round_trip_through_json():
    settings = PhogSettings(equalize=False, blur_ksize=3, blur_sigma=0.8, canny_low=30, canny_high=250,
                            bins=12, grid=(5, 4), normalise="l1", gradient_source="edges")
    restored = PhogSettings.from_dict(json.loads(json.dumps(settings.to_dict())))
    assert restored == settings
    assert PhogSettings.from_dict(PhogSettings().to_dict()) == PhogSettings()


@pytest.mark.parametrize(
    "values",
    [dict(blur_ksize=4), dict(blur_ksize=0), dict(blur_sigma=0), dict(blur_sigma=float("nan")),
     dict(canny_low=130, canny_high=128), dict(canny_low=-1), dict(bins=1), dict(bins=2.5),
     dict(pyramid_levels=0), dict(grid=(0, 3)), dict(grid=(5,)), dict(grid="5x5"), dict(normalise="l3"),
     dict(gradient_source="canny"), dict(equalize="yes")],
)
def test_invalid_settings_are_rejected_with_one_line(values):
    with pytest.raises(LearningError) as caught:
        PhogSettings(**values)
    assert "\n" not in str(caught.value)


def test_unknown_settings_are_rejected():
    with pytest.raises(LearningError, match="blur_size"):
        PhogSettings.from_dict({"blur_size": 5})


@pytest.mark.parametrize("image", [np.zeros((H, W), np.float32), np.zeros((H, W, 2), np.uint8), np.zeros(5, np.uint8)])
def test_pictures_of_the_wrong_kind_are_rejected(image):
    with pytest.raises(LearningError):
        phog_descriptor(image)


def test_a_picture_smaller_than_the_cells_is_rejected():
    with pytest.raises(LearningError, match="too small"):
        phog_descriptor(np.zeros((3, 3), np.uint8))


@hypothesis_settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), height=st.integers(8, 64), width=st.integers(8, 64))
def test_any_picture_gives_a_finite_unit_or_zero_vector(seed, height, width):
    image = np.random.default_rng(seed).integers(0, 256, (height, width, 3), dtype=np.uint8)
    descriptor = phog_descriptor(image)
    assert np.isfinite(descriptor).all() and (descriptor >= 0).all()
    assert np.linalg.norm(descriptor) == pytest.approx(1.0, rel=1e-5) or not descriptor.any()
