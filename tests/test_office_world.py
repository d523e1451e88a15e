"""The office floor the navigation work is judged on, and what a building needs
from the world format: thick walls with a finish per side, floors per room, rugs,
a start place; every scenario pose of every shipped world free; scenarios long
enough to be a test of finding the way (shortest_actions)."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from sim.errors import SimError
from sim.grid import FreeGrid, pose_conflict, scenario_lengths, shortest_actions
from sim.motion import NO_NOISE, PIONEER_2DX, SimBody
from sim.places import day_worlds
from sim.render import Renderer
from sim.textures import KINDS
from sim.world import WORLDS_DIR, list_worlds, load_world

MIN_SCENARIO_ACTIONS = 15

ROOM = """
arena: [0, 0, 4000, 3000]
ceiling_height_mm: 2500
camera: {height_mm: 950, tilt_deg: 0, hfov_deg: 60, width_px: 64, height_px: 48}
surfaces:
  grey: {texture: plain, color_bgr: [128, 128, 128]}
  red: {texture: plain, color_bgr: [30, 30, 220], scale_mm: 2000}
  blue: {texture: plain, color_bgr: [220, 30, 30], scale_mm: 2000}
  rug: {texture: carpet, color_bgr: [40, 160, 40]}
floor: grey
ceiling: grey
lights: [{kind: ambient, intensity: 1}]
walls:
  - {start: [0, 0], end: [4000, 0], height_mm: 2500, thickness_mm: 100, surface: grey}
  - {start: [4000, 0], end: [4000, 3000], height_mm: 2500, thickness_mm: 100, surface: grey}
  - {start: [4000, 3000], end: [0, 3000], height_mm: 2500, thickness_mm: 100, surface: grey}
  - {start: [0, 3000], end: [0, 0], height_mm: 2500, thickness_mm: 100, surface: grey}
  - {name: split, start: [2000, 0], end: [2000, 2000], height_mm: 2500, thickness_mm: 200, surface: grey,
     left: red, right: blue}
EXTRA
"""


def _room(tmp_path: Path, extra: str = "") -> Path:
    path = tmp_path / "room.yaml"
    path.write_text(ROOM.replace("EXTRA", extra))
    return path


# -- the format ----------------------------------------------------------------------


def test_a_thick_wall_is_a_box_whose_sides_show_their_own_finish(tmp_path):
    world = load_world(_room(tmp_path))
    split = next(w for w in world.walls if w.name == "split")
    faces = {f.key: f for f in split.faces("split")}
    assert set(faces) == {"split:right", "split:left", "split:end", "split:start"}
    assert all(f.one_sided for f in faces.values())
    # the wall runs north: its right is east (x > 2000), 100 mm off the line
    assert faces["split:right"].p0[0] == pytest.approx(2100) and faces["split:right"].surface.color_bgr == (220, 30, 30)
    assert faces["split:left"].p0[0] == pytest.approx(1900) and faces["split:left"].surface.color_bgr == (30, 30, 220)
    renderer = Renderer(world, noise=None)
    west = renderer.render((1000, 1000, 0)).reshape(-1, 3).mean(axis=0)  # faces the wall's left (west) side
    east = renderer.render((3000, 1000, 180)).reshape(-1, 3).mean(axis=0)
    assert west[2] > west[0] + 40 and east[0] > east[2] + 40


def test_the_robot_cannot_drive_into_a_thick_wall(tmp_path):
    world = load_world(_room(tmp_path))
    body = SimBody(world, start=(1000, 1000, 0), noise=NO_NOISE)
    for _ in range(100):
        body.advance(20.0, 0.0)
    # stopped by the wall's west face at x = 1900, not by its centre line
    assert body.true_pose[0] == pytest.approx(1900 - PIONEER_2DX.front_mm, abs=21)


def test_floors_and_rugs_colour_the_floor_but_block_nothing(tmp_path):
    extra = """
floors:
  - {name: east-room, box: {center: [3000, 1500], size: [2000, 3000]}, surface: blue}
