"""Node policy in ROS-free classes: the controller's pose gate and stale-pose watchdog, the
simulator's pacing and lockstep. Each refusal is followed by an input that
passes, and a refusal changes nothing."""

from __future__ import annotations

import math

import pytest

from helix_control.pose_gate import GateLimits, PoseGate
from helix_control.watchdog import PoseWatchdog
from helix_sim.pacing import Lockstep, Pacing

NOW_S = 100.0
HERE = (0.0, 0.0, 0.0)


# -- pose gate -------------------------------------------------------------------------


@pytest.mark.parametrize(
    "frame, stamp_s, position, reason",
    [
        ("map", 99.0, HERE, "pose frame 'map' is not the world frame 'world'"),
        ("", 99.0, HERE, "pose frame '' is not the world frame"),
        ("world", math.nan, HERE, "pose stamp is not finite"),
        ("world", 98.0, HERE, "pose stamp out of order"),
        ("world", 98.5, HERE, "pose stamp out of order"),  # equal to the last good one
        ("world", NOW_S + 0.6, HERE, "in the future of the node clock (max_future_s 0.5)"),
        ("world", 99.0, (0.0601, 0.0, 0.0), "outside the workspace"),
        ("world", 99.0, (0.0, -1e10, 0.0), "outside the workspace"),
    ],
)
def test_pose_gate_refuses_with_a_reason_and_keeps_its_reference(frame, stamp_s, position, reason):
    gate = PoseGate(GateLimits())
    gate.admit("world", 98.5, HERE, NOW_S)
    with pytest.raises(ValueError, match=reason.replace("(", r"\(").replace(")", r"\)")):
        gate.admit(frame, stamp_s, position, NOW_S)
    assert gate.last_stamp_s == 98.5  # nothing changed
    gate.admit("world", 98.6, (0.0, 0.0, 0.0595), NOW_S)  # inside box + margin: passes
    assert gate.last_stamp_s == 98.6


def test_pose_gate_without_margin_and_before_sim_time_starts():
    limits = GateLimits(workspace_margin_m=0.0, max_future_s=0.1)
    gate = PoseGate(limits)
    with pytest.raises(ValueError, match=r"outside the workspace \[-0.05, -0.05, -0.05\]"):
        gate.admit("world", 1.0, (0.0, 0.0501, 0.0), NOW_S)
    gate.admit("world", NOW_S + 0.09, (0.0, 0.05, 0.0), NOW_S)  # on the box edge, 90 ms ahead
    assert gate.last_stamp_s == NOW_S + 0.09
    unstarted = PoseGate(limits)
    unstarted.admit("world", 5.0, HERE, 0.0)  # sim time not started (0): no future check
    assert unstarted.last_stamp_s == 5.0


def test_pose_gate_restart_takes_any_stamp():
    gate = PoseGate(GateLimits())
    gate.admit("world", 50.0, HERE, NOW_S)
    with pytest.raises(ValueError, match="out of order"):
        gate.admit("world", 1.0, HERE, NOW_S)
    gate.restart()  # a restarted simulator starts its clock again
    gate.admit("world", 1.0, HERE, NOW_S)
    assert gate.last_stamp_s == 1.0


# -- watchdog --------------------------------------------------------------------------


@pytest.mark.parametrize(
    "stamp_s, now_s, expected",
    [
        (10.0, 10.03, (10.03, True)),  # 30 ms latency: predict to now
        (10.0, 9.99, (10.0, True)),  # localizer clock a little ahead: not before the stamp
        (10.0, 11.0, (11.0, True)),  # max_latency_s itself
        (10.0, 11.5, (10.0, False)),  # older than max_latency_s: clocks differ, no prediction
        (1.0, 1.8e9, (1.0, False)),  # stamps of another epoch (wall clock vs a counter)
        (3.0, 0.0, (3.0, True)),  # sim time not started
    ],
)
def test_pose_gate_act_time_is_now_unless_the_clocks_disagree(stamp_s, now_s, expected):
    assert PoseGate(GateLimits(max_latency_s=1.0)).act_time_s(stamp_s, now_s) == expected


