"""The simulated arena as plain data: walls, furniture, people, lights, places.

A world is what the thesis robot lived in (section 5.1): a 4 x 4 m arena fenced by
500 mm walls inside a bigger laboratory the camera sees over those walls. Everything
is a frozen dataclass so a world can be shared by the renderer, the motion model and
the map view without anyone changing it under the others' feet; "another day" is a
*new* World built from the same base with some things moved (``load_world``).

Units: lengths in millimetres, angles in degrees counter-clockwise from +x, time in
seconds. Colours are (blue, green, red) as OpenCV stores them.

A building (``office``) has thick walls with a finish per side, a floor per room
and rugs (``FloorPatch``); it is closed by walls the camera cannot see over.

World files live in ``sim/worlds/*.yaml`` and are read by ``sim.worldfile``
(``load_world`` here is the same). Every mistake in a file is reported as
``file:line: field.path: expected ..., got ...``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

from sim.errors import SimError

WORLDS_DIR = Path(__file__).resolve().parent / "worlds"


@dataclass(frozen=True)
class Surface:
    """How a face looks: a procedural texture the renderer draws.

    Two surfaces with the same texture, colour and seed look identical; the world
    files use that on purpose to make look-alike places."""

    texture: str  # "brick" | "wood" | "shelves" | "poster" | "door" | "window" | "plain" | "fabric" | "metal" | "tiles"
    color_bgr: tuple[int, int, int]
    seed: int
    scale_mm: float  # size of one texture tile on the surface [mm]


@dataclass(frozen=True)
class Wall:
    """A vertical wall from ``start`` to ``end``, visible from both sides.

    It spans heights ``base_mm`` to ``base_mm + height_mm`` above the floor: a poster
    or window is a wall with ``base_mm > 0`` hung just in front of a lab wall.

    A building's wall has a ``thickness_mm`` (centred on the line from start to end)
    and a finish per side: ``left`` is what one sees standing to the left of the
    line looking along it, ``right`` the other side; either defaults to ``surface``,
    which also covers the wall's two ends."""

    start: tuple[float, float]  # [mm]
    end: tuple[float, float]  # [mm]
    height_mm: float
    surface: Surface
    base_mm: float = 0.0
    name: str = ""
    thickness_mm: float = 0.0  # [mm] 0: a sheet (a poster, an arena fence)
    left: Surface | None = None
    right: Surface | None = None

    @property
    def top_mm(self) -> float:
        return self.base_mm + self.height_mm

    def outline(self) -> tuple[tuple[float, float], ...]:
        """The wall's footprint, counter-clockwise (4 corners), or its two ends if it
        has no thickness [mm]."""
        if self.thickness_mm <= 0:
            return (self.start, self.end)
        (x0, y0), (x1, y1) = self.start, self.end
        length = math.hypot(x1 - x0, y1 - y0)
        rx, ry = (y1 - y0) / length * self.thickness_mm / 2, -(x1 - x0) / length * self.thickness_mm / 2
        return ((x0 + rx, y0 + ry), (x1 + rx, y1 + ry), (x1 - rx, y1 - ry), (x0 - rx, y0 - ry))

    def faces(self, key: str) -> list["Face"]:
        right, left = self.right or self.surface, self.left or self.surface
        if self.thickness_mm <= 0:
            return [Face(self.start, self.end, self.base_mm, self.top_mm, right, key, surface_left=left)]
        a, b, c, d = self.outline()
        # each face of the box is seen only from outside, which is its right
        return [Face(a, b, self.base_mm, self.top_mm, right, f"{key}:right", one_sided=True),
                Face(b, c, self.base_mm, self.top_mm, self.surface, f"{key}:end", one_sided=True),
                Face(c, d, self.base_mm, self.top_mm, left, f"{key}:left", one_sided=True),
                Face(d, a, self.base_mm, self.top_mm, self.surface, f"{key}:start", one_sided=True)]


@dataclass(frozen=True)
class FloorPatch:
    """A flat region of the floor with its own surface: a room's carpet, a rug, a
    doormat. It does not block the robot; later patches lie on earlier ones."""

    name: str
    polygon: tuple[tuple[float, float], ...]  # any simple polygon [mm]
    surface: Surface


