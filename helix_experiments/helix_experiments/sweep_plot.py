"""``sweep plot``: a heat map of one metric over two axes of a sweep (matplotlib, Agg).

Each cell of the map aggregates every finished run with that pair of axis values (the other
axes and the seeds pooled): the median by default, the mean (for ``converged``: the converged
fraction) with ``agg="mean"``. Axis values are sorted numerically where they are numbers, and
by their numbers where they are vectors written ``"x,y,z"``.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pyarrow as pa

from helix_experiments.sweep_store import METRIC_PREFIX, PARAM_PREFIX

AGGREGATES = ("median", "mean", "min", "max")


def _column(table: pa.Table, name: str, prefix: str, what: str) -> str:
    for candidate in (prefix + name, name):
        if candidate in table.column_names:
            return candidate
    known = sorted(
        n.removeprefix(prefix) for n in table.column_names if n.startswith(prefix) or n == "seed"
    )
    raise ValueError(f"{what} {name!r} is not a column of this sweep; known: {', '.join(known)}")


def _sort_key(value):
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return (0, (float(value),), "")
    try:
        return (0, tuple(float(part) for part in str(value).split(",")), "")
    except ValueError:
        return (1, (), str(value))


def _label(value) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def heat_map(table: pa.Table, x: str, y: str, metric: str, agg: str = "median"):
    """The aggregated grid: (x values, y values, values[y, x]) over the finished runs.

    Raises
    ------
    ValueError
        For a name that is not a column of the sweep or an unknown ``agg``.
    """
    if agg not in AGGREGATES:
        raise ValueError(f"agg must be one of {', '.join(AGGREGATES)}, got {agg!r}")
    x_col = _column(table, x, PARAM_PREFIX, "--x")
    y_col = _column(table, y, PARAM_PREFIX, "--y")
    m_col = _column(table, metric, METRIC_PREFIX, "--metric")
    if x_col == y_col:
        raise ValueError("--x and --y must be two different axes")
    rows = [row for row in table.to_pylist() if row.get("status") == "ok"]
    xs = sorted({row[x_col] for row in rows}, key=_sort_key)
    ys = sorted({row[y_col] for row in rows}, key=_sort_key)
    pooled: dict[tuple, list[float]] = {}
    for row in rows:
        value = row.get(m_col)
        if value is None or (isinstance(value, float) and math.isnan(value)):
            continue
        pooled.setdefault((row[x_col], row[y_col]), []).append(float(value))
    reduce = getattr(np, agg)  # AGGREGATES are numpy function names
    values = np.full((len(ys), len(xs)), np.nan)
    for (xv, yv), numbers in pooled.items():
        values[ys.index(yv), xs.index(xv)] = float(reduce(np.asarray(numbers)))
    return xs, ys, values


def plot_heat_map(
    table: pa.Table, x: str, y: str, metric: str, out_path: Path, agg: str = "median"
) -> Path:
    """Draw :func:`heat_map` to a PNG at ``out_path`` (each cell annotated); returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    xs, ys, values = heat_map(table, x, y, metric, agg)
    width = max(5.0, 0.75 * len(xs) + 3.0)
    height = max(3.5, 0.45 * len(ys) + 2.0)
    fig, ax = plt.subplots(figsize=(width, height), constrained_layout=True)
    image = ax.imshow(np.ma.masked_invalid(values), origin="lower", aspect="auto", cmap="viridis")
    ax.set_xticks(range(len(xs)), [_label(v) for v in xs], rotation=30, ha="right")
    ax.set_yticks(range(len(ys)), [_label(v) for v in ys])
    ax.set_xlabel(x.removeprefix(PARAM_PREFIX))
    ax.set_ylabel(y.removeprefix(PARAM_PREFIX))
    name = metric.removeprefix(METRIC_PREFIX)
    ax.set_title(f"{name} ({agg} over seeds and other axes)")
    fig.colorbar(image, ax=ax, label=name)
    finite = values[np.isfinite(values)]
    middle = float(np.mean([finite.min(), finite.max()])) if finite.size else 0.0
    for (i, j), value in np.ndenumerate(values):
        if np.isfinite(value):
            color = "black" if value > middle else "white"
            ax.text(j, i, f"{value:.3g}", ha="center", va="center", fontsize=8, color=color)
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    temporary = out_path.with_name(f".{out_path.name}.tmp")
    fig.savefig(temporary, dpi=120, format="png")
    plt.close(fig)
    os.replace(temporary, out_path)
    return out_path
