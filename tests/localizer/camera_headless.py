"""The Fig. 6 mission behind the camera stand-in's model, headless: the one closed loop
(:func:`helix_experiments.closed_loop.run_closed_loop`) with the stand-in's sensor
(:class:`helix_sim.camera_model.CameraModel` of a :class:`CameraParams`) plugged in.

What ``test_camera_headless.py`` checks, and a table for the localizer guide:

    python tests/localizer/camera_headless.py
"""

from __future__ import annotations

import math
from dataclasses import dataclass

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


def seeds_table(seeds=range(10), controller: dict | None = None) -> str:
    """The stand-in's default camera (30 Hz, 2 um / 2 mrad, 20-50 ms, 5 % drops)."""
    outcomes = [run_mission(CameraParams(seed=seed), controller) for seed in seeds]
    held = [o for o in outcomes if o.held]
    lines = [f"{len(held)}/{len(outcomes)} seeds reach a HOLD that lasts 1 s"]
    if held:
        for label, values, scale, unit in (
            ("time to HOLD", [o.hold_time_s for o in held], 1.0, "s"),
            ("position error", [o.position_error_m for o in held], 1e6, "um"),
            ("approach error", [o.approach_error_rad for o in held], 180 / math.pi, "deg"),
        ):
            array = np.array(values) * scale
            lines.append(f"  {label}: mean {array.mean():.3g} {unit}, max {array.max():.3g} {unit}")
    return "\n".join(lines)


if __name__ == "__main__":
    print("shipped defaults:", seeds_table())
    print("estimator=none:", seeds_table(controller={"estimator": "none"}))