@dataclass(frozen=True)
class Obstacle:
    """A convex prism standing on the floor (box, chair, table, cupboard, charger).

    The polygon is counter-clockwise [mm]. It blocks the robot if ``height_mm > 0``;
    ``movable`` says whether "another day" may move it."""

    name: str
    kind: str
    polygon: tuple[tuple[float, float], ...]
    height_mm: float
    surface: Surface
    movable: bool = True

    def centroid(self) -> tuple[float, float]:
        xs = [p[0] for p in self.polygon]
        ys = [p[1] for p in self.polygon]
        return (sum(xs) / len(xs), sum(ys) / len(ys))

    def moved(self, to: tuple[float, float] | None = None, by: tuple[float, float] = (0.0, 0.0),
              rotate_deg: float = 0.0) -> "Obstacle":
        """The same obstacle turned by ``rotate_deg`` about its centroid and then
        placed with its centroid at ``to`` (or shifted by ``by``) [mm]."""
        cx, cy = self.centroid()
        tx, ty = to if to is not None else (cx + by[0], cy + by[1])
        c, s = math.cos(math.radians(rotate_deg)), math.sin(math.radians(rotate_deg))
        polygon = tuple(
            (tx + c * (x - cx) - s * (y - cy), ty + s * (x - cx) + c * (y - cy)) for x, y in self.polygon
        )
        return replace(self, polygon=polygon)


@dataclass(frozen=True)
class CameraMount:
    """Where the webcam sits on the robot and what it sees.

    ``tilt_deg`` is the pitch below the horizon (positive looks down);
    ``forward_mm`` is how far ahead of the robot's centre of rotation it sits."""

    height_mm: float
    tilt_deg: float
    hfov_deg: float
    width_px: int = 320
    height_px: int = 240
    forward_mm: float = 0.0


@dataclass(frozen=True)
class Light:
    """One light source; the renderer adds up what every light gives a face.

    * ``ambient``: the same everywhere, from everywhere.
    * ``directional``: parallel light (sun through the windows) travelling along
      ``direction_deg`` [deg, ccw from +x, horizontal]; faces turned towards where it
      comes from are brighter.
    * ``point``: a ceiling lamp at ``position`` [mm] and ``height_mm``, fading with
      distance.

    ``intensity`` is a fraction of full brightness (0..~1); ``color_bgr`` multiplies
    each channel (1, 1, 1 is white; more red than blue is warm)."""

    kind: str
    intensity: float
    color_bgr: tuple[float, float, float]
    direction_deg: float = 0.0
    position: tuple[float, float] | None = None
    height_mm: float = 2700.0


@dataclass(frozen=True)
class Person:
    """Someone walking a closed path at constant speed (and back to its start)."""

    name: str
    path: tuple[tuple[float, float], ...]  # [mm]
    speed_mm_s: float
    radius_mm: float
    height_mm: float
    surface: Surface

    def position_at(self, t_s: float) -> tuple[float, float]:
        points = list(self.path) + [self.path[0]]
        lengths = [math.dist(a, b) for a, b in zip(points, points[1:])]
        total = sum(lengths)
        if total <= 0 or self.speed_mm_s <= 0:
            return self.path[0]
        s = (self.speed_mm_s * t_s) % total
        for (a, b), length in zip(zip(points, points[1:]), lengths):
            if s <= length and length > 0:
                f = s / length
                return (a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]))
            s -= length
        return self.path[0]

    def polygon_at(self, t_s: float, sides: int = 8) -> tuple[tuple[float, float], ...]:
        """The person's body as a regular prism's footprint [mm], ccw."""
        x, y = self.position_at(t_s)
        return tuple(
            (x + self.radius_mm * math.cos(2 * math.pi * k / sides), y + self.radius_mm * math.sin(2 * math.pi * k / sides))
            for k in range(sides)
        )


@dataclass(frozen=True)
class Place:
    """A named robot pose: a labelled place, a scenario start or goal."""

    name: str
    x_mm: float
    y_mm: float
    theta_deg: float

    @property
    def pose(self) -> tuple[float, float, float]:
        return (self.x_mm, self.y_mm, self.theta_deg)


@dataclass(frozen=True)
class Scenario:
    """A navigation test of section 5.4: drive from each start to the goal."""

    name: str
    starts: tuple[str, ...]
    goal: str


