"""What the option dataclasses of :mod:`agents.bc` and :mod:`agents.aggregation` share."""

from __future__ import annotations

from typing import Any, TypeVar

import numpy as np

T = TypeVar("T")


def is_int(value: Any) -> bool:
    """An integer (Python or numpy), not a bool."""
    return isinstance(value, int | np.integer) and not isinstance(value, bool)


def resolve(options: T | None, cls: type[T], changes: dict[str, Any]) -> T:
    """``options`` (default ``cls()``) with the keyword ``changes`` applied by its ``replace``; an
    ``options`` of another type is a ``ValueError``."""
    if options is None:
        options = cls()
    elif not isinstance(options, cls):
        raise ValueError(f"options must be a {cls.__name__}, got {type(options).__name__} (pass the other "
                         "settings by keyword)")
    return options.replace(**changes)
