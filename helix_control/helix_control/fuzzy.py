"""The fuzzy gain scheduler of the paper (Tables 1 and 2), exact and fast.

Inputs are ``|E|`` (one helix error, dimensionless) and ``d|E|/dt`` [1/s]; outputs are the PI
gains ``Kp`` [Hz per unit error] and ``Ki`` [Hz per unit error per second].

The system as the paper states it: triangular terms spread uniformly over each universe
(``|E|``: ZO PS PM PB; ``d|E|/dt``: NB NM NS ZO PS PM PB; ``Kp``: SSS SS S M B BB on
[0, 25]; ``Ki``: NB NM NS ZO PS PM PB on [-1, 1]), AND = min, aggregation = max, centroid
defuzzification, implication = product (the paper's "Mamdani's product operator") or min.
The membership functions are scikit-fuzzy's :func:`skfuzzy.trimf`.

Three evaluations share that definition:

- :func:`control_system` builds it with ``skfuzzy.control`` (min implication only; slow,
  ~10-40 ms a call): the baseline the others are checked against.
- :func:`exact_gains` evaluates it vectorised over many inputs with numpy. For min
  implication it reproduces ``skfuzzy.control`` step by step (the same output universe, the
  same cut points added to it, the same piecewise-linear centroid).
- :class:`GainSurface` is the fast path for the control loop: both outputs tabulated once on
  a grid in normalised input coordinates (as centroid moment and area) and interpolated
  piecewise-linearly on triangles in pure Python; within 0.5 % of the exact one.

Input universes are not in the paper; :class:`FuzzySpec` makes them parameters (their
defaults and the reasoning are in ``docs/control.md``). Inputs outside a universe are clipped
to it, as ``skfuzzy.control`` does. Since every term is placed relative to its universe, the
defuzzified output in normalised coordinates does not depend on the universes at all: one
surface serves every choice of input universe, and output ranges scale linearly.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import skfuzzy

ERROR_TERMS = ("ZO", "PS", "PM", "PB")
RATE_TERMS = ("NB", "NM", "NS", "ZO", "PS", "PM", "PB")
KP_TERMS = ("SSS", "SS", "S", "M", "B", "BB")
KI_TERMS = ("NB", "NM", "NS", "ZO", "PS", "PM", "PB")
IMPLICATIONS = ("product", "min")

#: Table 1 (Kp): rows d|E|/dt NB..PB, columns |E| ZO..PB.
KP_TABLE = (
    ("BB", "B", "B", "M"),
    ("BB", "B", "M", "M"),
    ("B", "M", "S", "SS"),
    ("M", "S", "SS", "SS"),
    ("S", "S", "SS", "SS"),
    ("BB", "SS", "SS", "SSS"),
    ("BB", "SS", "SS", "SSS"),
)
#: Table 2 (Ki): rows d|E|/dt NB..PB, columns |E| ZO..PB.
KI_TABLE = (
    ("NM", "NM", "ZO", "ZO"),
    ("NM", "NS", "ZO", "ZO"),
    ("NS", "ZO", "PS", "PS"),
    ("ZO", "PS", "PS", "PM"),
    ("PS", "PS", "PM", "PM"),
    ("PS", "PM", "PB", "PB"),
    ("PM", "PB", "PB", "PB"),
)

PAPER_KP_RANGE = (0.0, 25.0)
PAPER_KI_RANGE = (-1.0, 1.0)
_CHUNK = 256  # inputs per vectorised batch (keeps temporaries small)


@dataclass(frozen=True)
class FuzzySpec:
    """Universes and operators of the fuzzy gain scheduler.

    Attributes
    ----------
    error_max : float
        ``|E|`` universe is ``[0, error_max]`` (dimensionless, > 0).
    error_rate_max_per_s : float
        ``d|E|/dt`` universe is ``[-error_rate_max_per_s, +error_rate_max_per_s]`` [1/s].
    kp_range, ki_range : tuple of 2 floats
        Output universes [Hz] and [Hz/s]; the paper's [0, 25] and [-1, 1] by default.
    implication : str
        ``"product"`` (the paper) or ``"min"``.
    output_points : int
        Points of each discretised output universe (>= 2 per term spacing; the breakpoints
        of every term are on it).
    """

    error_max: float = math.sin(math.radians(6.0))
    error_rate_max_per_s: float = 0.15
    kp_range: tuple[float, float] = PAPER_KP_RANGE
    ki_range: tuple[float, float] = PAPER_KI_RANGE
    implication: str = "product"
    output_points: int = 601

    def __post_init__(self) -> None:
        for name in ("error_max", "error_rate_max_per_s"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        for name in ("kp_range", "ki_range"):
            lo, hi = getattr(self, name)
            if not (math.isfinite(lo) and math.isfinite(hi) and hi > lo):
                raise ValueError(
                    f"{name} must be two finite numbers, low < high, got {getattr(self, name)!r}"
                )
        if self.implication not in IMPLICATIONS:
            raise ValueError(f"implication must be one of {IMPLICATIONS}, got {self.implication!r}")
        # Breakpoints on the grid: (points - 1) must be a multiple of 30 (5 and 6 spacings).
        if self.output_points < 31 or (self.output_points - 1) % 30:
            raise ValueError(
                "output_points must be 30 k + 1 (k >= 1) so that every term's "
                f"breakpoints lie on the grid, got {self.output_points!r}"
            )


def uniform_terms(low: float, high: float, count: int) -> np.ndarray:
    """``(count, 3)`` triangle corners ``[a, b, c]``, peaks spread uniformly over [low, high].

    The end terms are half triangles (``a == b`` at ``low``, ``b == c`` at ``high``), as in
    ``skfuzzy.control``'s ``automf``.
    """
    peaks = np.linspace(low, high, count)
    step = peaks[1] - peaks[0]
    terms = np.column_stack([peaks - step, peaks, peaks + step])
    terms[0, 0] = low
    terms[-1, 2] = high
    return terms


def _rule_masks(table, out_terms) -> np.ndarray:
    """One-hot ``(7, 4, n_out)``: rule (rate row, error column) -> output term."""
    mask = np.zeros((len(RATE_TERMS), len(ERROR_TERMS), len(out_terms)))
    for row, names in enumerate(table):
        for col, name in enumerate(names):
            mask[row, col, out_terms.index(name)] = 1.0
    return mask


def _memberships(values: np.ndarray, terms: np.ndarray) -> np.ndarray:
    """Membership of every value in every term: ``(N, n_terms)``, via ``skfuzzy.trimf``."""
    return np.column_stack([skfuzzy.trimf(values, abc) for abc in terms])


def _moment_and_area(x: np.ndarray, mfx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Row-wise first moment and area of piecewise-linear functions.

    ``x`` and ``mfx`` are ``(N, M)`` with each row of ``x`` sorted. Each segment is a trapezoid
    with area ``h (y1 + y2) / 2`` and first moment ``h x1 (y1 + y2) / 2 + h^2 (y2 + y1/2) / 3``;
    ``moment / area`` is ``skfuzzy.defuzz(x, mfx, 'centroid')``.
    """
    h = np.diff(x, axis=1)
    y1, y2 = mfx[:, :-1], mfx[:, 1:]
    area = 0.5 * h * (y1 + y2)
    moment = x[:, :-1] * area + h * h * (y2 + 0.5 * y1) / 3.0
    return moment.sum(axis=1), area.sum(axis=1)