@dataclass(frozen=True)
class Face:
    """One vertical quad to draw: from ``p0`` to ``p1`` [mm], heights ``bottom_mm``
    to ``top_mm``; ``key`` is a stable id for texture lookup and caching.

    ``surface`` is seen from the face's right (looking from p0 to p1),
    ``surface_left`` (default: the same) from its left; a ``one_sided`` face is
    never seen from its left (a side of a solid wall)."""

    p0: tuple[float, float]
    p1: tuple[float, float]
    bottom_mm: float
    top_mm: float
    surface: Surface
    key: str
    surface_left: Surface | None = None
    one_sided: bool = False


@dataclass(frozen=True)
class Top:
    """The horizontal top of an obstacle at ``height_mm`` (a camera above it sees it)."""

    polygon: tuple[tuple[float, float], ...]
    height_mm: float
    surface: Surface
    key: str


@dataclass(frozen=True)
class World:
    name: str
    walls: tuple[Wall, ...]
    obstacles: tuple[Obstacle, ...]
    people: tuple[Person, ...]
    lights: tuple[Light, ...]
    camera: CameraMount
    places: dict[str, Place]
    scenarios: tuple[Scenario, ...]
    arena: tuple[float, float, float, float]  # (x_min, y_min, x_max, y_max) the robot's area [mm]
    floor: Surface
    ceiling: Surface
    ceiling_height_mm: float
    seed: int
    source: str = field(default="", compare=False)  # the file it came from, for messages
    surfaces: dict[str, Surface] = field(default_factory=dict, compare=False)  # named in the file, for variants
    labelled_places: tuple[str, ...] = ()  # the places of the clustering experiment (section 5.3)
    floors: tuple[FloorPatch, ...] = ()  # rooms' floors over ``floor``, in order
    rugs: tuple[FloorPatch, ...] = ()  # lie on the floors; "another day" may change them
    start: str = ""  # the place a robot starts at when none is asked for ("": see start_place)

    @property
    def start_place(self) -> str | None:
        """Where a robot starts in this world by default: its ``start`` place, else
        its first scenario's first start, else its first place (None: no places)."""
        if self.start:
            return self.start
        if self.scenarios:
            return self.scenarios[0].starts[0]
        return next(iter(self.places), None)

    def faces(self, t_s: float = 0.0) -> list[Face]:
        """Every vertical quad at time ``t_s``: walls, obstacle sides, people."""
        faces = [f for i, w in enumerate(self.walls) for f in w.faces(w.name or f"wall{i}")]
        for o in self.obstacles:
            faces.extend(_prism_faces(o.polygon, o.height_mm, o.surface, o.name))
        for p in self.people:
            faces.extend(_prism_faces(p.polygon_at(t_s), p.height_mm, p.surface, p.name))
        return faces

    def tops(self) -> list[Top]:
        """The horizontal tops of the obstacles (people are too tall to look onto)."""
        return [Top(o.polygon, o.height_mm, o.surface, f"{o.name}:top") for o in self.obstacles if o.height_mm > 0]

    def obstacle(self, name: str) -> Obstacle:
        for o in self.obstacles:
            if o.name == name:
                return o
        raise SimError(f"world {self.name!r} has no obstacle {name!r}; known: {', '.join(o.name for o in self.obstacles)}")

    def place(self, name: str) -> Place:
        try:
            return self.places[name]
        except KeyError:
            raise SimError(
                f"world {self.name!r} has no place {name!r}; known: {', '.join(sorted(self.places))}"
            ) from None

    def scenario(self, name: str) -> Scenario:
        for s in self.scenarios:
            if s.name == name:
                return s
        raise SimError(f"world {self.name!r} has no scenario {name!r}; known: {', '.join(s.name for s in self.scenarios)}")


def _prism_faces(polygon, height_mm: float, surface: Surface, name: str) -> list[Face]:
    n = len(polygon)
    # the polygon is counter-clockwise, so each side's outside is on its right
    return [Face(polygon[i], polygon[(i + 1) % n], 0.0, height_mm, surface, f"{name}:side{i}", one_sided=True)
            for i in range(n)]


# ----------------------------------------------------------------------------------
# Loading (in sim.worldfile; here so that ``from sim.world import load_world`` works)
# ----------------------------------------------------------------------------------


def list_worlds() -> list[str]:
    """The names of the worlds shipped in ``sim/worlds``."""
    from sim.worldfile import list_worlds as shipped

    return shipped()


def load_world(name_or_path: str | Path) -> World:
    """A shipped world by name ("default", "office", ...) or a YAML file path."""
    from sim.worldfile import load_world as load

    return load(name_or_path)
