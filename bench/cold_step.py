"""What a cold cache costs the controller's step: ``Mission.update`` timed after a gap.

    source env.sh
    python bench/cold_step.py [--gaps-ms 0 0.1 0.3 1 2 4 8 16] [--steps 300] [--wait spin]
                              [--rounds 2] [--mypyc]

The mission of ``bench/latency.py`` (at the goal, approach 3 degrees off the nose: ORIENT
under the fuzzy-PI stage, shipped defaults, estimator on), fed a still pose stamped 10 ms
after the one before, and before each step a gap of ``gap`` ms in which this thread waits:
``--wait spin`` polls the clock (the thread stays on its core and touches almost no memory),
``--wait sleep`` sleeps. Prints the median step [us] per gap and its ratio to the back-to-back
step (gap 0), per round and over the rounds.

``--mypyc``: the same in a copy of the core compiled to C with mypyc (``helix_core``
``rotations`` and ``kinematics``; ``helix_control`` ``geometry``, ``laws``, ``estimator`` and
``mission``; built in a temporary directory, ~2 min), the two taking turns round by round,
with the compiled / source ratio per gap. It needs a C compiler; it changes nothing in the
checkout. Not a test.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from orient_goal import orient_goal

ROOT = Path(__file__).resolve().parents[1]
COMPILED = {
    "helix_core": ("rotations", "kinematics"),
    "helix_control": ("geometry", "laws", "estimator", "mission"),
}
_MYPY_CONFIG = "[mypy]\nignore_missing_imports = True\ndisable_error_code = annotation-unchecked\n"


def measure(gaps_ms: list[float], steps: int, wait: str) -> dict:
    """Median ``Mission.update`` time [us] after each gap (this process's ``helix_control``)."""
    from helix_control import mission as mission_module
    from helix_control.mission import Mission, Stage

    mission = Mission()
    mission.set_goal(orient_goal())
    stamp_s = 1000.0
    medians = {}
    for gap_ms in gaps_ms:
        gap_ns = int(gap_ms * 1e6)
        times = []
        for _ in range(steps):
            stamp_s += 0.01
            if wait == "sleep":
                time.sleep(gap_ns * 1e-9)
            else:
                end_ns = time.perf_counter_ns() + gap_ns
                while time.perf_counter_ns() < end_ns:
                    pass
            start = time.perf_counter_ns()
            mission.update(stamp_s, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), stamp_s)
            times.append(time.perf_counter_ns() - start)
        medians[gap_ms] = statistics.median(times[steps // 6 :]) / 1e3
    if mission.stage != Stage.ORIENT:
        raise SystemExit(f"cold_step: the mission left ORIENT ({mission.stage.name})")
    return {"module": mission_module.__file__, "medians_us": medians}


def compiled_copy(directory: Path) -> Path:
    """The two packages copied into ``directory`` and the modules of ``COMPILED`` built in
    place with mypyc (an extension module is imported before a ``.py`` of the same name)."""
    sources = []
    for package, modules in COMPILED.items():
        shutil.copytree(ROOT / package / package, directory / package)
        sources += [f"{package}/{module}.py" for module in modules]
    (directory / "mypy.ini").write_text(_MYPY_CONFIG)
    mypyc = Path(sys.executable).with_name("mypyc")
    built = subprocess.run(
        [str(mypyc), "--config-file", "mypy.ini", *sources],
        cwd=directory,
        capture_output=True,
        text=True,
    )
    if built.returncode != 0:
        raise SystemExit(f"cold_step: mypyc failed\n{built.stdout}{built.stderr}")
    return directory


def run_worker(paths: list[Path], options) -> dict:
    """One round in a fresh process with ``paths`` first on its ``sys.path``."""
    command = [
        sys.executable,
        __file__,
        "--worker",
        "--steps",
        str(options.steps),
        "--wait",
        options.wait,
        "--gaps-ms",
        *map(str, options.gaps_ms),
    ]
    environment = dict(os.environ, PYTHONPATH=os.pathsep.join(map(str, paths)))
    done = subprocess.run(command, env=environment, capture_output=True, text=True, check=True)
    result = json.loads(done.stdout)
    result["medians_us"] = {float(k): v for k, v in result["medians_us"].items()}
    return result


def print_table(title: str, gaps_ms: list[float], rounds: list[dict]) -> dict:
    """Per gap: each round's median and the median over rounds, with its ratio to gap 0."""
    print(f"\n{title} ({rounds[0]['module']})")
    print("| gap [ms] | step per round [us] | step [us] | / back to back |")
    print("|---|---|---|---|")
    overall = {g: statistics.median(r["medians_us"][g] for r in rounds) for g in gaps_ms}
    for gap in gaps_ms:
        each = ", ".join(f"{r['medians_us'][gap]:.1f}" for r in rounds)
        ratio = overall[gap] / overall[gaps_ms[0]]
        print(f"| {gap:g} | {each} | {overall[gap]:.1f} | {ratio:.2f} |")
    return overall


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--gaps-ms", type=float, nargs="+", default=[0, 0.1, 0.3, 1, 2, 4, 8, 16])
    parser.add_argument("--steps", type=int, default=300, help="steps per gap (default 300)")
    parser.add_argument("--wait", choices=("spin", "sleep"), default="spin")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--mypyc", action="store_true", help="also a mypyc-compiled copy")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    options = parser.parse_args(argv)
    if options.gaps_ms[0] != 0.0 or options.steps < 6 or options.rounds < 1:
        parser.error("the first gap must be 0 (the baseline), --steps >= 6, --rounds >= 1")
    if options.worker:
        print(json.dumps(measure(options.gaps_ms, options.steps, options.wait)))
        return 0
    source = [ROOT / "helix_core", ROOT / "helix_control"]
    print(
        f"command: python bench/cold_step.py --wait {options.wait} --steps {options.steps} "
        f"--rounds {options.rounds}{' --mypyc' if options.mypyc else ''} "
        f"({os.cpu_count()} cores, load {os.getloadavg()[0]:.2f})"
    )
    with tempfile.TemporaryDirectory(prefix="helix_cold_step_") as scratch:
        subjects = {"source": source}
        if options.mypyc:
            subjects["mypyc"] = [compiled_copy(Path(scratch))]
        rounds: dict[str, list[dict]] = {name: [] for name in subjects}
        for index in range(options.rounds):
            order = list(subjects) if index % 2 == 0 else list(subjects)[::-1]
            for name in order:
                rounds[name].append(run_worker(subjects[name], options))
    overall = {
        name: print_table(f"Mission.update after a {options.wait} gap, {name}", options.gaps_ms, r)
        for name, r in rounds.items()
    }
    if options.mypyc:
        ratios = ", ".join(
            f"{gap:g} ms {overall['mypyc'][gap] / overall['source'][gap]:.2f}"
            for gap in options.gaps_ms
        )
        print(f"\nmypyc / source per gap: {ratios}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
