"""The Fig. 6 mission behind the camera model, headless (plant + camera + mission, no ROS).

What the localizer guide's tables come from, and what ``test_camera_headless.py`` checks:
the plant is stepped at ``dt_s``, the camera is offered every true pose and the mission is
updated with each frame when the camera releases it, exactly as the graph does (the
controller steps once per received pose; the simulator holds the last rates).

    python tests/localizer/camera_headless.py            # the guide's tables
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from helix_control.geometry import heading_error_rad
from helix_control.mission import Goal, Mission, Stage, mission_params_from_overrides
from helix_sim.camera_model import CameraModel, CameraParams
from helix_sim.params import SimConfig
from helix_sim.plant import Plant

FIG6_POSITION_M = (-0.010, -0.015, 0.020)
FIG6_APPROACH = (4.0 / 9.0, 7.0 / 9.0, -4.0 / 9.0)

#: Controller parameters for a 30 Hz camera with 20-50 ms latency (docs/localizer.md).
CAMERA_TUNING = {"coarse_p_gain": 100.0, "swim_gain_hz_per_m": 1.0e5, "angle_tolerance_rad": 0.005}


@dataclass
class Outcome:
    """How a run ended. Errors are true ones, once HOLD has lasted ``hold_for_s``."""

    held: bool
    hold_time_s: float  # sim time at which the lasting HOLD began (nan if none)
    position_error_m: float
    approach_error_rad: float
    stage_changes: int


def run_mission(
    camera: CameraParams,
    controller: dict | None = None,
    *,
    dt_s: float = 0.001,
    time_limit_s: float = 40.0,
    hold_for_s: float = 1.0,
) -> Outcome:
    """Fly the Fig. 6 mission from the origin, body +X = world +X, behind ``camera``."""
    plant = Plant(SimConfig())
    sensor = CameraModel(camera)
    mission = Mission(mission_params_from_overrides(dict(controller or {})))
    goal_position = np.array(FIG6_POSITION_M)
    approach = np.array(FIG6_APPROACH)
    mission.set_goal(Goal(goal_position, approach))
    rates = np.zeros(3)
    hold_since = None
    changes = 0
    stage = mission.stage
    while plant.time_s < time_limit_s:
        now = plant.time_s
        sensor.offer(now, plant.position_m, plant.orientation_xyzw)
        for frame in sensor.pop_due(now):
            rates = mission.update(frame.stamp_s, frame.position_m, frame.orientation_xyzw).rates_hz
        if mission.stage != stage:
            stage, changes = mission.stage, changes + 1
        if stage == Stage.HOLD:
            hold_since = now if hold_since is None else hold_since
            if now - hold_since >= hold_for_s:
                return Outcome(
                    True,
                    hold_since,
                    float(np.linalg.norm(plant.position_m - goal_position)),
                    heading_error_rad(plant.rotation, approach),
                    changes,
                )
        else:
            hold_since = None
        plant.step(rates, dt_s)
    return Outcome(
        False,
        math.nan,
        float(np.linalg.norm(plant.position_m - goal_position)),
        heading_error_rad(plant.rotation, approach),
        changes,
    )


def _cell(outcome: Outcome) -> str:
    return f"{outcome.hold_time_s:.1f} s" if outcome.held else "no HOLD in 40 s"


def latency_table() -> str:
    """Time to a lasting HOLD against a fixed latency, noise and drops off."""
    latencies_ms = (0, 10, 20, 35, 50, 80, 120)
    lines = [
        "| controller | rate | " + " | ".join(f"{ms} ms" for ms in latencies_ms) + " |",
        "|---|---|" + "---|" * len(latencies_ms),
    ]
    for name, tuning in (("defaults", {}), ("camera tuning", CAMERA_TUNING)):
        for rate in (100.0, 30.0):
            cells = []
            for ms in latencies_ms:
                camera = CameraParams(
                    rate_hz=rate,
                    position_noise_m=0.0,
                    angle_noise_rad=0.0,
                    latency_min_s=ms / 1e3,
                    latency_max_s=ms / 1e3,
                    drop_probability=0.0,
                )
                cells.append(_cell(run_mission(camera, tuning)))
            lines.append(f"| {name} | {rate:g} Hz | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def seeds_table(seeds=range(10)) -> str:
    """The stand-in test's camera (30 Hz, 2 um / 2 mrad, 20-50 ms, 5 % drops), many seeds."""
    outcomes = [run_mission(CameraParams(seed=seed), CAMERA_TUNING) for seed in seeds]
    held = [o for o in outcomes if o.held]
    lines = [f"camera tuning, {len(held)}/{len(outcomes)} seeds reach a lasting HOLD"]
    if held:
        for label, values, scale, unit in (
            ("time to HOLD", [o.hold_time_s for o in held], 1.0, "s"),
            ("position error", [o.position_error_m for o in held], 1e6, "um"),
            ("approach error", [o.approach_error_rad for o in held], 180 / math.pi, "deg"),
        ):
            array = np.array(values) * scale
            lines.append(f"  {label}: mean {array.mean():.3g} {unit}, max {array.max():.3g} {unit}")
    defaults = [run_mission(CameraParams(seed=seed)) for seed in seeds]
    lines.append(
        f"defaults, {sum(o.held for o in defaults)}/{len(defaults)} seeds reach a lasting HOLD"
    )
    return "\n".join(lines)


if __name__ == "__main__":
    print(latency_table())
    print()
    print(seeds_table())
