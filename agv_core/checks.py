"""Checks that parameter dataclasses run in ``__post_init__``: a bad value names its field."""

from __future__ import annotations

import dataclasses
import math
from typing import Any


def require_finite(obj: Any) -> None:
    """Raise ValueError naming the first float field (or tuple entry) that is NaN or infinite."""
    for field in dataclasses.fields(obj):
        value = getattr(obj, field.name)
        values = value if isinstance(value, tuple) else (value,)
        for item in values:
            if isinstance(item, (int, float)) and not math.isfinite(item):
                raise ValueError(f"{type(obj).__name__}.{field.name} must be finite, got {value!r}")


def require_positive(obj: Any, *names: str) -> None:
    """Raise ValueError naming the first of ``names`` whose value is not > 0."""
    for name in names:
        value = getattr(obj, name)
        if not value > 0:
            raise ValueError(f"{type(obj).__name__}.{name} must be > 0, got {value!r}")


def require_non_negative(obj: Any, *names: str) -> None:
    """Raise ValueError naming the first of ``names`` whose value is not >= 0."""
    for name in names:
        value = getattr(obj, name)
        if not value >= 0:
            raise ValueError(f"{type(obj).__name__}.{name} must be >= 0, got {value!r}")


def require_ordered(obj: Any, low: str, high: str) -> None:
    """Raise ValueError unless field ``low`` < field ``high``."""
    lo, hi = getattr(obj, low), getattr(obj, high)
    if not lo < hi:
        raise ValueError(f"{type(obj).__name__}: {low} ({lo!r}) must be < {high} ({hi!r})")
