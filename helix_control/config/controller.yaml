# helix_control controller node: mission, law, gain, threshold and safety parameters.
# Generated from the parameter specs by tests/support/nodes_doc.py; every value here
# is the default. Use: --ros-args --params-file THIS_FILE (edit a copy).
/**:
  ros__parameters:
    # the only frame_id accepted on pose, goal and goal_pose
    world_frame: "world"
    # node-clock time without a good pose before FAULT 'stale pose' [s]; (0, 60]
    pose_timeout_s: 0.25
    # the same on the wall clock, for when /clock stops (0 = off) [s]; [0, 60]
    wall_pose_timeout_s: 2.0
    # a pose stamp further than this ahead of the node clock is rejected [s]; (0, 10]
    max_future_s: 0.5
    # a pose stamp further than this behind the node clock is from an unsynchronised clock: the estimator then predicts no latency (warning) [s]; (0, 10]
    max_latency_s: 1.0
    # lower corner of the box goals must lie in, world frame [m]; [-1, 1]
    workspace_min_m: [-0.05, -0.05, -0.05]
    # upper corner of the box goals must lie in, world frame [m]; [-1, 1]
    workspace_max_m: [0.05, 0.05, 0.05]
    # poses may lie this far outside the workspace box; farther is a bad pose [m]; [0, 1]
    workspace_margin_m: 0.01
    # orientation law: p, pi, fuzzy_pi or proposed (P above the switch angle, fuzzy-PI inside); one of p, pi, fuzzy_pi, proposed
    law: "proposed"
    # paper: straight swim once aligned; steer: heading correction while swimming; one of paper, steer
    mode: "steer"
    # limit of each commanded helix rate [Hz]; (0, 1000]
    omega_max_hz: 50.0
    # default position tolerance of a goal [m]; (0, 0.001]
    position_tolerance_m: 5e-06
    # default approach-vector tolerance of a goal [rad]; (0, 1.5708]
    angle_tolerance_rad: 0.0008726646259971648
    # ALIGN -> SWIM once the heading error to the goal is within this ('almost aligned'); at most 60 degrees [rad]; (0, 1.0472]
    align_threshold_rad: 0.17453292519943295
    # steer mode: SWIM -> ALIGN if the heading error exceeds this [rad]; (0, 3.14159]
    realign_angle_rad: 1.0471975511965976
    # HOLD/ORIENT leave when an error exceeds this many tolerances (hysteresis); [1, 100]
    reacquire_factor: 2.0
    # gain of the P law (rate per unit helix error) [Hz]; (0, 10000]
    p_gain: 50.0
    # gain of the proposed law's P stage above the switch angle [Hz]; (0, 100000]
    coarse_p_gain: 500.0
    # steer mode: heading correction per unit helix error while swimming [Hz]; (0, 10000]
    steer_gain: 100.0
    # swim rate per metre of distance to go along the approach vector (capped at omega_max_hz) [Hz/m]; (0, 1e+09]
    swim_gain_hz_per_m: 500000.0
    # proportional gain of the fixed PI law [Hz]; (0, 10000]
    pi_kp: 100.0
    # integral gain of the fixed PI law [Hz/s]; (0, 100000]
    pi_ki: 100.0
    # factor on the fuzzy Kp output (1 = the paper's [0, 25]); (0, 10000]
    fuzzy_kp_scale: 24.0
    # factor on the fuzzy Ki output (1 = the paper's [-1, 1]); (0, 1e+06]
    fuzzy_ki_scale: 1000.0
    # fuzzy implication: product (the paper) or min; one of product, min
    fuzzy_implication: "product"
    # |E| universe is [0, this]; (0, 1]
    fuzzy_error_max: 0.003490651415223732
    # d|E|/dt universe is [-this, this] [1/s]; (0, 100]
    fuzzy_error_rate_max_per_s: 0.01745325707611866
    # time constant of the d|E|/dt filter [s]; (0, 10]
    derivative_filter_time_s: 0.05
    # back-calculation tracking time of the PI integrals [s]; (0, 100]
    antiwindup_time_s: 0.1
    # proposed law: fuzzy-PI below this heading error, P above [rad]; (0, 1.5708]
    switch_angle_rad: 0.10471975511965978
    # proposed law: back to P only above switch angle + this [rad]; [0, 1.5708]
    switch_hysteresis_rad: 0.008726646259971648
    # pose estimator in front of the laws: kalman (latency compensation and filtering with the nominal model) or none (use each pose as it comes); one of kalman, none
    estimator: "kalman"
    # with the estimator: ORIENT holds the position along body +X with this common rate per metre (0 = off; a weak helix makes a pure rotation swim) [Hz/m]; [0, 1e+08]
    hold_gain_hz_per_m: 500000.0
    # with the estimator: HOLD once the filtered approach error plus this many std of its estimate is within the tolerance; [0, 10]
    hold_confidence_sigmas: 0.4
    # with the estimator: HOLD once that check has passed on this many frames in a row (one frame's noise must not open the door); [1, 1000]
    hold_confirm_frames: 3
    # with the estimator: HOLD also waits until the estimated body-rate bias is known to within this factor of its std with still helices (the last turn's model error forgotten; 0 = off, else >= 1), unless the recent frames agreed with the prediction to within a tenth of the assumed angle noise; [0, 100]
    hold_settle_factor: 1.2
    # with the estimator: HOLD is left for ORIENT once the approach of the mean of the frames taken in HOLD (the robot is still there), less this many std of that mean, is beyond the tolerance; [0, 10]
    hold_exit_sigmas: 0.55
    # with the estimator: that check waits for this many frames taken in HOLD (a few frames' noise must not close the door); [1, 1000]
    hold_exit_frames: 10
    # with the estimator: that mean weighs each of the first this many frames equally, then forgets with this time constant in frames (a drift late in a long HOLD is seen within about as many frames); [1, 100000]
    hold_average_frames: 90
    # with the estimator: first_crossing zeroes each fuzzy-PI integral when its error first changes sign (the overshoot of the turn), none keeps it; one of first_crossing, none
    fuzzy_integral_reset: "first_crossing"
    # with the estimator, steer mode: SWIM also steers on the helix errors integrated over this time, so a steady turn (a disturbance, a weak helix) does not hold the heading off the goal (0 = off) [s]; [0, 100]
    steer_integral_time_s: 1.0
    # with the estimator: the SWIM integral takes in only while the heading error is within this (not the turn ALIGN hands over) [rad]; (0, 1.5708]
    steer_integral_gate_rad: 0.03
    # with the estimator: ORIENT adds the helix rates that cancel this fraction of the estimated body-rate bias about body y and z, and so does HOLD (hold_bias_sigmas) (0 = off); [0, 1]
    bias_feedforward: 1.0
    # with the estimator: HOLD turns the helices to cancel bias_feedforward of the estimated body-rate bias about body y and z (a steady turn: a disturbance) while its size there exceeds this many std of its estimate; below, HOLD's rates are zero; [0, 100]
    hold_bias_sigmas: 4.0
    # with the estimator: gains are scaled so that the fastest loop rate x the pose period stays within this (2 = the stability bound of the sampled loop; docs/control.md); (0, 2]
    schedule_sample_product: 1.0
    # with the estimator: ... and loop rate x prediction error x latency within this; (0, 10]
    schedule_latency_product: 0.5
    # with the estimator: SWIM's stop (swim_gain_hz_per_m) keeps its loop rate x this many pose periods within schedule_sample_product, so a gap of that length between frames (a dropped frame, frames bunched by latency jitter) does not carry the robot past the goal into a re-alignment; [1, 10]
    schedule_gap_periods: 2.0
    # estimator: assumed position noise std of the sensor, per axis [m]; (0, 1]
    estimator_position_noise_m: 2e-06
    # estimator: assumed angle noise std of the sensor, per axis [rad]; (0, 1]
    estimator_angle_noise_rad: 0.002
    # estimator: relative model error the estimated helix efficiencies do not explain; [0, 10]
    estimator_model_uncertainty: 0.03
    # estimator: fixed sensor latency (0 = measure it from the pose stamps) [s]; [0, 10]
    estimator_latency_s: 0.0
    # estimator: fixed pose rate (0 = measure it from the pose stamps) [Hz]; [0, 10000]
    estimator_pose_rate_hz: 0.0
