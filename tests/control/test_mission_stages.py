"""The staged mission: parameters, goals, bad input, stage transitions, closed loop."""

import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from helix_control.mission import (
    MISSION_PARAMETERS,
    Goal,
    Mission,
    MissionOutput,
    MissionParams,
    Stage,
    mission_params_from_overrides,
)
from helix_core.rotations import (
    matrix_from_x_axis,
    matrix_to_quat,
    quat_exp_floats,
    quat_from_rotvec,
    quat_multiply_floats,
)
from helix_sim.params import config_from_overrides
from helix_sim.plant import Plant

IDENTITY = (0.0, 0.0, 0.0, 1.0)
FIG6_GOAL = Goal(np.array([-0.010, -0.015, 0.020]), np.array([4.0, 7.0, -4.0]))


def _fly(mission, plant, duration_s, dt_s=0.01):
    out = None
    for _ in range(int(duration_s / dt_s)):
        out = mission.update(plant.time_s, plant.position_m, plant.orientation_xyzw)
        if out.stage in (Stage.HOLD, Stage.FAULT):
            break
        plant.step(out.rates_hz, dt_s)
    return out


def test_stage_values_match_the_controller_state_message():
    assert [s.value for s in Stage] == [0, 1, 2, 3, 4, 5]
    assert [s.name for s in Stage] == ["IDLE", "ALIGN", "SWIM", "ORIENT", "HOLD", "FAULT"]


def test_parameter_spec_covers_every_field_with_its_default():
    fields = {f.name: f.default for f in dataclasses.fields(MissionParams)}
    assert [s.name for s in MISSION_PARAMETERS] == list(fields)
    for spec in MISSION_PARAMETERS:
        assert spec.default == fields[spec.name]
        assert spec.description
        assert spec.type_name in ("float", "int", "str")


@pytest.mark.parametrize(
    "overrides, match",
    [
        ({"law": "lqr"}, "law must be one of"),
        ({"mode": "fast"}, "mode must be one of"),
        ({"omega_max_hz": 0.0}, "omega_max_hz must be in"),
        ({"p_gain": -1.0}, "p_gain must be in"),
        ({"coarse_p_gain": math.nan}, r"coarse_p_gain must be in \(0, 100000\] Hz, got nan"),
        ({"align_threshold_rad": 1.5}, "align_threshold_rad must be in"),
        ({"realign_angle_rad": 0.1}, "realign_angle_rad must exceed align_threshold_rad"),
        ({"switch_hysteresis_rad": -0.01}, "switch_hysteresis_rad must be in"),
        ({"reacquire_factor": 0.5}, "reacquire_factor must be in"),
        ({"fuzzy_error_max": 2.0}, "fuzzy_error_max must be in"),
        ({"fuzzy_implication": "sum"}, "fuzzy_implication must be one of"),
        ({"pi_kp": True}, "pi_kp must be a number, got True"),
        ({"hold_confirm_frames": 0}, "hold_confirm_frames must be in"),
        ({"hold_confirm_frames": 2.5}, "hold_confirm_frames must be"),
        ({"bias_feedforward": 1.5}, "bias_feedforward must be in"),
        ({"hold_settle_factor": 0.5}, "hold_settle_factor must be 0 .off. or at least 1"),
        ({"fuzzy_integral_reset": "always"}, "fuzzy_integral_reset must be one of"),
    ],
)
def test_bad_parameters_are_refused_with_a_reason(overrides, match):
    with pytest.raises(ValueError, match=match):
        MissionParams(**overrides)


def test_overrides_parse_strings_and_refuse_unknown_names():
    params = mission_params_from_overrides({"p_gain": "80", "mode": "paper"})
    assert params.p_gain == 80.0 and params.mode == "paper"
    again = mission_params_from_overrides({"pi_ki": 3}, base=params)
    assert again.p_gain == 80.0 and again.pi_ki == 3.0
    with pytest.raises(ValueError, match="unknown mission parameter.*nope"):
        mission_params_from_overrides({"nope": 1})
    with pytest.raises(ValueError, match="cannot read"):
        mission_params_from_overrides({"p_gain": "fast"})


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"position_m": [0, 0], "approach": [1, 0, 0]}, "shape"),
        ({"position_m": [0, 0, math.inf], "approach": [1, 0, 0]}, "finite"),
        ({"position_m": [0, 0, 0], "approach": [0, 0, 0]}, "non-zero"),
        ({"position_m": [0, 0, 0], "approach": [1, 0, 0], "position_tolerance_m": -1}, ">= 0"),
    ],
)
def test_goal_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Goal(**kwargs)


