# Issue 13's robustness map: Fig. 6 with the shipped defaults behind imperfect sensors and
# plants. Every --param name of `experiment` may appear under grid/zip; vectors as "x,y,z".
# Pass: HOLD with TRUE final position error <= 10 um and TRUE approach error <= 0.1 deg;
# total time <= 12 s in the ideal cell (100 Hz, no latency, no noise, nominal plant) and
# <= 16 s in every cell. For contrast run it again with `estimator: none` added to grid.
# Its pass table and figure: python bench/robustness_map.py [--estimator none] (these runs)
case: fig6
seeds: 3
grid:
  pose_rate_hz: [30, 60, 100, 500]
  thrust_efficiency: ["0.8,0.8,0.8", "1,1,1", "1.2,1.2,1.2", "1,0.9,1"]
  disturbance_omega_radps: ["0,0,0", "0,0.05,0"]
zip:
  # latency with +-20 % jitter
  - latency_s: [0.0, 0.02, 0.05, 0.1]
    latency_jitter_s: [0.0, 0.004, 0.01, 0.02]
  # noise off, or 2 um and 2 mrad per frame
  - position_noise_m: [0.0, 2.0e-6]
    angle_noise_rad: [0.0, 0.002]
