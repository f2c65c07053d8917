# State of the helix controller, published once per processed pose (and on faults).

# Mission stages.
uint8 IDLE=0      # no goal, or cancelled: rates are zero
uint8 ALIGN=1     # pure rotation (sum of rates = 0) until body +X points at the goal position
uint8 SWIM=2      # all three helices forward: translation along body +X
uint8 ORIENT=3    # pure rotation of body +X onto the goal's approach vector
uint8 HOLD=4      # goal reached within both tolerances: rates are zero
uint8 FAULT=5     # bad input or stale pose: rates are zero, fault_reason says why

std_msgs/Header header

uint8 stage
# Name of the stage: "IDLE", "ALIGN", "SWIM", "ORIENT", "HOLD" or "FAULT".
string stage_name

# Control law in use at this step: "p", "pi", "fuzzy_pi", "swim" (equal rates), "bias" (HOLD
# turning the helices against a steady turn the estimator measured), "none".
string law
# Mission mode: "paper" or "steer".
string mission_mode

# Angle between body +X and the current target direction (goal direction in ALIGN/SWIM,
# approach vector in ORIENT/HOLD) [rad], in [0, pi].
float64 heading_error_rad
# Distance from the body centre to the goal position [m].
float64 distance_m

# Helix errors E1..E3 of eq. 27 (dimensionless; E1 + E2 + E3 = 0).
float64[3] errors

# Gains in use (proportional Kp [Hz], integral Ki [Hz/s]); 0 when the law has none.
float64 kp
float64 ki

# Commanded helix rates, helix 1, 2, 3 [Hz], as published on flagella_rates.
float64[3] rates_hz

# Why the stage is FAULT (empty otherwise).
string fault_reason

# Id of the goal pursued (UUID string, 8-4-4-4-12 hex): the ReachPose action goal's id, or one
# the controller gave a goal / goal_pose topic message; empty without a goal.
string goal_id

# The pose estimator in front of the laws (all 0 with estimator "none"): the sensor latency
# it estimates from the pose stamps against its clock [s], the pose rate it gets [Hz], and
# the size of its last correction (measured minus predicted pose at the frame's stamp) in
# position [m] and orientation [rad].
float64 estimated_latency_s
float64 pose_rate_hz
float64 innovation_position_m
float64 innovation_angle_rad
