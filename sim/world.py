"""The simulated arena as plain data: walls, furniture, people, lights, places.

A world is what the thesis robot lived in (section 5.1): a 4 x 4 m arena fenced by
500 mm walls inside a bigger laboratory the camera sees over those walls. Everything
is a frozen dataclass so a world can be shared by the renderer, the motion model and
the map view without anyone changing it under the others' feet; "another day" is a
*new* World built from the same base with some things moved (``load_world``).

Units: lengths in millimetres, angles in degrees counter-clockwise from +x, time in
seconds. Colours are (blue, green, red) as OpenCV stores them.

World files live in ``sim/worlds/*.yaml``. A file either describes a whole world or
names a ``base`` world and lists changes (see ``_VARIANT_KEYS``). Every mistake in a
file is reported as ``file:line: field.path: expected ..., got ...``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Iterable

import yaml
import yaml.constructor

from sim.errors import SimError
from sim.textures import KINDS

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
# Loading and validating world files
# ----------------------------------------------------------------------------------


def list_worlds() -> list[str]:
    """The names of the worlds shipped in ``sim/worlds``."""
    return sorted(p.stem for p in WORLDS_DIR.glob("*.yaml"))


def load_world(name_or_path: str | Path) -> World:
    """A shipped world by name ("default", "default-day2", ...) or a YAML file path."""
    return _load(_world_file(name_or_path), chain=())


def _world_file(name_or_path: str | Path) -> Path:
    candidate = Path(name_or_path)
    if candidate.suffix in (".yaml", ".yml") or candidate.parent != Path("."):
        if not candidate.is_file():
            raise SimError(f"{candidate}: no such world file; give a YAML path or one of: {', '.join(list_worlds())}")
        return candidate
    shipped = WORLDS_DIR / f"{name_or_path}.yaml"
    if not shipped.is_file():
        raise SimError(f"unknown world {str(name_or_path)!r}; choose one of: {', '.join(list_worlds())} or give a YAML path")
    return shipped


def _label(path: Path) -> str:
    return path.name if path.parent == WORLDS_DIR else str(path)


def _compose(path: Path) -> "_Doc":
    label = _label(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise SimError(f"{label}: cannot read world file ({exc}); check the path and that it is UTF-8 text") from None
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else 1
        problem = (exc.problem or exc.context or "syntax error").strip()
        raise SimError(f"{label}:{line}: invalid YAML: {problem}") from None
    except yaml.YAMLError as exc:
        raise SimError(f"{label}: invalid YAML: {str(exc).splitlines()[0]}") from None
    if node is None:
        raise SimError(f"{label}:1: empty world file; describe a world or name a base world")
    return _Doc(node, label, "")


class _Doc:
    """One YAML node plus the file and field path it came from, so that every
    complaint names ``file:line: path``."""

    _constructor = yaml.constructor.SafeConstructor()

    def __init__(self, node: yaml.Node, label: str, path: str) -> None:
        self.node = node
        self.label = label
        self.path = path

    @property
    def line(self) -> int:
        return self.node.start_mark.line + 1

    def fail(self, expected: str) -> SimError:
        return SimError(f"{self.label}:{self.line}: {self.path or '(top)'}: expected {expected}, got {self._shown()}")

    def _shown(self) -> str:
        if isinstance(self.node, yaml.MappingNode):
            return "a mapping"
        if isinstance(self.node, yaml.SequenceNode):
            return f"a list of {len(self.node.value)}"
        if self.node.tag.endswith(":str"):
            return f'"{self.node.value}"'
        return self.node.value or "nothing"

    def _child(self, node: yaml.Node, key: str | int) -> "_Doc":
        if isinstance(key, int):
            sub = f"{self.path}[{key}]"
        else:
            sub = f"{self.path}.{key}" if self.path else key
        return _Doc(node, self.label, sub)

    def _scalar(self):
        if not isinstance(self.node, yaml.ScalarNode):
            return None
        return self._constructor.construct_object(self.node)

    # -- shapes --------------------------------------------------------------------
    def mapping(self, required: Iterable[str] = (), optional: Iterable[str] = ()) -> dict[str, "_Doc"]:
        if not isinstance(self.node, yaml.MappingNode):
            raise self.fail("a mapping")
        required, allowed = list(required), set(required) | set(optional)
        out: dict[str, _Doc] = {}
        for key_node, value_node in self.node.value:
            key = key_node.value if isinstance(key_node, yaml.ScalarNode) else None
            where = f"{self.path}.{key}" if self.path else str(key)
            if key is None or (allowed and key not in allowed):
                names = ", ".join(sorted(allowed))
                raise SimError(f"{self.label}:{key_node.start_mark.line + 1}: {where}: unknown field; expected one of: {names}")
            if key in out:
                raise SimError(f"{self.label}:{key_node.start_mark.line + 1}: {where}: field given twice")
            out[key] = self._child(value_node, key)
        for key in required:
            if key not in out:
                raise SimError(f"{self.label}:{self.line}: {self.path or '(top)'}: missing field {key!r}")
        return out

    def free_mapping(self) -> dict[str, "_Doc"]:
        """A mapping whose keys are names chosen by the author (places, surfaces)."""
        if not isinstance(self.node, yaml.MappingNode):
            raise self.fail("a mapping of names")
        out: dict[str, _Doc] = {}
        for key_node, value_node in self.node.value:
            key = key_node.value if isinstance(key_node, yaml.ScalarNode) else ""
            if not key:
                raise SimError(f"{self.label}:{key_node.start_mark.line + 1}: {self.path}: expected a name as key")
            if key in out:
                raise SimError(f"{self.label}:{key_node.start_mark.line + 1}: {self.path}.{key}: given twice")
            out[key] = self._child(value_node, key)
        return out

    def items(self, min_len: int = 0, exact: int | None = None) -> list["_Doc"]:
        if not isinstance(self.node, yaml.SequenceNode) or (exact is not None and len(self.node.value) != exact) \
                or len(self.node.value) < min_len:
            want = f"a list of {exact}" if exact is not None else (f"a list of at least {min_len}" if min_len else "a list")
            raise self.fail(want)
        return [self._child(n, i) for i, n in enumerate(self.node.value)]

    # -- scalars -------------------------------------------------------------------
    def number(self, minimum: float | None = None, positive: bool = False) -> float:
        value = self._scalar()
        ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
        if ok and positive and value <= 0:
            ok = False
        if ok and minimum is not None and value < minimum:
            ok = False
        if not ok:
            want = "a number > 0" if positive else (f"a number >= {minimum:g}" if minimum is not None else "a number")
            raise self.fail(want)
        return float(value)

    def integer(self, minimum: int | None = None) -> int:
        value = self._scalar()
        if not isinstance(value, int) or isinstance(value, bool) or (minimum is not None and value < minimum):
            raise self.fail("a whole number" + (f" >= {minimum}" if minimum is not None else ""))
        return value

    def text(self, choices: Iterable[str] | None = None) -> str:
        value = self._scalar()
        if not isinstance(value, str) or not value:
            raise self.fail("a name")
        if choices is not None and value not in choices:
            raise self.fail("one of " + ", ".join(choices))
        return value

    def flag(self) -> bool:
        value = self._scalar()
        if not isinstance(value, bool):
            raise self.fail("true or false")
        return value

    def point(self) -> tuple[float, float]:
        x, y = self.items(exact=2)
        return (x.number(), y.number())

    def text_list(self) -> list[str]:
        return [d.text() for d in self.items()]


TEXTURES = tuple(KINDS)  # every texture the renderer draws
LIGHT_KINDS = ("ambient", "directional", "point")

_WORLD_KEYS = ("name", "seed", "arena", "ceiling_height_mm", "floor", "ceiling", "camera", "surfaces",
               "walls", "obstacles", "people", "lights", "places", "labelled_places", "scenarios",
               "floors", "rugs", "start")
# A variant names its base world and says what differs "another day":
#   move: {obstacle: {to: [x, y] | by: [dx, dy], rotate_deg: d}}   remove: [obstacle, ...]
#   add_obstacles: [...]   people / lights / camera / seed: replace the base's
#   changes_from: [variant, ...]  apply those variants' changes first (not their base)
#   rugs: replace the base's rugs
_VARIANT_KEYS = ("base", "name", "changes_from", "surfaces", "move", "remove", "add_obstacles",
                 "people", "lights", "camera", "seed", "places", "scenarios", "rugs", "start")


def _load(path: Path, chain: tuple[Path, ...]) -> World:
    if path.resolve() in chain:
        raise SimError(f"{_label(path)}: world files include each other in a loop ({' -> '.join(p.name for p in chain + (path,))})")
    doc = _compose(path)
    top = doc.mapping()
    if "base" in top:
        fields = doc.mapping(required=("base",), optional=_VARIANT_KEYS)
        base = _load(_world_file(fields["base"].text()), chain + (path.resolve(),))
        world = base
        if "changes_from" in fields:
            for item in fields["changes_from"].items():
                other_path = _world_file(item.text())
                other = _compose(other_path).mapping(required=("base",), optional=_VARIANT_KEYS)
                world = _apply_changes(world, other, chain + (path.resolve(),))
        world = _apply_changes(world, fields, chain)
        name = fields["name"].text() if "name" in fields else path.stem
        return replace(world, name=name, source=_label(path))
    fields = doc.mapping(required=("arena", "camera", "walls", "floor", "ceiling", "ceiling_height_mm", "lights"),
                         optional=_WORLD_KEYS)
    return _build_world(fields, default_name=path.stem, label=_label(path))


def _surfaces(fields: dict[str, _Doc], known: dict[str, Surface]) -> dict[str, Surface]:
    surfaces = dict(known)
    if "surfaces" in fields:
        for name, d in fields["surfaces"].free_mapping().items():
            surfaces[name] = _surface(d, surfaces)
    return surfaces


def _surface(d: _Doc, named: dict[str, Surface]) -> Surface:
    if isinstance(d.node, yaml.ScalarNode):
        name = d.text()
        if name not in named:
            raise d.fail("a surface defined under 'surfaces' (" + ", ".join(sorted(named)) + ")")
        return named[name]
    f = d.mapping(required=("texture", "color_bgr"), optional=("seed", "scale_mm"))
    color = f["color_bgr"].items(exact=3)
    bgr = tuple(c.integer(minimum=0) for c in color)
    for c, v in zip(color, bgr):
        if v > 255:
            raise c.fail("a colour channel 0..255")
    return Surface(
        texture=f["texture"].text(TEXTURES),
        color_bgr=bgr,  # type: ignore[arg-type]
        seed=f["seed"].integer(minimum=0) if "seed" in f else 0,
        scale_mm=f["scale_mm"].number(positive=True) if "scale_mm" in f else 500.0,
    )


def _build_world(fields: dict[str, _Doc], default_name: str, label: str) -> World:
    surfaces = _surfaces(fields, {})
    arena_items = fields["arena"].items(exact=4)
    arena = tuple(a.number() for a in arena_items)
    if not (arena[0] < arena[2] and arena[1] < arena[3]):
        raise fields["arena"].fail("[x_min, y_min, x_max, y_max] with x_min < x_max and y_min < y_max")
    walls = tuple(_wall(d, surfaces) for d in fields["walls"].items(min_len=1))
    obstacles = tuple(_obstacle(d, surfaces) for d in fields["obstacles"].items()) if "obstacles" in fields else ()
    _unique([o.name for o in obstacles], fields.get("obstacles"), "obstacle")
    people = tuple(_person(d, surfaces) for d in fields["people"].items()) if "people" in fields else ()
    places = _places(fields["places"]) if "places" in fields else {}
    world = World(
        name=fields["name"].text() if "name" in fields else default_name,
        walls=walls,
        obstacles=obstacles,
        people=people,
        lights=tuple(_light(d) for d in fields["lights"].items(min_len=1)),
        camera=_camera(fields["camera"]),
        places=places,
        scenarios=(),
        arena=arena,  # type: ignore[arg-type]
        floor=_surface(fields["floor"], surfaces),
        ceiling=_surface(fields["ceiling"], surfaces),
        ceiling_height_mm=fields["ceiling_height_mm"].number(positive=True),
        seed=fields["seed"].integer(minimum=0) if "seed" in fields else 0,
        source=label,
        surfaces=surfaces,
    )
    if "scenarios" in fields:
        world = replace(world, scenarios=_scenarios(fields["scenarios"], world.places))
    if "labelled_places" in fields:
        world = replace(world, labelled_places=_place_names(fields["labelled_places"], world.places))
    if "floors" in fields:
        world = replace(world, floors=_floor_patches(fields["floors"], surfaces))
    if "rugs" in fields:
        world = replace(world, rugs=_floor_patches(fields["rugs"], surfaces))
    if "start" in fields:
        world = replace(world, start=_start(fields["start"], world.places))
    return world


def _place_names(d: _Doc, places: dict[str, Place]) -> tuple[str, ...]:
    for item in d.items(min_len=1):
        if item.text() not in places:
            raise item.fail("a place named under 'places'")
    return tuple(d.text_list())


def _unique(names: list[str], d: _Doc | None, what: str) -> None:
    seen: set[str] = set()
    for i, name in enumerate(names):
        if name in seen and d is not None:
            raise SimError(f"{d.label}:{d.items()[i].line}: {d.path}[{i}].name: {what} name {name!r} used twice")
        seen.add(name)


def _wall(d: _Doc, surfaces: dict[str, Surface]) -> Wall:
    f = d.mapping(required=("start", "end", "height_mm", "surface"),
                  optional=("base_mm", "name", "thickness_mm", "left", "right"))
    start, end = f["start"].point(), f["end"].point()
    if start == end:
        raise f["end"].fail("an end point different from start")
    return Wall(
        start=start,
        end=end,
        height_mm=f["height_mm"].number(positive=True),
        surface=_surface(f["surface"], surfaces),
        base_mm=f["base_mm"].number(minimum=0) if "base_mm" in f else 0.0,
        name=f["name"].text() if "name" in f else "",
        thickness_mm=f["thickness_mm"].number(minimum=0) if "thickness_mm" in f else 0.0,
        left=_surface(f["left"], surfaces) if "left" in f else None,
        right=_surface(f["right"], surfaces) if "right" in f else None,
    )


def _floor_patches(d: _Doc, surfaces: dict[str, Surface]) -> tuple[FloorPatch, ...]:
    """Floors and rugs: ``{name, surface, box: {center, size[, rotation_deg]}}`` or
    ``{name, surface, polygon: [[x, y], ...]}`` (any simple polygon)."""
    patches = []
    for item in d.items():
        f = item.mapping(required=("name", "surface"), optional=("polygon", "box"))
        if ("polygon" in f) == ("box" in f):
            raise SimError(f"{item.label}:{item.line}: {item.path}: give exactly one of 'polygon' or 'box'")
        if "box" in f:
            polygon = _box_polygon(f["box"])
        else:
            polygon = tuple(p.point() for p in f["polygon"].items(min_len=3))
            if len(set(polygon)) < 3:
                raise f["polygon"].fail("a polygon of at least 3 different corners")
        patches.append(FloorPatch(f["name"].text(), polygon, _surface(f["surface"], surfaces)))
    _unique([p.name for p in patches], d, "floor patch")
    return tuple(patches)


def _start(d: _Doc, places: dict[str, Place]) -> str:
    if d.text() not in places:
        raise d.fail("a place named under 'places' (" + ", ".join(places) + ")")
    return d.text()


def _box_polygon(d: _Doc) -> tuple[tuple[float, float], ...]:
    f = d.mapping(required=("center", "size"), optional=("rotation_deg",))
    cx, cy = f["center"].point()
    w_item, h_item = f["size"].items(exact=2)
    w, h = w_item.number(positive=True), h_item.number(positive=True)
    a = math.radians(f["rotation_deg"].number()) if "rotation_deg" in f else 0.0
    c, s = math.cos(a), math.sin(a)
    corners = [(-w / 2, -h / 2), (w / 2, -h / 2), (w / 2, h / 2), (-w / 2, h / 2)]
    return tuple((cx + c * x - s * y, cy + s * x + c * y) for x, y in corners)


def _convex_ccw(d: _Doc, polygon: list[tuple[float, float]]) -> tuple[tuple[float, float], ...]:
    n = len(polygon)
    crosses = []
    for i in range(n):
        (ax, ay), (bx, by), (cx, cy) = polygon[i], polygon[(i + 1) % n], polygon[(i + 2) % n]
        crosses.append((bx - ax) * (cy - by) - (by - ay) * (cx - bx))
    if all(c > 0 for c in crosses):
        return tuple(polygon)
    if all(c < 0 for c in crosses):
        return tuple(reversed(polygon))
    raise d.fail("a convex polygon of at least 3 corners, none repeated")


def _obstacle(d: _Doc, surfaces: dict[str, Surface]) -> Obstacle:
    f = d.mapping(required=("name", "kind", "height_mm", "surface"), optional=("polygon", "box", "movable"))
    if ("polygon" in f) == ("box" in f):
        raise SimError(f"{d.label}:{d.line}: {d.path}: give exactly one of 'polygon' or 'box'")
    if "box" in f:
        polygon = _box_polygon(f["box"])
    else:
        polygon = _convex_ccw(f["polygon"], [p.point() for p in f["polygon"].items(min_len=3)])
    return Obstacle(
        name=f["name"].text(),
        kind=f["kind"].text(),
        polygon=polygon,
        height_mm=f["height_mm"].number(minimum=0),
        surface=_surface(f["surface"], surfaces),
        movable=f["movable"].flag() if "movable" in f else True,
    )


def _person(d: _Doc, surfaces: dict[str, Surface]) -> Person:
    f = d.mapping(required=("name", "path", "speed_mm_s", "radius_mm", "height_mm", "surface"))
    return Person(
        name=f["name"].text(),
        path=tuple(p.point() for p in f["path"].items(min_len=1)),
        speed_mm_s=f["speed_mm_s"].number(minimum=0),
        radius_mm=f["radius_mm"].number(positive=True),
        height_mm=f["height_mm"].number(positive=True),
        surface=_surface(f["surface"], surfaces),
    )


def _light(d: _Doc) -> Light:
    f = d.mapping(required=("kind", "intensity"), optional=("color_bgr", "direction_deg", "position", "height_mm"))
    kind = f["kind"].text(LIGHT_KINDS)
    if kind == "point" and "position" not in f:
        raise SimError(f"{d.label}:{d.line}: {d.path}: a point light needs a 'position' [x, y]")
    color = tuple(c.number(minimum=0) for c in f["color_bgr"].items(exact=3)) if "color_bgr" in f else (1.0, 1.0, 1.0)
    return Light(
        kind=kind,
        intensity=f["intensity"].number(minimum=0),
        color_bgr=color,  # type: ignore[arg-type]
        direction_deg=f["direction_deg"].number() if "direction_deg" in f else 0.0,
        position=f["position"].point() if "position" in f else None,
        height_mm=f["height_mm"].number(positive=True) if "height_mm" in f else 2700.0,
    )


def _camera(d: _Doc) -> CameraMount:
    f = d.mapping(required=("height_mm", "tilt_deg", "hfov_deg"), optional=("width_px", "height_px", "forward_mm"))
    hfov = f["hfov_deg"].number(positive=True)
    if hfov >= 180:
        raise f["hfov_deg"].fail("a field of view below 180 degrees")
    return CameraMount(
        height_mm=f["height_mm"].number(positive=True),
        tilt_deg=f["tilt_deg"].number(),
        hfov_deg=hfov,
        width_px=f["width_px"].integer(minimum=8) if "width_px" in f else 320,
        height_px=f["height_px"].integer(minimum=8) if "height_px" in f else 240,
        forward_mm=f["forward_mm"].number() if "forward_mm" in f else 0.0,
    )


def _places(d: _Doc) -> dict[str, Place]:
    places = {}
    for name, item in d.free_mapping().items():
        x, y, theta = item.items(exact=3)
        places[name] = Place(name, x.number(), y.number(), theta.number())
    return places


def _scenarios(d: _Doc, places: dict[str, Place]) -> tuple[Scenario, ...]:
    scenarios = []
    for item in d.items():
        f = item.mapping(required=("name", "starts", "goal"))
        starts = _place_names(f["starts"], places)
        if f["goal"].text() not in places:
            raise f["goal"].fail("a place named under 'places'")
        scenarios.append(Scenario(f["name"].text(), starts, f["goal"].text()))
    return tuple(scenarios)


def _apply_changes(world: World, f: dict[str, _Doc], chain: tuple[Path, ...]) -> World:
    surfaces = _surfaces(f, world.surfaces)
    obstacles = {o.name: o for o in world.obstacles}
    if "remove" in f:
        for item in f["remove"].items():
            if item.text() not in obstacles:
                raise item.fail("an obstacle of the base world (" + ", ".join(obstacles) + ")")
            del obstacles[item.text()]
    if "move" in f:
        for name, d in f["move"].free_mapping().items():
            if name not in obstacles:
                raise SimError(f"{d.label}:{d.line}: {d.path}: no obstacle {name!r} in the base world; known: {', '.join(obstacles)}")
            if not obstacles[name].movable:
                raise SimError(f"{d.label}:{d.line}: {d.path}: obstacle {name!r} is fixed (movable: false)")
            m = d.mapping(optional=("to", "by", "rotate_deg"))
            if "to" in m and "by" in m:
                raise SimError(f"{d.label}:{d.line}: {d.path}: give 'to' or 'by', not both")
            obstacles[name] = obstacles[name].moved(
                to=m["to"].point() if "to" in m else None,
                by=m["by"].point() if "by" in m else (0.0, 0.0),
                rotate_deg=m["rotate_deg"].number() if "rotate_deg" in m else 0.0,
            )
    if "add_obstacles" in f:
        for d in f["add_obstacles"].items():
            o = _obstacle(d, surfaces)
            if o.name in obstacles:
                raise SimError(f"{d.label}:{d.line}: {d.path}.name: obstacle {o.name!r} already exists")
            obstacles[o.name] = o
    changes: dict[str, object] = {"obstacles": tuple(obstacles.values()), "surfaces": surfaces}
    if "people" in f:
        changes["people"] = tuple(_person(d, surfaces) for d in f["people"].items())
    if "lights" in f:
        changes["lights"] = tuple(_light(d) for d in f["lights"].items(min_len=1))
    if "camera" in f:
        changes["camera"] = _camera(f["camera"])
    if "seed" in f:
        changes["seed"] = f["seed"].integer(minimum=0)
    if "places" in f:
        changes["places"] = {**world.places, **_places(f["places"])}
    world = replace(world, **changes)
    if "scenarios" in f:
        world = replace(world, scenarios=_scenarios(f["scenarios"], world.places))
    if "rugs" in f:
        world = replace(world, rugs=_floor_patches(f["rugs"], surfaces))
    if "start" in f:
        world = replace(world, start=_start(f["start"], world.places))
    return world

