"""The one JSON encoding of the learning code's floats: ±∞ as "inf" / "-inf", NaN as null.

JSON has no ±∞ or NaN, and a fit has both (θ = +∞ is "a1 everywhere"; R is NaN where an action is
unavailable). Every document Gyre writes — `gyre fit --json`, stored fits, reproduce's
results.json — goes through `to_json`, and every reader through `from_json`/`array_from_json`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def to_json(value: float | np.ndarray) -> Any:
    """Floats for JSON: ±∞ as "inf" / "-inf", NaN as None; arrays as nested lists."""
    if np.ndim(value) > 0:
        return [to_json(item) for item in value]
    value = float(value)
    if math.isnan(value):
        return None
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return value


def from_json(value: Any) -> float:
    """The float `to_json` encoded: None is NaN, "inf" / "-inf" are ±∞."""
    return math.nan if value is None else float(value)


def array_from_json(values: Any) -> np.ndarray:
    """The array `to_json` encoded."""
    if isinstance(values, list):
        return np.array([array_from_json(item) for item in values], dtype=float)
    return np.asarray(from_json(values))


def finite_or_none(value: Any) -> float | None:
    """An encoded number as a finite float, or None for ±∞ and NaN (an API field, a SQL column)."""
    number = from_json(value)
    return number if math.isfinite(number) else None