rugs:
  - {name: rug, polygon: [[600, 600], [1400, 600], [1400, 1400], [600, 1400]], surface: rug}
places: {here: [1000, 1000, 0]}
"""
    world = load_world(_room(tmp_path, extra))
    assert [p.name for p in world.floors] == ["east-room"] and world.rugs[0].surface.texture == "carpet"
    body = SimBody(world, start=(1000, 1000, 0), noise=NO_NOISE)  # standing on the rug
    assert not body.collides((1000, 1000, 90))
    renderer = Renderer(world, noise=None)
    down = replace(world.camera, tilt_deg=60)
    looking_down = Renderer(replace(world, camera=down), noise=None)
    on_rug = looking_down.render((700, 1000, 0)).reshape(-1, 3).mean(axis=0)
    east = looking_down.render((3000, 1000, 0)).reshape(-1, 3).mean(axis=0)
    grey = looking_down.render((1000, 2500, 0)).reshape(-1, 3).mean(axis=0)
    assert on_rug[1] > on_rug[0] + 30 and on_rug[1] > on_rug[2] + 30  # green
    assert east[0] > east[2] + 30  # blue
    assert abs(grey[0] - grey[2]) < 15
    assert renderer.render((1000, 1000, 0)).shape == (48, 64, 3)


def test_every_texture_the_renderer_draws_is_allowed_in_a_world_file(tmp_path):
    for kind in KINDS:
        extra = f"rugs: [{{name: r, box: {{center: [1000, 1000], size: [500, 500]}}, " \
                f"surface: {{texture: {kind}, color_bgr: [1, 2, 3]}}}}]"
        assert load_world(_room(tmp_path, extra)).rugs[0].surface.texture == kind


@pytest.mark.parametrize("extra, message", [
    ("start: nowhere\nplaces: {a: [1000, 1000, 0]}", "room.yaml:.*start: expected a place named under 'places' \\(a\\)"),
    ("rugs: [{name: r, surface: rug}]", "room.yaml:.*rugs\\[0\\]: give exactly one of 'polygon' or 'box'"),
    ("rugs: [{name: r, polygon: [[0, 0], [1, 1]], surface: rug}]", "room.yaml:.*rugs\\[0\\].polygon: expected a list of at least 3"),
    ("floors: [{name: f, box: {center: [0, 0], size: [1, 1]}, surface: nothing}]",
     "room.yaml:.*floors\\[0\\].surface: expected a surface defined under 'surfaces'"),
])
def test_mistakes_are_one_line_naming_file_entry_and_fix(tmp_path, extra, message):
    with pytest.raises(SimError, match=message) as caught:
        load_world(_room(tmp_path, extra))
    assert "\n" not in str(caught.value)


def test_a_wall_needs_a_thickness_of_at_least_zero(tmp_path):
    path = _room(tmp_path, "")
    path.write_text(path.read_text().replace("thickness_mm: 200", "thickness_mm: -5"))
    with pytest.raises(SimError, match=r"room.yaml:\d+: walls\[4\].thickness_mm: expected a number >= 0"):
        load_world(path)


def test_a_world_starts_at_its_start_place_else_its_first_scenario_start(tmp_path):
    assert load_world("office").start_place == "hall-entrance-west"
    assert load_world("default").start_place == "scenario1-start-a"
    extra = "places: {a: [1000, 1000, 0], b: [3000, 1000, 0]}\nscenarios: [{name: s, starts: [b], goal: a}]"
    assert load_world(_room(tmp_path, extra)).start_place == "b"


# -- the shortest path ----------------------------------------------------------------


def test_shortest_actions_counts_moves_and_turns_round_a_wall(tmp_path):
    world = load_world(_room(tmp_path))
    assert shortest_actions(world, (1000, 1000, 0), (1000, 1000, 0)) == 0
    assert shortest_actions(world, (1000, 1000, 0), (1000, 1000, 180), tolerance_deg=0) == 2
    # from the west room to the east one: round the split wall's north end (y 2000 .. 3000)
    strict = shortest_actions(world, (1000, 1000, 0), (3000, 1000, 0), tolerance_mm=0, tolerance_deg=0)
    assert strict == 1 + 3 + 1 + 4 + 1 + 3 + 1  # left, 3 north, right, 4 east, right, 3 south, left
    assert shortest_actions(world, (1000, 1000, 0), (3000, 1000, 0)) < strict  # within 500 mm and 45 deg
    assert shortest_actions(world, (1000, 1000, 0), (9000, 1000, 0)) is None  # outside the building
    with pytest.raises(SimError, match="collides"):
        shortest_actions(world, (2000, 1000, 0), (1000, 1000, 0))


def test_the_grid_search_and_the_simulator_agree_on_collisions():
    world = load_world("office")
    grid = FreeGrid(world, world.place("hall-entrance-west").pose)
    body = SimBody(world, noise=NO_NOISE)
    rng = np.random.default_rng(9)
    poses = np.column_stack([rng.uniform(0, 18000, 400), rng.uniform(0, 11000, 400), rng.uniform(-180, 180, 400)])
    agree = [grid._hits(PIONEER_2DX.polygon(p)) == body.collides(p, t_s=0.0) for p in poses]
    assert all(agree)


# -- the shipped worlds ----------------------------------------------------------------


def _scenario_places(world):
    return sorted({name for s in world.scenarios for name in (*s.starts, s.goal)})


@pytest.mark.parametrize("name", list_worlds())
def test_every_scenario_pose_of_every_shipped_world_is_free_at_all_times(name):
    world = load_world(name)
    conflicts = [(p, pose_conflict(world, world.place(p).pose)) for p in _scenario_places(world)]
    assert [c for c in conflicts if c[1]] == []
    static = replace(world, people=())
    assert [p for p in world.labelled_places if pose_conflict(static, world.place(p).pose)] == []


@pytest.mark.parametrize("name", [n for n in list_worlds() if "-" in n])
def test_a_variant_keeps_its_base_worlds_scenario_poses_free(name):
    import yaml

    base = yaml.safe_load((WORLDS_DIR / f"{name}.yaml").read_text())["base"]
    base_world, variant = load_world(base), load_world(name)
    conflicts = [(p, pose_conflict(variant, base_world.place(p).pose)) for p in _scenario_places(base_world)]
    assert [c for c in conflicts if c[1]] == []


def test_the_office_floor_is_a_building():
    world = load_world("office")
    x0, y0, x1, y1 = world.arena
    assert x1 - x0 >= 15000 and y1 - y0 >= 10000
    rooms = [f.name for f in world.floors if f.name.startswith("r")]
    assert len(rooms) >= 5 and "hall" in [f.name for f in world.floors]
    tall = [w for w in world.walls if w.thickness_mm > 0 and w.base_mm == 0]
    assert all(w.top_mm >= world.ceiling_height_mm for w in tall)  # the camera sees over none
    assert len(world.scenarios) >= 5 and len(world.labelled_places) >= 14
    for place in world.places.values():
        assert place.x_mm % 500 == 0 and place.y_mm % 500 == 0 and place.theta_deg % 90 == 0
    doors = [o for o in world.obstacles if o.kind == "door"]
    assert len(doors) >= 6 and len({o.surface for o in doors}) == 1  # identical doors: look-alikes
    assert [w.name for w in day_worlds("office")] == ["office", "office-dim", "office-changed"]


def test_the_office_scenarios_are_at_least_15_actions_long_some_between_rooms():
    lengths = scenario_lengths(load_world("office"))
    assert len(lengths) >= 5
    assert all(n is not None and n >= MIN_SCENARIO_ACTIONS for n in lengths.values()), lengths
    assert lengths[("office-to-office", "r1-start")] >= 20  # R1 to R2: out, along the corridor, in


def test_labelled_pictures_of_the_office_are_planned_on_each_of_its_days():
    from sim.places import plan_shots

    shots = plan_shots(day_worlds("office"), per_place=3, seed=3)
    assert len(shots) == 3 * len(load_world("office").labelled_places)
    assert {s.day for s in shots} == {0, 1, 2}  # a corridor walker stands on the first place at t=0 on one day