def _centroid_of(moment: np.ndarray, area: np.ndarray) -> np.ndarray:
    return moment / np.fmax(area, np.finfo(float).eps)


def _defuzzify(
    activation: np.ndarray, terms: np.ndarray, universe: np.ndarray, implication: str
) -> tuple[np.ndarray, np.ndarray]:
    """Moment and area of ``max_t implication(activation[:, t], mf_t)`` for each row."""
    n = activation.shape[0]
    if implication == "min":
        # As skfuzzy.control: add the points where each term crosses its cut level, so the
        # clipped triangles are represented exactly on the (per-row) grid.
        a, b, c = terms[:, 0], terms[:, 1], terms[:, 2]
        rising = a + activation * (b - a)
        falling = c - activation * (c - b)
        x = np.sort(
            np.concatenate(
                [np.broadcast_to(universe, (n, universe.size)), rising, falling], axis=1
            ),
            axis=1,
        )
        mf = _memberships(x.ravel(), terms).reshape(n, x.shape[1], len(terms))
        agg = np.max(np.minimum(mf, activation[:, None, :]), axis=2)
    else:
        mf = _memberships(universe, terms)  # (M, T)
        agg = np.zeros((n, universe.size))
        for t in range(len(terms)):
            np.maximum(agg, activation[:, t : t + 1] * mf[None, :, t], out=agg)
        x = np.broadcast_to(universe, (n, universe.size))
    return _moment_and_area(x, agg)


