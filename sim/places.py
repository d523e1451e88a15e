"""The labelled pictures of the thesis's clustering experiment (section 5.3).

The thesis took 1400 pictures in 14 places, 100 each, and labelled them by hand to
score the clustering methods. Here the simulator takes them: each picture stands a
little off the place (the robot never stops exactly on its spot) and the room is
seen on one of its "other days" (furniture moved, people walking, other light), so
the pictures of one label differ the way the thesis's did.

Planning the shots is pure (``plan_shots``); ``write_labelled_places`` renders and
stores them as an ordinary dataset (action "none", outcome "done") plus
``labels.csv``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable, Protocol, Sequence

import numpy as np

from memory.dataset import DatasetWriter, write_labels
from sim.errors import SimError
from sim.motion import NO_NOISE, SimBody
from sim.world import World, list_worlds, load_world

DAY_SUFFIXES = ("", "-day2", "-people", "-dim", "-warm", "-changed")  # the room's "other days"
SECONDS_BETWEEN_PICTURES = 2.0  # [s] timestamps of the stored pictures
PEOPLE_TIME_SPAN_S = 3600.0  # people are caught at a random moment of this hour [s]
_TRIES = 50


@dataclass(frozen=True)
class PlaceJitter:
    """How far off its place the robot stands for one picture (uniform in +-)."""

    position_mm: float = 100.0
    heading_deg: float = 8.0


@dataclass(frozen=True)
class PlaceShot:
    """One picture to take: which place it shows, on which day, from where, when."""

    label: str
    day: int  # index into the list of worlds
    pose: tuple[float, float, float]  # true pose [mm, mm, deg]
    t_s: float  # where the people are [s]


class PictureSource(Protocol):
    def render(self, pose_true, t_s: float = 0.0, moving_speed_mm_s: float = 0.0, rng=None) -> np.ndarray: ...


def day_worlds(name: str) -> list[World]:
    """The world ``name`` followed by those of its shipped "other day" variants."""
    shipped = set(list_worlds())
    names = [name] + [name + s for s in DAY_SUFFIXES[1:] if name + s in shipped]
    return [load_world(n) for n in names]


def plan_shots(worlds: Sequence[World], per_place: int, seed: int, jitter: PlaceJitter = PlaceJitter()) -> list[PlaceShot]:
    """``per_place`` shots of every labelled place of ``worlds[0]``, cycling through
    the days, each from a free jittered pose at a moment no one stands in the robot."""
    if not worlds:
        raise SimError("no worlds to take pictures in")
    if per_place < 1:
        raise SimError(f"--per-place must be at least 1, got {per_place}")
    labels = worlds[0].labelled_places or tuple(worlds[0].places)
    if not labels:
        raise SimError(f"world {worlds[0].name!r} has no places to take pictures of; add 'places' to its file")
    rng = np.random.default_rng(seed)
    colliders = [_Collider(w, [w.place(label).pose for label in labels]) for w in worlds]
    shots = []
    for label in labels:
        place = worlds[0].place(label)
        first_day = int(rng.integers(len(worlds)))
        for k in range(per_place):
            day = (first_day + k) % len(worlds)
            shots.append(_free_shot(label, day, place.pose, colliders[day], rng, jitter))
    return shots


class _Collider:
    """Free-pose tests of one day: walls and furniture, and people at a time."""

    def __init__(self, world: World, poses) -> None:
        self.world = world
        # SimBody refuses a colliding start: these test bodies start on a place
        # that is free (of the people too, at time 0).
        self.static = _body_on_a_free_place(replace(world, people=()), poses)
        self.walkers = _body_on_a_free_place(world, poses) if world.people else None


def _body_on_a_free_place(world: World, poses) -> SimBody:
    for pose in poses:
        try:
            return SimBody(world, start=pose, noise=NO_NOISE)
        except SimError:
            continue
    raise SimError(f"world {world.name!r}: every labelled place collides with something; move them off the furniture")


def _free_shot(label, day, pose, collider: _Collider, rng: np.random.Generator, jitter: PlaceJitter) -> PlaceShot:
    for _ in range(_TRIES):
        dx, dy = rng.uniform(-jitter.position_mm, jitter.position_mm, 2)
        dtheta = rng.uniform(-jitter.heading_deg, jitter.heading_deg)
        candidate = (float(pose[0] + dx), float(pose[1] + dy), float(pose[2] + dtheta))
        t_s = float(rng.uniform(0.0, PEOPLE_TIME_SPAN_S))
        if collider.static.collides(candidate):
            continue
        if collider.walkers is not None and collider.walkers.collides(candidate, t_s=t_s):
            continue
        return PlaceShot(label, day, candidate, t_s)
    raise SimError(
        f"place {label!r} of world {collider.world.name!r} has no free pose within the jitter; move it off the furniture"
    )


def write_labelled_places(
    folder: str | Path,
    shots: Sequence[PlaceShot],
    renderers: Sequence[PictureSource],
    seed: int,
    on_picture: Callable[[int], None] | None = None,
) -> dict[str, str]:
    """Render every shot with its day's renderer into a dataset at ``folder``; write
    and return the labels (picture -> place name)."""
    labels: dict[str, str] = {}
    with DatasetWriter(folder) as writer:
        for k, shot in enumerate(shots):
            image = renderers[shot.day].render(shot.pose, t_s=shot.t_s, rng=np.random.default_rng([seed, k]))
            record = writer.record(image, k * SECONDS_BETWEEN_PICTURES, shot.pose, "none", "done")
            labels[record.picture] = shot.label
            if on_picture is not None:
                on_picture(k)
    write_labels(folder, labels)
    return labels

