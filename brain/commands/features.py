"""``brain features``: look at what the PHOG descriptor sees, to tune its parameters.

``show`` draws one picture's stages (equalized, smoothed, Canny edges) and, per
pyramid level, every cell's orientation histogram as a rose of bins over the edges,
like the thesis's figure 14; ``table`` draws the six Canny settings of the
thesis's table 1 side by side, to choose thresholds on one's own pictures.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import click
import cv2
import numpy as np

from brain.learning.phog import GRADIENT_SOURCES, PhogSettings, phog_stages
from memory.dataset import load_picture

# (Canny low, Canny high, smoothing) of the thesis's table 1, in its order.
THESIS_TABLE_1 = [(1, 128, False), (1, 128, True), (1, 255, False), (1, 255, True), (30, 250, False), (30, 250, True)]
_MIN_PANEL_HEIGHT_PX = 240  # smaller pictures are enlarged so roses and labels stay legible
_ROSE_COLOUR = (0, 215, 255)  # BGR amber
_GRID_COLOUR = (90, 90, 90)


@click.group("features")
def features() -> None:
    """PHOG features: show a picture's stages and histograms, compare Canny settings."""


@features.command("show")
@click.argument("picture", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--canny", nargs=2, type=float, default=None, metavar="LOW HIGH", help="Canny hysteresis thresholds [default: 1 128].")
@click.option("--sigma", type=float, default=None, help="Gaussian smoothing sigma [px] [default: 1.25].")
@click.option("--ksize", type=int, default=None, help="Gaussian kernel side [px], odd; 1 = no smoothing [default: 5].")
@click.option("--levels", type=int, default=None, help="Pyramid levels: 3 = 1, 2x2, 4x4 cells [default: 3].")
@click.option("--grid", nargs=2, type=int, default=None, metavar="ROWS COLS", help="A plain ROWS x COLS grid instead of the pyramid.")
@click.option("--bins", type=int, default=None, help="Orientation bins over 360 deg [default: 8].")
@click.option("--no-equalize", is_flag=True, help="Skip histogram equalization.")
@click.option("--gradients", type=click.Choice(GRADIENT_SOURCES), default=None,
              help="Which gradients vote: of the smoothed picture (default) or of the edge image.")
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False, path_type=Path), help="Where to write the drawing (.png).")
def show(picture, canny, sigma, ksize, levels, grid, bins, no_equalize, gradients, output) -> None:
    """Draw PICTURE's equalized, smoothed and edge images and its histogram pyramid."""
    overrides = {
        "canny_low": canny[0] if canny else None,
        "canny_high": canny[1] if canny else None,
        "blur_sigma": sigma,
        "blur_ksize": ksize,
        "pyramid_levels": levels,
        "grid": tuple(grid) if grid else None,
        "bins": bins,
        "equalize": False if no_equalize else None,
        "gradient_source": gradients,
    }
    settings = dataclasses.replace(PhogSettings(), **{k: v for k, v in overrides.items() if v is not None})
    _check_writable(output)
    stages = phog_stages(load_picture(picture), settings)
    canvas = draw_stages(stages, settings)
    _write(output, canvas)
    click.echo(f"wrote {output} ({settings.descriptor_length} numbers, {int(np.count_nonzero(stages['edges']))} edge pixels)")


@features.command("table")
@click.argument("picture", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--sigma", type=float, default=1.25, show_default=True, help="Gaussian smoothing sigma [px].")
@click.option("--ksize", type=int, default=5, show_default=True, help="Gaussian kernel side [px], odd.")
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False, path_type=Path), help="Where to write the drawing (.png).")
def table(picture, sigma, ksize, output) -> None:
    """Draw PICTURE's Canny edges for the six settings of the thesis's table 1."""
    smoothing = PhogSettings(blur_ksize=ksize, blur_sigma=sigma)
    _check_writable(output)
    image = load_picture(picture)
    panels = [_labelled(_enlarged(image), "(a) original"),
              _labelled(_enlarged(phog_stages(image, smoothing)["equalized"]), "(a) equalized")]
    for letter, (low, high, smoothed) in zip("bcdefg", THESIS_TABLE_1):
        settings = dataclasses.replace(smoothing, canny_low=low, canny_high=high, blur_ksize=ksize if smoothed else 1)
        edges = phog_stages(image, settings)["edges"]
        how = f"sigma {sigma:g}" if smoothed else "no smoothing"
        panels.append(_labelled(_enlarged(edges), f"({letter}) Canny {low:g}/{high:g}, {how}"))
    _write(output, _tiled(panels, columns=2))
    click.echo(f"wrote {output}")


