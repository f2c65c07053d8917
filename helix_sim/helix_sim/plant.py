"""The simulated robot: kinematics, actuator, disturbances and pose sensor in one stateful object.

Per step, in order: the commanded helix rates [Hz] are clipped to +-``omega_max_hz``, pass
through the first-order actuator lag, are scaled by the per-helix thrust efficiency, and give
the body twist of :func:`helix_core.kinematics.body_twist`; the disturbance angular velocity
(body frame) is added to it; the pose advances exactly under that twist held constant; the
background flow (world frame) carries the robot; Brownian translation and rotation are added.

With an actuator lag the rates vary within a step: the step then uses their exact mean over
the step. That is exact while the twist keeps its direction (a straight swim, a turn about one
axis) and first order in the step otherwise.

Randomness: ``SimConfig.seed`` seeds two independent streams, one for the process noise
(Brownian motion) and one for the sensor noise, so how often :meth:`Plant.measure` is called
does not change the true trajectory. Two plants with one config are bit-identical.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from helix_core.kinematics import body_twist, euler_step, rigid_step
from helix_core.rotations import (
    euler_zyx_to_matrix,
    matrix_to_euler_zyx,
    matrix_to_quat,
    quat_from_rotvec,
    quat_multiply,
    quat_normalize,
    quat_to_matrix,
)
from helix_core.validation import finite_vector
from helix_sim.params import SimConfig

_TIME_TOLERANCE_S = 1e-9


@dataclass(frozen=True)
class Measurement:
    """A pose as the camera reports it.

    Attributes
    ----------
    stamp_s : float
        Plant time at which this pose was true [s] (``time_s - latency_s`` or earlier).
    position_m : np.ndarray, shape (3,)
        World position with noise [m].
    orientation_xyzw : np.ndarray, shape (4,)
        Unit quaternion, world-from-body, with noise.
    """

    stamp_s: float
    position_m: np.ndarray
    orientation_xyzw: np.ndarray


class Plant:
    """Truth model of the robot, stepped by its owner.

    Parameters
    ----------
    config : SimConfig
    initial_position_m : array_like, shape (3,)
        World position [m] at time 0 and after :meth:`reset` without arguments.
    initial_orientation_xyzw : array_like, shape (4,)
        World-from-body quaternion at time 0 (normalised here).

    Attributes
    ----------
    time_s : float
        Plant time [s], 0 at construction and reset.
    position_m : np.ndarray, shape (3,)
        True world position [m].
    orientation_xyzw : np.ndarray, shape (4,)
        True orientation, unit quaternion, world-from-body.
    rotation : np.ndarray, shape (3, 3)
        The same as a matrix; ``rotation[:, 0]`` is the approach vector.
    rates_hz : np.ndarray, shape (3,)
        Actual helix rates [Hz] after the limit and the actuator lag (before efficiency).
    """

    def __init__(
        self,
        config: SimConfig,
        initial_position_m=(0.0, 0.0, 0.0),
        initial_orientation_xyzw=(0.0, 0.0, 0.0, 1.0),
    ) -> None:
        if not isinstance(config, SimConfig):
            raise ValueError(f"config must be a SimConfig, got {type(config).__name__}")
        self._config = config
        self._initial_position = finite_vector("initial_position_m", initial_position_m)
        self._initial_orientation = quat_normalize(initial_orientation_xyzw)
        self.reset()

    @property
    def config(self) -> SimConfig:
        """The configuration (immutable)."""
        return self._config

    def reset(self, position_m=None, orientation_xyzw=None) -> None:
        """Restart at time 0 from a pose (None: the initial one), at rest, reseeded."""
        position = (
            self._initial_position
            if position_m is None
            else finite_vector("position_m", position_m)
        )
        orientation = (
            self._initial_orientation
            if orientation_xyzw is None
            else quat_normalize(orientation_xyzw)
        )
        self._time_s = 0.0
        self._time_error_s = 0.0
        self._position = position.copy()
        self._orientation = orientation.copy()
        self._euler_rpy = np.array(matrix_to_euler_zyx(quat_to_matrix(orientation)))
        self._rates = np.zeros(3)
        process_seed, sensor_seed = np.random.SeedSequence(self._config.seed).spawn(2)
        self._process_rng = np.random.default_rng(process_seed)
        self._sensor_rng = np.random.default_rng(sensor_seed)
        self._history: deque[tuple[float, np.ndarray, np.ndarray]] = deque(
            [(0.0, self._position.copy(), self._orientation.copy())]
        )

    @property
    def time_s(self) -> float:
        return self._time_s

    @property
    def position_m(self) -> np.ndarray:
        return self._position.copy()

    @property
    def orientation_xyzw(self) -> np.ndarray:
        return self._orientation.copy()

    @property
    def rotation(self) -> np.ndarray:
        return quat_to_matrix(self._orientation)

    @property
    def rates_hz(self) -> np.ndarray:
        return self._rates.copy()

    def _actuate(self, commanded_rates_hz, dt_s: float) -> np.ndarray:
        """Update the actual rates; return their mean over the step [Hz]."""
        limit = self._config.plant.omega_max_hz
        command = np.clip(commanded_rates_hz, -limit, limit)
        tau = self._config.disturbance.actuator_time_constant_s
        if tau == 0.0:
            self._rates = command
            return command
        decay = math.exp(-dt_s / tau)
        start = self._rates
        self._rates = command + (start - command) * decay
        return command + (start - command) * (tau * (1.0 - decay) / dt_s)

    def step(self, commanded_rates_hz, dt_s: float) -> None:
        """Advance the truth by ``dt_s`` [s] under ``commanded_rates_hz`` [Hz] held constant.

        Raises
        ------
        ValueError
            If the rates are not 3 finite numbers or ``dt_s`` is not a finite positive number.
        """
        command = finite_vector("commanded_rates_hz", commanded_rates_hz)
        try:
            dt_s = float(dt_s)
        except (TypeError, ValueError):
            dt_s = math.nan
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            raise ValueError(f"dt_s must be a finite positive number, got {dt_s!r}")
        plant, disturbance = self._config.plant, self._config.disturbance
        effective = self._actuate(command, dt_s) * disturbance.thrust_efficiency
        velocity, omega = body_twist(effective, plant)
        omega = omega + disturbance.disturbance_omega_radps
        if plant.model == "rigid":
            self._position, self._orientation = rigid_step(
                self._position, self._orientation, velocity, omega, dt_s
            )
        else:
            self._position, self._euler_rpy = euler_step(
                self._position, self._euler_rpy, velocity[0], omega, dt_s
            )
        self._position = self._position + np.multiply(disturbance.flow_mps, dt_s)
        self._diffuse(dt_s)
        if plant.model == "euler":
            self._orientation = matrix_to_quat(euler_zyx_to_matrix(*self._euler_rpy))
        self._advance_time(dt_s)
        self._record()

    def _advance_time(self, dt_s: float) -> None:
        """Compensated (Kahan) sum, so that 1000 steps of 0.001 s end at 1.0 s."""
        increment = dt_s - self._time_error_s
        total = self._time_s + increment
        self._time_error_s = (total - self._time_s) - increment
        self._time_s = total

    def _diffuse(self, dt_s: float) -> None:
        """Brownian translation (world frame) and rotation (body frame; Euler angles in the
        Euler model), each ``sqrt(2 D dt)`` standard normal per axis."""
        disturbance = self._config.disturbance
        if disturbance.brownian_translation_m2ps > 0.0:
            scale = math.sqrt(2.0 * disturbance.brownian_translation_m2ps * dt_s)
            self._position = self._position + scale * self._process_rng.standard_normal(3)
        if disturbance.brownian_rotation_rad2ps > 0.0:
            kick = math.sqrt(
                2.0 * disturbance.brownian_rotation_rad2ps * dt_s
            ) * self._process_rng.standard_normal(3)
            if self._config.plant.model == "euler":
                self._euler_rpy = self._euler_rpy + kick
            else:
                self._orientation = quat_normalize(
                    quat_multiply(self._orientation, quat_from_rotvec(kick))
                )

    def _record(self) -> None:
        """Keep the true poses the sensor may still report: the newest one at least
        ``latency_s`` old and all newer ones (at most ``latency_s / dt + 2`` entries)."""
        self._history.append((self._time_s, self._position.copy(), self._orientation.copy()))
        target = self._time_s - self._config.sensor.latency_s + _TIME_TOLERANCE_S
        while len(self._history) > 1 and self._history[1][0] <= target:
            self._history.popleft()

    def measure(self) -> Measurement:
        """The pose as the camera reports it now: the truth ``latency_s`` ago plus noise.

        Position noise: ``position_noise_m`` times a standard normal per world axis.
        Orientation noise: a body-frame rotation vector, ``angle_noise_rad`` times a standard
        normal per axis. Before ``latency_s`` has elapsed the initial pose is reported.
        """
        stamp, position, orientation = self._history[0]
        sensor = self._config.sensor
        if sensor.position_noise_m > 0.0:
            position = position + sensor.position_noise_m * self._sensor_rng.standard_normal(3)
        if sensor.angle_noise_rad > 0.0:
            noise = quat_from_rotvec(sensor.angle_noise_rad * self._sensor_rng.standard_normal(3))
            orientation = quat_normalize(quat_multiply(orientation, noise))
        return Measurement(stamp, position.copy(), orientation.copy())
