"""``brain sim ...``: look at the simulated arena and make labelled pictures.

    brain sim worlds
    brain sim render [--world NAME] --pose X,Y,THETA -o view.png [--time S] [--seed N]
    brain sim map [--world NAME] [--pose X,Y,THETA] -o map.png
    brain sim frames [--world NAME] [--place NAME ...] [--columns 4] [--clean] -o frames.png
    brain sim places [--world NAME] -o DIR [--per-place 100] [--seed N]

Bad input raises ``SimError``; the ``brain`` entry point prints it as one line.
"""

from __future__ import annotations

import math
from pathlib import Path

import click
import cv2

from body.arcos.params import MODELS
from sim.errors import SimError
from sim.world import list_worlds, load_world

# The sonar rays drawn on maps: a Pioneer 2-DX's front ring, as the fake robot fires it.
P2DX_FRONT_SONARS = MODELS["p2dx"].front_ring


def parse_pose(text: str) -> tuple[float, float, float]:
    """``"X,Y,THETA"`` [mm, mm, deg] as a pose."""
    parts = [p.strip() for p in text.split(",")]
    try:
        if len(parts) != 3:
            raise ValueError
        x, y, theta = (float(p) for p in parts)
        if not all(math.isfinite(v) for v in (x, y, theta)):
            raise ValueError
    except ValueError:
        raise SimError(f"--pose {text!r}: expected X,Y,THETA in mm, mm, degrees, e.g. --pose 500,500,90") from None
    return (x, y, theta)


def _write_png(path: str, image) -> None:
    target = Path(path)
    if target.parent and not target.parent.exists():
        raise SimError(f"{target}: folder {target.parent} does not exist; create it first")
    if not cv2.imwrite(str(target), image, [cv2.IMWRITE_PNG_COMPRESSION, 9]):
        raise SimError(f"{target}: cannot write the image; use a .png name in a writable folder")


@click.group("sim")
def sim() -> None:
    """The simulated arena: worlds, camera views, maps, labelled pictures."""


@sim.command("worlds")
def worlds_command() -> None:
    """List the shipped worlds."""
    for name in list_worlds():
        world = load_world(name)
        click.echo(f"{name:20s} {len(world.obstacles):3d} obstacles {len(world.people):2d} people "
                   f"{len(world.places):3d} places {len(world.scenarios)} scenarios")


@sim.command("render")
@click.option("--world", "world_name", default="default", show_default=True, help="World name or YAML path.")
@click.option("--pose", required=True, help="Camera's robot pose X,Y,THETA [mm, mm, deg].")
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False), help="PNG file to write.")
@click.option("--time", "t_s", default=0.0, show_default=True, type=float, help="Simulated time [s] (where people are).")
@click.option("--seed", default=0, show_default=True, type=int, help="Seed of the camera noise.")
def render_command(world_name: str, pose: str, output: str, t_s: float, seed: int) -> None:
    """Render what the robot's camera sees at a pose."""
    import numpy as np

    from sim.render import Renderer

    robot_pose = parse_pose(pose)
    world = load_world(world_name)
    image = Renderer(world, seed=seed).render(robot_pose, t_s=t_s, rng=np.random.default_rng(seed))
    _write_png(output, image)
    click.echo(f"wrote {output} ({image.shape[1]}x{image.shape[0]})")


@sim.command("map")
@click.option("--world", "world_name", default="default", show_default=True, help="World name or YAML path.")
@click.option("--pose", default=None, help="Draw the robot and its sonar rays at X,Y,THETA [mm, mm, deg].")
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False), help="PNG file to write.")
@click.option("--time", "t_s", default=0.0, show_default=True, type=float, help="Simulated time [s] (where people are).")
@click.option("--scale", "scale_px_per_m", default=80.0, show_default=True, type=float, help="Pixels per metre.")
def map_command(world_name: str, pose: str | None, output: str, t_s: float, scale_px_per_m: float) -> None:
    """Draw the world from above, with places and scenarios."""
    from sim.mapview import draw_map
    from sim.motion import NO_NOISE, SimBody

    if scale_px_per_m <= 0 or scale_px_per_m > 1000:
        raise SimError(f"--scale {scale_px_per_m:g}: expected pixels per metre in (0, 1000]")
    world = load_world(world_name)
    robot_pose, rays = None, None
    if pose is not None:
        robot_pose = parse_pose(pose)
        body = SimBody(world, start=robot_pose, noise=NO_NOISE)
        body.time_s = t_s
        rays = body.sonar_rays(P2DX_FRONT_SONARS)
    image = draw_map(world, pose=robot_pose, sonar_rays=rays, scale_px_per_m=scale_px_per_m, t_s=t_s)
    _write_png(output, image)
    click.echo(f"wrote {output} ({image.shape[1]}x{image.shape[0]})")


