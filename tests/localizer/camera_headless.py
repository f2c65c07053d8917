"""The Fig. 6 mission behind the camera stand-in's model, headless: the one closed loop
(:func:`helix_experiments.closed_loop.run_closed_loop`) with the stand-in's sensor
(:class:`helix_sim.camera_model.CameraModel` of a :class:`CameraParams`) plugged in.

What ``test_camera_headless.py`` checks, and the figures of the localizer guide: the
stand-in's default camera, seeds 0..N-1, and how many missions end beyond issue 13's 10 um
and 0.1 deg (what ``test_camera_localizer.py`` would meet if it asserted 0.1 deg):

    python tests/localizer/camera_headless.py [--seeds 10] [--jobs 1]
"""

from __future__ import annotations

import argparse
import math
import multiprocessing
from dataclasses import dataclass
from functools import partial

import numpy as np

from helix_control.mission import Goal, mission_params_from_overrides
from helix_core.rotations import quat_to_matrix
from helix_experiments.closed_loop import MissionController, run_closed_loop
from helix_sim.camera_model import CameraModel, CameraParams
from helix_sim.params import SimConfig
from helix_sim.plant import Plant

FIG6_POSITION_M = (-0.010, -0.015, 0.020)
FIG6_APPROACH = (4.0 / 9.0, 7.0 / 9.0, -4.0 / 9.0)


@dataclass
class Outcome:
    """How a run ended. Errors are TRUE ones, once HOLD has lasted ``hold_for_s``."""

    held: bool
    hold_time_s: float  # sim time at which the lasting HOLD began (nan if none)
    position_error_m: float
    approach_error_rad: float
    stage_changes: int


def run_mission(
    camera: CameraParams,
    controller: dict | None = None,
    *,
    time_limit_s: float = 40.0,
    hold_for_s: float = 1.0,
) -> Outcome:
    """Fly the Fig. 6 mission from the origin, body +X = world +X, behind ``camera``, with
    the controller's shipped defaults changed by ``controller`` (mission parameters)."""
    plant = Plant(SimConfig())
    goal = Goal(np.array(FIG6_POSITION_M), np.array(FIG6_APPROACH))
    mission = MissionController(
        mission_params_from_overrides(dict(controller or {})), goal, hold_for_s=hold_for_s
    )
    run_closed_loop(plant, mission, time_limit_s, CameraModel(camera))
    held = mission.hold_since_s is not None and plant.time_s - mission.hold_since_s >= hold_for_s
    approach = quat_to_matrix(plant.orientation_xyzw)[:, 0]
    return Outcome(
        held,
        mission.hold_since_s if held else math.nan,
        float(np.linalg.norm(plant.position_m - np.array(FIG6_POSITION_M))),
        math.acos(min(1.0, float(approach @ np.array(FIG6_APPROACH)))),
        mission.stage_changes,
    )


#: Issue 13's bounds on the TRUE errors of a mission behind a camera.
ISSUE_POSITION_M = 10e-6
ISSUE_APPROACH_DEG = 0.1


def _seed_outcome(seed: int, controller: dict | None) -> Outcome:
    return run_mission(CameraParams(seed=seed), controller)


def seeds_table(seeds=range(10), controller: dict | None = None, jobs: int = 1) -> str:
    """The stand-in's default camera (30 Hz, 2 um / 2 mrad, 20-50 ms, 5 % drops), one mission
    per seed (``jobs`` processes): the figures, and each seed beyond issue 13's bounds."""
    seeds = list(seeds)
    run = partial(_seed_outcome, controller=controller)
    if jobs > 1:
        with multiprocessing.Pool(jobs) as pool:
            outcomes = pool.map(run, seeds, chunksize=8)
    else:
        outcomes = [run(seed) for seed in seeds]
    held = [o for o in outcomes if o.held]
    lines = [f"{len(held)}/{len(outcomes)} seeds reach a HOLD that lasts 1 s"]
    if held:
        for label, values, scale, unit in (
            ("time to HOLD", [o.hold_time_s for o in held], 1.0, "s"),
            ("position error", [o.position_error_m for o in held], 1e6, "um"),
            ("approach error", [o.approach_error_rad for o in held], 180 / math.pi, "deg"),
        ):
            array = np.array(values) * scale
            lines.append(
                f"  {label}: mean {array.mean():.3g} {unit}, 99th percentile "
                f"{np.percentile(array, 99):.3g} {unit}, max {array.max():.3g} {unit}"
            )
        beyond = [
            (seed, o)
            for seed, o in zip(seeds, outcomes)
            if o.held
            and (
                o.position_error_m > ISSUE_POSITION_M
                or math.degrees(o.approach_error_rad) > ISSUE_APPROACH_DEG
            )
        ]
        lines.append(
            f"  {len(beyond)} of the {len(held)} beyond {ISSUE_POSITION_M * 1e6:g} um or "
            f"{ISSUE_APPROACH_DEG:g} deg" + (":" if beyond else "")
        )
        lines += [
            f"    seed {seed}: {o.position_error_m * 1e6:.2f} um, "
            f"{math.degrees(o.approach_error_rad):.4f} deg, HOLD at {o.hold_time_s:.2f} s"
            for seed, o in beyond
        ]
    return "\n".join(lines)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10, help="camera seeds 0..N-1")
    parser.add_argument("--jobs", type=int, default=1, help="processes")
    args = parser.parse_args()
    print(f"command: python tests/localizer/camera_headless.py --seeds {args.seeds}")
    print("shipped defaults:", seeds_table(range(args.seeds), jobs=args.jobs))
    print(
        "estimator=none:",
        seeds_table(range(args.seeds), controller={"estimator": "none"}, jobs=args.jobs),
    )
