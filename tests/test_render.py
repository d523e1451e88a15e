"""The simulated camera's pictures: reproducible, geometric, full of real edges."""

from __future__ import annotations

import math
from dataclasses import replace

import cv2
import numpy as np
import pytest

from sim.errors import SimError
from sim.render import CameraNoise, Renderer, radial_motion_blur
from sim.textures import KINDS, texture_tile
from sim.world import Obstacle, Surface, load_world


@pytest.fixture(scope="module")
def world():
    """The default world seen through a low webcam (400 mm, 7 deg down), where the
    arena walls fill much of the view: the geometry these tests reason about."""
    default = load_world("default")
    return replace(default, camera=replace(default.camera, height_mm=400.0, tilt_deg=7.0))


@pytest.fixture(scope="module")
def renderer(world):
    return Renderer(world, seed=7)


@pytest.fixture(scope="module")
def clean(world):
    return Renderer(world, noise=None)


def _diff(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(a.astype(np.int16) - b.astype(np.int16)).max(axis=2)


def test_same_pose_and_seed_give_identical_bytes(world, renderer):
    pose = (1500.0, 1200.0, 63.0)
    first = renderer.render(pose, t_s=4.0)
    assert first.tobytes() == renderer.render(pose, t_s=4.0).tobytes()
    assert first.tobytes() == Renderer(world, seed=7).render(pose, t_s=4.0).tobytes()


def test_another_seed_gives_other_noise_on_the_same_scene(world, renderer, clean):
    pose = (1500.0, 1200.0, 63.0)
    mine = renderer.render(pose)
    other = Renderer(world, seed=8).render(pose)
    assert mine.tobytes() != other.tobytes()
    truth = clean.render(pose).astype(np.float32)
    # both are the same scene: the noise is small next to the picture
    assert np.abs(mine - truth).mean() < 4.0 and np.abs(other - truth).mean() < 4.0


def test_shot_noise_grows_with_brightness_and_blue_is_noisiest(world):
    flat = np.empty((240, 320, 3), np.uint8)
    flat[:120] = 30
    flat[120:] = 220
    noisy = Renderer(world, seed=1)._sensor.apply(flat, np.random.default_rng(5)).astype(np.float32)
    dark, bright = (noisy[:120] - 30).std(axis=(0, 1)), (noisy[120:] - 220).std(axis=(0, 1))
    assert np.all(bright > dark * 1.5)
    assert dark[0] > dark[1] and dark[0] > dark[2]


def test_a_step_towards_a_near_wall_changes_the_picture_more(clean):
    near = (2000.0, 700.0, 270.0)  # camera 550 mm from the south arena wall
    far = (2000.0, 700.0, 90.0)  # 3 m of arena, then the lab

    def step_change(pose):
        x, y, theta = pose
        ahead = (x + 200 * math.cos(math.radians(theta)), y + 200 * math.sin(math.radians(theta)), theta)
        return _diff(clean.render(pose), clean.render(ahead)).mean()

    assert step_change(near) > 1.5 * step_change(far)


def _silhouette(world, obstacle, pose, shape) -> np.ndarray:
    """The obstacle's prism projected with the camera model, computed here from
    the mount alone (not by the renderer)."""
    cam = world.camera
    h, w = shape
    f = (w / 2) / math.tan(math.radians(cam.hfov_deg) / 2)
    x, y, theta = pose
    c, s = math.cos(math.radians(theta)), math.sin(math.radians(theta))
    cx_mm, cy_mm = x + cam.forward_mm * c, y + cam.forward_mm * s
    tau = math.radians(cam.tilt_deg)
    points = []
    for px, py in obstacle.polygon:
        for z in (0.0, obstacle.height_mm):
            fwd = (px - cx_mm) * c + (py - cy_mm) * s
            lat = -(px - cx_mm) * s + (py - cy_mm) * c
            right, down = -lat, -(z - cam.height_mm)
            depth = down * math.sin(tau) + fwd * math.cos(tau)
            down_t = down * math.cos(tau) - fwd * math.sin(tau)
            points.append((depth, w / 2 + f * right / max(depth, 1e-6), h / 2 + f * down_t / max(depth, 1e-6)))
    mask = np.zeros(shape, np.uint8)
    depths = [p[0] for p in points]
    if max(depths) <= 0:
        return mask
    assert min(depths) > 0, f"{obstacle.name} straddles the camera plane; pick another pose"
    hull = cv2.convexHull(np.array([[p[1], p[2]] for p in points], np.float32))
    cv2.fillConvexPoly(mask, np.round(hull).astype(np.int32), 255)
    return mask


def test_another_day_differs_only_where_the_room_changed(world):
    day2 = replace(load_world("default-day2"), camera=world.camera)
    pose = (2000.0, 500.0, 90.0)
    today, tomorrow = Renderer(world, noise=None).render(pose), Renderer(day2, noise=None).render(pose)
    changed = _diff(today, tomorrow) > 8
    old = {o.name: o for o in world.obstacles}
    moved = [o for o in day2.obstacles if o.polygon != old[o.name].polygon]
    assert moved
    region = np.zeros(changed.shape, np.uint8)
    for obstacle in moved:
        region |= _silhouette(world, old[obstacle.name], pose, changed.shape)
        region |= _silhouette(day2, obstacle, pose, changed.shape)
    region = cv2.dilate(region, np.ones((5, 5), np.uint8)) > 0
    assert changed.sum() > 500  # the moved boxes are in view
    assert changed[~region].sum() == 0


def test_a_camera_above_an_obstacle_sees_its_top(world):
    """A 10 mm poster mat on the floor: only its top can show the poster."""
    mat = Obstacle("mat", "box", ((1500.0, 1100.0), (2500.0, 1100.0), (2500.0, 1700.0), (1500.0, 1700.0)), 10.0,
                   Surface("poster", (40, 40, 200), 5, 500.0))
    with_mat = replace(world, obstacles=world.obstacles + (mat,))
    pose = (2000.0, 700.0, 90.0)
    bare, covered = Renderer(world, noise=None).render(pose), Renderer(with_mat, noise=None).render(pose)
    inside = cv2.erode(_silhouette(with_mat, mat, pose, bare.shape[:2]), np.ones((5, 5), np.uint8)) > 0
    assert inside.sum() > 2000
    assert (_diff(bare, covered)[inside] > 20).mean() > 0.8


def test_pictures_have_real_edges_in_many_directions(world, renderer, clean):
    """Thesis section 5.2: Canny 1/128 after 5x5 sigma 1.25 smoothing."""
    for name in ("sw-corner-east", "centre-west-north", "box2-view-south"):
        pose = world.place(name).pose
        counts = {}
        for which, r in (("noisy", renderer), ("clean", clean)):
            gray = cv2.GaussianBlur(cv2.cvtColor(r.render(pose), cv2.COLOR_BGR2GRAY), (5, 5), 1.25)
            edges = cv2.Canny(gray, 1, 128) > 0
            counts[which] = edges.sum()
            if which == "noisy":
                gx, gy = cv2.Sobel(gray, cv2.CV_32F, 1, 0), cv2.Sobel(gray, cv2.CV_32F, 0, 1)
                angle = (np.degrees(np.arctan2(gy, gx)) % 180)[edges]
                hist = np.histogram(angle, bins=8, range=(0, 180))[0]
        assert counts["noisy"] > 0.02 * edges.size, name
        assert (hist > 0.04 * counts["noisy"]).sum() >= 6, (name, hist)
        # the edges are the room's, not the sensor noise's
        assert counts["noisy"] < 1.4 * counts["clean"], name


@pytest.mark.parametrize("size", [(320, 240), (640, 480)])
def test_picture_shape_and_type(world, size):
    image = Renderer(world, *size).render((1000.0, 3000.0, 200.0), t_s=1.0, moving_speed_mm_s=300.0)
    assert image.shape == (size[1], size[0], 3) and image.dtype == np.uint8
    assert image.flags.c_contiguous


def test_level_camera_sees_the_same_scene_without_the_tilt(world):
    level_world = replace(world, camera=replace(world.camera, tilt_deg=0.0))
    level = Renderer(level_world, noise=None).render((2000.0, 700.0, 90.0))
    tilted = Renderer(world, noise=None).render((2000.0, 700.0, 90.0))
    # tilting down moves the view up: the horizon row of the tilted picture sits lower
    f = 160 / math.tan(math.radians(30))
    shift = int(round(f * math.tan(math.radians(world.camera.tilt_deg))))
    assert _diff(level[shift + 20:200], tilted[20:200 - shift]).mean() < _diff(level[20:200], tilted[20:200]).mean()


def test_people_walk_and_the_empty_room_stands_still(world, clean):
    assert clean.render((2000.0, 1000.0, 90.0), t_s=0.0).tobytes() == clean.render((2000.0, 1000.0, 90.0), t_s=9.0).tobytes()
    people = Renderer(load_world("default-people"), noise=None)
    pose = (3500.0, 1500.0, 180.0)  # looking along the inside walker's stroll
    assert _diff(people.render(pose, t_s=0.0), people.render(pose, t_s=2.0)).mean() > 1.0


def test_driving_blurs_the_picture(clean):
    image = clean.render((2000.0, 700.0, 90.0))
    blurred = radial_motion_blur(image, 400.0, CameraNoise(), (160.0, 100.0))
    sharpness = [cv2.Laplacian(cv2.cvtColor(im, cv2.COLOR_BGR2GRAY), cv2.CV_32F).var() for im in (image, blurred)]
    assert sharpness[1] < 0.8 * sharpness[0]
    assert radial_motion_blur(image, 0.0, CameraNoise(), (160.0, 100.0)) is image


def test_a_pose_that_is_not_a_number_is_refused(renderer):
    with pytest.raises(SimError, match="finite"):
        renderer.render((float("nan"), 0.0, 0.0))


def test_textures_are_deterministic_and_seeded():
    for kind in KINDS:
        a = texture_tile(kind, (120, 130, 140), 5)
        assert a.dtype == np.uint8 and a.ndim == 3
        texture_tile.cache_clear()
        assert np.array_equal(a, texture_tile(kind, (120, 130, 140), 5)), kind
        assert not np.array_equal(a, texture_tile(kind, (120, 130, 140), 6)), kind


def test_repeated_textures_tile_without_seams():
    """The step from a tile's last column (row) into its first is no bigger than
    some step inside the tile: a joint maybe, never a cut."""
    for kind, spec in KINDS.items():
        if spec.fitted:
            continue
        tile = texture_tile(kind, (90, 140, 200), 3).astype(np.float32)
        for axis in (0, 1):
            steps = np.abs(np.diff(tile, axis=axis, append=np.take(tile, [0], axis=axis))).mean(axis=(1 - axis, 2))
            assert steps[-1] <= steps[:-1].max(), (kind, axis)
