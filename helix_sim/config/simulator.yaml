# helix_sim simulator node: plant, disturbance, sensor and timing parameters.
# Generated from the parameter specs by tests/support/nodes_doc.py; every value here
# is the default. Use: --ros-args --params-file THIS_FILE (edit a copy).
/**:
  ros__parameters:
    # frame_id of pose and pose_truth
    world_frame: "world"
    # plant integration rate, sim time (step = 1 / this) [Hz]; [1, 100000]
    integration_rate_hz: 1000.0
    # sim seconds per wall second (> 1: faster than real time); [0.01, 100]
    real_time_factor: 1.0
    # wall-clock rate of the stepping timer (each tick catches up); rates are applied at the next tick [Hz]; [1, 1000]
    tick_rate_hz: 250.0
    # sim time without flagella_rates after which the helices stop (0 = never) [s]; [0, 60]
    rates_timeout_s: 0.5
    # publish sim time on /clock
    publish_clock: true
    # after each pose, hold sim time until the controller answers it (controller_state stamped with that pose, else any flagella_rates): no transport delay in sim time; real_time_factor becomes an upper bound
    lockstep: false
    # lockstep: wall time to wait for the answer before going on without it [s]; (0, 10]
    lockstep_timeout_s: 0.1
    # start pose position, world frame (also the reset default) [m]; [-1, 1]
    initial_position_m: [0.0, 0.0, 0.0]
    # start orientation, world-from-body quaternion x, y, z, w; [-1, 1]
    initial_orientation_xyzw: [0.0, 0.0, 0.0, 1.0]
    # reset and initial positions must lie within +-this on every axis, world frame [m]; (0, 1]
    reset_position_limit_m: 0.1
    # forward speed per unit rate sum (eq 21) [mm/s/Hz]; (0, 1]
    c1: 0.0213
    # roll rate per unit rate sum (eq 22) [rad/s/Hz]; [-1, 1]
    c2: 0.0227
    # pitch rate per unit (2 w1 - w2 - w3) (eq 23) [rad/s/Hz]; (0, 1]
    c3: 0.0184
    # yaw rate per unit (w2 - w3) (eq 24, sign fixed) [rad/s/Hz]; (0, 1]
    c4: 0.016
    # helix axis distance a from body X [mm]; (0, 10]
    helix_offset_mm: 0.5
    # limit of each helix rate [Hz]; (0, 1000]
    omega_max_hz: 50.0
    # rigid (SO(3)) or euler (eqs 21-25 literally); one of rigid, euler
    model: "rigid"
    # use eq 24 as printed: C4 (w3 - w2)
    printed_yaw_sign: false
    # background flow, world frame [m/s]; [-0.1, 0.1]
    flow_mps: [0.0, 0.0, 0.0]
    # disturbance angular velocity, body frame [rad/s]; [-10, 10]
    disturbance_omega_radps: [0.0, 0.0, 0.0]
    # per-helix efficiency (mismatch); [0, 2]
    thrust_efficiency: [1.0, 1.0, 1.0]
    # translational diffusion D_t [m^2/s]; [0, 1e-09]
    brownian_translation_m2ps: 0.0
    # rotational diffusion D_r [rad^2/s]; [0, 1]
    brownian_rotation_rad2ps: 0.0
    # first-order lag of the helix rates (0 = none) [s]; [0, 10]
    actuator_time_constant_s: 0.0
    # sensor frame rate (sim time) [Hz]; (0, 10000]
    pose_rate_hz: 100.0
    # mean sensor latency (pose true -> delivered) [s]; [0, 10]
    latency_s: 0.0
    # latency uniform in latency_s +- this (<= latency_s); frames stay in order [s]; [0, 10]
    latency_jitter_s: 0.0
    # probability a frame is lost; [0, 0.99]
    frame_drop_probability: 0.0
    # pose position noise std, per axis [m]; [0, 0.001]
    position_noise_m: 0.0
    # pose angle noise std, per axis [rad]; [0, 0.5]
    angle_noise_rad: 0.0
    # start of a sensor outage (wall-clock epoch seconds fit) [s]; [-1e+10, 1e+10]
    outage_start_s: 0.0
    # length of the outage (0 = none; 1e9 = until the parameters change) [s]; [0, 1e+09]
    outage_duration_s: 0.0
    # seed of all plant and sensor randomness; [0, 2.14748e+09]
    seed: 0
