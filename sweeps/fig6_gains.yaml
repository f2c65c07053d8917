# The Fig. 6 mission over the two gains that set its speed, behind a slightly noisy camera.
# 10 x 10 cells x 10 seeds = 1,000 runs (README, "Sweeps"):
#   sweep sweeps/fig6_gains.yaml --out out/sweeps/fig6_gains
#   sweep plot out/sweeps/fig6_gains --x coarse_p_gain --y swim_gain_hz_per_m \
#         --metric total_time_s --out docs/figures/sweep_fig6_gains.png
case: fig6
law: proposed
mode: steer
seeds: 10                      # seeds 0..9: the sensor noise of each run
params:                        # fixed for every run
  angle_noise_rad: 1.0e-4      # pose angle noise std per axis
  position_noise_m: 5.0e-7     # pose position noise std per axis
grid:
  # P gain of the proposed law above the switch angle [Hz]
  coarse_p_gain: [50, 100, 150, 200, 300, 500, 750, 1000, 1500, 2000]
  # swim rate per metre still to go [Hz/m] (capped at omega_max_hz)
  swim_gain_hz_per_m: [2.0e+4, 5.0e+4, 1.0e+5, 2.0e+5, 3.0e+5, 5.0e+5, 7.0e+5, 1.0e+6, 2.0e+6, 5.0e+6]
