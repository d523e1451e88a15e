"""Reading world files: ``sim/worlds/*.yaml`` or any YAML path, into a ``World``.

A file either describes a whole world (``_WORLD_KEYS``) or names a ``base`` world
and lists what differs "another day" (``_VARIANT_KEYS``). Every mistake is one
line: ``file:line: field.path: expected ..., got ...`` (see ``sim.yamldoc``).
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import yaml

from sim.errors import SimError
from sim.textures import KINDS
from sim.world import (
    WORLDS_DIR,
    CameraMount,
    FloorPatch,
    Light,
    Obstacle,
    Person,
    Place,
    Scenario,
    Surface,
    Wall,
    World,
)
from sim.yamldoc import Doc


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


def _compose(path: Path) -> Doc:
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
    return Doc(node, label, "")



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


def _surfaces(fields: dict[str, Doc], known: dict[str, Surface]) -> dict[str, Surface]:
    surfaces = dict(known)
    if "surfaces" in fields:
        for name, d in fields["surfaces"].free_mapping().items():
            surfaces[name] = _surface(d, surfaces)
    return surfaces


def _surface(d: Doc, named: dict[str, Surface]) -> Surface:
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


def _build_world(fields: dict[str, Doc], default_name: str, label: str) -> World:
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


def _place_names(d: Doc, places: dict[str, Place]) -> tuple[str, ...]:
    for item in d.items(min_len=1):
        if item.text() not in places:
            raise item.fail("a place named under 'places'")
    return tuple(d.text_list())


def _unique(names: list[str], d: Doc | None, what: str) -> None:
    seen: set[str] = set()
    for i, name in enumerate(names):
        if name in seen and d is not None:
            raise SimError(f"{d.label}:{d.items()[i].line}: {d.path}[{i}].name: {what} name {name!r} used twice")
        seen.add(name)


def _wall(d: Doc, surfaces: dict[str, Surface]) -> Wall:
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


def _floor_patches(d: Doc, surfaces: dict[str, Surface]) -> tuple[FloorPatch, ...]:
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


def _start(d: Doc, places: dict[str, Place]) -> str:
    if d.text() not in places:
        raise d.fail("a place named under 'places' (" + ", ".join(places) + ")")
    return d.text()


def _box_polygon(d: Doc) -> tuple[tuple[float, float], ...]:
    f = d.mapping(required=("center", "size"), optional=("rotation_deg",))
    cx, cy = f["center"].point()
    w_item, h_item = f["size"].items(exact=2)
    w, h = w_item.number(positive=True), h_item.number(positive=True)
    a = math.radians(f["rotation_deg"].number()) if "rotation_deg" in f else 0.0
    c, s = math.cos(a), math.sin(a)
    corners = [(-w / 2, -h / 2), (w / 2, -h / 2), (w / 2, h / 2), (-w / 2, h / 2)]
    return tuple((cx + c * x - s * y, cy + s * x + c * y) for x, y in corners)


def _convex_ccw(d: Doc, polygon: list[tuple[float, float]]) -> tuple[tuple[float, float], ...]:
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


def _obstacle(d: Doc, surfaces: dict[str, Surface]) -> Obstacle:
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


def _person(d: Doc, surfaces: dict[str, Surface]) -> Person:
    f = d.mapping(required=("name", "path", "speed_mm_s", "radius_mm", "height_mm", "surface"))
    return Person(
        name=f["name"].text(),
        path=tuple(p.point() for p in f["path"].items(min_len=1)),
        speed_mm_s=f["speed_mm_s"].number(minimum=0),
        radius_mm=f["radius_mm"].number(positive=True),
        height_mm=f["height_mm"].number(positive=True),
        surface=_surface(f["surface"], surfaces),
    )


def _light(d: Doc) -> Light:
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


def _camera(d: Doc) -> CameraMount:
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


def _places(d: Doc) -> dict[str, Place]:
    places = {}
    for name, item in d.free_mapping().items():
        x, y, theta = item.items(exact=3)
        places[name] = Place(name, x.number(), y.number(), theta.number())
    return places


def _scenarios(d: Doc, places: dict[str, Place]) -> tuple[Scenario, ...]:
    scenarios = []
    for item in d.items():
        f = item.mapping(required=("name", "starts", "goal"))
        starts = _place_names(f["starts"], places)
        if f["goal"].text() not in places:
            raise f["goal"].fail("a place named under 'places'")
        scenarios.append(Scenario(f["name"].text(), starts, f["goal"].text()))
    return tuple(scenarios)


def _apply_changes(world: World, f: dict[str, Doc], chain: tuple[Path, ...]) -> World:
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
