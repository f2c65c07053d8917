"""The simulated robot: kinematics, actuator, disturbances and pose sensor in one stateful object.

Per step, in order: the commanded helix rates [Hz] are clipped to +-``omega_max_hz``, pass
through the first-order actuator lag, are scaled by the per-helix thrust efficiency, and give
the body twist of :func:`helix_core.kinematics.body_twist`; the disturbance angular velocity
(body frame) is added to it; the pose advances exactly under that twist held constant; the
background flow (world frame) carries the robot; Brownian translation and rotation are added.

With an actuator lag the rates vary within a step: the step then uses their exact mean over
the step. That is exact while the twist keeps its direction (a straight swim, a turn about one
axis) and first order in the step otherwise.

The pose sensor is the one model of :mod:`helix_sim.camera_model`
(:attr:`Plant.sensor`, parameters ``SimConfig.sensor``): :meth:`Plant.capture` offers it the
true pose now, :meth:`Plant.delivered` returns the frames it delivers by now, and
:meth:`Plant.measure` does both and returns the newest frame delivered so far (the held
output of a camera).

Randomness: ``SimConfig.seed`` seeds two independent streams, one for the process noise
(Brownian motion) and one for the sensor, so how often the sensor is read does not change the
true trajectory. Two plants with one config are bit-identical.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from helix_core.kinematics import body_twist_floats, euler_step, rigid_step_floats
from helix_core.rotations import (
    matrix_to_euler_zyx,
    quat_from_euler_zyx_floats,
    quat_from_rotvec,
    quat_multiply,
    quat_normalize,
    quat_to_matrix,
)
from helix_core.validation import finite_vector
from helix_sim.camera_model import CameraModel, Frame
from helix_sim.params import SimConfig


@dataclass(frozen=True)
class Measurement:
    """A pose as the camera reports it.

    Attributes
    ----------
    stamp_s : float
        Plant time at which this pose was true [s] (a frame's stamp, or 0 for the initial
        pose before the first frame arrives).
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
        self._position_t = tuple(position.tolist())
        self._orientation_t = tuple(orientation.tolist())
        self._euler_rpy = np.array(matrix_to_euler_zyx(quat_to_matrix(orientation)))
        self._rates = (0.0, 0.0, 0.0)  # actual helix rates [Hz]
        process_seed, sensor_seed = np.random.SeedSequence(self._config.seed).spawn(2)
        self._process_rng = np.random.default_rng(process_seed)
        self._sensor = CameraModel(self._config.sensor, sensor_seed)
        self._held = Measurement(0.0, position.copy(), orientation.copy())

    @property
    def time_s(self) -> float:
        return self._time_s

    @property
    def position_m(self) -> np.ndarray:
        return np.array(self._position_t)

    @property
    def orientation_xyzw(self) -> np.ndarray:
        return np.array(self._orientation_t)

    @property
    def pose_floats(self) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
        """``(position_m, orientation_xyzw)`` as float tuples (no copies, no arrays)."""
        return self._position_t, self._orientation_t

    @property
    def rotation(self) -> np.ndarray:
        return quat_to_matrix(self._orientation_t)

    @property
    def rates_hz(self) -> np.ndarray:
        return np.array(self._rates)

    @property
    def sensor(self) -> CameraModel:
        """The pose sensor (seeded from ``config.seed``; reseeded by :meth:`reset`)."""
        return self._sensor

    def _actuate(self, command: tuple, dt_s: float) -> tuple:
        """Update the actual rates from the (clipped) ``command``; return their mean over the
        step [Hz]."""
        tau = self._config.disturbance.actuator_time_constant_s
        if tau == 0.0:
            self._rates = command
            return command
        decay = math.exp(-dt_s / tau)
        mean_weight = tau * (1.0 - decay) / dt_s
        (c1, c2, c3), (r1, r2, r3) = command, self._rates
        self._rates = (c1 + (r1 - c1) * decay, c2 + (r2 - c2) * decay, c3 + (r3 - c3) * decay)
        return (
            c1 + (r1 - c1) * mean_weight,
            c2 + (r2 - c2) * mean_weight,
            c3 + (r3 - c3) * mean_weight,
        )

    def step(self, commanded_rates_hz, dt_s: float) -> None:
        """Advance the truth by ``dt_s`` [s] under ``commanded_rates_hz`` [Hz] held constant.

        Raises
        ------
        ValueError
            If the rates are not 3 finite numbers or ``dt_s`` is not a finite positive number.
        """
        try:
            w1, w2, w3 = map(float, commanded_rates_hz)
        except (TypeError, ValueError):
            w1 = math.nan
        if not (math.isfinite(w1) and math.isfinite(w2) and math.isfinite(w3)):
            finite_vector("commanded_rates_hz", commanded_rates_hz)  # raises with the reason
        try:
            dt_s = float(dt_s)
        except (TypeError, ValueError):
            dt_s = math.nan
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            raise ValueError(f"dt_s must be a finite positive number, got {dt_s!r}")
        plant, disturbance = self._config.plant, self._config.disturbance
        limit = plant.omega_max_hz
        command = (
            min(max(w1, -limit), limit),
            min(max(w2, -limit), limit),
            min(max(w3, -limit), limit),
        )
        a1, a2, a3 = self._actuate(command, dt_s)
        k1, k2, k3 = disturbance.thrust_efficiency
        e1, e2, e3 = a1 * k1, a2 * k2, a3 * k3
        velocity, (ox, oy, oz) = body_twist_floats(e1, e2, e3, plant)
        dx, dy, dz = disturbance.disturbance_omega_radps
        omega = (ox + dx, oy + dy, oz + dz)
        if plant.model == "rigid":
            position, orientation = rigid_step_floats(
                self._position_t, self._orientation_t, velocity, omega, dt_s
            )
        else:
            position_array, self._euler_rpy = euler_step(
                self._position_t, self._euler_rpy, velocity[0], omega, dt_s
            )
            position, orientation = tuple(position_array.tolist()), self._orientation_t
        fx, fy, fz = disturbance.flow_mps
        self._position_t = (
            position[0] + fx * dt_s,
            position[1] + fy * dt_s,
            position[2] + fz * dt_s,
        )
        self._orientation_t = orientation
        self._diffuse(dt_s)
        if plant.model == "euler":
            self._orientation_t = quat_from_euler_zyx_floats(*self._euler_rpy)
        self._advance_time(dt_s)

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
            kick = scale * self._process_rng.standard_normal(3)
            self._position_t = tuple((np.array(self._position_t) + kick).tolist())
        if disturbance.brownian_rotation_rad2ps > 0.0:
            kick = math.sqrt(
                2.0 * disturbance.brownian_rotation_rad2ps * dt_s
            ) * self._process_rng.standard_normal(3)
            if self._config.plant.model == "euler":
                self._euler_rpy = self._euler_rpy + kick
            else:
                self._orientation_t = tuple(
                    quat_normalize(
                        quat_multiply(self._orientation_t, quat_from_rotvec(kick))
                    ).tolist()
                )

    def capture(self) -> Frame | None:
        """Offer the true pose now to the sensor; the frame put in flight, if one is due."""
        return self._sensor.offer(self._time_s, self._position_t, self._orientation_t)

    def delivered(self) -> list[Frame]:
        """The frames the sensor delivers by now, oldest first."""
        return self._sensor.pop_due(self._time_s)

    def measure(self) -> Measurement:
        """The pose as the camera shows it now: :meth:`capture`, then the newest frame
        delivered so far (held between frames; the initial pose, stamp 0, before the first).

        A frame is the truth at its stamp plus the sensor's noise (``position_noise_m`` per
        world axis, ``angle_noise_rad`` per body axis), delivered ``latency_s`` (+- jitter)
        after its stamp, at ``pose_rate_hz`` (captures happen when this is called).
        """
        self.capture()
        frames = self.delivered()
        if frames:
            frame = frames[-1]
            self._held = Measurement(frame.stamp_s, frame.position_m, frame.orientation_xyzw)
        held = self._held
        return Measurement(held.stamp_s, held.position_m.copy(), held.orientation_xyzw.copy())
