"""Task options: typed dataclasses with validation and string coercion.

Every task declares its options as a frozen dataclass deriving from
:class:`TaskOptions` (its ``default_config``). ``gymnasium.make(id, **options)``
and ``env.reset(options=...)`` both go through :meth:`TaskOptions.updated`,
which rejects unknown names and out-of-range values with a ``ValueError``
and converts strings (``--set stiffness=2e5`` on the command line) to the
declared field type.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import types
import typing
from collections.abc import Mapping
from typing import Any


def _coerce(name: str, value: Any, annotation: Any) -> Any:
    """Convert ``value`` to the field type ``annotation`` or raise ValueError."""
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if origin in (typing.Union, types.UnionType):
        if value is None or (isinstance(value, str) and value.lower() in ("none", "null")):
            if type(None) in args:
                return None
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _coerce(name, value, arg)
            except ValueError:
                continue
        raise ValueError(f"option {name!r}: cannot interpret {value!r} as {annotation}")
    if isinstance(annotation, type) and issubclass(annotation, enum.Enum):
        try:
            return annotation(value.value if isinstance(value, enum.Enum) else value)
        except ValueError:
            choices = ", ".join(repr(m.value) for m in annotation)
            raise ValueError(f"option {name!r}: {value!r} is not one of {choices}") from None
    if annotation is bool:
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.lower() in ("1", "true", "yes", "on"):
            return True
        if isinstance(value, str) and value.lower() in ("0", "false", "no", "off"):
            return False
        if isinstance(value, (int, float)) and value in (0, 1):
            return bool(value)
        raise ValueError(f"option {name!r}: expected a boolean, got {value!r}")
    if annotation is float:
        try:
            out = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"option {name!r}: expected a number, got {value!r}") from None
        if math.isnan(out):
            raise ValueError(f"option {name!r}: NaN is not allowed")
        return out
    if annotation is int:
        if isinstance(value, bool):
            raise ValueError(f"option {name!r}: expected an integer, got {value!r}")
        try:
            out = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"option {name!r}: expected an integer, got {value!r}") from None
        if not out.is_integer():
            raise ValueError(f"option {name!r}: expected an integer, got {value!r}")
        return int(out)
    if annotation is str:
        return str(value)
    if origin is tuple:
        if isinstance(value, str):
            value = [v for v in value.replace("(", "").replace(")", "").split(",") if v.strip()]
        item_type = args[0] if args else float
        return tuple(_coerce(name, v, item_type) for v in value)
    return value


@dataclasses.dataclass(frozen=True)
class TaskOptions:
    """Base class for a task's options. Subclasses add fields and ``validate``."""

    def validate(self) -> None:
        """Raise ValueError naming the offending option. Subclasses extend."""

    @classmethod
    def field_names(cls) -> list[str]:
        return [f.name for f in dataclasses.fields(cls)]

    def updated(self, options: Mapping[str, Any] | None) -> "TaskOptions":
        """Return a validated copy with ``options`` applied."""
        if not options:
            self.validate()
            return self
        hints = typing.get_type_hints(type(self))
        unknown = sorted(set(options) - set(self.field_names()))
        if unknown:
            raise ValueError(
                f"unknown option(s) {unknown} for {type(self).__name__}; "
                f"known options: {self.field_names()}"
            )
        changes = {k: _coerce(k, v, hints[k]) for k, v in options.items()}
        new = dataclasses.replace(self, **changes)
        new.validate()
        return new

    def as_dict(self) -> dict[str, Any]:
        out = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            out[f.name] = value.value if isinstance(value, enum.Enum) else value
        return out


def require(condition: bool, message: str) -> None:
    """Raise ``ValueError(message)`` unless ``condition``."""
    if not condition:
        raise ValueError(message)


def parse_assignments(items: list[str] | None) -> dict[str, str]:
    """Parse ``["key=value", ...]`` (the CLI's ``--set``) into a dict of strings."""
    out: dict[str, str] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"expected key=value, got {item!r}")
        out[key.strip()] = value.strip()
    return out
