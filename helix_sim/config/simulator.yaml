# helix_sim simulator node: plant, disturbance, sensor and timing parameters.
# Generated from the parameter specs by tests/support/nodes_doc.py; every value here
# is the default. Use: --ros-args --params-file THIS_FILE (edit a copy).
/**:
  ros__parameters:
    # frame_id of pose and pose_truth
    world_frame: "world"
    # pose publication rate, sim time [Hz]
    pose_rate_hz: 100.0
    # plant integration rate, sim time (step = 1 / this) [Hz]
    integration_rate_hz: 1000.0
    # sim seconds per wall second (> 1: faster than real time)
    real_time_factor: 1.0
    # wall-clock rate of the stepping timer (each tick catches up); rates are applied at the next tick [Hz]
    tick_rate_hz: 250.0
    # sim time without flagella_rates after which the helices stop (0 = never) [s]
    rates_timeout_s: 0.5
    # publish sim time on /clock
    publish_clock: true
    # after each pose, hold sim time until flagella_rates answers (no transport delay in sim time; real_time_factor becomes an upper bound)
    lockstep: false
    # lockstep: wall time to wait for the answer before going on without it [s]
    lockstep_timeout_s: 0.1
    # start pose position, world frame (also the reset default) [m]
    initial_position_m: [0.0, 0.0, 0.0]
    # start orientation, world-from-body quaternion x, y, z, w
    initial_orientation_xyzw: [0.0, 0.0, 0.0, 1.0]
    # forward speed per unit rate sum (eq 21) [mm/s/Hz]
    c1: 0.0213
    # roll rate per unit rate sum (eq 22) [rad/s/Hz]
    c2: 0.0227
    # pitch rate per unit (2 w1 - w2 - w3) (eq 23) [rad/s/Hz]
    c3: 0.0184
    # yaw rate per unit (w2 - w3) (eq 24, sign fixed) [rad/s/Hz]
    c4: 0.016
    # helix axis distance a from body X [mm]
    helix_offset_mm: 0.5
    # limit of each helix rate [Hz]
    omega_max_hz: 50.0
    # rigid (SO(3)) or euler (eqs 21-25 literally)
    model: "rigid"
    # use eq 24 as printed: C4 (w3 - w2)
    printed_yaw_sign: false
    # background flow, world frame [m/s]
    flow_mps: [0.0, 0.0, 0.0]
    # disturbance angular velocity, body frame [rad/s]
    disturbance_omega_radps: [0.0, 0.0, 0.0]
    # per-helix efficiency (mismatch)
    thrust_efficiency: [1.0, 1.0, 1.0]
    # translational diffusion D_t [m^2/s]
    brownian_translation_m2ps: 0.0
    # rotational diffusion D_r [rad^2/s]
    brownian_rotation_rad2ps: 0.0
    # first-order lag of the helix rates (0 = none) [s]
    actuator_time_constant_s: 0.0
    # sensor frame rate (sim time) [Hz]
    pose_rate_hz: 100.0
    # mean sensor latency (pose true -> delivered) [s]
    latency_s: 0.0
    # latency uniform in latency_s +- this (<= latency_s); frames stay in order [s]
    latency_jitter_s: 0.0
    # probability a frame is lost
    frame_drop_probability: 0.0
    # pose position noise std, per axis [m]
    position_noise_m: 0.0
    # pose angle noise std, per axis [rad]
    angle_noise_rad: 0.0
    # start of a sensor outage [s]
    outage_start_s: 0.0
    # length of the outage (0 = none) [s]
    outage_duration_s: 0.0
    # seed of all plant and sensor randomness
    seed: 0