@sim.command("frames")
@click.option("--world", "world_name", default="default", show_default=True, help="World name or YAML path.")
@click.option("--place", "place_names", multiple=True,
              help="A place to show (repeat; default: the labelled places, else every place).")
@click.option("--columns", default=4, show_default=True, type=click.IntRange(1, 20), help="Pictures per row.")
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False), help="PNG file to write.")
@click.option("--seed", default=0, show_default=True, type=int, help="Seed of the camera noise.")
@click.option("--clean", is_flag=True, help="Without the camera's noise (smaller files, for documents).")
def frames_command(world_name: str, place_names: tuple[str, ...], columns: int, output: str, seed: int,
                   clean: bool) -> None:
    """A montage of what the camera sees at places, each picture with its name."""
    import numpy as np

    from sim.render import Renderer

    world = load_world(world_name)
    names = list(place_names) or list(world.labelled_places) or list(world.places)
    if not names:
        raise SimError(f"world {world.name!r} has no places to show; add 'places' to its file or give --place")
    places = [world.place(n) for n in names]
    renderer = Renderer(world, seed=seed, noise=None) if clean else Renderer(world, seed=seed)
    pictures = [renderer.render(p.pose, rng=np.random.default_rng([seed, k])) for k, p in enumerate(places)]
    image = montage(pictures, [f"{p.name} ({p.x_mm:.0f}, {p.y_mm:.0f}, {p.theta_deg:.0f})" for p in places], columns)
    _write_png(output, image)
    click.echo(f"wrote {output} ({image.shape[1]}x{image.shape[0]}, {len(places)} places)")


def montage(pictures, labels, columns: int, gap_px: int = 4, caption_px: int = 16):
    """Pictures of one size in rows of ``columns``, each with its caption below."""
    import numpy as np

    h, w = pictures[0].shape[:2]
    rows = -(-len(pictures) // columns)
    cell_h, cell_w = h + caption_px + gap_px, w + gap_px
    sheet = np.full((rows * cell_h + gap_px, columns * cell_w + gap_px, 3), 255, np.uint8)
    for k, (picture, label) in enumerate(zip(pictures, labels)):
        y, x = gap_px + (k // columns) * cell_h, gap_px + (k % columns) * cell_w
        sheet[y:y + h, x:x + w] = picture
        cv2.putText(sheet, label, (x + 2, y + h + caption_px - 4), cv2.FONT_HERSHEY_SIMPLEX, 0.36, (40, 40, 40), 1,
                    cv2.LINE_AA)
    return sheet


@sim.command("places")
@click.option("--world", "world_name", default="default", show_default=True,
              help="Shipped world name; its shipped -day2/-people/-dim/-warm/-changed variants are cycled through.")
@click.option("-o", "--output", required=True, type=click.Path(file_okay=False), help="Dataset folder to write.")
@click.option("--per-place", default=100, show_default=True, type=int, help="Pictures per labelled place.")
@click.option("--seed", default=0, show_default=True, type=int, help="Seed of poses, times and camera noise.")
def places_command(world_name: str, output: str, per_place: int, seed: int) -> None:
    """Take the labelled pictures of the clustering experiment (14 places x 100)."""
    from sim.places import day_worlds, plan_shots, write_labelled_places
    from sim.render import Renderer

    if Path(output).exists() and any(Path(output).iterdir()):
        raise SimError(f"{output}: folder is not empty; give a new folder for the labelled pictures")
    worlds = day_worlds(world_name) if world_name in list_worlds() else [load_world(world_name)]
    shots = plan_shots(worlds, per_place, seed)
    renderers = [Renderer(w, seed=seed + i) for i, w in enumerate(worlds)]
    with click.progressbar(length=len(shots), label=f"rendering {len(shots)} pictures") as bar:
        labels = write_labelled_places(output, shots, renderers, seed, on_picture=lambda _k: bar.update(1))
    places = len(set(labels.values()))
    click.echo(f"wrote {len(labels)} pictures of {places} places on {len(worlds)} days to {output}")