def test_watchdog_faults_after_the_timeout_of_silence_and_recovers():
    dog = PoseWatchdog(0.25)
    assert dog.tick(10.0) is None  # first tick starts the count
    assert dog.tick(10.2) is None
    silent = dog.tick(10.3)
    assert silent == pytest.approx(0.3)
    dog.feed()
    assert dog.tick(10.35) is None  # poses are back
    assert dog.tick(10.55) is None
    assert dog.tick(10.65) == pytest.approx(0.3)


def test_watchdog_ignores_a_clock_jump_while_poses_come():
    """A /clock backlog handled after a flood of poses: the node clock jumps 2 s between a
    pose and the next tick. Poses came since the last tick, so it is not stale."""
    dog = PoseWatchdog(0.25)
    dog.tick(1.0)
    for t_s in (1.05, 1.10, 3.10, 3.15):  # the clock jumps at the third tick
        dog.feed()
        assert dog.tick(t_s) is None
    assert dog.tick(3.2) is None
    assert dog.tick(3.45) == pytest.approx(0.3)  # a real stop is still reported


def test_watchdog_clock_going_back_restarts_the_count_and_zero_is_off():
    dog = PoseWatchdog(0.25)
    dog.tick(5.0)
    assert dog.tick(0.1) is None  # sim time restarted at 0
    assert dog.tick(0.3) is None
    assert dog.tick(0.4) == pytest.approx(0.3)
    dog.timeout_s = 0.0
    assert dog.tick(100.0) is None
    with pytest.raises(ValueError, match="finite and >= 0"):
        dog.timeout_s = math.inf
    assert dog.timeout_s == 0.0


# -- simulator pacing ------------------------------------------------------------------


def test_pacing_runs_at_the_real_time_factor_and_drops_a_backlog():
    pacing = Pacing(real_time_factor=4.0, max_backlog_wall_s=0.1)
    assert pacing.target_s(wall_s=10.0, sim_s=0.0) == (0.0, 0.0)
    assert pacing.target_s(wall_s=10.05, sim_s=0.0) == pytest.approx((0.2, 0.0))
    # the plant kept up to 0.2 s; then the machine stalls for 1 s of wall time
    target_s, dropped_s = pacing.target_s(wall_s=11.05, sim_s=0.2)
    assert dropped_s == pytest.approx(1.0)
    assert target_s == pytest.approx(0.2 + 0.1 * 4.0)  # at most the backlog bound
    pacing.anchor()
    assert pacing.target_s(wall_s=20.0, sim_s=0.6) == (0.6, 0.0)
    with pytest.raises(ValueError, match="real_time_factor must be finite and > 0"):
        Pacing(0.0)


def test_lockstep_holds_until_the_answer_or_the_timeout():
    lockstep = Lockstep(0.1)
    assert lockstep.blocked(0.0) == (False, None)
    assert not lockstep.answer()  # rates without a pending pose release nothing
    lockstep.wait(1.0)
    assert lockstep.awaiting and lockstep.blocked(1.05) == (True, None)
    assert lockstep.answer() and not lockstep.awaiting
    lockstep.wait(2.0)
    holding, waited_s = lockstep.blocked(2.15)
    assert not holding and waited_s == pytest.approx(0.15)
    assert lockstep.blocked(2.2) == (False, None)
    with pytest.raises(ValueError, match="lockstep_timeout_s"):
        Lockstep(math.nan)


def test_lockstep_stamped_answers_release_only_their_own_pose():
    lockstep = Lockstep(0.1)
    lockstep.wait(1.0, (3, 0))
    assert not lockstep.answer((2, 990_000_000))  # a late answer to the pose before
    assert lockstep.awaiting
    assert lockstep.answer((3, 0)) and not lockstep.awaiting
    assert not lockstep.answer((3, 0))  # a repeat releases nothing
    lockstep.wait(2.0, (3, 10_000_000))
    assert lockstep.answer()  # rates that name no pose (flagella_rates) release any hold
