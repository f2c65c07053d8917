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


def positive_number(name: str, value) -> float:
    """``value`` as a finite float > 0, or ``ValueError`` naming ``name`` (bools are not
    numbers)."""
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float))
        or not math.isfinite(value)
        or value <= 0
    ):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return float(value)