def test_goal_normalises_the_approach():
    goal = Goal([1, 2, 3], [0, 0, 5])
    assert_allclose(goal.approach, [0, 0, 1])
    assert_allclose(goal.position_m, [1, 2, 3])


def test_idle_without_goal_gives_zero_rates():
    out = Mission().update(0.0, [0, 0, 0], IDENTITY)
    assert out.stage == Stage.IDLE and out.law == "none"
    assert_allclose(out.rates_hz, 0.0)


@pytest.mark.parametrize(
    "t, position, orientation, match",
    [
        (math.nan, [0, 0, 0], IDENTITY, "time stamp is not finite"),
        ("soon", [0, 0, 0], IDENTITY, "time stamp is not a number"),
        (1.0, [0, 0, math.nan], IDENTITY, "position is not finite"),
        (1.0, [0, 0], IDENTITY, "position must be 3 numbers"),
        (1.0, [0, 0, 0], (0, 0, 0, 0), "zero norm"),
        (1.0, [0, 0, 0], (0, 0, math.inf, 1), "orientation is not finite"),
    ],
)
def test_bad_input_faults_with_a_reason_and_never_raises(t, position, orientation, match):
    mission = Mission()
    mission.set_goal(FIG6_GOAL)
    out = mission.update(t, position, orientation)
    assert out.stage == Stage.FAULT
    assert out.fault_reason and __import__("re").search(match, out.fault_reason)
    assert_allclose(out.rates_hz, 0.0)


def test_time_going_backwards_faults_then_recovers_at_align():
    # Without the estimator every pose is used as it comes: an old stamp is bad input.
    mission = Mission(MissionParams(estimator="none"))
    mission.set_goal(FIG6_GOAL)
    assert mission.update(1.0, [0, 0, 0], IDENTITY).stage == Stage.ALIGN
    out = mission.update(0.5, [0, 0, 0], IDENTITY)
    assert out.stage == Stage.FAULT and "not increasing" in out.fault_reason
    assert mission.update(0.6, [0, 0, 0], IDENTITY).stage == Stage.ALIGN


def test_fault_then_recovery_without_goal_is_idle():
    mission = Mission()
    out = mission.fault("stale pose")
    assert out.stage == Stage.FAULT and out.fault_reason == "stale pose"
    assert mission.update(0.0, [0, 0, 0], IDENTITY).stage == Stage.IDLE


def test_cancel_goes_idle_and_new_goal_restarts_from_align():
    mission = Mission()
    plant = Plant(config_from_overrides({}))
    mission.set_goal(FIG6_GOAL)
    _fly(mission, plant, 3.0)
    assert mission.stage == Stage.SWIM
    mission.set_goal(Goal([0.0, 0.0, 0.0], [0, 1, 0]))
    assert mission.stage == Stage.ALIGN
    out = mission.update(plant.time_s + 0.01, plant.position_m, plant.orientation_xyzw)
    assert out.stage == Stage.ALIGN
    mission.cancel()
    out = mission.update(plant.time_s + 0.02, plant.position_m, plant.orientation_xyzw)
    assert out.stage == Stage.IDLE and mission.goal is None
    assert_allclose(out.rates_hz, 0.0)


def test_set_params_takes_effect_and_keeps_goal_and_stage():
    mission = Mission()
    mission.set_goal(FIG6_GOAL)
    mission.update(0.0, [0, 0, 0], IDENTITY)
    mission.set_params(dataclasses.replace(mission.params, mode="paper", omega_max_hz=20.0))
    assert mission.stage == Stage.ALIGN and mission.goal is FIG6_GOAL
    out = mission.update(0.01, [0, 0, 0], IDENTITY)
    assert out.mode == "paper" and np.max(np.abs(out.rates_hz)) <= 20.0 + 1e-9


def test_align_is_a_pure_rotation_and_swim_moves_forward():
    mission = Mission(MissionParams(mode="paper"))
    mission.set_goal(FIG6_GOAL)
    out = mission.update(0.0, [0, 0, 0], IDENTITY)
    assert out.stage == Stage.ALIGN and out.rates_hz.sum() == pytest.approx(0.0, abs=1e-9)
    aligned = matrix_to_quat(matrix_from_x_axis(FIG6_GOAL.position_m))
    out = mission.update(0.01, [0, 0, 0], aligned)
    assert out.stage == Stage.SWIM and out.law == "swim"
    assert_allclose(out.rates_hz, 50.0)
    assert out.distance_m == pytest.approx(np.linalg.norm(FIG6_GOAL.position_m))


