"""Which simulated world a command runs in, and where the robot starts in it.

``sim.world`` (or a command's ``--world`` / ``--test-world``) names a shipped
world (``brain sim worlds``) or a world YAML file. The default ``sim.start``,
``scenario1-start-a``, is a place of the default world only; in any other world
the robot starts at that world's ``start`` place, else at its first scenario's
first start (``World.start_place``). A ``sim.start`` set on purpose (neither
the default nor the start of the config's own world) must be a place of the
chosen world.
"""

from __future__ import annotations

from brain.config import BrainConfig, ConfigError, SimConfig
from sim.errors import SimError


def with_world(config: BrainConfig, world: str | None = None) -> BrainConfig:
    """``config`` on ``world`` (None: the config's own ``sim.world``), with a start
    place of that world. Loads the world once, so a bad name or file is reported
    (one line) before anything runs."""
    from sim.world import load_world

    name = world or config.sim.world
    if world and not config.uses_simulator:
        raise ConfigError(f"--world {world}: the config drives a real robot on {config.robot.port}; "
                          f"a world needs the simulator (robot.port fakepioneer://...)")
    if not config.uses_simulator:
        return config
    loaded = load_world(name)
    start = config.sim.start
    if start not in loaded.places:
        if not _chosen_for_the_world(config):
            raise ConfigError(f"sim.start: no place {start!r} in world {loaded.name!r} "
                              f"(places: {', '.join(loaded.places)}); choose one or leave sim.start out")
        start = loaded.start_place
        if start is None:
            raise ConfigError(f"world {loaded.name!r} ({name}) has no places to start at; "
                              f"add 'places' and a 'start' place to its file")
    return config.with_overrides(sim={"world": str(name), "start": start})


def _chosen_for_the_world(config: BrainConfig) -> bool:
    """Whether ``sim.start`` is the default or the start ``with_world`` chose for
    the config's own world (then another world may have another start)."""
    from sim.world import load_world

    if config.sim.start == SimConfig().start:
        return True
    try:
        return config.sim.start == load_world(config.sim.world).start_place
    except SimError:  # the config's own world does not load: its start was not chosen for it
        return False
