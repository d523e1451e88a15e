"""Place recognition: which training pictures were taken where this one was.

The appearance of a picture is its PHOG vector (thesis 4.1) beside a tiny grey
thumbnail. PHOG says what kind of edges lie where, and so which wall the robot
faces; it changes little over a step towards a far wall. The thumbnail (16 x 12
pixels, zero mean, unit norm, so global light changes cancel) keeps the layout of
light and dark, which shifts with every step and every few degrees of turn.
Both halves have unit length and are weighed equally; the distance between two
appearances lies in [0, 2].

A third part, a wider grey strip (48 x 12 pixels), is not searched: it is the
visual compass. Two pictures taken at one spot a few degrees apart show the same
scene shifted sideways; ``compass`` slides one strip over the other and answers
how well they agree at the best shift and the turn that shift stands for (a
column is hfov / width degrees), so a match gives a heading, not only a place.

``nearest`` answers the k most similar pictures of a set in blocks, so 50,000
training pictures need no 50,000 x 50,000 matrix.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import cv2
import numpy as np

from brain.learning.errors import LearningError
from brain.learning.phog import PhogSettings, phog_descriptor


@dataclass(frozen=True)
class AppearanceSettings:
    """PHOG settings, the thumbnail's size [px] and weight beside PHOG, the compass
    strip's size [px] (0: none), the widest shift it tries [columns] and the
    camera's horizontal field of view [deg]."""

    phog: PhogSettings = field(default_factory=PhogSettings)
    thumbnail_width: int = 16
    thumbnail_height: int = 12
    thumbnail_weight: float = 1.0
    strip_width: int = 48
    strip_height: int = 12
    strip_max_shift: int = 12
    hfov_deg: float = 60.0

    @property
    def matching_length(self) -> int:
        """Numbers searched by ``nearest``: PHOG and the thumbnail."""
        return self.phog.descriptor_length + self.thumbnail_width * self.thumbnail_height

    @property
    def strip_length(self) -> int:
        return self.strip_width * self.strip_height

    @property
    def descriptor_length(self) -> int:
        return self.matching_length + self.strip_length

    def to_dict(self) -> dict[str, Any]:
        values = asdict(self)
        values["phog"] = self.phog.to_dict()
        return values

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> "AppearanceSettings":
        values = dict(values)
        if "strip_width" not in values:  # saved before the compass existed
            values.update(strip_width=0, strip_height=0)
        return cls(phog=PhogSettings.from_dict(values.pop("phog")), **values)

    def describe(self, image: np.ndarray) -> np.ndarray:
        return appearance_descriptor(image, self)


def appearance_descriptor(image: np.ndarray, settings: AppearanceSettings = AppearanceSettings()) -> np.ndarray:
    """PHOG (unit length), the weighted thumbnail (unit length), then the compass
    strip (zero mean, unit length), float32."""
    if image is None or image.ndim not in (2, 3) or image.size == 0:
        raise LearningError("an appearance needs a grey or BGR picture")
    phog = phog_descriptor(image, settings.phog).astype(np.float32)
    norm = float(np.linalg.norm(phog))
    if norm > 0:
        phog /= norm
    grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image
    small = _unit(cv2.resize(grey, (settings.thumbnail_width, settings.thumbnail_height),
                             interpolation=cv2.INTER_AREA))
    parts = [phog, settings.thumbnail_weight * small]
    if settings.strip_length:
        parts.append(_unit(cv2.resize(grey, (settings.strip_width, settings.strip_height),
                                      interpolation=cv2.INTER_AREA)))
    return np.concatenate(parts).astype(np.float32)


def _unit(picture: np.ndarray) -> np.ndarray:
    values = picture.astype(np.float32).ravel()
    values -= values.mean()
    norm = float(np.linalg.norm(values))
    return values / norm if norm > 0 else values


def phog_part(appearances: np.ndarray, settings: AppearanceSettings) -> np.ndarray:
    """The (unit-length) PHOG halves of appearance vectors."""
    return appearances[..., :settings.phog.descriptor_length]


def thumbnail_part(appearances: np.ndarray, settings: AppearanceSettings) -> np.ndarray:
    return appearances[..., settings.phog.descriptor_length:settings.matching_length]


def matching_part(appearances: np.ndarray, settings: AppearanceSettings) -> np.ndarray:
    """PHOG and thumbnail: what place recognition searches."""
    return appearances[..., :settings.matching_length]


def strip_part(appearances: np.ndarray, settings: AppearanceSettings) -> np.ndarray:
    return appearances[..., settings.matching_length:settings.descriptor_length]


