"""Issue 13's random-orientation figure: 500 random orientations (random roll) behind a
30 Hz camera with 50 +- 10 ms of latency, 5 % dropped frames and 2 um / 2 mrad of noise per
frame, the shipped defaults: every run is within 0.1 deg of the target, by the TRUE pose,
within its 20 s and stays there (``experiment random --count 500 --param ...``, about 25 s).
With ``estimator=none`` none of them gets there (checked: 0 of 100)."""

from helix_experiments.experiments import resolve_random, run_random
from support.cameras import ISSUE_CAMERA


def test_500_random_orientations_behind_a_camera_are_within_0p1_deg_within_20_s():
    params, sim = resolve_random(overrides=ISSUE_CAMERA)
    result = run_random(params, sim, count=500, seed=0, duration_s=20.0)
    worst = result["worst"]
    assert result["converged"] == 500, worst
    assert worst["time_to_0p1_deg_s"] is not None and worst["time_to_0p1_deg_s"] <= 20.0, worst
    assert worst["final_heading_error_deg"] <= 0.1, worst
