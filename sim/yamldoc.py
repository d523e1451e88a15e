"""A YAML node that knows the file and field path it came from, so that every
complaint about a world file names ``file:line: path: expected ..., got ...``.
"""

from __future__ import annotations

import math
from typing import Iterable

import yaml
import yaml.constructor

from sim.errors import SimError


class Doc:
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

    def _child(self, node: yaml.Node, key: str | int) -> "Doc":
        if isinstance(key, int):
            sub = f"{self.path}[{key}]"
        else:
            sub = f"{self.path}.{key}" if self.path else key
        return Doc(node, self.label, sub)

    def _scalar(self):
        if not isinstance(self.node, yaml.ScalarNode):
            return None
        return self._constructor.construct_object(self.node)

    # -- shapes --------------------------------------------------------------------
    def mapping(self, required: Iterable[str] = (), optional: Iterable[str] = ()) -> dict[str, "Doc"]:
        if not isinstance(self.node, yaml.MappingNode):
            raise self.fail("a mapping")
        required, allowed = list(required), set(required) | set(optional)
        out: dict[str, Doc] = {}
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

    def free_mapping(self) -> dict[str, "Doc"]:
        """A mapping whose keys are names chosen by the author (places, surfaces)."""
        if not isinstance(self.node, yaml.MappingNode):
            raise self.fail("a mapping of names")
        out: dict[str, Doc] = {}
        for key_node, value_node in self.node.value:
            key = key_node.value if isinstance(key_node, yaml.ScalarNode) else ""
            if not key:
                raise SimError(f"{self.label}:{key_node.start_mark.line + 1}: {self.path}: expected a name as key")
            if key in out:
                raise SimError(f"{self.label}:{key_node.start_mark.line + 1}: {self.path}.{key}: given twice")
            out[key] = self._child(value_node, key)
        return out

    def items(self, min_len: int = 0, exact: int | None = None) -> list["Doc"]:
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
