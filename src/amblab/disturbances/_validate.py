"""Input checks shared by the speed profiles and the disturbance signals (private).

Every check raises the error class it is given (:class:`~amblab.errors.ConfigError` for the
Python API, :class:`~amblab.errors.ScenarioError` for scenario dictionaries) with the field
path, the value and what is allowed.
"""

from __future__ import annotations

import numbers
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from amblab.errors import ConfigError

__all__: list[str] = []


class _Missing:
    """Marker for a required field that is absent (prints as ``<missing>``)."""

    def __repr__(self) -> str:
        return "<missing>"


MISSING: Any = _Missing()


def real(value: object, field: str, allowed: str, error: type[ConfigError]) -> float:
    """Return ``value`` as a finite float, or raise ``error`` (bools and strings are refused)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise error(field, value, allowed)
    out = float(value)
    if not np.isfinite(out):
        raise error(field, value, allowed)
    return out


def finite(value: object, field: str, error: type[ConfigError] = ConfigError) -> float:
    """A finite real number."""
    return real(value, field, "a finite number", error)


def positive(value: object, field: str, error: type[ConfigError] = ConfigError) -> float:
    """A finite real number > 0."""
    out = real(value, field, "a finite number > 0", error)
    if out <= 0.0:
        raise error(field, value, "a finite number > 0")
    return out


def nonnegative(value: object, field: str, error: type[ConfigError] = ConfigError) -> float:
    """A finite real number >= 0."""
    out = real(value, field, "a finite number >= 0", error)
    if out < 0.0:
        raise error(field, value, "a finite number >= 0")
    return out


def count(value: object, field: str, error: type[ConfigError] = ConfigError) -> int:
    """A non-negative integer (bools refused)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or int(value) < 0:
        raise error(field, value, "an integer >= 0")
    return int(value)


def choice(value: object, field: str, options: Iterable[str], error: type[ConfigError]) -> str:
    """One of the strings ``options``."""
    options = tuple(options)
    if not isinstance(value, str) or value not in options:
        raise error(field, value, "one of " + ", ".join(repr(o) for o in options))
    return value


def mapping(value: object, field: str, error: type[ConfigError]) -> Mapping[str, Any]:
    """A table (dict-like) of a scenario file."""
    if not isinstance(value, Mapping):
        raise error(field, value, "a table (mapping of field names to values)")
    return value


def check_keys(
    d: Mapping[str, Any], field: str, allowed: Iterable[str], error: type[ConfigError]
) -> None:
    """Refuse keys of ``d`` not in ``allowed`` (a misspelled key must not be ignored)."""
    allowed = tuple(allowed)
    for key in d:
        if key not in allowed:
            raise error(
                f"{field}.{key}", d[key], "no such field; known fields: " + ", ".join(allowed)
            )


def get(d: Mapping[str, Any], key: str, field: str, error: type[ConfigError]) -> Any:
    """``d[key]``, or raise ``error`` naming ``field.key`` as a missing required field."""
    if key not in d:
        raise error(f"{field}.{key}", MISSING, "a value (required field)")
    return d[key]


def channel_names(
    value: object, field: str, sizes: tuple[int, ...] | None, error: type[ConfigError]
) -> tuple[str, ...]:
    """A list of distinct, non-empty channel names; ``sizes`` restricts its length."""
    if isinstance(value, str) or not isinstance(value, Iterable):
        raise error(field, value, "a list of channel names")
    names = tuple(value)
    if sizes is not None and len(names) not in sizes:
        raise error(field, value, "a list of " + " or ".join(map(str, sizes)) + " channel names")
    if not names:
        raise error(field, value, "a non-empty list of channel names")
    for i, name in enumerate(names):
        if not isinstance(name, str) or not name:
            raise error(f"{field}[{i}]", name, "a non-empty string")
    if len(set(names)) != len(names):
        raise error(field, value, "distinct channel names")
    return names