def draw_stages(stages: dict, settings: PhogSettings) -> np.ndarray:
    """One BGR canvas: the three stage images in a row, then one panel per level."""
    smoothing = "no smoothing" if settings.blur_ksize == 1 else f"{settings.blur_ksize}x{settings.blur_ksize}, sigma {settings.blur_sigma:g}"
    panels = [
        _labelled(_enlarged(stages["equalized"]), "equalized" if settings.equalize else "grey (not equalized)"),
        _labelled(_enlarged(stages["smoothed"]), f"smoothed ({smoothing})"),
        _labelled(_enlarged(stages["edges"]), f"Canny {settings.canny_low:g}/{settings.canny_high:g}"),
    ]
    backdrop = _enlarged(stages["edges"]) // 3
    for level, cells in enumerate(stages["cells"]):
        rows, cols, _ = cells.shape
        name = f"grid {rows}x{cols}" if settings.grid else f"level {level}: {rows}x{cols}"
        panels.append(_labelled(_rose_panel(backdrop, cells), name))
    return _tiled(panels, columns=3)


def _rose_panel(backdrop: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Each cell's histogram as spokes from the cell centre, one per orientation bin
    (bin k points at k * 360 / bins deg, counter-clockwise as seen), the longest
    spoke of the level reaching the cell border."""
    panel = cv2.cvtColor(backdrop, cv2.COLOR_GRAY2BGR)
    height, width = backdrop.shape
    rows, cols, bins = cells.shape
    tallest = float(cells.max())
    for r in range(rows):
        for c in range(cols):
            top, bottom = r * height // rows, (r + 1) * height // rows
            left, right = c * width // cols, (c + 1) * width // cols
            cv2.rectangle(panel, (left, top), (right - 1, bottom - 1), _GRID_COLOUR, 1)
            if tallest <= 0:
                continue
            centre = ((left + right) / 2, (top + bottom) / 2)
            reach = 0.45 * min(right - left, bottom - top)
            for k in range(bins):
                length = reach * cells[r, c, k] / tallest
                if length < 1:
                    continue
                angle = 2 * math.pi * k / bins
                tip = (centre[0] + length * math.cos(angle), centre[1] - length * math.sin(angle))
                cv2.line(panel, _px(centre), _px(tip), _ROSE_COLOUR, 2, cv2.LINE_AA)
    return panel


def _px(point: tuple[float, float]) -> tuple[int, int]:
    return int(round(point[0])), int(round(point[1]))


def _enlarged(image: np.ndarray) -> np.ndarray:
    scale = max(1, math.ceil(_MIN_PANEL_HEIGHT_PX / image.shape[0]))
    if scale == 1:
        return image
    return cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)


def _labelled(image: np.ndarray, text: str) -> np.ndarray:
    panel = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR) if image.ndim == 2 else image.copy()
    (text_w, text_h), baseline = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, 0.45, 1)
    cv2.rectangle(panel, (0, 0), (text_w + 8, text_h + baseline + 6), (0, 0, 0), -1)
    cv2.putText(panel, text, (4, text_h + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
    return panel


def _tiled(panels: list[np.ndarray], columns: int, gap_px: int = 4) -> np.ndarray:
    height, width = panels[0].shape[:2]
    rows = math.ceil(len(panels) / columns)
    canvas = np.full((rows * (height + gap_px) - gap_px, columns * (width + gap_px) - gap_px, 3), 32, np.uint8)
    for i, panel in enumerate(panels):
        top, left = (i // columns) * (height + gap_px), (i % columns) * (width + gap_px)
        canvas[top:top + height, left:left + width] = panel
    return canvas


def _check_writable(output: Path) -> None:
    if not cv2.haveImageWriter(str(output)):
        raise click.BadParameter(f"{output}: cannot write pictures of this kind; name it *.png", param_hint="-o")


def _write(output: Path, canvas: np.ndarray) -> None:
    try:
        written = cv2.imwrite(str(output), canvas)
    except cv2.error:
        written = False
    if not written:
        raise click.ClickException(f"{output}: cannot write the drawing (does the folder exist and is it writable?)")
