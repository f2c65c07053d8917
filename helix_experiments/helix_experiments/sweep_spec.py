"""What a sweep is: a case, fixed overrides, a grid and zipped axes, seeds; its runs and hashes.

A spec (YAML file or command line) expands to one :class:`Run` per grid cell and seed. Every
parameter name and value is checked against the experiment parameter specs (plant, sensor and
mission: the same names as ``experiment --param``) through
:func:`helix_experiments.experiments.resolve`, before any run starts; the first bad entry is
reported as one sentence (:class:`SpecError`).

Each run has a content hash (``run_id``) of what it actually runs: the case, the duration, the
control period and every resolved plant and mission parameter (numbers compared as floats, so
``30`` and ``30.0`` are the same run). A rerun of the same spec finds the same ids.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from helix_control.mission import MISSION_PARAMETERS
from helix_experiments.experiments import CASE_NAMES, resolve, resolve_random
from helix_sim.params import PARAMETERS

#: Separator of a vector's components inside one ``--grid`` value (``,`` separates values).
CLI_VECTOR_SEPARATOR = ":"
SPEC_KEYS = ("case", "law", "mode", "seeds", "duration_s", "params", "grid", "zip")
_SEED = "seed"


class SpecError(ValueError):
    """A spec that cannot run: the message is one sentence naming the bad entry."""


def parameter_names() -> tuple[str, ...]:
    """Every name a sweep may set: the plant/sensor names, then the mission names."""
    names = [spec.name for spec in PARAMETERS]
    return tuple(names + [spec.name for spec in MISSION_PARAMETERS if spec.name not in names])


@dataclass(frozen=True)
class Run:
    """One run of a sweep.

    Attributes
    ----------
    case : str
        An experiment case (``random``: one random start/target orientation drawn from
        ``seed``).
    law, mode : str or None
        As ``experiment --law/--mode`` (None: the case's default).
    duration_s : float or None
        Simulated time (rotation) or time limit (mission) [s]; None: the case's default.
    overrides : tuple of (name, value)
        Every parameter the run sets, fixed and swept, except ``seed``; values as the spec
        gives them (numbers, bools, strings; vectors as ``"x,y,z"``).
    seed : int
        Seeds all plant and sensor randomness (and the orientation of a ``random`` run).
    run_id : str
        Content hash of the resolved run (hex).
    cell_id : str
        Hash of the grid cell (the run without its seed).
    """

    case: str
    law: str | None
    mode: str | None
    duration_s: float | None
    overrides: tuple[tuple[str, object], ...]
    seed: int
    run_id: str = ""
    cell_id: str = ""

    def override_dict(self) -> dict[str, object]:
        """The overrides including ``seed``, as ``resolve`` takes them."""
        return {**dict(self.overrides), _SEED: self.seed}


@dataclass(frozen=True)
class SweepSpec:
    """A parsed, not yet validated sweep.

    ``grid`` is a tuple of (name, values) axes combined as a cartesian product; each entry of
    ``zipped`` is a group of (name, values) axes of equal length that vary together (one axis
    of the product). ``params`` are fixed overrides.
    """

    case: str
    law: str | None = None
    mode: str | None = None
    seeds: tuple[int, ...] = (0,)
    duration_s: float | None = None
    params: tuple[tuple[str, object], ...] = ()
    grid: tuple[tuple[str, tuple[object, ...]], ...] = ()
    zipped: tuple[tuple[tuple[str, tuple[object, ...]], ...], ...] = ()

    def axes(self) -> list[str]:
        """The swept parameter names, grid first, then zipped groups, in spec order."""
        return [name for name, _ in self.grid] + [
            name for group in self.zipped for name, _ in group
        ]

    def cell_count(self) -> int:
        """Number of grid cells (runs = cells x seeds)."""
        count = 1
        for _, values in self.grid:
            count *= len(values)
        for group in self.zipped:
            count *= len(group[0][1])
        return count


def _canonical(value):
    """A value for the hash: numbers as floats, containers as lists, the rest as is."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, Mapping):
        return {str(k): _canonical(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_canonical(v) for v in value]
    return repr(value)


def _digest(content) -> str:
    text = json.dumps(_canonical(content), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def resolved_content(run: Run) -> dict[str, object]:
    """What a run actually runs (case, duration, control period, every resolved parameter).

    Raises
    ------
    ValueError
        For an unknown parameter or a value its spec refuses (from ``resolve``).
    """
    overrides = run.override_dict()
    if run.case == "random":
        params, sim = resolve_random(run.law, run.mode, overrides)
        dt_s = None
    else:
        setup = resolve(run.case, run.law, run.mode, overrides)
        params, sim, dt_s = setup.params, setup.sim, setup.dt_s
    return {
        "case": run.case,
        "duration_s": run.duration_s,
        "dt_s": dt_s,
        "mission": dataclasses.asdict(params),
        "sim": dataclasses.asdict(sim),
    }


def _seeds(value) -> tuple[int, ...]:
    if isinstance(value, bool):
        raise SpecError(f"seeds: expected a count or a list of integers, got {value!r}")
    if isinstance(value, int):
        if value <= 0:
            raise SpecError(f"seeds: a count must be positive, got {value}")
        return tuple(range(value))
    if isinstance(value, (list, tuple)) and value:
        if all(isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in value):
            if len(set(value)) != len(value):
                raise SpecError(f"seeds: the list repeats a seed: {list(value)}")
            return tuple(value)
    raise SpecError(f"seeds: expected a positive count or a list of integers >= 0, got {value!r}")


def _spec_types() -> dict[str, str]:
    types = {spec.name: spec.type_name for spec in MISSION_PARAMETERS}
    types.update({spec.name: spec.type_name for spec in PARAMETERS})
    return types


def _value(where: str, value, type_name: str | None = None):
    """A spec value as a run override: vectors (lists) become ``"x,y,z"`` strings, and a
    number written as a string (the command line) becomes a number where ``type_name`` is
    ``float`` or ``int`` (what it cannot read is left to the parameter's check)."""
    if isinstance(value, str) and type_name in ("float", "int"):
        try:
            return int(value) if type_name == "int" else float(value)
        except ValueError:
            return value
    if isinstance(value, (list, tuple)):
        if not value or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in value
        ):
            raise SpecError(f"{where}: a vector must be a list of numbers, got {value!r}")
        return ",".join(repr(float(v)) for v in value)
    if value is None or isinstance(value, Mapping):
        raise SpecError(f"{where}: expected a number, string or list of numbers, got {value!r}")
    return value


def _axis(where: str, name, values) -> tuple[str, tuple[object, ...]]:
    if not isinstance(name, str) or not name:
        raise SpecError(f"{where}: a parameter name must be a string, got {name!r}")
    if not isinstance(values, (list, tuple)):
        raise SpecError(f"{where} '{name}': expected a list of values, got {values!r}")
    if not values:
        raise SpecError(f"{where} '{name}': the list of values is empty")
    type_name = _spec_types().get(name)
    converted = tuple(_value(f"{where} '{name}'", v, type_name) for v in values)
    if len({json.dumps(_canonical(v)) for v in converted}) != len(converted):
        raise SpecError(f"{where} '{name}': a value is repeated in {list(values)}")
    return name, converted


def spec_from_mapping(data) -> SweepSpec:
    """Parse the mapping of a spec file (see ``docs/sweep.md``); checks its shape only."""
    if not isinstance(data, Mapping):
        raise SpecError("the spec must be a mapping with at least 'case' and 'grid'")
    unknown = [key for key in data if key not in SPEC_KEYS]
    if unknown:
        raise SpecError(f"unknown spec key '{unknown[0]}'; known: {', '.join(SPEC_KEYS)}")
    if "case" not in data:
        raise SpecError("the spec has no 'case'")
    grid = data.get("grid") or {}
    if not isinstance(grid, Mapping):
        raise SpecError(f"grid: expected a mapping of parameter -> list of values, got {grid!r}")
    zipped_data = data.get("zip") or []
    if isinstance(zipped_data, Mapping):
        zipped_data = [zipped_data]
    if not isinstance(zipped_data, list):
        raise SpecError(f"zip: expected a list of mappings, got {zipped_data!r}")
    zipped = []
    for index, group in enumerate(zipped_data):
        if not isinstance(group, Mapping) or not group:
            raise SpecError(f"zip[{index}]: expected a non-empty mapping, got {group!r}")
        axes = tuple(_axis(f"zip[{index}]", name, values) for name, values in group.items())
        lengths = {name: len(values) for name, values in axes}
        if len(set(lengths.values())) != 1:
            raise SpecError(f"zip[{index}]: the lists differ in length: {lengths}")
        zipped.append(axes)
    params = data.get("params") or {}
    if not isinstance(params, Mapping):
        raise SpecError(f"params: expected a mapping of parameter -> value, got {params!r}")
    duration = data.get("duration_s")
    if duration is not None and (
        isinstance(duration, bool)
        or not isinstance(duration, (int, float))
        or not (math.isfinite(duration) and duration > 0)
    ):
        raise SpecError(f"duration_s: expected a positive number of seconds, got {duration!r}")
    return SweepSpec(
        case=data["case"],
        law=data.get("law"),
        mode=data.get("mode"),
        seeds=_seeds(data.get("seeds", 1)),
        duration_s=None if duration is None else float(duration),
        params=tuple(
            (str(k), _value(f"params '{k}'", v, _spec_types().get(str(k))))
            for k, v in params.items()
        ),
        grid=tuple(_axis("grid", name, values) for name, values in grid.items()),
        zipped=tuple(zipped),
    )


def read_spec_file(path: Path) -> dict:
    """The mapping of a YAML spec file (parse it with :func:`spec_from_mapping`)."""
    import yaml

    try:
        data = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except OSError as error:
        raise SpecError(f"cannot read the spec {path}: {error.strerror}") from None
    except yaml.YAMLError as error:
        raise SpecError(f"{path} is not valid YAML: {str(error).splitlines()[0]}") from None
    if not isinstance(data, dict):
        raise SpecError(f"{path}: the spec must be a mapping with at least 'case' and 'grid'")
    return data


def parse_grid_option(item: str) -> tuple[str, list[str]]:
    """``NAME=V1,V2,...`` of ``--grid``; ``:`` separates a vector's components."""
    name, sep, values = item.partition("=")
    if not sep or not name.strip() or not values.strip():
        raise SpecError(f"--grid expects NAME=V1,V2,..., got {item!r}")
    parts = [part.strip() for part in values.split(",")]
    if not all(parts):
        raise SpecError(f"--grid {name.strip()}: an empty value in {values!r}")
    return name.strip(), [part.replace(CLI_VECTOR_SEPARATOR, ",") for part in parts]


def _check_names(spec: SweepSpec, known: Sequence[str]) -> None:
    seen: set[str] = set()
    entries = [("params", name) for name, _ in spec.params] + [
        ("grid" if name in dict(spec.grid) else "zip", name) for name in spec.axes()
    ]
    for where, name in entries:
        if name == _SEED:
            raise SpecError(f"{where} '{name}': give seeds with 'seeds' (a count or a list)")
        if name not in known:
            raise SpecError(
                f"{where} '{name}': unknown parameter (the names of `experiment --help`)"
            )
        if name in seen:
            raise SpecError(f"{where} '{name}': the parameter is set twice in the spec")
        seen.add(name)


def _cells(spec: SweepSpec) -> list[tuple[tuple[str, object], ...]]:
    axes: list[list[tuple[tuple[str, object], ...]]] = [
        [((name, value),) for value in values] for name, values in spec.grid
    ]
    for group in spec.zipped:
        length = len(group[0][1])
        axes.append([tuple((name, values[i]) for name, values in group) for i in range(length)])
    return [tuple(pair for part in combo for pair in part) for combo in itertools.product(*axes)]


def expand(spec: SweepSpec) -> list[Run]:
    """Validate ``spec`` and list its runs (cells in grid order, seeds innermost).

    Every grid value and every zip row is checked on its own first (so the message names the
    entry), then every cell as a whole, before anything runs.

    Raises
    ------
    SpecError
        One sentence naming the first bad entry.
    """
    if spec.case not in CASE_NAMES:
        raise SpecError(f"case '{spec.case}': unknown; known: {', '.join(CASE_NAMES)}")
    if not spec.grid and not spec.zipped:
        raise SpecError("grid: empty; give at least one parameter with a list of values")
    _check_names(spec, parameter_names())
    base = Run(spec.case, spec.law, spec.mode, spec.duration_s, spec.params, spec.seeds[0])
    try:
        resolved_content(base)
    except ValueError as error:
        raise SpecError(f"case/law/mode/params: {error}") from None
    # A grid value on its own; a zip row as a whole (its values vary together, and may
    # depend on each other: latency_jitter_s <= latency_s).
    single = [
        ("grid", f"'{name}' value {v!r}", ((name, v),))
        for name, values in spec.grid
        for v in values
    ] + [
        (
            "zip",
            "row " + ", ".join(f"{name}={values[i]!r}" for name, values in group),
            tuple((name, values[i]) for name, values in group),
        )
        for group in spec.zipped
        for i in range(len(group[0][1]))
    ]
    for where, what, pairs in single:
        try:
            resolved_content(dataclasses.replace(base, overrides=spec.params + pairs))
        except ValueError as error:
            raise SpecError(f"{where} {what}: {error}") from None
    runs = []
    first_cell: dict[str, tuple] = {}
    for cell in _cells(spec):
        cell_run = dataclasses.replace(base, overrides=spec.params + cell)
        try:
            content = resolved_content(cell_run)
            sim: dict = content["sim"]  # type: ignore[assignment]
        except ValueError as error:
            raise SpecError(f"grid cell {_show(cell)}: {error}") from None
        sim[_SEED] = None
        cell_id = _digest(content)
        if cell_id in first_cell:
            raise SpecError(
                f"grid cells {_show(first_cell[cell_id])} and {_show(cell)} are the same run"
            )
        first_cell[cell_id] = cell
        for seed in spec.seeds:
            sim[_SEED] = seed
            runs.append(
                dataclasses.replace(cell_run, seed=seed, run_id=_digest(content), cell_id=cell_id)
            )
    return runs


def _show(cell) -> str:
    return ", ".join(f"{name}={value}" for name, value in cell)
