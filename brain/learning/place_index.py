"""The training pictures indexed by where they were taken and which way they face."""

from __future__ import annotations

import numpy as np


class PlaceIndex:
    """The training pictures by square cell of the map and by heading (eight
    sectors of 45 deg), to gather those taken near a cloud of poses, looking
    about the same way, without measuring every distance. A picture turned
    more than the compass's widest shift (15 deg) from the robot's camera
    cannot match it, so only the sectors of the cloud's headings and the two
    beside each are gathered (at least 45 deg either way): about a third of
    the pictures around."""

    sectors = 8
    _span = 1 << 24  # cells per axis a key can tell apart (8,000 km at 500 mm)

    def __init__(self, poses: np.ndarray, cell_mm: float = 500.0) -> None:
        self.cell_mm = float(cell_mm)
        keys = self._keys(np.asarray(poses))
        order = np.argsort(keys, kind="stable")
        cells, starts = np.unique(keys[order], return_index=True)
        self._cells = dict(zip(cells.tolist(), np.split(order, starts[1:])))

    def _keys(self, poses: np.ndarray, offsets: np.ndarray | None = None) -> np.ndarray:
        """One integer per (cell x, cell y, sector), each pose's or, with
        ``offsets`` (M, 3), those of the cells and sectors that far from each."""
        cells = np.floor(poses[:, :2] / self.cell_mm).astype(np.int64) + self._span // 2
        sector = np.floor(np.mod(poses[:, 2], 2 * np.pi) / (2 * np.pi / self.sectors)).astype(np.int64)
        key = np.column_stack([cells, sector])
        if offsets is not None:
            key = (np.unique(key, axis=0)[:, None, :] + offsets[None]).reshape(-1, 3)
        return (key[:, 0] * self._span + key[:, 1]) * self.sectors + np.mod(key[:, 2], self.sectors)

    def near(self, poses: np.ndarray) -> np.ndarray:
        """Indices of the pictures in the cells of ``poses`` (N, 3) and the eight
        around each, in their heading sectors and the sectors beside, in order."""
        around = np.unique(self._keys(np.asarray(poses), _NEIGHBOURS)).tolist()
        chunks = [self._cells[k] for k in around if k in self._cells]
        return np.sort(np.concatenate(chunks)) if chunks else np.zeros(0, dtype=np.int64)


_NEIGHBOURS = np.array([(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1)], dtype=np.int64)