def test_at_the_goal_it_orients_then_holds():
    # Raw poses (no estimator), so a jump between two poses is taken at once.
    mission = Mission(MissionParams(estimator="none"))
    goal = Goal([0.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    mission.set_goal(goal)
    out = mission.update(0.0, [1e-6, 0, 0], IDENTITY)
    assert out.stage == Stage.ORIENT
    assert out.heading_error_rad == pytest.approx(math.pi / 2)
    facing = matrix_to_quat(matrix_from_x_axis([0.0, 1.0, 0.0]))
    out = mission.update(0.01, [1e-6, 0, 0], facing)
    assert out.stage == Stage.HOLD and out.law == "none"
    assert_allclose(out.rates_hz, 0.0)
    # Pushed off the goal: start over.
    out = mission.update(0.02, [1e-3, 0, 0], facing)
    assert out.stage == Stage.ALIGN


def test_goal_tolerances_override_the_defaults():
    # One raw pose decides (with the estimator, one frame is not enough evidence for HOLD).
    mission = Mission(MissionParams(estimator="none"))
    mission.set_goal(Goal([0.0, 0.0, 0.0], [1, 0, 0], position_tolerance_m=1e-3))
    out = mission.update(0.0, [5e-4, 0, 0], IDENTITY)
    assert out.stage == Stage.HOLD


@pytest.mark.parametrize("mode", ["steer", "paper"])
def test_fig6_mission_reaches_both_tolerances(mode):
    params = MissionParams(mode=mode)
    mission = Mission(params)
    plant = Plant(config_from_overrides({}))
    mission.set_goal(FIG6_GOAL)
    out = _fly(mission, plant, 40.0)
    assert out.stage == Stage.HOLD
    assert np.linalg.norm(plant.position_m - FIG6_GOAL.position_m) <= 10e-6
    approach_error = math.acos(min(1.0, float(plant.rotation[:, 0] @ FIG6_GOAL.approach)))
    assert math.degrees(approach_error) <= 0.1


@pytest.mark.parametrize("threshold_deg", [45.0, 3.0])
def test_paper_mode_reaches_the_position_whatever_the_align_threshold(threshold_deg):
    params = MissionParams(mode="paper", align_threshold_rad=math.radians(threshold_deg))
    mission = Mission(params)
    plant = Plant(config_from_overrides({}))
    mission.set_goal(FIG6_GOAL)
    stages = []
    for _ in range(6000):
        out = mission.update(plant.time_s, plant.position_m, plant.orientation_xyzw)
        stages.append(out.stage)
        if out.stage == Stage.HOLD:
            break
        plant.step(out.rates_hz, 0.01)
    assert out.stage == Stage.HOLD
    assert np.linalg.norm(plant.position_m - FIG6_GOAL.position_m) <= 10e-6
    # A loose threshold misses on the first straight swim and has to re-align.
    realigns = sum(1 for a, b in zip(stages, stages[1:]) if a == Stage.SWIM and b == Stage.ALIGN)
    assert realigns >= 1


def test_output_is_immutable_and_shares_no_writable_array():
    mission = Mission()
    out = mission.update(0.0, [0, 0, 0], IDENTITY)
    assert isinstance(out, MissionOutput)
    with pytest.raises(AttributeError):
        out.stage = Stage.HOLD  # type: ignore[misc]
    out.errors[0] = out.rates_hz[0] = 1.0  # its own arrays: the next output is untouched
    again = mission.update(0.1, [0, 0, 0], IDENTITY)
    assert again.errors.tolist() == [0.0] * 3 and again.rates_hz.tolist() == [0.0] * 3
    fault = mission.update(0.2, [math.nan, 0, 0], IDENTITY)
    assert fault.stage == Stage.FAULT
    with pytest.raises(ValueError, match="read-only"):
        fault.errors[0] = 1.0  # the shared zeros of an output without a law


@pytest.mark.parametrize("estimator", ["kalman", "none"])
def test_on_rates_gets_each_steps_rates_as_floats_and_nothing_for_a_fault(estimator):
    """What a node publishes from ``on_rates`` is exactly the output's rates."""
    mission = Mission(dataclasses.replace(MissionParams(), estimator=estimator))
    mission.set_goal(FIG6_GOAL)
    seen: list = []
    for k in range(5):
        out = mission.update(0.01 * k, [0, 0, 0], IDENTITY, on_rates=seen.append)
        assert out.stage == Stage.ALIGN and np.abs(out.rates_hz).max() > 1.0
        assert seen[-1] == tuple(out.rates_hz.tolist()) and len(seen) == k + 1
        assert [type(v) for v in seen[-1]] == [float] * 3
    fault = mission.update(0.05, [0, 0, math.inf], IDENTITY, on_rates=seen.append)
    assert fault.stage == Stage.FAULT and len(seen) == 5


def test_idle_reports_what_the_estimator_measures_before_any_goal():
    mission = Mission()
    for k in range(5):
        out = mission.update(0.01 * k, [0, 0, 0], IDENTITY, now_s=0.01 * k + 0.03)
    assert out.stage == Stage.IDLE and out.rates_hz.tolist() == [0.0] * 3
    assert out.pose_rate_hz == pytest.approx(100.0) and out.latency_s == pytest.approx(0.03)


def test_a_raising_on_rates_propagates_and_the_estimator_still_has_the_command():
    mission = Mission()
    mission.set_goal(FIG6_GOAL)
    mission.update(0.0, [0, 0, 0], IDENTITY)

    def publish_fails(rates):
        raise RuntimeError("publisher gone")

    with pytest.raises(RuntimeError, match="publisher gone"):
        mission.update(0.01, [0, 0, 0], IDENTITY, on_rates=publish_fails)
    assert mission.estimator is not None
    assert mission.estimator._commands[-1][0] == pytest.approx(
        0.01 + MissionParams().estimator_latency_s
    )
    assert mission.update(0.02, [0, 0, 0], IDENTITY).stage == Stage.ALIGN


@pytest.mark.parametrize("estimator", ["kalman", "none"])
def test_hold_needs_the_check_on_hold_confirm_frames_frames_in_a_row(estimator):
    """A still robot on the goal, pointing along the approach: with the estimator HOLD comes
    ``hold_confirm_frames - 1`` frames after the first frame whose check passes; without it
    at the first frame within the tolerance (today's behaviour)."""

    def frames_to_hold(confirm: int) -> int:
        mission = Mission(MissionParams(estimator=estimator, hold_confirm_frames=confirm))
        mission.set_goal(Goal([0.0, 0.0, 0.0], [1.0, 0.0, 0.0]))
        for k in range(1, 200):
            if mission.update(0.01 * k, [0, 0, 0], [0, 0, 0, 1]).stage == Stage.HOLD:
                return k
        raise AssertionError("no HOLD")

    first = frames_to_hold(1)
    if estimator == "kalman":
        assert frames_to_hold(3) == first + 2 and frames_to_hold(5) == first + 4
    else:
        assert frames_to_hold(5) == first


def test_hold_goes_back_to_orient_when_the_frames_in_hold_see_the_approach_outside():
    """A still robot, 30 Hz frames: HOLD on the approach, then every frame taken in HOLD
    0.07 deg off it (beyond the 0.05 deg tolerance: HOLD was entered on frames that said
    otherwise). With the shipped ``hold_exit_sigmas`` the mean of those frames takes HOLD
    back to ORIENT once it is known to within the margin (0.05 deg + 0.55 sqrt 2 x 2 mrad /
    sqrt N < 0.07 deg: N > 19.9); with the check out of reach (10 std) HOLD stays."""

    def stages_in_hold(exit_sigmas: float) -> list[Stage]:
        mission = Mission(MissionParams(hold_exit_sigmas=exit_sigmas))
        mission.set_goal(Goal([0.0, 0.0, 0.0], [1.0, 0.0, 0.0]))
        off = quat_from_rotvec([0.0, 0.0, math.radians(0.07)])
        stages: list[Stage] = []
        for k in range(1, 400):
            held = Stage.HOLD in stages
            stages.append(mission.update(k / 30.0, [0, 0, 0], off if held else IDENTITY).stage)
        return stages[stages.index(Stage.HOLD) :]

    shipped = stages_in_hold(MissionParams().hold_exit_sigmas)
    assert 20 <= shipped.index(Stage.ORIENT) <= 30
    assert set(stages_in_hold(10.0)) == {Stage.HOLD}


def test_a_drift_late_in_a_long_hold_is_seen_within_hold_average_frames():
    """20 s of HOLD on the approach (30 Hz, noise-free), then every frame 0.1 deg off: the
    mean forgets with ``hold_average_frames`` (90) and takes HOLD back to ORIENT within about
    that many frames (0.1 deg x (1 - (1 - 1/90)^k) beyond 0.05 deg + the margin: k = 81); a
    plain mean of all the 600 frames would take longer than HOLD has lasted."""

    def frames_until_orient(average_frames: int) -> int:
        mission = Mission(MissionParams(hold_average_frames=average_frames))
        mission.set_goal(Goal([0.0, 0.0, 0.0], [1.0, 0.0, 0.0]))
        off = quat_from_rotvec([0.0, 0.0, math.radians(0.1)])
        held_from = None
        for k in range(1, 2000):
            late = held_from is not None and k > held_from + 600
            stage = mission.update(k / 30.0, [0, 0, 0], off if late else IDENTITY).stage
            if held_from is None and stage == Stage.HOLD:
                held_from = k
            if late and stage == Stage.ORIENT:
                return k - held_from - 600
        return 2000

    assert 70 <= frames_until_orient(MissionParams().hold_average_frames) <= 95
    assert frames_until_orient(100000) > 600


def test_a_still_robot_behind_noisy_frames_stays_in_hold():
    """A still robot on the approach, 30 Hz frames with a camera's 2 um / 2 mrad of noise,
    25 s for each of 20 seeds: every run reaches HOLD and leaves it less than once per run
    on average (3 times in all on 2026-12-21). With the exit of ``b84a31c`` (the filtered
    pose against the tolerance) it left 663 times: the filter wanders about where a still
    robot is, the mean of the frames taken in HOLD converges on it."""
    exits, held = 0, 0
    for seed in range(20):
        rng = np.random.default_rng(seed)
        mission = Mission(MissionParams())
        mission.set_goal(Goal([0.0, 0.0, 0.0], [1.0, 0.0, 0.0]))
        stages = [
            mission.update(
                k / 30.0,
                2e-6 * rng.standard_normal(3),
                quat_from_rotvec(2e-3 * rng.standard_normal(3)),
            ).stage
            for k in range(1, 750)
        ]
        held += Stage.HOLD in stages
        exits += sum(a == Stage.HOLD != b for a, b in zip(stages, stages[1:]))
    assert held == 20
    assert exits < 20, exits


def _fly_fig6(factor: float, angle_noise_rad: float = 0.0, seed: int = 0):
    """Fig. 6 at 100 Hz with ``hold_settle_factor`` = ``factor``, each frame's orientation off
    by ``angle_noise_rad`` per body axis (and the position by 1e-3 of it in metres); the
    time of HOLD and the estimator."""
    rng = np.random.default_rng(seed)
    mission = Mission(MissionParams(hold_settle_factor=factor))
    plant = Plant(config_from_overrides({}))
    mission.set_goal(FIG6_GOAL)
    out = None
    for _ in range(4000):
        position, orientation = plant.pose_floats
        if angle_noise_rad > 0.0:
            position = tuple(np.add(position, rng.normal(0.0, 1e-3 * angle_noise_rad, 3)))
            turn = rng.normal(0.0, angle_noise_rad, 3)
            orientation = quat_multiply_floats(orientation, quat_exp_floats(*turn))
        out = mission.update(plant.time_s, position, orientation)
        if out.stage in (Stage.HOLD, Stage.FAULT):
            break
        plant.step(out.rates_hz, 0.01)
    assert out is not None and out.stage == Stage.HOLD
    assert mission.estimator is not None
    return plant.time_s, mission.estimator


def test_hold_waits_until_the_filter_has_forgotten_the_turn_behind_noisy_frames():
    """2 um / 2 mrad per frame, the estimator's assumed noise: without the wait HOLD comes
    while the bias std is still inflated by ORIENT's fast turn; with the shipped factor HOLD
    comes later, at the first confirmed frame whose ratio is within it."""
    factor = MissionParams().hold_settle_factor
    t_wait, waited = _fly_fig6(factor, angle_noise_rad=2e-3)
    t_now, at_once = _fly_fig6(0.0, angle_noise_rad=2e-3)
    assert at_once.bias_settle_ratio > factor >= waited.bias_settle_ratio
    assert t_wait > t_now + 0.1
    assert waited.innovation_noise_ratio > 0.5


def test_hold_does_not_wait_behind_frames_that_agree_with_the_model():
    """A perfect sensor (the ideal cell of the robustness map): the innovations are far
    below the assumed noise, so nothing makes the bias estimate wander and HOLD comes as
    without the wait, with the ratio still above the factor (11.17 s; 11.57 s with the
    wait)."""
    factor = MissionParams().hold_settle_factor
    t_shipped, estimator = _fly_fig6(factor)
    t_off, _ = _fly_fig6(0.0)
    assert t_shipped == t_off < 12.0
    assert estimator.bias_settle_ratio > factor
    assert estimator.innovation_noise_ratio < 0.1