def compass(query: np.ndarray, references: np.ndarray, settings: AppearanceSettings,
            block: int = 512, row_weight: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(distance, turn_rad) of query appearances against references (K, D); the
    query is one appearance (D,) or one per reference (K, D). The distance is the
    strips' at their best sideways shift (zero mean and unit length over the
    columns both see; 0 alike .. 2); the turn is how far the query camera is
    turned from the reference's, counter-clockwise positive (the scene moves
    right in the picture when the camera turns left). Without strips: 0 and 0.

    Every shift's overlap sums come from one product of column pairs per
    reference (its diagonals) and running column sums, in blocks of ``block``.
    ``row_weight``: see ``CompassTable`` (one query only)."""
    references = np.atleast_2d(references)
    if not settings.strip_length:
        return np.zeros(len(references)), np.zeros(len(references))
    if np.ndim(query) == 1:
        return CompassTable(references, settings, row_weight).compare(query)
    if row_weight:
        raise LearningError("the compass weighs rows only for one query against many references")
    width, height = settings.strip_width, settings.strip_height
    q = strip_part(np.atleast_2d(np.asarray(query, dtype=np.float32)), settings).reshape(-1, height, width)
    r = strip_part(np.asarray(references, dtype=np.float32), settings).reshape(-1, height, width)
    widest = min(settings.strip_max_shift, width - 2)
    distance = np.empty(len(r))
    turn = np.empty(len(r))
    for start in range(0, len(r), block):
        rb = r[start:start + block]
        d, shift = _best_shift(q if len(q) == 1 else q[start:start + block], rb, widest)
        distance[start:start + len(rb)] = d
        turn[start:start + len(rb)] = np.radians(shift * settings.hfov_deg / width)
    return distance, turn


class CompassTable:
    """Reference strips laid out once for ``compass`` of one picture against many
    of them (a navigator's every picture against the training pictures): their
    running column sums are kept, and the query slid to every shift, its columns
    outside the overlap zeroed, is one matrix (shifts, H * W), so the overlap
    products of every reference at every shift are one matrix product rather
    than a (W, W) product and a trace per shift per reference. The same
    arithmetic as for pairs, the products in float32 (a distance differs from
    the pairs' by about 1e-6, up to 1e-3 for a picture against itself).

    ``row_weight`` > 0 also compares the strips with every row brought to zero
    mean and unit length, and the distance at each shift becomes the mean of
    the whole strip's and ``row_weight`` times the rows'. Another light (a warm
    lamp, a dim evening) changes how bright the wall is against the floor, which
    the whole strip's zero mean does not cancel and each row's does; rows
    alone lose the contrast between wall and floor that tells places apart.
    Measured on 200 fresh pictures at random free poses of the default arena
    and its variants against the 2637 pictures of its seed-1 training, the
    first match was within 500 mm and 45 deg of the truth for 95 / 77 / 83 /
    67 / 37 % (same day / warm light / dim light / furniture moved / all of
    it) by the whole strip, 94 / 81 / 88 / 68 / 44 % by rows, 97 / 80 / 94 /
    71 / 42 % by both at a row weight of 0.5. At one spot the rows' distance
    runs about twice the strip's (median 0.46 against 0.23), so 0.5 keeps the
    scale that the navigator's thresholds were set on."""

    def __init__(self, appearances: np.ndarray, settings: AppearanceSettings, row_weight: float = 0.0) -> None:
        self.settings = settings
        self.height, self.width = settings.strip_height, settings.strip_width
        self.widest = min(settings.strip_max_shift, self.width - 2)
        self.row_weight = float(row_weight)
        strips = np.ascontiguousarray(strip_part(np.atleast_2d(appearances), settings), dtype=np.float32)
        self._tables = [_StripSums(strips, self.height, self.width)]
        if self.row_weight:
            self._tables.append(_StripSums(_rows_to_unit(strips, self.height, self.width), self.height, self.width))

    def __len__(self) -> int:
        return len(self._tables[0].strips)

    def compare(self, query: np.ndarray, among: np.ndarray | None = None, block: int = 8192,
                rows: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """(distance, turn_rad) of one appearance against every reference, or those
        indexed by ``among``; ``rows`` False: by the whole strip alone."""
        q = strip_part(np.asarray(query, dtype=np.float32), self.settings)
        shifts = np.arange(-self.widest, self.widest + 1)
        with_rows = bool(self.row_weight) and rows
        queries = [q] if not with_rows else [q, _rows_to_unit(q[None], self.height, self.width)[0]]
        slid = [table.slide(part, shifts) for table, part in zip(self._tables, queries)]
        indices = np.arange(len(self)) if among is None else np.asarray(among, dtype=np.int64)
        distance, turn = np.empty(len(indices)), np.empty(len(indices))
        for start in range(0, len(indices), block):
            chunk = slice(start, start + block) if among is None else indices[start:start + block]  # a view, or gathered
            d = self._tables[0].distances(chunk, *slid[0])
            if with_rows:
                d = 0.5 * (d + self.row_weight * self._tables[1].distances(chunk, *slid[1]))
            best = np.argmin(d, axis=1)  # the first of equals, as for pairs
            distance[start:start + len(d)] = d[np.arange(len(d)), best]
            turn[start:start + len(d)] = np.radians(shifts[best] * self.settings.hfov_deg / self.width)
        return distance, turn


class _StripSums:
    """Strips (K, H * W) and their running column sums and squares, for ``CompassTable``."""

    def __init__(self, strips: np.ndarray, height: int, width: int) -> None:
        self.strips, self.height, self.width = strips, height, width
        columns = strips.reshape(-1, height, width)
        self.column_sums = _running(columns.sum(axis=1, dtype=np.float64))
        self.column_squares = _running(np.einsum("khw,khw->kw", columns, columns, dtype=np.float64))

    def slide(self, query: np.ndarray, shifts: np.ndarray) -> tuple:
        """The query strip at every shift (H * W, shifts) with its overlap sums."""
        height, width = self.height, self.width
        q = query.reshape(height, width)
        seen = width - np.abs(shifts)
        q0, r0 = np.maximum(shifts, 0), np.maximum(-shifts, 0)  # first column of each strip in the overlap
        slid = np.zeros((len(shifts), height, width), dtype=np.float32)
        for k in range(len(shifts)):
            slid[k, :, r0[k]:r0[k] + seen[k]] = q[:, q0[k]:q0[k] + seen[k]]
        q64 = q.astype(np.float64)
        q_sum, q_sq = _running(q64.sum(axis=0)[None])[0], _running((q64 ** 2).sum(axis=0)[None])[0]
        sa, saa = q_sum[q0 + seen] - q_sum[q0], q_sq[q0 + seen] - q_sq[q0]
        return slid.reshape(len(shifts), -1).T, sa, saa, height * seen, r0, seen

    def distances(self, chunk, slid, sa, saa, n, r0, seen) -> np.ndarray:
        """(K, shifts) strip distances of the references in ``chunk`` to the slid query."""
        cross = self.strips[chunk] @ slid  # (K, shifts)
        r_sum, r_sq = self.column_sums[chunk], self.column_squares[chunk]
        sb, sbb = r_sum[:, r0 + seen] - r_sum[:, r0], r_sq[:, r0 + seen] - r_sq[:, r0]
        dot = cross - sa * sb / n
        norms = np.sqrt(np.maximum(saa - sa * sa / n, 1e-12) * np.maximum(sbb - sb * sb / n, 1e-12))
        return np.sqrt(np.maximum(2.0 - 2.0 * dot / norms, 0.0))


def _rows_to_unit(strips: np.ndarray, height: int, width: int) -> np.ndarray:
    """Strips (K, H * W) with every row at zero mean and unit length, then the
    whole at unit length; a flat row stays zero."""
    rows = strips.reshape(-1, height, width).astype(np.float32)
    rows = rows - rows.mean(axis=2, keepdims=True)
    rows /= np.maximum(np.linalg.norm(rows, axis=2, keepdims=True), 1e-6)
    flat = rows.reshape(len(rows), -1)
    return np.ascontiguousarray(flat / np.maximum(np.linalg.norm(flat, axis=1, keepdims=True), 1e-6))


def _running(values: np.ndarray) -> np.ndarray:
    """Running sums along the columns (K, W) -> (K, W + 1), starting at 0."""
    return np.concatenate([np.zeros((len(values), 1)), np.cumsum(values, axis=1)], axis=1)


def compass_pairs(appearances: np.ndarray, i: np.ndarray, j: np.ndarray, settings: AppearanceSettings,
                  block: int = 512) -> tuple[np.ndarray, np.ndarray]:
    """``compass`` of pictures ``i`` against pictures ``j`` of one set, gathered a
    block at a time (a million pairs need no copy of a million appearances)."""
    distance = np.zeros(len(i))
    turn = np.zeros(len(i))
    for start in range(0, len(i), block):
        rows = slice(start, start + block)
        distance[rows], turn[rows] = compass(appearances[i[rows]], appearances[j[rows]], settings, block=block)
    return distance, turn


def _best_shift(q: np.ndarray, r: np.ndarray, widest: int) -> tuple[np.ndarray, np.ndarray]:
    """Best distance and shift [columns] of strips q (1 or K, H, W) against r (K, H, W)."""
    height, width = r.shape[1], r.shape[2]
    columns = np.matmul(q.transpose(0, 2, 1).astype(np.float64), r.astype(np.float64))  # (K, W, W)
    running = [np.concatenate([np.zeros((len(x), 1)), np.cumsum(v, axis=1)], axis=1)
               for x in (q, r) for v in (x.sum(axis=1, dtype=np.float64), (x.astype(np.float64) ** 2).sum(axis=1))]
    q_sum, q_sq, r_sum, r_sq = running
    best = np.full(len(r), np.inf)
    best_shift = np.zeros(len(r))
    for shift in range(-widest, widest + 1):
        seen = width - abs(shift)
        q0, r0 = max(shift, 0), max(-shift, 0)  # first column of each strip in the overlap
        n = height * seen
        sa = q_sum[:, q0 + seen] - q_sum[:, q0]
        sb = r_sum[:, r0 + seen] - r_sum[:, r0]
        saa = q_sq[:, q0 + seen] - q_sq[:, q0]
        sbb = r_sq[:, r0 + seen] - r_sq[:, r0]
        cross = np.trace(columns, offset=-shift, axis1=1, axis2=2)
        dot = cross - sa * sb / n
        norms = np.sqrt(np.maximum(saa - sa * sa / n, 1e-12) * np.maximum(sbb - sb * sb / n, 1e-12))
        d = np.sqrt(np.maximum(2.0 - 2.0 * dot / norms, 0.0))
        better = d < best
        best[better] = d[better]
        best_shift[better] = shift
    return best, best_shift


def nearest(queries: np.ndarray, references: np.ndarray, k: int, block: int = 2048,
            exclude=None, reference_sq: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(indices, distances), each (Q, k), of the k references nearest to every
    query, nearest first. ``exclude(rows, distances)`` may set distances of
    pairs that must not match to inf in place (rows: the block's query indices).
    ``reference_sq``: the references' squared norms, if the caller keeps them."""
    queries = np.asarray(queries, dtype=np.float32)
    references = np.asarray(references, dtype=np.float32)
    k = min(k, len(references))
    if reference_sq is None:
        reference_sq = np.einsum("ij,ij->i", references, references)
    indices = np.zeros((len(queries), k), dtype=np.int64)
    distances = np.zeros((len(queries), k), dtype=np.float32)
    for start in range(0, len(queries), block):
        q = queries[start:start + block]
        squared = np.sum(q ** 2, axis=1)[:, None] + reference_sq[None, :] - 2.0 * (q @ references.T)
        np.maximum(squared, 0.0, out=squared)
        if exclude is not None:
            exclude(np.arange(start, start + len(q)), squared)
        if k < len(references):
            part = np.argpartition(squared, k - 1, axis=1)[:, :k]
        else:
            part = np.tile(np.arange(len(references)), (len(q), 1))
        chosen = np.take_along_axis(squared, part, axis=1)
        order = np.argsort(chosen, axis=1, kind="stable")
        indices[start:start + len(q)] = np.take_along_axis(part, order, axis=1)
        distances[start:start + len(q)] = np.sqrt(np.take_along_axis(chosen, order, axis=1))
    return indices, distances


def same_spot_distance(descriptors: np.ndarray, poses: np.ndarray, radius_mm: float, radius_rad: float,
                       max_pairs: int = 200_000) -> float:
    """The median descriptor distance between pictures taken within ``radius_mm``
    and ``radius_rad`` of each other (poses (N, 3) [mm, mm, rad] from the map): the
    scale of the localizer's likelihood, learned from the data."""
    from scipy.spatial import cKDTree

    pairs = cKDTree(poses[:, :2]).query_pairs(radius_mm, output_type="ndarray")
    if len(pairs) > max_pairs:
        pairs = pairs[np.linspace(0, len(pairs) - 1, max_pairs).astype(np.int64)]
    if len(pairs):
        turn = np.abs((poses[pairs[:, 0], 2] - poses[pairs[:, 1], 2] + np.pi) % (2 * np.pi) - np.pi)
        pairs = pairs[turn <= radius_rad]
    if len(pairs) == 0:
        return 0.15
    distances = np.linalg.norm(descriptors[pairs[:, 0]] - descriptors[pairs[:, 1]], axis=1)
    return max(float(np.median(distances)), 1e-3)
