"""The staged 5-DOF mission: a small state machine over the orientation laws (ROS-free).

Stages (values match ``helix_msgs/ControllerState``)::

    IDLE --set_goal--> ALIGN --heading within align_threshold--> SWIM --at goal--> ORIENT
    ORIENT --approach within angle tolerance--> HOLD
    SWIM --closest approach reached but outside the position tolerance--> ALIGN (re-align)
    ORIENT/HOLD --pushed off the goal (reacquire_factor x tolerance)--> ALIGN
    HOLD --approach off by reacquire_factor x tolerance (with the estimator instead: the
          mean of the frames taken in HOLD off by the tolerance plus hold_exit_sigmas x its
          std)--> ORIENT
    any --bad input / fault()--> FAULT --next valid update--> ALIGN (goal) or IDLE

- ALIGN and ORIENT are pure rotations (rates sum to zero) under the selected law; with the
  estimator ALIGN's rates are weighted by the estimated helix efficiencies, so that the
  actual helices' net thrust is zero (``in_place_rates``).
- SWIM in ``paper`` mode: all three helices at the same rate, a straight swim. In ``steer``
  mode: ``w_i = w_swim + steer_gain * E_i`` toward the goal, which keeps ``sum(w) = 3 w_swim``
  (the correction has zero sum), so the forward speed is unchanged by the steering; the
  correction is scaled down first if it would exceed the rate limit.
- The swim rate is ``min(omega_max_hz, swim_gain_hz_per_m * along)`` with ``along`` the
  distance to the goal along the approach vector: full speed until the last fraction of a
  millimetre, then a first-order stop, so a 100 Hz loop does not step over a micrometre
  tolerance.

Frames and units: positions in metres (world), orientation as a world-from-body quaternion
``[x, y, z, w]``, angles in radians, rates in Hz, time in seconds.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from helix_control.estimator import EstimatorParams, PoseEstimator
from helix_control.fuzzy import IMPLICATIONS, PAPER_KP_RANGE, FuzzySpec, GainSurface
from helix_control.geometry import heading_error_unchecked, helix_errors_unchecked
from helix_control.laws import (
    FuzzyPILaw,
    PILaw,
    PLaw,
    SwitchedLaw,
    bias_cancelling_rates,
    in_place_rates,
    saturate_about,
)
from helix_core.kinematics import PlantParams
from helix_core.parameters import ParamSpec, by_name, check_fields, parse_overrides
from helix_core.rotations import quat_to_axes, quat_x_axis_floats
from helix_core.validation import finite_vector

LAWS = ("p", "pi", "fuzzy_pi", "proposed")
MODES = ("paper", "steer")
ESTIMATORS = ("kalman", "none")
FUZZY_INTEGRAL_RESETS = ("first_crossing", "none")
#: Bound of each term of SWIM's steering integral (helix-error units; x steer_gain = 5 Hz
#: with the defaults, over 4x the 1.1 Hz on helix 1 of the zero-sum rates (eq 22) that
#: cancel the robustness map's 0.05 rad/s pitch disturbance at thrust efficiency 0.8).
_STEER_INTEGRAL_LIMIT = 0.05


#: Below this :attr:`~helix_control.estimator.PoseEstimator.innovation_noise_ratio` the
#: frames agree with the prediction to within a tenth of the assumed noise: HOLD then does not
#: wait for ``hold_settle_factor`` (a bias estimate driven by such innovations has nothing to
#: wander with).
_QUIET_INNOVATION_RATIO = 0.1


class Stage(enum.IntEnum):
    """Mission stage; same values as the ``helix_msgs/ControllerState`` constants."""

    IDLE = 0
    ALIGN = 1
    SWIM = 2
    ORIENT = 3
    HOLD = 4
    FAULT = 5


# The stages as module constants for the per-pose path: on Python 3.11 an enum member lookup
# (``Stage.HOLD``) costs about 0.5 us and ``len(Stage)`` 1 us; a pose made a dozen of them.
_IDLE, _ALIGN, _SWIM, _ORIENT, _HOLD, _FAULT = Stage
_STAGE_COUNT = len(Stage)


@dataclass(frozen=True)
class Goal:
    """A 5-DOF goal: a position and an approach vector (world frame).

    Attributes
    ----------
    position_m : array_like, shape (3,)
        Target position of the body centre [m].
    approach : array_like, shape (3,)
        Desired approach vector (body +X at the end); any non-zero length, normalised here.
    position_tolerance_m : float
        [m]; 0 = the mission default (``MissionParams.position_tolerance_m``).
    angle_tolerance_rad : float
        [rad]; 0 = the mission default.
    """

    position_m: np.ndarray
    approach: np.ndarray
    position_tolerance_m: float = 0.0
    angle_tolerance_rad: float = 0.0

    def __post_init__(self) -> None:
        position = finite_vector("position_m", self.position_m)
        approach = finite_vector("approach", self.approach)
        norm = float(np.linalg.norm(approach))
        if norm < 1e-12:
            raise ValueError("approach must be non-zero")
        approach = approach / norm
        position.setflags(write=False)
        approach.setflags(write=False)
        object.__setattr__(self, "position_m", position)
        object.__setattr__(self, "approach", approach)
        for name in ("position_tolerance_m", "angle_tolerance_rad"):
            value = getattr(self, name)
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not math.isfinite(value)
                or value < 0
            ):
                raise ValueError(f"{name} must be finite and >= 0 (0 = default), got {value!r}")
            object.__setattr__(self, name, float(value))


@dataclass(frozen=True)
class MissionParams:
    """Everything the mission and its laws can be tuned by; validated on construction.

    See :data:`MISSION_PARAMETERS` for units and descriptions and ``docs/control.md`` for how
    the defaults were chosen.
    """

    law: str = "proposed"
    mode: str = "steer"
    omega_max_hz: float = 50.0
    position_tolerance_m: float = 5e-6
    angle_tolerance_rad: float = math.radians(0.05)
    align_threshold_rad: float = math.radians(10.0)
    realign_angle_rad: float = math.radians(60.0)
    reacquire_factor: float = 2.0
    p_gain: float = 50.0
    coarse_p_gain: float = 500.0
    steer_gain: float = 100.0
    swim_gain_hz_per_m: float = 5.0e5
    pi_kp: float = 100.0
    pi_ki: float = 100.0
    fuzzy_kp_scale: float = 24.0
    fuzzy_ki_scale: float = 1000.0
    fuzzy_implication: str = "product"
    fuzzy_error_max: float = math.sin(math.radians(0.2))
    fuzzy_error_rate_max_per_s: float = 5.0 * math.sin(math.radians(0.2))
    derivative_filter_time_s: float = 0.05
    antiwindup_time_s: float = 0.1
    switch_angle_rad: float = math.radians(6.0)
    switch_hysteresis_rad: float = math.radians(0.5)
    estimator: str = "kalman"
    hold_gain_hz_per_m: float = 5.0e5
    hold_confidence_sigmas: float = 0.4
    hold_confirm_frames: int = 3
    hold_settle_factor: float = 1.2
    hold_exit_sigmas: float = 0.55
    hold_exit_frames: int = 10
    hold_average_frames: int = 90
    fuzzy_integral_reset: str = "first_crossing"
    steer_integral_time_s: float = 1.0
    steer_integral_gate_rad: float = 0.03
    bias_feedforward: float = 1.0
    hold_bias_sigmas: float = 4.0
    schedule_sample_product: float = 1.0
    schedule_latency_product: float = 0.5
    schedule_gap_periods: float = 2.0
    estimator_position_noise_m: float = 2.0e-6
    estimator_angle_noise_rad: float = 2.0e-3
    estimator_model_uncertainty: float = 0.03
    estimator_latency_s: float = 0.0
    estimator_pose_rate_hz: float = 0.0

    def __post_init__(self) -> None:
        check_fields(self, MISSION_PARAMETERS)
        if self.switch_angle_rad + self.switch_hysteresis_rad >= math.pi / 2:
            raise ValueError("switch_angle_rad + switch_hysteresis_rad must be below 90 degrees")
        if 0.0 < self.hold_settle_factor < 1.0:
            raise ValueError(
                "hold_settle_factor must be 0 (off) or at least 1: the bias std never falls "
                "below its value with still helices"
            )
        if self.realign_angle_rad <= self.align_threshold_rad:
            raise ValueError(
                "realign_angle_rad must exceed align_threshold_rad, or SWIM and "
                "ALIGN would hand over to each other at once"
            )

    @property
    def estimator_params(self) -> EstimatorParams:
        """The estimator these parameters select (``estimator != "none"``)."""
        return EstimatorParams(
            position_noise_m=self.estimator_position_noise_m,
            angle_noise_rad=self.estimator_angle_noise_rad,
            model_uncertainty=self.estimator_model_uncertainty,
            latency_s=self.estimator_latency_s,
            pose_rate_hz=self.estimator_pose_rate_hz,
        )

    @property
    def fuzzy_spec(self) -> FuzzySpec:
        """The fuzzy system these parameters select (paper output ranges, unscaled)."""
        return FuzzySpec(
            error_max=self.fuzzy_error_max,
            error_rate_max_per_s=self.fuzzy_error_rate_max_per_s,
            implication=self.fuzzy_implication,
        )


def _spec(
    name, unit, description, bounds=None, choices=(), low_inclusive=False, integer=False
) -> ParamSpec:
    """The spec of :class:`MissionParams` field ``name``: a float (an int if ``integer``) in
    ``(low, high]`` (``[low, high]`` if ``low_inclusive``) with ``(low, high) = bounds``, or a
    string in ``choices``."""
    default = MissionParams.__dataclass_fields__[name].default
    if choices:
        return ParamSpec(name, "str", default, description, unit, choices=tuple(choices))
    low, high = bounds
    return ParamSpec(
        name,
        "int" if integer else "float",
        default,
        description,
        unit,
        low=low,
        high=high,
        low_exclusive=not low_inclusive,
    )


_HALF_PI = math.pi / 2
#: Name, type, unit, default, description (and bounds) of every :class:`MissionParams` field.
MISSION_PARAMETERS: tuple[ParamSpec, ...] = (
    _spec(
        "law",
        "",
        "orientation law: p, pi, fuzzy_pi or proposed (P above the switch angle, fuzzy-PI inside)",
        choices=LAWS,
    ),
    _spec(
        "mode",
        "",
        "paper: straight swim once aligned; steer: heading correction while swimming",
        choices=MODES,
    ),
    _spec("omega_max_hz", "Hz", "limit of each commanded helix rate", bounds=(0.0, 1000.0)),
    _spec("position_tolerance_m", "m", "default position tolerance of a goal", bounds=(0.0, 0.001)),
    _spec(
        "angle_tolerance_rad",
        "rad",
        "default approach-vector tolerance of a goal",
        bounds=(0.0, _HALF_PI),
    ),
    _spec(
        "align_threshold_rad",
        "rad",
        "ALIGN -> SWIM once the heading error to the goal "
        "is within this ('almost aligned'); at most 60 degrees",
        bounds=(0.0, math.pi / 3),
    ),
    _spec(
        "realign_angle_rad",
        "rad",
        "steer mode: SWIM -> ALIGN if the heading error exceeds this",
        bounds=(0.0, math.pi),
    ),
    _spec(
        "reacquire_factor",
        "",
        "HOLD/ORIENT leave when an error exceeds this many tolerances (hysteresis)",
        bounds=(1.0, 100.0),
        low_inclusive=True,
    ),
    _spec("p_gain", "Hz", "gain of the P law (rate per unit helix error)", bounds=(0.0, 10000.0)),
    _spec(
        "coarse_p_gain",
        "Hz",
        "gain of the proposed law's P stage above the switch angle",
        bounds=(0.0, 100000.0),
    ),
    _spec(
        "steer_gain",
        "Hz",
        "steer mode: heading correction per unit helix error while swimming",
        bounds=(0.0, 10000.0),
    ),
    _spec(
        "swim_gain_hz_per_m",
        "Hz/m",
        "swim rate per metre of distance to go along the approach vector (capped at omega_max_hz)",
        bounds=(0.0, 1e9),
    ),
    _spec("pi_kp", "Hz", "proportional gain of the fixed PI law", bounds=(0.0, 10000.0)),
    _spec("pi_ki", "Hz/s", "integral gain of the fixed PI law", bounds=(0.0, 100000.0)),
    _spec(
        "fuzzy_kp_scale",
        "",
        "factor on the fuzzy Kp output (1 = the paper's [0, 25])",
        bounds=(0.0, 10000.0),
    ),
    _spec(
        "fuzzy_ki_scale",
        "",
        "factor on the fuzzy Ki output (1 = the paper's [-1, 1])",
        bounds=(0.0, 1000000.0),
    ),
    _spec(
        "fuzzy_implication",
        "",
        "fuzzy implication: product (the paper) or min",
        choices=IMPLICATIONS,
    ),
    _spec("fuzzy_error_max", "", "|E| universe is [0, this]", bounds=(0.0, 1.0)),
    _spec(
        "fuzzy_error_rate_max_per_s",
        "1/s",
        "d|E|/dt universe is [-this, this]",
        bounds=(0.0, 100.0),
    ),
    _spec(
        "derivative_filter_time_s", "s", "time constant of the d|E|/dt filter", bounds=(0.0, 10.0)
    ),
    _spec(
        "antiwindup_time_s",
        "s",
        "back-calculation tracking time of the PI integrals",
        bounds=(0.0, 100.0),
    ),
    _spec(
        "switch_angle_rad",
        "rad",
        "proposed law: fuzzy-PI below this heading error, P above",
        bounds=(0.0, _HALF_PI),
    ),
    _spec(
        "switch_hysteresis_rad",
        "rad",
        "proposed law: back to P only above switch angle + this",
        bounds=(0.0, _HALF_PI),
        low_inclusive=True,
    ),
    _spec(
        "estimator",
        "",
        "pose estimator in front of the laws: kalman (latency compensation and filtering with "
        "the nominal model) or none (use each pose as it comes)",
        choices=ESTIMATORS,
    ),
    _spec(
        "hold_gain_hz_per_m",
        "Hz/m",
        "with the estimator: ORIENT holds the position along body +X with this common rate "
        "per metre (0 = off; a weak helix makes a pure rotation swim)",
        bounds=(0.0, 1.0e8),
        low_inclusive=True,
    ),
    _spec(
        "hold_confidence_sigmas",
        "",
        "with the estimator: HOLD once the filtered approach error plus this many std of its "
        "estimate is within the tolerance",
        bounds=(0.0, 10.0),
        low_inclusive=True,
    ),
    _spec(
        "hold_confirm_frames",
        "",
        "with the estimator: HOLD once that check has passed on this many frames in a row "
        "(one frame's noise must not open the door)",
        bounds=(1, 1000),
        low_inclusive=True,
        integer=True,
    ),
    _spec(
        "hold_settle_factor",
        "",
        "with the estimator: HOLD also waits until the estimated body-rate bias is known to "
        "within this factor of its std with still helices (the last turn's model error "
        "forgotten; 0 = off, else >= 1), unless the recent frames agreed with the prediction "
        "to within a tenth of the assumed angle noise",
        bounds=(0.0, 100.0),
        low_inclusive=True,
    ),
    _spec(
        "hold_exit_sigmas",
        "",
        "with the estimator: HOLD is left for ORIENT once the approach of the mean of the "
        "frames taken in HOLD (the robot is still there), less this many std of that mean, "
        "is beyond the tolerance",
        bounds=(0.0, 10.0),
        low_inclusive=True,
    ),
    _spec(
        "hold_exit_frames",
        "",
        "with the estimator: that check waits for this many frames taken in HOLD (a few "
        "frames' noise must not close the door)",
        bounds=(1, 1000),
        low_inclusive=True,
        integer=True,
    ),
    _spec(
        "hold_average_frames",
        "",
        "with the estimator: that mean weighs each of the first this many frames equally, "
        "then forgets with this time constant in frames (a drift late in a long HOLD is seen "
        "within about as many frames)",
        bounds=(1, 100000),
        low_inclusive=True,
        integer=True,
    ),
    _spec(
        "fuzzy_integral_reset",
        "",
        "with the estimator: first_crossing zeroes each fuzzy-PI integral when its error first "
        "changes sign (the overshoot of the turn), none keeps it",
        choices=FUZZY_INTEGRAL_RESETS,
    ),
    _spec(
        "steer_integral_time_s",
        "s",
        "with the estimator, steer mode: SWIM also steers on the helix errors integrated over "
        "this time, so a steady turn (a disturbance, a weak helix) does not hold the heading "
        "off the goal (0 = off)",
        bounds=(0.0, 100.0),
        low_inclusive=True,
    ),
    _spec(
        "steer_integral_gate_rad",
        "rad",
        "with the estimator: the SWIM integral takes in only while the heading error is "
        "within this (not the turn ALIGN hands over)",
        bounds=(0.0, _HALF_PI),
    ),
    _spec(
        "bias_feedforward",
        "",
        "with the estimator: ORIENT adds the helix rates that cancel this fraction of the "
        "estimated body-rate bias about body y and z, and so does HOLD (hold_bias_sigmas) "
        "(0 = off)",
        bounds=(0.0, 1.0),
        low_inclusive=True,
    ),
    _spec(
        "hold_bias_sigmas",
        "",
        "with the estimator: HOLD turns the helices to cancel bias_feedforward of the "
        "estimated body-rate bias about body y and z (a steady turn: a disturbance) while its "
        "size there exceeds this many std of its estimate; below, HOLD's rates are zero",
        bounds=(0.0, 100.0),
        low_inclusive=True,
    ),
    _spec(
        "schedule_sample_product",
        "",
        "with the estimator: gains are scaled so that the fastest loop rate x the pose period "
        "stays within this (2 = the stability bound of the sampled loop; docs/control.md)",
        bounds=(0.0, 2.0),
    ),
    _spec(
        "schedule_latency_product",
        "",
        "with the estimator: ... and loop rate x prediction error x latency within this",
        bounds=(0.0, 10.0),
    ),
    _spec(
        "schedule_gap_periods",
        "",
        "with the estimator: SWIM's stop (swim_gain_hz_per_m) keeps its loop rate x this many "
        "pose periods within schedule_sample_product, so a gap of that length between frames "
        "(a dropped frame, frames bunched by latency jitter) does not carry the robot past "
        "the goal into a re-alignment",
        bounds=(1.0, 10.0),
        low_inclusive=True,
    ),
    _spec(
        "estimator_position_noise_m",
        "m",
        "estimator: assumed position noise std of the sensor, per axis",
        bounds=(0.0, 1.0),
    ),
    _spec(
        "estimator_angle_noise_rad",
        "rad",
        "estimator: assumed angle noise std of the sensor, per axis",
        bounds=(0.0, 1.0),
    ),
    _spec(
        "estimator_model_uncertainty",
        "",
        "estimator: relative model error the estimated helix efficiencies do not explain",
        bounds=(0.0, 10.0),
        low_inclusive=True,
    ),
    _spec(
        "estimator_latency_s",
        "s",
        "estimator: fixed sensor latency (0 = measure it from the pose stamps)",
        bounds=(0.0, 10.0),
        low_inclusive=True,
    ),
    _spec(
        "estimator_pose_rate_hz",
        "Hz",
        "estimator: fixed pose rate (0 = measure it from the pose stamps)",
        bounds=(0.0, 10000.0),
        low_inclusive=True,
    ),
)

_SPECS = by_name(MISSION_PARAMETERS)


def mission_params_from_overrides(
    overrides: Mapping[str, object], base: MissionParams | None = None
) -> MissionParams:
    """``base`` (default: all defaults) with ``overrides`` applied and validated.

    Parameters
    ----------
    overrides : mapping of str to object
        Parameter name -> value, typed or as a string (``"0.05"``, ``"steer"``).

    Raises
    ------
    ValueError
        For an unknown name (the message lists the known ones) or an invalid value.
    """
    params = MissionParams() if base is None else base
    converted: dict = parse_overrides(_SPECS, overrides, "mission parameter")
    return dataclasses.replace(params, **converted)


#: Read-only zeros: the rates and errors of every output without a law.
_ZERO3 = np.zeros(3)
_ZERO3.setflags(write=False)


class MissionOutput(NamedTuple):
    """One step of the mission (a named tuple: immutable, and built on every pose at a
    third of a frozen dataclass's cost). Its arrays are not to be modified.

    Attributes
    ----------
    rates_hz : numpy.ndarray, shape (3,)
        Commanded helix rates [Hz].
    stage : Stage
    law : str
        ``"p"``, ``"pi"``, ``"fuzzy_pi"``, ``"swim"``, ``"bias"`` (HOLD cancelling a steady
        turn) or ``"none"``.
    mode : str
    heading_error_rad : float
        Angle from body +X to the current target direction (goal direction in ALIGN/SWIM,
        approach in ORIENT/HOLD) [rad]; 0 without a goal.
    distance_m : float
        Distance to the goal position [m]; 0 without a goal.
    errors : numpy.ndarray, shape (3,)
        Helix errors toward the current target direction.
    kp, ki : float
        Gains in use [Hz], [Hz/s]; 0 when the law has none.
    fault_reason : str
    latency_s : float
        Estimated sensor latency [s] (0 without the estimator).
    pose_rate_hz : float
        Estimated pose rate [Hz] (0 without the estimator, or before two poses).
    innovation_m, innovation_rad : float
        Size of the estimator's last correction (measured minus predicted) in position [m]
        and orientation [rad]; 0 without the estimator.
    """

    rates_hz: np.ndarray
    stage: Stage
    law: str
    mode: str
    heading_error_rad: float = 0.0
    distance_m: float = 0.0
    errors: np.ndarray = _ZERO3
    kp: float = 0.0
    ki: float = 0.0
    fault_reason: str = ""
    latency_s: float = 0.0
    pose_rate_hz: float = 0.0
    innovation_m: float = 0.0
    innovation_rad: float = 0.0


class _Step(NamedTuple):
    """A stage's step as float tuples, before it becomes a :class:`MissionOutput`: the rates
    can go out before any array is built (see :meth:`Mission.update`)."""

    rates_hz: tuple[float, float, float]
    law: str
    heading_error_rad: float
    distance_m: float
    errors: tuple[float, float, float]
    gains: tuple[float, float]


_IDLE_STEP = _Step((0.0, 0.0, 0.0), "none", 0.0, 0.0, (0.0, 0.0, 0.0), (0.0, 0.0))


def build_law(params: MissionParams):
    """The orientation law ``params.law`` selects, with ``params``' gains."""
    omega = params.omega_max_hz
    if params.law == "p":
        return PLaw(params.p_gain, omega)
    if params.law == "pi":
        return PILaw(params.pi_kp, params.pi_ki, omega, params.antiwindup_time_s)
    spec = params.fuzzy_spec
    fuzzy = FuzzyPILaw(
        spec,
        params.fuzzy_kp_scale,
        params.fuzzy_ki_scale,
        omega,
        params.derivative_filter_time_s,
        params.antiwindup_time_s,
        GainSurface(spec),
        reset_at_first_crossing=(
            params.estimator != "none" and params.fuzzy_integral_reset == "first_crossing"
        ),
    )
    if params.law == "fuzzy_pi":
        return fuzzy
    return SwitchedLaw(
        PLaw(params.coarse_p_gain, omega),
        fuzzy,
        params.switch_angle_rad,
        params.switch_hysteresis_rad,
    )


def loop_rate_per_s(params: MissionParams, plant: PlantParams) -> float:
    """The fastest small-error loop rate of ``params``' gains [1/s] (docs/control.md).

    Rotation: a pitch error ``theta`` under ``w_i = K E_i`` turns at ``3 C3 K theta``; the
    largest ``K`` is the coarse P gain or the fuzzy-PI's top ``Kp`` (paper range x scale).
    Translation: the swim and hold laws close ``3 C1 K_s`` on the distance along +X.
    """
    rotation_gain = max(
        params.coarse_p_gain,
        params.p_gain,
        params.pi_kp,
        PAPER_KP_RANGE[1] * params.fuzzy_kp_scale,
    )
    translation_gain = max(params.swim_gain_hz_per_m, params.hold_gain_hz_per_m)
    return max(3.0 * plant.c3 * rotation_gain, 3.0 * plant.c1_m_per_s_per_hz * translation_gain)


def gain_scale(
    params: MissionParams,
    plant: PlantParams,
    pose_rate_hz: float,
    latency_s: float,
    prediction_error: float,
    loop_rate: float | None = None,
) -> float:
    """The factor in (0, 1] on every loop gain for a pose rate and latency (docs/control.md).

    With ``lambda`` the loop rate of :func:`loop_rate_per_s`, the scaled loop keeps
    ``g lambda / pose_rate_hz <= schedule_sample_product`` (sampled integrator: stable below
    2, dead-beat at 1) and ``g lambda prediction_error latency_s <= schedule_latency_product``
    (the part of the latency the prediction gets wrong acts as a delay; small-gain bound).
    An unknown rate (0) counts as fast enough. ``loop_rate``: :func:`loop_rate_per_s` of
    ``params`` and ``plant`` when the caller has it already [1/s] (the mission, every pose).
    """
    rate = loop_rate_per_s(params, plant) if loop_rate is None else loop_rate
    scale = 1.0
    if pose_rate_hz > 0.0:
        scale = min(scale, params.schedule_sample_product * pose_rate_hz / rate)
    delay = prediction_error * latency_s
    if delay > 0.0:
        scale = min(scale, params.schedule_latency_product / (rate * delay))
    return scale


def swim_gain_scale(
    params: MissionParams, plant: PlantParams, pose_rate_hz: float, scale: float
) -> float:
    """The factor on SWIM's stop gain ``swim_gain_hz_per_m``: at most ``scale``
    (:func:`gain_scale`) and such that ``g lambda_s schedule_gap_periods / pose_rate_hz <=
    schedule_sample_product`` with ``lambda_s = 3 C1 swim_gain_hz_per_m``: a gap of
    ``schedule_gap_periods`` periods between frames must not carry the robot past the goal,
    where SWIM would hand over to a re-alignment (docs/control.md). An unknown rate (0)
    counts as fast enough."""
    if pose_rate_hz <= 0.0:
        return scale
    swim_rate_per_s = 3.0 * plant.c1_m_per_s_per_hz * params.swim_gain_hz_per_m
    bound = (
        params.schedule_sample_product
        * pose_rate_hz
        / (params.schedule_gap_periods * swim_rate_per_s)
    )
    return min(scale, bound)


def scaled_gains(
    params: MissionParams, scale: float, swim_scale: float | None = None
) -> MissionParams:
    """``params`` with every loop gain times ``scale``, but ``swim_gain_hz_per_m`` times
    ``swim_scale`` (default ``scale``); thresholds and limits unchanged."""
    swim_scale = scale if swim_scale is None else swim_scale
    return dataclasses.replace(
        params,
        p_gain=params.p_gain * scale,
        coarse_p_gain=params.coarse_p_gain * scale,
        steer_gain=params.steer_gain * scale,
        swim_gain_hz_per_m=params.swim_gain_hz_per_m * swim_scale,
        hold_gain_hz_per_m=params.hold_gain_hz_per_m * scale,
        pi_kp=params.pi_kp * scale,
        pi_ki=params.pi_ki * scale,
        fuzzy_kp_scale=params.fuzzy_kp_scale * scale,
        fuzzy_ki_scale=params.fuzzy_ki_scale * scale,
    )


#: The bias cancel and ALIGN's turn in place take an estimated helix efficiency below this
#: (a helix that barely thrusts, a filter gone astray) at this: they then ask at most 5x the
#: nominal rates.
_LEAST_EFFICIENCY = 0.2


def _floored_efficiency(estimator: PoseEstimator) -> tuple[float, float, float]:
    """The estimated helix efficiencies, each at least :data:`_LEAST_EFFICIENCY`."""
    e1, e2, e3 = estimator.efficiency
    return max(e1, _LEAST_EFFICIENCY), max(e2, _LEAST_EFFICIENCY), max(e3, _LEAST_EFFICIENCY)


#: The schedule rebuilds the laws only when its factor moves by more than this (relative).
_SCHEDULE_STEP = 0.05


class Mission:
    """The staged mission controller; feed it poses, get helix rates.

    Parameters
    ----------
    params : MissionParams
    plant : PlantParams, optional
        The nominal model the estimator predicts with (default ``PlantParams()``: the paper's
        C1..C4).
    """

    def __init__(self, params: MissionParams = MissionParams(), plant: PlantParams | None = None):
        if not isinstance(params, MissionParams):
            raise ValueError("params must be a MissionParams")
        self._plant = PlantParams() if plant is None else plant
        self._params = params
        self._loop_params = params
        self._loop_rate_per_s = loop_rate_per_s(params, self._plant)
        self.gain_scale = 1.0
        self.swim_gain_scale = 1.0
        self._law = build_law(params)
        self._estimator = self._build_estimator()
        self.stage = Stage.IDLE
        self.goal: Goal | None = None
        self._last_time_s: float | None = None
        self._last_now_s: float | None = None
        self._estimate_figures = (0.0, 0.0, 0.0, 0.0)
        self._seen_pose: tuple | None = None
        self._steer_integral = (0.0, 0.0, 0.0)
        self._hold_checks_passed = 0
        # HOLD with the estimator: the mean of the measured body +X axes of the frames taken
        # since its rates act (the robot is still there): (x, y, z, frame count).
        self._hold_from_s = math.inf
        self._still_axes = (0.0, 0.0, 0.0, 0)

    def _build_estimator(self) -> PoseEstimator | None:
        if self._params.estimator == "none":
            return None
        return PoseEstimator(self._plant, self._params.estimator_params)

    @property
    def estimator(self) -> PoseEstimator | None:
        """The pose estimator in front of the laws (None with ``estimator=none``)."""
        return self._estimator

    # -- configuration -------------------------------------------------------------------

    @property
    def params(self) -> MissionParams:
        return self._params

    def set_params(self, params: MissionParams) -> None:
        """Use ``params`` from the next update on; goal and stage are kept.

        The law is rebuilt, so integrators and filters restart from zero.
        """
        if not isinstance(params, MissionParams):
            raise ValueError("params must be a MissionParams")
        estimator_changed = (params.estimator, params.estimator_params) != (
            self._params.estimator,
            self._params.estimator_params,
        )
        self._params = params
        self._loop_rate_per_s = loop_rate_per_s(params, self._plant)
        self._loop_params = scaled_gains(params, self.gain_scale, self.swim_gain_scale)
        self._law = build_law(self._loop_params)
        if estimator_changed:
            self._estimator = self._build_estimator()

    def set_goal(self, goal: Goal) -> None:
        """Start (or restart) a mission toward ``goal`` from ALIGN; integrators reset."""
        if not isinstance(goal, Goal):
            raise ValueError("goal must be a Goal")
        self.goal = goal
        self._goal_floats = (tuple(goal.position_m.tolist()), tuple(goal.approach.tolist()))
        self._enter(Stage.ALIGN)

    def cancel(self) -> None:
        """Drop the goal and go IDLE (zero rates)."""
        self.goal = None
        self._enter(Stage.IDLE)
        self._command_zero()

    def _command_zero(self) -> None:
        """Tell the estimator the helices stop (from the last time rates were commanded)."""
        if self._estimator is not None and self._last_now_s is not None:
            self._estimator.command(self._last_now_s, (0.0, 0.0, 0.0))

    def fault(self, reason: str) -> MissionOutput:
        """Go to FAULT with ``reason`` and return the zero-rate output."""
        self._enter(Stage.FAULT)
        self._command_zero()
        return MissionOutput(
            rates_hz=_ZERO3.copy(),
            stage=Stage.FAULT,
            law="none",
            mode=self._params.mode,
            fault_reason=str(reason),
        )

    def _enter(self, stage: Stage) -> None:
        self.stage = stage
        self._law.reset()
        self._steer_integral = (0.0, 0.0, 0.0)
        self._hold_checks_passed = 0
        if stage == _HOLD:
            last = self._last_now_s
            self._hold_from_s = math.inf if last is None else last
            self._still_axes = (0.0, 0.0, 0.0, 0)

    # -- the loop ------------------------------------------------------------------------

    def _tolerances(self) -> tuple[float, float]:
        goal, params = self.goal, self._params
        assert goal is not None  # only called with a goal
        return (
            goal.position_tolerance_m or params.position_tolerance_m,
            goal.angle_tolerance_rad or params.angle_tolerance_rad,
        )

    def update(
        self,
        t_s: float,
        position_m,
        orientation_xyzw,
        now_s: float | None = None,
        on_rates: Callable[[tuple[float, float, float]], None] | None = None,
    ) -> MissionOutput:
        """One control step from a pose measured at ``t_s``.

        Parameters
        ----------
        t_s : float
            Time the pose was true (its stamp) [s]. Without the estimator it must increase
            strictly from call to call; with it, an older or repeated stamp is ignored by the
            estimator (the prediction of the newer state is used).
        position_m : array_like, shape (3,)
            Body centre, world frame [m].
        orientation_xyzw : array_like, shape (4,)
            World-from-body quaternion (normalised here).
        now_s : float, optional
            Time the rates returned will act from [s], on the clock of ``t_s`` (the
            controller's clock at receipt); must not decrease. The estimator predicts the pose
            to it. Default: ``t_s + estimator_latency_s``.
        on_rates : callable, optional
            Called with the rates [Hz] (three floats) as soon as they are known, before the
            output is built and the estimator told: a node publishes them from there, so
            the rest of the step is off the pose-to-rates path. Not called for a FAULT
            output (its rates are zero). What it raises propagates, the rates commanded.

        Returns
        -------
        MissionOutput
            Bad input (non-finite, wrong shape, zero quaternion, time not increasing) gives a
            FAULT output with the reason and zero rates; this method never raises for data.
        """
        try:
            t = float(t_s)
        except (TypeError, ValueError):
            return self.fault(f"time stamp is not a number: {t_s!r}")
        if not math.isfinite(t):
            return self.fault(f"time stamp is not finite: {t!r}")
        try:
            px, py, pz = map(float, position_m)
            qx, qy, qz, qw = map(float, orientation_xyzw)
        except (TypeError, ValueError):
            return self.fault(
                "position must be 3 numbers and orientation 4 numbers, got "
                f"{position_m!r}, {orientation_xyzw!r}"
            )
        if not all(map(math.isfinite, (px, py, pz))):
            return self.fault(f"position is not finite: {[px, py, pz]}")
        if not all(map(math.isfinite, (qx, qy, qz, qw))):
            return self.fault(f"orientation is not finite: {[qx, qy, qz, qw]}")
        norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
        if norm < 1e-9:
            return self.fault("orientation quaternion has zero norm")
        estimator = self._estimator
        if estimator is None:
            last = self._last_time_s
            self._last_time_s = t
            if last is not None and t <= last:
                return self.fault(f"time stamp not increasing: {t!r} after {last!r}")
            dt_s = 0.0 if last is None else t - last
        else:
            now = t + self._params.estimator_latency_s if now_s is None else float(now_s)
            if not math.isfinite(now) or now < t:
                return self.fault(f"time now {now!r} is not finite or before the stamp {t!r}")
            last = self._last_now_s
            if last is not None and now < last:
                return self.fault(f"time now not increasing: {now!r} after {last!r}")
            self._last_now_s = now
            dt_s = 0.0 if last is None else now - last
            inverse = 1.0 / norm
            measured = (qx * inverse, qy * inverse, qz * inverse, qw * inverse)
            estimate = estimator.update(t, (px, py, pz), measured, now)
            if self.stage == _HOLD and estimate.accepted and t >= self._hold_from_s:
                self._add_still_axis(quat_x_axis_floats(measured))
            (px, py, pz), (qx, qy, qz, qw) = estimate.position_m, estimate.orientation_xyzw
            norm = 1.0
            self._seen_pose = (
                estimate.stamp_position_m,
                estimate.stamp_orientation_xyzw,
                estimate.angle_std_rad,
            )
            self._schedule(estimate.pose_rate_hz, estimate.latency_s)
            self._estimate_figures = (
                estimate.latency_s,
                estimate.pose_rate_hz,
                estimate.innovation_m,
                estimate.innovation_rad,
            )
        step = self._stage_output(dt_s, (px, py, pz), (qx, qy, qz, qw), norm)
        if isinstance(step, MissionOutput):  # the stage machine's own FAULT
            return step
        try:
            if on_rates is not None:
                on_rates(step.rates_hz)
        finally:  # the rates are commanded even if the callback raises
            if estimator is not None:
                estimator.command(now, step.rates_hz)
        return self._output(step)

    def _stage_output(
        self, dt_s: float, position: tuple, quaternion: tuple, norm: float
    ) -> _Step | MissionOutput:
        """The stage machine's step for a checked pose (``quaternion / norm`` is unit)."""
        px, py, pz = position
        qx, qy, qz, qw = quaternion
        if self.stage == _FAULT:
            self._enter(_ALIGN if self.goal is not None else _IDLE)
        if self.goal is None:
            self.stage = _IDLE
        if self.stage == _IDLE:
            return _IDLE_STEP
        axes = quat_to_axes((qx / norm, qy / norm, qz / norm, qw / norm))
        return self._step(dt_s, (px, py, pz), axes)

    def _schedule(self, pose_rate_hz: float, latency_s: float) -> None:
        """Scale the loop gains to the measured pose rate and latency (:func:`gain_scale`,
        :func:`swim_gain_scale`); the laws are rebuilt (integrators restart) only on a change
        beyond 5 %, and the swim gain (not part of a law) follows its factor alike."""
        estimator = self._estimator
        if estimator is None:
            return
        scale = gain_scale(
            self._params,
            self._plant,
            pose_rate_hz,
            latency_s,
            estimator.prediction_error,
            self._loop_rate_per_s,
        )
        rebuild = abs(scale - self.gain_scale) > _SCHEDULE_STEP * self.gain_scale
        if rebuild:
            self.gain_scale = scale
        swim_scale = swim_gain_scale(self._params, self._plant, pose_rate_hz, self.gain_scale)
        retune = abs(swim_scale - self.swim_gain_scale) > _SCHEDULE_STEP * self.swim_gain_scale
        if retune:
            self.swim_gain_scale = swim_scale
        if rebuild or retune:
            self._loop_params = scaled_gains(self._params, self.gain_scale, self.swim_gain_scale)
        if rebuild:
            self._law = build_law(self._loop_params)

    @property
    def filtered_pose(self) -> tuple | None:
        """With the estimator: the filtered pose at the newest stamp, ``(position_m,
        orientation_xyzw, angle_std_rad)`` (float tuples; the std per body axis [rad]), which
        the HOLD check uses; None without the estimator or before the first pose."""
        return self._seen_pose

    def _approach_seen_within(self, angle_tolerance_rad: float) -> bool:
        """With the estimator: was the approach within ``angle_tolerance_rad`` already at the
        newest stamp, by the filtered (not predicted) pose, with ``hold_confidence_sigmas``
        of its uncertainty to spare? HOLD is only declared when the sensor has seen it too:
        the prediction over the latency carries the model's error, the filtered pose does
        not, and noise must not open the door. Nor before the filter has forgotten the last
        turn (``hold_settle_factor``): until then its bias estimate wanders with the frames'
        noise, and so does the pose it predicts; behind frames that agree with the prediction
        to within :data:`_QUIET_INNOVATION_RATIO` of the assumed noise it has nothing to
        wander with, and HOLD does not wait."""
        seen = self._seen_pose
        if seen is None:
            return True
        estimator, factor = self._estimator, self._params.hold_settle_factor
        if (
            factor > 0.0
            and estimator is not None
            and estimator.bias_settle_ratio > factor
            and estimator.innovation_noise_ratio >= _QUIET_INNOVATION_RATIO
        ):
            return False
        error_rad = heading_error_unchecked(quat_x_axis_floats(seen[1]), self._goal_floats[1])
        # The heading error has two axes' worth of estimation error.
        margin = self._params.hold_confidence_sigmas * math.sqrt(2.0) * seen[2]
        return error_rad + margin <= angle_tolerance_rad

    def _add_still_axis(self, x_axis: tuple) -> None:
        """Take one frame's body +X into HOLD's mean: the plain mean of the first
        ``hold_average_frames`` frames, then an exponential one of that time constant."""
        mx, my, mz, count = self._still_axes
        count += 1
        weight = 1.0 / min(count, self._params.hold_average_frames)
        self._still_axes = (
            mx + weight * (x_axis[0] - mx),
            my + weight * (x_axis[1] - my),
            mz + weight * (x_axis[2] - mz),
            count,
        )

    def _still_approach_beyond(self, angle_tolerance_rad: float) -> bool:
        """With the estimator, in HOLD: is the approach beyond ``angle_tolerance_rad`` by the
        mean of the measured body +X axes of the frames taken since HOLD's rates act
        (:meth:`_add_still_axis`), with ``hold_exit_sigmas`` of that mean's std
        (``estimator_angle_noise_rad / sqrt N`` per axis, N at most ``hold_average_frames``)
        to spare? The robot is still in HOLD, so the mean converges on where it points: an
        entry on a frame whose filter error happened to point inside is caught as the frames
        add up, and the filter's own wander (which a still robot does not have) does not end
        HOLD. A drift in HOLD (a disturbance, a push) shows in the mean with a lag of about
        half its duration, at most about ``hold_average_frames``. False before
        ``hold_exit_frames`` such frames."""
        params = self._params
        mx, my, mz, count = self._still_axes
        norm = math.sqrt(mx * mx + my * my + mz * mz)
        if count < params.hold_exit_frames or norm == 0.0:
            return False
        inverse = 1.0 / norm
        error_rad = heading_error_unchecked(
            (mx * inverse, my * inverse, mz * inverse), self._goal_floats[1]
        )
        std_rad = params.estimator_angle_noise_rad / math.sqrt(
            min(count, params.hold_average_frames)
        )
        margin = params.hold_exit_sigmas * math.sqrt(2.0) * std_rad
        return error_rad - margin > angle_tolerance_rad

    def _bias_significant(self, estimator: PoseEstimator) -> bool:
        """Is the estimated body-rate bias about body y and z beyond ``hold_bias_sigmas`` of
        its std (a steady turn worth cancelling in HOLD, not the filter's noise)?"""
        params = self._params
        if params.bias_feedforward <= 0.0:
            return False
        _, bias_y, bias_z = estimator.omega_bias_radps
        threshold = params.hold_bias_sigmas * estimator.omega_bias_std_radps
        return bias_y * bias_y + bias_z * bias_z > threshold * threshold

    def _turning_in_place(self, rates, delta: tuple, x_axis: tuple, estimator: PoseEstimator):
        """``rates`` (summing to zero) with the position held along body +X and the estimated
        body-rate bias cancelled (``hold_gain_hz_per_m``, ``bias_feedforward``; 0 = off).
        A weak helix makes a "pure" rotation swim: the common rate cancels it, and the
        zero-sum rates are scaled down only if the limit needs it. The settle must not wait
        for a law's integral to learn a steady turn that the estimator has already measured.
        The cancel is divided by the estimated helix efficiencies (each taken at least
        :data:`_LEAST_EFFICIENCY`), so that the actual helices make it."""
        params = self._loop_params
        if params.hold_gain_hz_per_m > 0.0:
            along = delta[0] * x_axis[0] + delta[1] * x_axis[1] + delta[2] * x_axis[2]
            rates = saturate_about(params.hold_gain_hz_per_m * along, rates, params.omega_max_hz)
        if params.bias_feedforward > 0.0:
            rates = bias_cancelling_rates(
                rates,
                estimator.omega_bias_radps,
                self._plant,
                params.bias_feedforward,
                params.omega_max_hz,
                _floored_efficiency(estimator),
            )
        return rates

    def _steer_with_integral(
        self, errors: tuple, heading_rad: float, dt_s: float, params: MissionParams
    ) -> tuple:
        """SWIM's helix errors plus their integral over ``steer_integral_time_s``, which
        takes in only while the heading is within ``steer_integral_gate_rad`` (each term
        within +-:data:`_STEER_INTEGRAL_LIMIT`)."""
        integral = self._steer_integral
        if heading_rad < params.steer_integral_gate_rad:
            weight = dt_s / params.steer_integral_time_s
            limit = _STEER_INTEGRAL_LIMIT
            integral = tuple(
                min(limit, max(-limit, i + weight * e)) for i, e in zip(integral, errors)
            )
            self._steer_integral = integral
        return tuple(e + i for e, i in zip(errors, integral))

    def _step(self, dt_s: float, position: tuple, axes: tuple) -> _Step | MissionOutput:
        """One step toward the goal; ``position`` [m] and the body ``axes`` (world
        coordinates, see ``quat_to_axes``) as float tuples: plain floats throughout, array
        calls cost more than this arithmetic on every pose."""
        params = self._loop_params
        estimator = self._estimator
        position_tolerance_m, angle_tolerance_rad = self._tolerances()
        (gx, gy, gz), approach = self._goal_floats
        delta = (gx - position[0], gy - position[1], gz - position[2])
        distance = math.sqrt(delta[0] * delta[0] + delta[1] * delta[1] + delta[2] * delta[2])
        x_axis = axes[0]
        approach_error = heading_error_unchecked(x_axis, approach)
        for _ in range(_STAGE_COUNT):
            stage = self.stage
            if (
                stage in (_ORIENT, _HOLD)
                and distance > params.reacquire_factor * position_tolerance_m
            ):
                self._enter(_ALIGN)
                continue
            if stage == _HOLD:
                if (
                    self._still_approach_beyond(angle_tolerance_rad)
                    if estimator is not None
                    else approach_error > params.reacquire_factor * angle_tolerance_rad
                ):
                    self._enter(_ORIENT)
                    continue
                if estimator is not None and self._bias_significant(estimator):
                    # Stay still against a steady turn (a disturbance), as HOLD's mean of
                    # frames assumes.
                    rates = self._turning_in_place((0.0, 0.0, 0.0), delta, x_axis, estimator)
                    law = "bias"
                else:
                    rates, law = (0.0, 0.0, 0.0), "none"
                return _Step(rates, law, approach_error, distance, (0.0, 0.0, 0.0), (0.0, 0.0))
            if stage == _ORIENT:
                if approach_error <= angle_tolerance_rad and self._approach_seen_within(
                    angle_tolerance_rad
                ):
                    self._hold_checks_passed += 1
                    if estimator is None or self._hold_checks_passed >= params.hold_confirm_frames:
                        self._enter(_HOLD)
                        continue
                else:
                    self._hold_checks_passed = 0
                errors = helix_errors_unchecked(axes, approach)
                rates = self._law.update(errors, dt_s)
                if estimator is not None:
                    rates = self._turning_in_place(rates, delta, x_axis, estimator)
                return _Step(
                    rates, self._law.active, approach_error, distance, errors, self._law.gains
                )
            # ALIGN or SWIM: the target direction is the goal position.
            if distance <= position_tolerance_m:
                self._enter(_ORIENT)
                continue
            direction = tuple(c / distance for c in delta)
            errors = helix_errors_unchecked(axes, direction)
            heading = heading_error_unchecked(x_axis, direction)
            if stage == _ALIGN:
                if heading <= params.align_threshold_rad:
                    self._enter(_SWIM)
                    continue
                rates = self._law.update(errors, dt_s)
                if estimator is not None:
                    efficiency = _floored_efficiency(estimator)
                    rates = in_place_rates(rates, efficiency, params.omega_max_hz)
                return _Step(rates, self._law.active, heading, distance, errors, self._law.gains)
            # SWIM
            along = delta[0] * x_axis[0] + delta[1] * x_axis[1] + delta[2] * x_axis[2]
            if along <= 0.25 * position_tolerance_m or (
                params.mode == "steer" and heading > params.realign_angle_rad
            ):
                self._enter(_ALIGN)
                continue
            swim_hz = min(params.omega_max_hz, params.swim_gain_hz_per_m * along)
            if params.mode == "steer":
                # Leave headroom for the correction: the helix that must spin fastest sets
                # the common rate, so steering costs speed only while the heading is off.
                steering = errors
                if estimator is not None and params.steer_integral_time_s > 0.0:
                    steering = self._steer_with_integral(errors, heading, dt_s, params)
                correction = tuple(params.steer_gain * e for e in steering)
                swim_hz = max(0.0, min(swim_hz, params.omega_max_hz - max(correction)))
                rates = saturate_about(swim_hz, correction, params.omega_max_hz)
                gains = (params.steer_gain, 0.0)
            else:
                rates = (swim_hz, swim_hz, swim_hz)
                gains = (0.0, 0.0)
            return _Step(rates, "swim", heading, distance, errors, gains)
        return self.fault("mission stage machine did not settle")  # pragma: no cover

    def _output(self, step: _Step) -> MissionOutput:
        """The public output of ``step`` (its arrays fresh)."""
        return MissionOutput(
            rates_hz=np.array(step.rates_hz, dtype=float),
            stage=self.stage,
            law=step.law,
            mode=self._params.mode,
            heading_error_rad=float(step.heading_error_rad),
            distance_m=float(step.distance_m),
            errors=np.array(step.errors, dtype=float),
            kp=float(step.gains[0]),
            ki=float(step.gains[1]),
            latency_s=self._estimate_figures[0],
            pose_rate_hz=self._estimate_figures[1],
            innovation_m=self._estimate_figures[2],
            innovation_rad=self._estimate_figures[3],
        )
