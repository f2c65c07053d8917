"""Input checks shared by the cores (ROS-free): clear ``ValueError`` messages, one wording."""

from __future__ import annotations

import math

import numpy as np


def finite_vector(name: str, value, size: int = 3) -> np.ndarray:
    """``value`` as a new float array of ``size`` finite numbers, or ``ValueError`` naming
    ``name``."""
    try:
        vector = np.array(value, dtype=float)
    except (TypeError, ValueError):
        vector = None
    if vector is None or vector.shape != (size,) or not np.all(np.isfinite(vector)):
        shown = value.tolist() if isinstance(value, np.ndarray) else value
        raise ValueError(f"{name} must be {size} finite numbers, shape ({size},); got {shown!r}")
    return vector


def check_number(
    name: str, value, *, minimum: float | None = None, strictly_positive: bool = False
) -> float:
    """``value`` as a finite float, or ``ValueError`` naming ``name`` (bools are not numbers)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if strictly_positive and value <= 0.0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    if minimum is not None and value < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value!r}")
    return value