@dataclass(frozen=True)
class _Model:
    error_terms: np.ndarray
    rate_terms: np.ndarray
    kp_terms: np.ndarray
    ki_terms: np.ndarray
    kp_universe: np.ndarray
    ki_universe: np.ndarray
    kp_mask: np.ndarray
    ki_mask: np.ndarray


@functools.lru_cache(maxsize=16)
def _model(spec: FuzzySpec) -> _Model:
    kp_universe = np.linspace(*spec.kp_range, spec.output_points)
    ki_universe = np.linspace(*spec.ki_range, spec.output_points)
    return _Model(
        error_terms=uniform_terms(0.0, spec.error_max, len(ERROR_TERMS)),
        rate_terms=uniform_terms(
            -spec.error_rate_max_per_s, spec.error_rate_max_per_s, len(RATE_TERMS)
        ),
        kp_terms=uniform_terms(*spec.kp_range, len(KP_TERMS)),
        ki_terms=uniform_terms(*spec.ki_range, len(KI_TERMS)),
        kp_universe=kp_universe,
        ki_universe=ki_universe,
        kp_mask=_rule_masks(KP_TABLE, KP_TERMS),
        ki_mask=_rule_masks(KI_TABLE, KI_TERMS),
    )


def exact_gains(spec: FuzzySpec, error_abs, error_rate_per_s) -> tuple[np.ndarray, np.ndarray]:
    """Evaluate the fuzzy system for many inputs at once.

    Parameters
    ----------
    spec : FuzzySpec
    error_abs : array_like
        ``|E|`` values (clipped to ``[0, error_max]``).
    error_rate_per_s : array_like, same shape
        ``d|E|/dt`` values [1/s] (clipped to the rate universe).

    Returns
    -------
    kp, ki : numpy.ndarray
        The defuzzified gains, same shape as the inputs [Hz] and [Hz/s].
    """
    (kp_moment, kp_area), (ki_moment, ki_area) = _defuzzified_parts(
        spec, error_abs, error_rate_per_s
    )
    return _centroid_of(kp_moment, kp_area), _centroid_of(ki_moment, ki_area)


def _defuzzified_parts(spec: FuzzySpec, error_abs, error_rate_per_s):
    """``((kp_moment, kp_area), (ki_moment, ki_area))``: centroid = moment / area."""
    e = np.asarray(error_abs, dtype=float)
    r = np.asarray(error_rate_per_s, dtype=float)
    shape = np.broadcast_shapes(e.shape, r.shape)
    e = np.clip(np.broadcast_to(e, shape).ravel(), 0.0, spec.error_max)
    r = np.clip(
        np.broadcast_to(r, shape).ravel(), -spec.error_rate_max_per_s, spec.error_rate_max_per_s
    )
    if e.size > _CHUNK:
        chunks = [
            _defuzzified_parts(spec, e[k : k + _CHUNK], r[k : k + _CHUNK])
            for k in range(0, e.size, _CHUNK)
        ]
        return tuple(
            tuple(np.concatenate([c[out][part] for c in chunks]).reshape(shape) for part in (0, 1))
            for out in (0, 1)
        )
    m = _model(spec)
    # Rule firing strengths (N, 7, 4): AND = min of the two antecedent memberships.
    strength = np.minimum(
        _memberships(r, m.rate_terms)[:, :, None], _memberships(e, m.error_terms)[:, None, :]
    )
    results = []
    for mask, terms, universe in (
        (m.kp_mask, m.kp_terms, m.kp_universe),
        (m.ki_mask, m.ki_terms, m.ki_universe),
    ):
        # Activation of each output term: max over the rules that conclude it.
        activation = np.max(strength[:, :, :, None] * mask[None], axis=(1, 2))
        moment, area = _defuzzify(activation, terms, universe, spec.implication)
        results.append((moment.reshape(shape), area.reshape(shape)))
    return results[0], results[1]


