"""The arena's world files: they load, bad files are named by file, line and field,
and "another day" variants change only what they say they change."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from sim.errors import SimError
from sim.world import WORLDS_DIR, list_worlds, load_world

VARIANTS = ["default-day2", "default-people", "default-dim", "default-warm", "default-changed"]


def test_every_shipped_world_loads():
    names = list_worlds()
    assert "default" in names and set(VARIANTS) <= set(names)
    for name in names:
        world = load_world(name)
        assert world.name == name
        assert world.faces(0.0)


def test_default_is_the_thesis_arena():
    world = load_world("default")
    assert world.arena == (0.0, 0.0, 4000.0, 4000.0)
    arena_walls = [w for w in world.walls if w.name.startswith("arena-")]
    assert arena_walls and all(w.height_mm == 500 for w in arena_walls)
    assert {w.surface.texture for w in arena_walls} == {"brick", "wood"}
    lab_walls = [w for w in world.walls if w.name.startswith("lab-")]
    assert all(2500 <= w.height_mm <= 3000 for w in lab_walls)
    assert 2500 <= world.ceiling_height_mm <= 3000
    kinds = {o.kind for o in world.obstacles}
    assert {"cupboard", "chair", "table", "charger", "box"} <= kinds
    assert {w.surface.texture for w in world.walls} >= {"door", "window", "poster"}
    assert world.people == ()
    assert len(world.labelled_places) == 14
    # the mast camera sees the lab over the 500 mm arena walls (thesis 5.1)
    assert 500 < world.camera.height_mm <= 1200 and 0 < world.camera.tilt_deg <= 15
    assert (world.camera.width_px, world.camera.height_px) == (320, 240)


def test_look_alike_posters_share_one_surface():
    """The map poster hangs on the west and the east wall with one surface (so the
    two views look alike); every other poster has a surface of its own."""
    world = load_world("default")
    posters = {w.name: w for w in world.walls if w.surface.texture == "poster"}
    look_alikes = {"poster-map-w", "poster-map-e"}
    assert look_alikes <= set(posters)
    west, east = posters["poster-map-w"], posters["poster-map-e"]
    assert west.surface == east.surface
    assert (west.start, west.end) != (east.start, east.end)
    others = [w.surface for name, w in posters.items() if name not in look_alikes]
    assert others and west.surface not in others
    assert len(set(others)) == len(others)


def test_scenarios_mirror_section_5_4():
    world = load_world("default")
    by_name = {s.name: s for s in world.scenarios}
    assert len(by_name["scenario1"].starts) == 2
    assert by_name["scenario2"].starts == by_name["scenario3"].starts
    assert by_name["scenario2"].goal != by_name["scenario3"].goal
    x0, y0, x1, y1 = world.arena
    for place in world.places.values():
        assert x0 < place.x_mm < x1 and y0 < place.y_mm < y1
        assert place.x_mm % 500 == 0 and place.y_mm % 500 == 0 and place.theta_deg % 90 == 0


def test_faces_cover_walls_obstacle_sides_and_people():
    world = load_world("default-people")
    faces = world.faces(12.5)
    expected = len(world.walls) + sum(len(o.polygon) for o in world.obstacles) + 8 * len(world.people)
    assert len(faces) == expected
    assert len({f.key for f in faces}) == len(faces)
    poster = next(f for f in faces if f.key == "poster-robot")
    assert poster.bottom_mm == 1100 and poster.top_mm == 2200


def test_people_walk_their_closed_path_at_their_speed():
    world = load_world("default-people")
    person = next(p for p in world.people if p.name == "inside-walker")
    # there and back: 2 * 1300 mm walked at 400 mm/s
    assert person.position_at(0.0) == pytest.approx((750, 1250))
    assert person.position_at(2.5) == pytest.approx((1750, 1250))
    assert person.position_at(1300 / 400) == pytest.approx((2050, 1250))
    assert person.position_at(1700 / 400) == pytest.approx((1650, 1250))
    assert person.position_at(2600 / 400) == pytest.approx(person.position_at(0.0))
    assert person.position_at(1.0) != person.position_at(2.0)


def _by_name(items):
    return {i.name: i for i in items}


def test_day2_moves_only_chairs_boxes_and_a_table():
    base, day2 = load_world("default"), load_world("default-day2")
    assert day2.walls == base.walls and day2.lights == base.lights and day2.people == base.people
    assert day2.places == base.places and day2.scenarios == base.scenarios and day2.camera == base.camera
    before, after = _by_name(base.obstacles), _by_name(day2.obstacles)
    assert before.keys() == after.keys()
    moved = {n for n in before if before[n] != after[n]}
    assert {"chair-1", "chair-2", "chair-3", "chair-4", "box-1", "box-2"} <= moved
    assert all(before[n].movable for n in moved)
    for n in moved:  # moved, not reshaped: same kind, height, surface
        assert (after[n].kind, after[n].height_mm, after[n].surface) == (before[n].kind, before[n].height_mm, before[n].surface)
    assert after["box-1"].centroid() == pytest.approx((1500, 2500))


def test_people_variant_adds_people_inside_and_outside_the_arena():
    base, people = load_world("default"), load_world("default-people")
    assert people.obstacles == base.obstacles and people.walls == base.walls and people.lights == base.lights
    x0, y0, x1, y1 = base.arena
    inside = [p for p in people.people if all(x0 < x < x1 and y0 < y < y1 for x, y in p.path)]
    outside = [p for p in people.people if all(not (x0 < x < x1 and y0 < y < y1) for x, y in p.path)]
    assert inside and outside


def test_light_variants_change_only_the_lights():
    base, dim, warm = load_world("default"), load_world("default-dim"), load_world("default-warm")
    for variant in (dim, warm):
        assert variant.obstacles == base.obstacles and variant.people == base.people and variant.walls == base.walls
        assert variant.lights != base.lights

    def total(world):
        return sum(light.intensity for light in world.lights)

    assert total(dim) < 0.8 * total(base)
    warm_ambient = next(light for light in warm.lights if light.kind == "ambient")
    assert warm_ambient.color_bgr[2] > warm_ambient.color_bgr[0]
    sun = {w.name: next(light for light in w.lights if light.kind == "directional") for w in (base, warm)}
    assert sun["default"].direction_deg != sun["default-warm"].direction_deg


def test_changed_world_combines_every_change():
    day2, people, changed = load_world("default-day2"), load_world("default-people"), load_world("default-changed")
    base = load_world("default")
    assert changed.obstacles == day2.obstacles
    assert changed.people == people.people
    assert changed.lights != base.lights
    assert sum(light.intensity for light in changed.lights) < sum(light.intensity for light in base.lights)


# -- validation --------------------------------------------------------------------


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _line_of(text: str, needle: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), 1) if needle in line)


def test_a_bad_number_names_file_line_and_field(tmp_path):
    text = (WORLDS_DIR / "default.yaml").read_text()
    needle = "{name: arena-e-south, start: [4000, 0], end: [4000, 2000], height_mm: 500"
    assert needle in text
    bad = text.replace(needle, needle.replace("height_mm: 500", 'height_mm: "tall"'))
    path = _write(tmp_path, "tall.yaml", bad)
    with pytest.raises(SimError) as caught:
        load_world(path)
    line = _line_of(bad, "arena-e-south")
    assert str(caught.value) == f'{path}:{line}: walls[2].height_mm: expected a number > 0, got "tall"'


@pytest.mark.parametrize(
    "text, field, words",
    [
        ("base: default\nlights:\n  - {kind: lamp, intensity: 1}\n", "lights[0].kind", "one of ambient"),
        ("base: default\nmove:\n  chair-9: {to: [1, 2]}\n", "move.chair-9", "no obstacle"),
        ("base: default\nmove:\n  cupboard-w: {by: [1, 2]}\n", "move.cupboard-w", "fixed"),
        ("base: default\nlihgts: []\n", "lihgts", "unknown field"),
        ("base: default\npeople:\n  - {name: p, path: [[0, 0]], speed_mm_s: -1, radius_mm: 200, height_mm: 1700, surface: chair_blue}\n",
         "people[0].speed_mm_s", "expected a number >= 0"),
        ("base: default\npeople:\n  - {name: p, path: [[0, 0]], speed_mm_s: 1, radius_mm: 200, height_mm: 1700, surface: velvet}\n",
         "people[0].surface", "surface defined under"),
        ("base: default\nadd_obstacles:\n  - {name: b, kind: box, polygon: [[0, 0], [10, 10], [10, 0], [0, 10]], height_mm: 1, surface: cardboard}\n",
         "add_obstacles[0].polygon", "convex polygon"),
        ("base: default\nscenarios:\n  - {name: s, starts: [nowhere], goal: scenario1-goal}\n", "scenarios[0].starts[0]", "a place"),
    ],
)
def test_variant_mistakes_name_the_line_and_field(tmp_path, text, field, words):
    path = _write(tmp_path, "variant.yaml", text)
    with pytest.raises(SimError) as caught:
        load_world(path)
    message = str(caught.value)
    assert "\n" not in message
    match = re.match(rf"^{re.escape(str(path))}:(\d+): {re.escape(field)}: ", message)
    assert match, message
    assert words in message
    assert int(match.group(1)) == len(text.splitlines())


def test_missing_field_and_syntax_error_and_unknown_world(tmp_path):
    path = _write(tmp_path, "bare.yaml", "arena: [0, 0, 1, 1]\n")
    with pytest.raises(SimError, match=r"bare\.yaml:1: \(top\): missing field 'camera'"):
        load_world(path)
    path = _write(tmp_path, "broken.yaml", "base: default\nlights: [1, 2\n")
    with pytest.raises(SimError, match=r"broken\.yaml:3: invalid YAML"):
        load_world(path)
    with pytest.raises(SimError, match="unknown world 'nowhere'.*default"):
        load_world("nowhere")
    with pytest.raises(SimError, match="no such world file"):
        load_world(tmp_path / "absent.yaml")


def test_bases_that_include_each_other_are_refused(tmp_path):
    a = _write(tmp_path, "a.yaml", f"base: {tmp_path / 'b.yaml'}\n")
    _write(tmp_path, "b.yaml", f"base: {a}\n")
    with pytest.raises(SimError, match="loop"):
        load_world(a)


# -- the labelled-place plan -------------------------------------------------------


def test_place_shots_jitter_round_each_place_and_cycle_through_the_days():
    from sim.places import PlaceJitter, day_worlds, plan_shots

    worlds = day_worlds("default")
    assert [w.name for w in worlds] == ["default"] + VARIANTS
    shots = plan_shots(worlds, per_place=12, seed=2, jitter=PlaceJitter(100.0, 8.0))
    assert len(shots) == 14 * 12
    for shot in shots:
        place = worlds[0].place(shot.label)
        assert abs(shot.pose[0] - place.x_mm) <= 100 and abs(shot.pose[1] - place.y_mm) <= 100
        assert abs(shot.pose[2] - place.theta_deg) <= 8
    for label in worlds[0].labelled_places:
        days = [s.day for s in shots if s.label == label]
        assert sorted(days) == sorted(list(range(len(worlds))) * 2)
    assert plan_shots(worlds, 12, seed=2) == shots
    assert plan_shots(worlds, 12, seed=3) != shots
