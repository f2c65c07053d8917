"""Pose estimator in front of the laws (ROS-free): latency compensation and noise filtering.

The controller sees old, noisy, sometimes missing poses; the laws were designed for the
present, exact pose. :class:`PoseEstimator` closes that gap:

- It takes stamped poses (the stamp is the time the pose was true) and keeps the history of
  the helix rates the controller commanded (:meth:`PoseEstimator.command`: the rates act from
  the given time on).
- Between stamps, and from the newest stamp to the time the next rates act (``now_s``), it
  predicts with the nominal model (C1..C4 of :class:`helix_core.kinematics.PlantParams`)
  through :func:`helix_core.kinematics.rigid_step_floats`, the same exact kinematics as the
  plant, with the estimated helix efficiencies and an estimated constant twist bias (body
  angular velocity, world velocity) that absorbs a constant disturbance or flow.
- A Kalman filter estimates the three helix efficiencies (actual / nominal thrust of each
  helix: strong helices turn the robot 20 % faster than the model says, one weak helix makes
  a pure rotation swim) from the innovation along body +X and about the body axes, whose
  regressors are the columns of eqs 21-24 times each helix's commanded turns; the
  prediction uses them.
- Under steady rates (a swim) an efficiency error turns the robot at a steady rate too, and
  the rate bias takes it in: the innovations cannot tell the two apart. The filter keeps how
  much of an efficiency error its attitude and rate bias hold (3 x 3 sensitivities: a linear
  account of what a joint filter carries in its cross-covariance, at a fraction of its
  cost); the efficiencies learn only from what an innovation shows beyond that, and when
  they change the bias gives back its share. After a swim the bias holds the disturbance,
  not the swim's share of an efficiency error.
- At each stamp it corrects the prediction with the measurement: an error-state Kalman filter
  on SO(3) x R3 with a constant-bias model per axis. The position and the body rotation-vector
  errors each use one 2-state ``(error, bias)`` filter shared by their three axes (the noise
  model is isotropic), so the update costs a few float operations. The prediction's variance
  grows with process noise and with ``model_uncertainty`` times the commanded motion over the
  interval (thrust mismatch): a fast turn trusts the camera, a still robot averages frames.
  The angular-velocity bias's random walk follows the helices too: full while they turn
  (what the efficiencies do not explain of their motion changes with it), a tenth of its
  variance with still helices (then the bias is the disturbance alone), in proportion to
  their activity in between.
- An innovation far beyond what the noise and model explain (a push, a reset of the pose, a
  teleport in a test) restarts the filter at that measurement.
- Frames with a stamp at or before the newest one already used (out of order, repeated) are
  counted and ignored (the newer information is already in); a dropped frame only lengthens
  the prediction; a late frame is predicted over its full latency.
- A correction starts from the last prediction's state at its last command start before the
  new stamp, where the prediction got to with the same state and commands: the same
  segments, so the same floats, with fewer steps when the latency exceeds the frame period.
- It measures the latency (``now_s - stamp``) and the pose rate (stamps per second) with
  exponential averages; parameters may fix either.
- It measures how the orientation innovations compare with the assumed angle noise
  (:attr:`PoseEstimator.innovation_noise_ratio`): near 0 behind a sensor much better than
  assumed, about 1 with the assumed noise.

Frames: world positions [m], world-from-body quaternions ``[x, y, z, w]``, body-frame angular
velocity [rad/s]; times [s] on the controller's clock.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import NamedTuple

from helix_core.kinematics import PlantParams, body_twist_floats, rigid_step_floats
from helix_core.rotations import quat_exp_floats, quat_multiply_floats, quat_x_axis_floats

#: Three rows of three floats (a 3 x 3 matrix, row by row).
_Rows3 = tuple[tuple[float, float, float], ...]

#: Weight of each new sample in the latency and pose-rate averages.
_AVERAGE_WEIGHT = 0.1
#: An innovation beyond this many standard deviations restarts the filter at the measurement.
_GATE_SIGMAS = 8.0
#: Weight of each frame in :attr:`PoseEstimator.innovation_noise_ratio` (about 20 frames).
_INNOVATION_RATIO_WEIGHT = 0.05


@dataclass(frozen=True)
class EstimatorParams:
    """Noise model and overrides of :class:`PoseEstimator`; validated by the mission.

    Attributes
    ----------
    position_noise_m : float
        Assumed std of the measured position, per world axis [m] (> 0).
    angle_noise_rad : float
        Assumed std of the measured orientation, per body axis [rad] (> 0).
    model_uncertainty : float
        Relative model error the efficiencies do not explain: the prediction's std grows by
        this times the motion the helices' activity ``sum |w_i| dt`` could cause [-] (>= 0).
    position_process_mps : float
        Position random walk [m/sqrt(s)] (>= 0): what the model does not explain.
    angle_process_radps : float
        Orientation random walk [rad/sqrt(s)] (>= 0).
    bias_process_mps2 : float
        Random walk of the velocity bias [m/s/sqrt(s)] (>= 0).
    bias_process_radps2 : float
        Random walk of the angular-velocity bias while the helices turn [rad/s/sqrt(s)]
        (>= 0): the bias takes in what the estimated efficiencies do not explain of their
        motion, which changes with it.
    still_bias_fraction : float
        Share of that random walk's variance left with still helices [-] (0..1): then the
        bias is the disturbance alone, which changes slowly. In between, the variance grows
        in proportion to the helices' activity ``sum |w_i|``, up to the full one at
        ``bias_full_activity_hz``.
    bias_full_activity_hz : float
        Helix activity ``sum |w_i|`` from which the full random walk applies [Hz] (> 0).
    latency_s : float
        Fixed latency [s] used for the reported figure and when no ``now_s`` is given;
        0 = measure it from the stamps.
    pose_rate_hz : float
        Fixed pose rate [Hz]; 0 = measure it from the stamps.
    efficiency_std : float
        Prior std of each helix efficiency (actual / nominal thrust) [-].
    efficiency_process_per_sqrt_s : float
        Random walk of the efficiencies [1/sqrt(s)].
    """

    position_noise_m: float = 2.0e-6
    angle_noise_rad: float = 2.0e-3
    model_uncertainty: float = 0.03
    position_process_mps: float = 2.0e-7
    angle_process_radps: float = 2.0e-4
    bias_process_mps2: float = 2.0e-7
    bias_process_radps2: float = 2.0e-3
    still_bias_fraction: float = 0.1
    bias_full_activity_hz: float = 10.0
    latency_s: float = 0.0
    pose_rate_hz: float = 0.0
    efficiency_std: float = 0.3
    efficiency_process_per_sqrt_s: float = 0.003


class _AxisFilter:
    """A 2-state ``(error, bias)`` Kalman filter shared by three axes: the covariance only."""

    __slots__ = ("p_ee", "p_eb", "p_bb", "r2", "q_e", "q_b", "bias_variance")

    def __init__(self, noise: float, process: float, bias_process: float, bias_std: float):
        self.r2 = noise * noise
        self.q_e = process * process
        self.q_b = bias_process * bias_process
        self.bias_variance = bias_std * bias_std
        self.restart()

    def restart(self) -> None:
        """Covariance of a state just set from one measurement."""
        self.p_ee, self.p_eb, self.p_bb = self.r2, 0.0, self.bias_variance

    def predict(self, dt_s: float, model_variance: float, bias_share: float = 1.0) -> float:
        """Propagate the covariance over ``dt_s`` (the bias random walk's variance times
        ``bias_share``); the innovation variance per axis."""
        self.p_ee += 2.0 * dt_s * self.p_eb + dt_s * dt_s * self.p_bb
        self.p_ee += self.q_e * dt_s + model_variance
        self.p_eb += dt_s * self.p_bb
        self.p_bb += self.q_b * dt_s * bias_share
        return self.p_ee + self.r2

    def update(self) -> tuple[float, float]:
        """Measurement update after :meth:`predict`; the gains ``(K_error, K_bias)``."""
        s = self.p_ee + self.r2
        k_e, k_b = self.p_ee / s, self.p_eb / s
        self.p_bb -= k_b * self.p_eb
        self.p_ee *= 1.0 - k_e
        self.p_eb *= 1.0 - k_e
        return k_e, k_b


class _EfficiencyFilter:
    """Kalman filter of the three helix efficiencies (actual / nominal thrust of each helix,
    the plant's ``thrust_efficiency``), random-walk model, scalar measurement updates.

    The covariance is symmetric: its six distinct entries are kept as floats."""

    __slots__ = ("covariance", "process")

    def __init__(self, std: float, process: float):
        variance = std * std
        # (P00, P01, P02, P11, P12, P22)
        self.covariance = (variance, 0.0, 0.0, variance, 0.0, variance)
        self.process = process * process

    def correct(self, dt_s: float, rows: tuple) -> tuple[float, float, float]:
        """Predict over ``dt_s`` [s], then take the scalar measurements ``rows`` one after
        the other, each ``(regressor, innovation, noise_variance)`` meaning ``innovation =
        regressor . d_efficiency + noise``; returns the efficiency change ``d_efficiency``."""
        q = self.process * dt_s
        p00, p01, p02, p11, p12, p22 = self.covariance
        p00, p11, p22 = p00 + q, p11 + q, p22 + q
        d0 = d1 = d2 = 0.0
        for (h0, h1, h2), innovation, noise_variance in rows:
            a0 = p00 * h0 + p01 * h1 + p02 * h2
            a1 = p01 * h0 + p11 * h1 + p12 * h2
            a2 = p02 * h0 + p12 * h1 + p22 * h2
            s = h0 * a0 + h1 * a1 + h2 * a2 + noise_variance
            if s <= 0.0:
                continue
            k0, k1, k2 = a0 / s, a1 / s, a2 / s
            residual = innovation - (h0 * d0 + h1 * d1 + h2 * d2)
            d0, d1, d2 = d0 + k0 * residual, d1 + k1 * residual, d2 + k2 * residual
            p00, p01, p02 = p00 - k0 * a0, p01 - k0 * a1, p02 - k0 * a2
            p11, p12, p22 = p11 - k1 * a1, p12 - k1 * a2, p22 - k2 * a2
        self.covariance = (p00, p01, p02, p11, p12, p22)
        return d0, d1, d2

    @property
    def std(self) -> float:
        """The largest efficiency std [-]."""
        p = self.covariance
        return math.sqrt(max(p[0], p[3], p[5]))


def _rotation_residual(q_from: tuple, q_to: tuple) -> tuple[float, float, float]:
    """Body-frame rotation vector ``log(q_from^-1 q_to)`` [rad] (shortest way)."""
    x, y, z, w = q_from
    dx, dy, dz, dw = quat_multiply_floats((-x, -y, -z, w), q_to)
    if dw < 0.0:
        dx, dy, dz, dw = -dx, -dy, -dz, -dw
    s = math.sqrt(dx * dx + dy * dy + dz * dz)
    if s < 1e-12:
        return 2.0 * dx, 2.0 * dy, 2.0 * dz
    scale = 2.0 * math.atan2(s, dw) / s
    return dx * scale, dy * scale, dz * scale


class Estimate(NamedTuple):
    """The estimator's output for one frame (a named tuple: one per pose).

    Attributes
    ----------
    position_m, orientation_xyzw : tuple
        Predicted pose at ``time_s`` (world position [m], world-from-body quaternion).
    time_s : float
        The time the prediction is for (``now_s``) [s].
    latency_s : float
        Estimated latency (measured average or the fixed value) [s].
    pose_rate_hz : float
        Estimated pose rate [Hz] (0 until two frames arrived).
    innovation_m, innovation_rad : float
        Size of the last correction: measured minus predicted position [m] and orientation
        [rad] at the frame's stamp.
    accepted : bool
        False if the frame was ignored (out of order or repeated).
    stamp_position_m, stamp_orientation_xyzw : tuple
        The filtered pose at the newest stamp (what the sensor has seen, without the
        prediction over the latency).
    angle_std_rad : float
        Std of the filtered orientation at the newest stamp, per body axis [rad].
    """

    position_m: tuple
    orientation_xyzw: tuple
    time_s: float
    latency_s: float
    pose_rate_hz: float
    innovation_m: float
    innovation_rad: float
    accepted: bool
    stamp_position_m: tuple = (0.0, 0.0, 0.0)
    stamp_orientation_xyzw: tuple = (0.0, 0.0, 0.0, 1.0)
    angle_std_rad: float = 0.0


class PoseEstimator:
    """Latency-compensating pose filter (see the module docstring).

    Parameters
    ----------
    plant : PlantParams
        The nominal model (C1..C4, yaw sign).
    params : EstimatorParams
    """

    _attitude_sensitivity: _Rows3
    _bias_sensitivity: _Rows3

    def __init__(self, plant: PlantParams, params: EstimatorParams = EstimatorParams()):
        self._plant = plant
        self._params = params
        self.reset()

    def reset(self) -> None:
        """Forget the state, the rate history and the measured latency and rate."""
        params = self._params
        self._position_filter = _AxisFilter(
            params.position_noise_m, params.position_process_mps, params.bias_process_mps2, 1e-5
        )
        angle_filter_args = (
            params.angle_noise_rad,
            params.angle_process_radps,
            params.bias_process_radps2,
            0.05,
        )
        self._angle_filter = _AxisFilter(*angle_filter_args)
        # The same frames without the model's uncertainty: what the covariance would be had
        # the helices been still (the reference of :attr:`bias_settle_ratio`).
        self._still_angle_filter = _AxisFilter(*angle_filter_args)
        self._innovation_ratio_squared = 1.0
        self._stamp_s: float | None = None
        self._position = (0.0, 0.0, 0.0)
        self._orientation = (0.0, 0.0, 0.0, 1.0)
        self._velocity_bias = (0.0, 0.0, 0.0)
        self._omega_bias = (0.0, 0.0, 0.0)
        self._sensitivities_zero()
        self._efficiency = (1.0, 1.0, 1.0)
        self._efficiency_filter = _EfficiencyFilter(
            params.efficiency_std, params.efficiency_process_per_sqrt_s
        )
        # (time the rates start acting [s], w1, w2, w3 [Hz]).
        self._commands: deque[tuple[float, float, float, float]] = deque()
        # The last prediction's state at each command start inside it: (time [s], position,
        # orientation, u1, u2, u3, activity). The next correction starts from the last one
        # before its stamp: the same segments, so the same floats, with fewer steps.
        self._path: list[tuple] = []
        self._latency_s: float | None = None
        self._period_s: float | None = None
        self.rejected = 0
        self.restarts = 0
        self._innovation = (0.0, 0.0)

    @property
    def stamp_s(self) -> float | None:
        """Stamp of the newest frame used [s], or None."""
        return self._stamp_s

    @property
    def latency_s(self) -> float:
        """Estimated latency [s]: the fixed value if set, else the measured average (0 before
        the first frame)."""
        if self._params.latency_s > 0.0:
            return self._params.latency_s
        return self._latency_s or 0.0

    @property
    def pose_rate_hz(self) -> float:
        """Estimated pose rate [Hz]: the fixed value if set, else measured (0 before two
        frames)."""
        if self._params.pose_rate_hz > 0.0:
            return self._params.pose_rate_hz
        return 1.0 / self._period_s if self._period_s else 0.0

    @property
    def efficiency(self) -> tuple[float, float, float]:
        """Estimated thrust efficiency of helices 1, 2, 3 (1 = nominal) [-]."""
        return self._efficiency

    @property
    def omega_bias_radps(self) -> tuple[float, float, float]:
        """Estimated constant body angular-velocity bias (a disturbance, and what the
        efficiencies do not explain), body frame [rad/s]."""
        return self._omega_bias

    @property
    def omega_bias_std_radps(self) -> float:
        """Std of each component of :attr:`omega_bias_radps` [rad/s] (the filter's own)."""
        return math.sqrt(self._angle_filter.p_bb)

    @property
    def bias_settle_ratio(self) -> float:
        """Std of the estimated angular-velocity bias over the std the same frames would leave
        with still helices [-]: 1 once the filter has forgotten the last turn's model error,
        large just after a fast turn (its bias estimate then still wanders)."""
        return math.sqrt(self._angle_filter.p_bb / self._still_angle_filter.p_bb)

    @property
    def innovation_noise_ratio(self) -> float:
        """Size of the recent orientation innovations over what the assumed angle noise
        alone would give [-]: the root of an exponential average (about 20 frames) of the
        squared innovation over its variance with still helices (the least the assumed noise
        leaves). Starts at 1; about 1 or more with noise as assumed (more while the model's
        error adds to it), near 0 behind a sensor and a model that agree to far better than
        the assumed noise."""
        return math.sqrt(self._innovation_ratio_squared)

    @property
    def prediction_error(self) -> float:
        """Relative error of the prediction over the latency: the largest efficiency std plus
        ``model_uncertainty`` [-]."""
        return self._efficiency_filter.std + self._params.model_uncertainty

    def command(self, t_s: float, rates_hz) -> None:
        """The rates ``rates_hz`` [Hz] act from ``t_s`` on (until the next command)."""
        w1, w2, w3 = map(float, rates_hz)
        commands = self._commands
        while commands and commands[-1][0] >= t_s:
            commands.pop()  # a command for the same time (or an earlier clock) replaces it
            self._path = []  # the prediction went through it
        commands.append((t_s, w1, w2, w3))

    def _propagate(
        self,
        position,
        orientation,
        t0: float,
        t1: float,
        integrals: tuple = (0.0, 0.0, 0.0, 0.0),
        path: list | None = None,
    ):
        """The pose at ``t1`` from the pose at ``t0`` under the commanded rates, the estimated
        helix efficiencies and the bias.

        Also returns the integrals ``u_i`` of each commanded helix rate from ``t0`` [Hz s]
        (the efficiencies' regressors) and their activity ``sum |u_i|``, which start from
        ``integrals`` ``(u1, u2, u3, activity)``. ``path``: a list that gets the state at
        each command start before ``t1`` (see ``self._path``).
        """
        bvx, bvy, bvz = self._velocity_bias
        box, boy, boz = self._omega_bias
        e1, e2, e3 = self._efficiency
        plant = self._plant
        u1, u2, u3, activity = integrals
        commands = self._commands
        count = len(commands)
        t = t0
        # Before the first command the helices are still; then each command until the next.
        for index in range(-1, count):
            if index < 0:
                w1 = w2 = w3 = 0.0
            else:
                _, w1, w2, w3 = commands[index]
            end = commands[index + 1][0] if index + 1 < count else math.inf
            end = min(end, t1)
            dt = end - t
            if dt <= 0.0:
                continue
            velocity, (ox, oy, oz) = body_twist_floats(e1 * w1, e2 * w2, e3 * w3, plant)
            position, orientation = rigid_step_floats(
                position, orientation, velocity, (ox + box, oy + boy, oz + boz), dt
            )
            position = (position[0] + bvx * dt, position[1] + bvy * dt, position[2] + bvz * dt)
            u1, u2, u3 = u1 + w1 * dt, u2 + w2 * dt, u3 + w3 * dt
            activity += (abs(w1) + abs(w2) + abs(w3)) * dt
            t = end
            if t >= t1:
                break
            if path is not None:
                path.append((t, position, orientation, u1, u2, u3, activity))
        return position, orientation, (u1, u2, u3), activity

    def _prune(self) -> None:
        """Drop commands that ended before the newest stamp."""
        commands, stamp = self._commands, self._stamp_s
        while stamp is not None and len(commands) > 1 and commands[1][0] <= stamp:
            commands.popleft()

    def update(self, stamp_s: float, position_m, orientation_xyzw, now_s: float | None = None):
        """Use the frame ``(stamp_s, pose)`` and predict the pose at ``now_s``.

        Parameters
        ----------
        stamp_s : float
            Time the pose was true [s].
        position_m : tuple of 3 floats
            Measured world position [m].
        orientation_xyzw : tuple of 4 floats
            Measured world-from-body unit quaternion.
        now_s : float, optional
            Time the next rates will act [s]; default ``stamp_s + latency_s`` (the fixed
            latency, else 0).

        Returns
        -------
        Estimate
        """
        params = self._params
        if now_s is None:
            now_s = stamp_s + params.latency_s
        accepted = self._stamp_s is None or stamp_s > self._stamp_s
        if not accepted:
            self.rejected += 1
        elif self._stamp_s is None:
            self._stamp_s = stamp_s
            self._restart(tuple(position_m), tuple(orientation_xyzw))
        else:
            self._correct(stamp_s, tuple(position_m), tuple(orientation_xyzw))
        if accepted:
            latency = now_s - stamp_s
            if self._latency_s is None:
                self._latency_s = latency
            else:
                self._latency_s += _AVERAGE_WEIGHT * (latency - self._latency_s)
            self._prune()
        stamp = stamp_s if self._stamp_s is None else self._stamp_s
        self._path = []
        position, orientation, _, _ = self._propagate(
            self._position, self._orientation, stamp, now_s, path=self._path
        )
        return Estimate(
            position,
            orientation,
            now_s,
            self.latency_s,
            self.pose_rate_hz,
            self._innovation[0],
            self._innovation[1],
            accepted,
            self._position,
            self._orientation,
            math.sqrt(self._angle_filter.p_ee),
        )

    def _correct(self, stamp_s: float, measured_position: tuple, measured_orientation: tuple):
        """Predict the state to ``stamp_s`` and correct it with the measurement: first the
        helix efficiencies (what the commanded rates explain), then the error state."""
        previous = stamp_s if self._stamp_s is None else self._stamp_s
        dt = stamp_s - previous
        period = self._period_s
        self._period_s = dt if period is None else period + _AVERAGE_WEIGHT * (dt - period)
        start, position, orientation = previous, self._position, self._orientation
        integrals: tuple = (0.0, 0.0, 0.0, 0.0)
        for point in self._path:  # the last prediction's way to the stamp, as far as it went
            if point[0] > stamp_s:
                break
            start, position, orientation, integrals = point[0], point[1], point[2], point[3:]
        self._path = []  # the state changes below
        position, orientation, (u1, u2, u3), activity = self._propagate(
            position, orientation, start, stamp_s, integrals
        )
        params, plant = self._params, self._plant
        # What a mismatch could add beyond the efficiencies [m], [rad].
        unexplained_m = params.model_uncertainty * plant.c1_m_per_s_per_hz * activity
        unexplained_rad = params.model_uncertainty * 2.0 * plant.c3 * activity
        s_position = self._position_filter.predict(dt, unexplained_m * unexplained_m)
        bias_share = self._bias_share(dt, activity)
        s_angle = self._angle_filter.predict(dt, unexplained_rad * unexplained_rad, bias_share)
        s_still_angle = self._still_angle_filter.predict(dt, 0.0, bias_share)
        mx, my, mz = measured_position
        ex, ey, ez = mx - position[0], my - position[1], mz - position[2]
        rx, ry, rz = _rotation_residual(orientation, measured_orientation)
        e2, r2 = ex * ex + ey * ey + ez * ez, rx * rx + ry * ry + rz * rz
        self._innovation = (math.sqrt(e2), math.sqrt(r2))
        self._stamp_s = stamp_s
        if e2 > _GATE_SIGMAS**2 * s_position or r2 > _GATE_SIGMAS**2 * s_angle:
            # Far outside what the model explains (a push, a reset, a jump): start over here.
            self.restarts += 1
            self._restart(measured_position, measured_orientation)
            return
        self._innovation_ratio_squared += _INNOVATION_RATIO_WEIGHT * (
            r2 / (3.0 * s_still_angle) - self._innovation_ratio_squared
        )
        # Efficiencies: the innovation along body +X and about the body axes, per unit of the
        # helices' commanded turns (the columns of eqs 21-24 times u_i).
        x_axis = quat_x_axis_floats(orientation)
        along = ex * x_axis[0] + ey * x_axis[1] + ez * x_axis[2]
        c1, yaw = plant.c1_m_per_s_per_hz, plant.yaw_sign * plant.c4
        # What an efficiency error shows in this innovation: the turn it causes over the
        # interval (the columns of eqs 21-24 times u_i), less what the filtered attitude and
        # rate bias have already taken in of it (under steady rates the bias takes it all in,
        # and the innovation shows none).
        (a0, a1, a2), (a3, a4, a5), (a6, a7, a8) = self._attitude_sensitivity
        (b0, b1, b2), (b3, b4, b5), (b6, b7, b8) = self._bias_sensitivity
        c2, c3 = plant.c2, plant.c3
        shown = (
            (c2 * u1 - a0 - dt * b0, c2 * u2 - a1 - dt * b1, c2 * u3 - a2 - dt * b2),
            (2.0 * c3 * u1 - a3 - dt * b3, -c3 * u2 - a4 - dt * b4, -c3 * u3 - a5 - dt * b5),
            (0.0 - a6 - dt * b6, yaw * u2 - a7 - dt * b7, -yaw * u3 - a8 - dt * b8),
        )
        rows = (
            ((c1 * u1, c1 * u2, c1 * u3), along, s_position),
            (shown[0], rx, s_angle),
            (shown[1], ry, s_angle),
            (shown[2], rz, s_angle),
        )
        d1, d2, d3 = self._efficiency_filter.correct(dt, rows)
        e1, e2_, e3 = self._efficiency
        self._efficiency = (e1 + d1, e2_ + d2, e3 + d3)
        # The bias gives back what it had taken in of the efficiency change.
        box, boy, boz = self._omega_bias
        box -= b0 * d1 + b1 * d2 + b2 * d3
        boy -= b3 * d1 + b4 * d2 + b5 * d3
        boz -= b6 * d1 + b7 * d2 + b8 * d3
        # The motion the new efficiencies explain goes into the pose in full.
        (h_moved, _, _), (h_x, _, _), (h_y, _, _), (h_z, _, _) = rows
        moved = h_moved[0] * d1 + h_moved[1] * d2 + h_moved[2] * d3
        turned_x = h_x[0] * d1 + h_x[1] * d2 + h_x[2] * d3
        turned_y = h_y[0] * d1 + h_y[1] * d2 + h_y[2] * d3
        turned_z = h_z[0] * d1 + h_z[1] * d2 + h_z[2] * d3
        xa, ya, za = x_axis
        position = (position[0] + moved * xa, position[1] + moved * ya, position[2] + moved * za)
        ex, ey, ez = ex - moved * xa, ey - moved * ya, ez - moved * za
        orientation = quat_multiply_floats(
            orientation, quat_exp_floats(turned_x, turned_y, turned_z)
        )
        rx, ry, rz = rx - turned_x, ry - turned_y, rz - turned_z
        k_p, k_v = self._position_filter.update()
        k_a, k_w = self._angle_filter.update()
        self._still_angle_filter.update()
        self._position = (position[0] + k_p * ex, position[1] + k_p * ey, position[2] + k_p * ez)
        cx, cy, cz, cw = quat_multiply_floats(
            orientation, quat_exp_floats(k_a * rx, k_a * ry, k_a * rz)
        )
        inverse = 1.0 / math.sqrt(cx * cx + cy * cy + cz * cz + cw * cw)
        self._orientation = (cx * inverse, cy * inverse, cz * inverse, cw * inverse)
        bvx, bvy, bvz = self._velocity_bias
        self._velocity_bias = (bvx + k_v * ex, bvy + k_v * ey, bvz + k_v * ez)
        self._omega_bias = (box + k_w * rx, boy + k_w * ry, boz + k_w * rz)
        # What the corrected attitude and bias now hold of the remaining efficiency error.
        kept = k_a - 1.0
        (g0, g1, g2), (g3, g4, g5), (g6, g7, g8) = shown
        self._attitude_sensitivity = (
            (kept * g0, kept * g1, kept * g2),
            (kept * g3, kept * g4, kept * g5),
            (kept * g6, kept * g7, kept * g8),
        )
        self._bias_sensitivity = (
            (b0 + k_w * g0, b1 + k_w * g1, b2 + k_w * g2),
            (b3 + k_w * g3, b4 + k_w * g4, b5 + k_w * g5),
            (b6 + k_w * g6, b7 + k_w * g7, b8 + k_w * g8),
        )

    def _bias_share(self, dt_s: float, activity: float) -> float:
        """Share of the angular-velocity bias's random-walk variance over an interval of
        ``dt_s`` [s] in which the helices made ``activity`` [Hz s] (``sum |w_i| dt``): from
        ``still_bias_fraction`` with still helices up to 1 at ``bias_full_activity_hz``.
        Corrections only: their stamps increase, so ``dt_s > 0``."""
        params = self._params
        still = params.still_bias_fraction
        turning = min(1.0, activity / (params.bias_full_activity_hz * dt_s))
        return still + (1.0 - still) * turning

    def _sensitivities_zero(self) -> None:
        """The attitude and rate bias hold nothing of an efficiency error (just set).

        ``_attitude_sensitivity[i][j]``: the filtered attitude's error about body axis ``i``
        [rad] per unit error of helix ``j``'s efficiency; ``_bias_sensitivity[i][j]``: the
        same of the rate bias [rad/s]. Signs: estimate minus truth, per unit of efficiency the
        estimate lacks (true minus estimated, the efficiency filter's ``d_efficiency``)."""
        zero = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        self._attitude_sensitivity = self._bias_sensitivity = zero

    def _restart(self, position: tuple, orientation: tuple) -> None:
        """Set the state to a measurement, biases and sensitivities zero (the efficiencies are
        kept: they are a property of the robot, not of its pose)."""
        self._position, self._orientation = position, orientation
        self._velocity_bias = (0.0, 0.0, 0.0)
        self._omega_bias = (0.0, 0.0, 0.0)
        self._sensitivities_zero()
        self._position_filter.restart()
        self._angle_filter.restart()
        self._still_angle_filter.restart()