def control_system(spec: FuzzySpec):
    """The same system built with ``skfuzzy.control`` (min implication only).

    Returns
    -------
    skfuzzy.control.ControlSystem
        Antecedents ``error_abs`` and ``error_rate``, consequents ``kp`` and ``ki``.
        Simulate with ``ControlSystemSimulation(system)`` (inputs are clipped to the
        universes by default).
    """
    from skfuzzy import control as ctrl

    if spec.implication != "min":
        raise ValueError("skfuzzy.control supports min implication only")
    m = _model(spec)
    # Input universes: the breakpoints must be grid points so interpolation is exact.
    error = ctrl.Antecedent(np.linspace(0.0, spec.error_max, 301), "error_abs")
    rate = ctrl.Antecedent(
        np.linspace(-spec.error_rate_max_per_s, spec.error_rate_max_per_s, 601), "error_rate"
    )
    kp = ctrl.Consequent(m.kp_universe, "kp", defuzzify_method="centroid")
    ki = ctrl.Consequent(m.ki_universe, "ki", defuzzify_method="centroid")
    for variable, names, terms in (
        (error, ERROR_TERMS, m.error_terms),
        (rate, RATE_TERMS, m.rate_terms),
        (kp, KP_TERMS, m.kp_terms),
        (ki, KI_TERMS, m.ki_terms),
    ):
        for name, abc in zip(names, terms):
            variable[name] = skfuzzy.trimf(variable.universe, abc)
    rules = []
    for row, rate_name in enumerate(RATE_TERMS):
        for col, error_name in enumerate(ERROR_TERMS):
            antecedent = rate[rate_name] & error[error_name]
            rules.append(ctrl.Rule(antecedent, (kp[KP_TABLE[row][col]], ki[KI_TABLE[row][col]])))
    return ctrl.ControlSystem(rules)


def _nested(array: np.ndarray) -> tuple:
    return tuple(map(tuple, array.tolist()))


@functools.lru_cache(maxsize=8)
def _surface_tables(implication: str, output_points: int, error_cells: int):
    """Moments and areas of both outputs at the grid nodes and the cell centres.

    Normalised coordinates: ``|E| / error_max`` on [0, 1], ``rate / rate_max`` on [-1, 1]
    (``2 error_cells`` cells), outputs on [0, 1]. Returns ``(nodes, centres)``, each a tuple
    ``(kp_moment, kp_area, ki_moment, ki_area)`` of nested tuples (fast to index).
    """
    unit = FuzzySpec(
        error_max=1.0,
        error_rate_max_per_s=1.0,
        kp_range=(0.0, 1.0),
        ki_range=(0.0, 1.0),
        implication=implication,
        output_points=output_points,
    )
    rate_cells = 2 * error_cells
    h = 1.0 / error_cells
    grids = (
        np.meshgrid(
            np.linspace(0.0, 1.0, error_cells + 1),
            np.linspace(-1.0, 1.0, rate_cells + 1),
            indexing="ij",
        ),
        np.meshgrid(
            np.arange(error_cells) * h + 0.5 * h,
            np.arange(rate_cells) * h - 1.0 + 0.5 * h,
            indexing="ij",
        ),
    )
    tables = []
    for ee, rr in grids:
        (kp_m, kp_a), (ki_m, ki_a) = _defuzzified_parts(unit, ee, rr)
        tables.append(tuple(_nested(part) for part in (kp_m, kp_a, ki_m, ki_a)))
    return tables[0], tables[1]


