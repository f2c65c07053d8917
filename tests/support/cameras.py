"""Issue 13's camera as sensor parameters (the namespace of ``experiment --param``): 30 Hz,
50 +- 10 ms of latency, 5 % dropped frames, 2 um / 2 mrad of noise per frame."""

ISSUE_CAMERA = {
    "pose_rate_hz": 30.0,
    "latency_s": 0.05,
    "latency_jitter_s": 0.01,
    "frame_drop_probability": 0.05,
    "position_noise_m": 2e-6,
    "angle_noise_rad": 2e-3,
}
