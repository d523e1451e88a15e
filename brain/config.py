"""One typed configuration, built from YAML (+ CLI flags) and validated once at start.

Every key is documented in ``brain/robot-brain.example.yaml``; an unknown or
mistyped key is an error naming the file and the key, never silently ignored.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, get_type_hints

import yaml


class ConfigError(Exception):
    """A config file or value that cannot be used; the message names the key."""


@dataclass(frozen=True)
class RobotConfig:
    port: str = "fakepioneer://sim"  # serial device, socket://host:8101 (MobileSim) or fakepioneer://NAME
    baud: int = 9600  # Pioneer 2 default
    sip_timeout_s: float = 8.0  # drop the link after this long without a SIP (ARIA's default)
    sip_stale_s: float = 1.0  # no SIP for this long: stop the robot, stop feeding its 2 s watchdog
    reconnect_attempts: int = 5
    params: dict = field(default_factory=dict)  # overrides of the model's conversion factors


@dataclass(frozen=True)
class CameraConfig:
    source: str = "sim"  # "sim", a device index ("0"), a video file / stream URL, or "folder:PATH"
    width_px: int = 320
    height_px: int = 240
    fps: float = 2.0  # frames read per second of the clock
    stale_after_s: float = 3.0  # no frame for this long: the camera is reported stale


@dataclass(frozen=True)
class SimConfig:
    world: str = "default"  # a shipped world name (brain sim worlds) or a YAML path
    seed: int = 1
    realtime: bool = False  # true: wall-clock time (teleop); false: simulated time, as fast as the CPU allows
    start: str = "scenario1-start-a"  # named place the robot starts at


@dataclass(frozen=True)
class TrainingConfig:
    step_mm: float = 500.0  # Z: the move action's length
    turn_deg: float = 90.0  # the turn actions' angle
    action_timeout_s: float = 10.0  # X: an action not finished by then is marked "timeout"
    obstacle_backoff_mm: float = 300.0  # Y: how far the enforced "obstacle" action backs off
    obstacle_range_mm: float = 250.0  # a front sonar closer than this while moving forward stops the move
    dataset: str = "robot-brain-data/datasets/training"
    seed: int = 0
    explore: str = "frontier"  # or "random": the thesis's random wander (behaviors/explore.py)
    escape_after: int = 2  # blocked outcomes in a row before the wander escapes a wedge (0: never, the thesis)


@dataclass(frozen=True)
class ProcessingConfig:
    method: str = "neural-gas"  # or "kmeans"
    clusters: str = "auto"  # a number, or "auto": arena area / step x 4 headings
    arena_m2: float = 16.0  # for clusters: auto
    pca: int = 0  # project onto this many principal components first (0: no PCA)
    seed: int = 0


@dataclass(frozen=True)
class NavigationConfig:
    model: str = "robot-brain-data/models/current"
    navigator: str = "pose-map"  # or "clusters": the thesis's cluster states and Bayes filter
    planner: str = "value-iteration"  # or "prioritized-sweeping", "policy-iteration" (clusters only), "random"
    epsilon: float = 0.1  # the thesis's experiments (0.25 in its section 4.3)
    discount: float = 0.9
    max_actions: int = 100  # give up after this many actions
    max_time_s: float = 500.0  # or after this long (the thesis: 500 s)
    action_selection: str = "belief"  # "belief" (QMDP over the Bayes filter) or "most-probable" (the thesis)
    repeat_unchanged: bool = False  # plan a move that kept the view as "not done yet" (see Navigator)
    escape_after: int = 2  # blocked outcomes in a row before navigation escapes a wedge as training does (0: never)


@dataclass(frozen=True)
class DaemonConfig:
    socket: str = "robot-brain-data/brain.sock"  # the control socket (mode 0660)
    cycle_period_s: float = 0.1  # the Brain loop's period (ARIA's 100 ms cycle)
    memory_log: str = "robot-brain-data/memory/memory.sqlite"
    memory_log_max_mb: float = 256.0


@dataclass(frozen=True)
class BrainConfig:
    robot: RobotConfig = field(default_factory=RobotConfig)
    camera: CameraConfig = field(default_factory=CameraConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    training: TrainingConfig = field(default_factory=TrainingConfig)
    processing: ProcessingConfig = field(default_factory=ProcessingConfig)
    navigation: NavigationConfig = field(default_factory=NavigationConfig)
    daemon: DaemonConfig = field(default_factory=DaemonConfig)

    @property
    def uses_simulator(self) -> bool:
        return self.robot.port.startswith("fakepioneer://")

    def navigator_options(self) -> dict:
        """Keyword arguments for ``Navigator`` from the navigation section."""
        nav = self.navigation
        return {"epsilon": nav.epsilon, "planner": nav.planner, "discount": nav.discount,
                "action_selection": nav.action_selection, "repeat_unchanged": nav.repeat_unchanged}

    def with_overrides(self, **sections: dict[str, Any]) -> "BrainConfig":
        """A copy with some keys changed, e.g. ``with_overrides(training={"step_mm": 1000})``."""
        changed = {}
        for name, values in sections.items():
            section = getattr(self, name)
            changed[name] = _build_section(type(section), {**dataclasses.asdict(section), **values}, name, "overrides")
        return dataclasses.replace(self, **changed)


_POSITIVE = {
    "baud", "sip_timeout_s", "width_px", "height_px", "fps", "stale_after_s", "step_mm",
    "turn_deg", "action_timeout_s", "obstacle_backoff_mm", "obstacle_range_mm", "arena_m2",
    "max_actions", "max_time_s", "cycle_period_s", "memory_log_max_mb",
}
_CHOICES = {
    "method": ("neural-gas", "kmeans"),
    "planner": ("value-iteration", "prioritized-sweeping", "policy-iteration", "random"),
    "navigator": ("pose-map", "clusters"),
    "action_selection": ("belief", "most-probable"),
    "explore": ("random", "frontier"),
}


def _check_value(key: str, value: Any, kind: type, where: str) -> Any:
    if kind is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: {key}: expected true or false, got {value!r}")
        return value
    if kind in (int, float):
        value = _number(key, value, where)
        if kind is int and value != int(value):
            raise ConfigError(f"{where}: {key}: expected a whole number, got {value!r}")
        value = kind(value)
        if key.rsplit(".", 1)[-1] in _POSITIVE and value <= 0:
            raise ConfigError(f"{where}: {key}: must be > 0, got {value!r}")
        if key.endswith("epsilon") and not 0.0 <= value <= 1.0:
            raise ConfigError(f"{where}: {key}: must be between 0 and 1, got {value!r}")
        if key.endswith("discount") and not 0.0 < value < 1.0:
            raise ConfigError(f"{where}: {key}: must be between 0 and 1 (exclusive), got {value!r}")
        if key.endswith(("pca", "reconnect_attempts", "escape_after")) and value < 0:
            raise ConfigError(f"{where}: {key}: must be >= 0, got {value!r}")
        return value
    if kind is str:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            value = str(value)
        if not isinstance(value, str) or not value:
            raise ConfigError(f"{where}: {key}: expected a non-empty string, got {value!r}")
        choices = _CHOICES.get(key.rsplit(".", 1)[-1])
        if choices and value not in choices:
            raise ConfigError(f"{where}: {key}: expected one of {', '.join(choices)}, got {value!r}")
        if key.endswith("clusters") and value != "auto" and not (value.isdigit() and int(value) > 0):
            raise ConfigError(f"{where}: {key}: expected a positive number or auto, got {value!r}")
        return value
    if kind is dict:
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: {key}: expected a mapping, got {value!r}")
        return value
    raise AssertionError(kind)


def _number(key: str, value: Any, where: str) -> int | float:
    """A finite number; YAML 1.1 reads ``1e9`` (no dot) as a string, so a string
    that spells a number is taken as that number."""
    given = value
    if isinstance(value, str):
        try:
            value = float(value)
        except ValueError:
            pass
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{where}: {key}: expected a number, got {given!r}")
    if not math.isfinite(value):
        raise ConfigError(f"{where}: {key}: expected a finite number, got {given!r}")
    return value


def _build_section(cls: type, values: Any, name: str, where: str):
    if not isinstance(values, dict):
        raise ConfigError(f"{where}: {name}: expected a mapping of keys, got {values!r}")
    hints = get_type_hints(cls)
    known = {f.name for f in dataclasses.fields(cls)}
    for key in values:
        if key not in known:
            raise ConfigError(f"{where}: {name}.{key}: unknown key (known: {', '.join(sorted(known))})")
    checked = {key: _check_value(f"{name}.{key}", value, hints[key], where) for key, value in values.items()}
    return cls(**checked)


def config_from_dict(data: Any, where: str = "config") -> BrainConfig:
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: the top level must be a mapping of sections")
    sections = {f.name: f for f in dataclasses.fields(BrainConfig)}
    built = {}
    for name, values in data.items():
        if name not in sections:
            raise ConfigError(f"{where}: {name}: unknown section (known: {', '.join(sections)})")
        built[name] = _build_section(sections[name].default_factory().__class__, values or {}, name, where)
    return BrainConfig(**built)


def load_config(path: str | Path | None) -> BrainConfig:
    """Read a YAML config; ``None`` gives the defaults (the built-in simulator)."""
    if path is None:
        return BrainConfig()
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the config ({exc.strerror}); see brain/robot-brain.example.yaml") from exc
    except UnicodeDecodeError as exc:
        line = text_line_of(exc.object, exc.start)
        raise ConfigError(f"{path}:{line}: not UTF-8 text (byte 0x{exc.object[exc.start]:02x}); "
                          f"save the config as UTF-8") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = f":{mark.line + 1}" if mark else ""
        raise ConfigError(f"{path}{line}: not valid YAML ({getattr(exc, 'problem', exc)})") from None
    return config_from_dict(data, str(path))


def text_line_of(data: bytes, offset: int) -> int:
    """The 1-based line of byte ``offset`` in ``data``."""
    return data.count(b"\n", 0, offset) + 1


def example_config_path() -> Path:
    return Path(__file__).with_name("robot-brain.example.yaml")