class GainSurface:
    """Fast path: both gains from a precomputed table, interpolated in pure Python.

    The table is built once per (implication, output points, resolution) from the exact
    evaluation in normalised coordinates (``|E| / error_max`` on [0, 1], rate on [-1, 1])
    and cached; the universes and output ranges of ``spec`` are applied at lookup time.

    Two choices make a coarse table accurate:

    - The centroid is ``moment / area`` of the aggregated output set. Both are nearly linear
      in the term activations (exactly so where neighbouring scaled triangles do not
      overlap), while their ratio is strongly curved where a far-away output term starts to
      fire (Table 1's BB -> SS step at small ``|E|``). So the table holds moment and area of
      each output, interpolates them, and divides.
    - The rule strengths ``min(mu_rate, mu_error)`` have kinks on both diagonals of every
      term cell and on its mid-lines. Every grid cell is split into four triangles by its
      diagonals and interpolated linearly on each (node values plus a cell-centre value);
      with ``error_cells`` a multiple of 6 (and ``2 error_cells`` cells along the rate), the
      grid lines fall on every term peak and mid-line and the cell diagonals line up with
      the term cells' diagonals, so every such kink lies on a triangle edge.

    Parameters
    ----------
    spec : FuzzySpec
    error_cells : int
        Grid cells along ``|E|`` (a positive multiple of 6); ``d|E|/dt`` gets twice as many.
    """

    def __init__(self, spec: FuzzySpec, error_cells: int = 24):
        if (
            isinstance(error_cells, bool)
            or not isinstance(error_cells, int)
            or error_cells <= 0
            or error_cells % 6
        ):
            raise ValueError(f"error_cells must be a positive multiple of 6, got {error_cells!r}")
        self.spec = spec
        self._nodes, self._centres = _surface_tables(
            spec.implication, spec.output_points, error_cells
        )
        self._error_cells = error_cells
        self._rate_cells = 2 * error_cells
        self._error_scale = error_cells / spec.error_max
        self._rate_scale = error_cells / spec.error_rate_max_per_s
        self._kp_low, self._kp_span = spec.kp_range[0], spec.kp_range[1] - spec.kp_range[0]
        self._ki_low, self._ki_span = spec.ki_range[0], spec.ki_range[1] - spec.ki_range[0]

    def gains(self, error_abs: float, error_rate_per_s: float) -> tuple[float, float]:
        """``(Kp, Ki)`` for one input pair [Hz], [Hz/s]; inputs clipped to the universes."""
        n, m = self._error_cells, self._rate_cells
        u = error_abs * self._error_scale
        v = error_rate_per_s * self._rate_scale + n
        u = 0.0 if u < 0.0 else (float(n) if u > n else u)
        v = 0.0 if v < 0.0 else (float(m) if v > m else v)
        i = int(u)
        j = int(v)
        if i == n:
            i -= 1
        if j == m:
            j -= 1
        x, y = u - i, v - j
        # The triangle holding (x, y): the cell centre and the two corners of the nearest
        # edge. Barycentric weights: centre 2 * (distance to that edge), corners the rest.
        if y <= x:
            if y <= 1.0 - x:  # bottom edge: corners (i, j), (i+1, j)
                wc, wa, wb = 2.0 * y, 1.0 - x - y, x - y
                ia, ja, ib, jb = i, j, i + 1, j
            else:  # right edge: corners (i+1, j), (i+1, j+1)
                wc, wa, wb = 2.0 - 2.0 * x, x - y, x + y - 1.0
                ia, ja, ib, jb = i + 1, j, i + 1, j + 1
        elif y <= 1.0 - x:  # left edge: corners (i, j), (i, j+1)
            wc, wa, wb = 2.0 * x, 1.0 - x - y, y - x
            ia, ja, ib, jb = i, j, i, j + 1
        else:  # top edge: corners (i, j+1), (i+1, j+1)
            wc, wa, wb = 2.0 - 2.0 * y, y - x, x + y - 1.0
            ia, ja, ib, jb = i, j + 1, i + 1, j + 1
        values = [
            wc * c[i][j] + wa * t[ia][ja] + wb * t[ib][jb]
            for c, t in zip(self._centres, self._nodes)
        ]
        kp = values[0] / values[1]
        ki = values[2] / values[3]
        return self._kp_low + self._kp_span * kp, self._ki_low + self._ki_span * ki
