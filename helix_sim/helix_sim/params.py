"""Plant, disturbance and sensor parameters, and their one flat namespace.

Units
-----
The paper prints C1..C4 = 0.0213, 0.0227, 0.0184, 0.0160 without units. Its lengths are read
here as millimetres: C1 is in mm s^-1 Hz^-1 (forward speed per unit helix rate, rates in Hz), and
C2..C4 in rad s^-1 Hz^-1. Everything is converted to SI at this boundary: use the ``*_m_*``
properties (``PlantParams.c1_m_per_s_per_hz``, ``PlantParams.helix_offset_m``) inside the plant.
All other parameters are SI already.

The flat namespace (:data:`PARAMETERS`, :func:`config_from_overrides`, :func:`config_to_flat`)
is shared by the ``open_loop`` command's ``--param NAME=VALUE``, the simulator node's ROS
parameters and the README table; the names are the dataclass field names.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field

from helix_core.kinematics import PLANT_PARAMETERS, PlantParams
from helix_core.parameters import ParamSpec, by_name, check_fields, field_spec, parse_overrides


@dataclass(frozen=True)
class DisturbanceParams:
    """Disturbances of the plant; all off by default.

    Attributes
    ----------
    flow_mps : tuple of 3 floats
        Constant uniform background flow [m/s], world frame; the robot drifts with it.
    disturbance_omega_radps : tuple of 3 floats
        Constant disturbance angular velocity [rad/s], body frame, added to the helices'.
    thrust_efficiency : tuple of 3 floats
        Per-helix efficiency (>= 0; 1 = nominal): helix ``i`` acts as if it turned at
        ``thrust_efficiency[i] * w_i``. Models helix mismatch.
    brownian_translation_m2ps : float
        Translational diffusion coefficient D_t [m^2/s] (>= 0), isotropic, world frame.
    brownian_rotation_rad2ps : float
        Rotational diffusion coefficient D_r [rad^2/s] (>= 0), isotropic.
    actuator_time_constant_s : float
        First-order lag of the helix rates behind the (clipped) command [s]; 0 = no lag.
    """

    flow_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    disturbance_omega_radps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    thrust_efficiency: tuple[float, float, float] = (1.0, 1.0, 1.0)
    brownian_translation_m2ps: float = 0.0
    brownian_rotation_rad2ps: float = 0.0
    actuator_time_constant_s: float = 0.0

    def __post_init__(self) -> None:
        check_fields(self, DISTURBANCE_PARAMETERS)


DISTURBANCE_PARAMETERS: tuple[ParamSpec, ...] = (
    field_spec(
        DisturbanceParams,
        "flow_mps",
        "float[3]",
        "background flow, world frame",
        "m/s",
        low=-0.1,
        high=0.1,
    ),
    field_spec(
        DisturbanceParams,
        "disturbance_omega_radps",
        "float[3]",
        "disturbance angular velocity, body frame",
        "rad/s",
        low=-10.0,
        high=10.0,
    ),
    field_spec(
        DisturbanceParams,
        "thrust_efficiency",
        "float[3]",
        "per-helix efficiency (mismatch)",
        low=0.0,
        high=2.0,
    ),
    field_spec(
        DisturbanceParams,
        "brownian_translation_m2ps",
        "float",
        "translational diffusion D_t",
        "m^2/s",
        low=0.0,
        high=1e-9,
    ),
    field_spec(
        DisturbanceParams,
        "brownian_rotation_rad2ps",
        "float",
        "rotational diffusion D_r",
        "rad^2/s",
        low=0.0,
        high=1.0,
    ),
    field_spec(
        DisturbanceParams,
        "actuator_time_constant_s",
        "float",
        "first-order lag of the helix rates (0 = none)",
        "s",
        low=0.0,
        high=10.0,
    ),
)


#: Upper bounds that keep every accepted sensor value serviceable (bounded memory and work).
MAX_POSE_RATE_HZ = 10000.0
MAX_LATENCY_S = 10.0


@dataclass(frozen=True)
class SensorParams:
    """The pose sensor (a camera localizer); a perfect 100 Hz sensor by default.

    One model (:class:`helix_sim.camera_model.CameraModel`) uses these everywhere: the
    plant's sensor, the headless runner and the ``camera_standin`` node.

    Attributes
    ----------
    pose_rate_hz : float
        Frame rate [Hz], in (0, 10000]; independent of the integration and control rates.
    latency_s : float
        Mean time from the moment a pose was true to its delivery [s], in [0, 10].
    latency_jitter_s : float
        Half-width of the uniform latency spread [s]: each frame's latency is uniform in
        ``[latency_s - latency_jitter_s, latency_s + latency_jitter_s]``; in [0, latency_s].
        Frames stay in order (first in, first out).
    frame_drop_probability : float
        Probability that a frame is lost, independently, in [0, 1).
    position_noise_m : float
        Standard deviation of the position noise on each world axis [m] (>= 0).
    angle_noise_rad : float
        Standard deviation of each component of the body-frame rotation-vector noise applied
        to the measured orientation [rad] (>= 0).
    outage_start_s : float
        Start of a sensor outage [s, the sensor's clock]; finite.
    outage_duration_s : float
        Length of the outage [s], >= 0 (0: none; 1e9: for good, until the parameters change).
    """

    pose_rate_hz: float = 100.0
    latency_s: float = 0.0
    latency_jitter_s: float = 0.0
    frame_drop_probability: float = 0.0
    position_noise_m: float = 0.0
    angle_noise_rad: float = 0.0
    outage_start_s: float = 0.0
    outage_duration_s: float = 0.0

    def __post_init__(self) -> None:
        check_fields(self, SENSOR_PARAMETERS)
        if self.latency_jitter_s > self.latency_s:
            raise ValueError(
                f"latency_jitter_s ({self.latency_jitter_s:g}) must not exceed "
                f"latency_s ({self.latency_s:g})"
            )

    @property
    def period_s(self) -> float:
        """Time between frames [s]."""
        return 1.0 / self.pose_rate_hz

    def in_outage(self, t_s: float) -> bool:
        """True if a frame stamped ``t_s`` falls in the outage."""
        return (
            self.outage_duration_s > 0.0
            and self.outage_start_s <= t_s < self.outage_start_s + self.outage_duration_s
        )

    @property
    def is_perfect(self) -> bool:
        """No latency, no noise, no drops, no outage: every frame is the truth, at once."""
        return (
            self.latency_s == 0.0
            and self.position_noise_m == 0.0
            and self.angle_noise_rad == 0.0
            and self.frame_drop_probability == 0.0
            and self.outage_duration_s == 0.0
        )


SENSOR_PARAMETERS: tuple[ParamSpec, ...] = (
    field_spec(
        SensorParams,
        "pose_rate_hz",
        "float",
        "sensor frame rate (sim time)",
        "Hz",
        low=0.0,
        high=MAX_POSE_RATE_HZ,
        low_exclusive=True,
    ),
    field_spec(
        SensorParams,
        "latency_s",
        "float",
        "mean sensor latency (pose true -> delivered)",
        "s",
        low=0.0,
        high=MAX_LATENCY_S,
    ),
    field_spec(
        SensorParams,
        "latency_jitter_s",
        "float",
        "latency uniform in latency_s +- this (<= latency_s); frames stay in order",
        "s",
        low=0.0,
        high=MAX_LATENCY_S,
    ),
    field_spec(
        SensorParams,
        "frame_drop_probability",
        "float",
        "probability a frame is lost",
        low=0.0,
        high=0.99,
    ),
    field_spec(
        SensorParams,
        "position_noise_m",
        "float",
        "pose position noise std, per axis",
        "m",
        low=0.0,
        high=1e-3,
    ),
    field_spec(
        SensorParams,
        "angle_noise_rad",
        "float",
        "pose angle noise std, per axis",
        "rad",
        low=0.0,
        high=0.5,
    ),
    field_spec(
        SensorParams,
        "outage_start_s",
        "float",
        "start of a sensor outage (wall-clock epoch seconds fit)",
        "s",
        low=-1e10,
        high=1e10,
    ),
    field_spec(
        SensorParams,
        "outage_duration_s",
        "float",
        "length of the outage (0 = none; 1e9 = until the parameters change)",
        "s",
        low=0.0,
        high=1e9,
    ),
)


@dataclass(frozen=True)
class SimConfig:
    """Everything the plant needs; ``seed`` drives all of its randomness."""

    plant: PlantParams = field(default_factory=PlantParams)
    disturbance: DisturbanceParams = field(default_factory=DisturbanceParams)
    sensor: SensorParams = field(default_factory=SensorParams)
    seed: int = 0

    def __post_init__(self) -> None:
        for name, kind in (
            ("plant", PlantParams),
            ("disturbance", DisturbanceParams),
            ("sensor", SensorParams),
        ):
            if not isinstance(getattr(self, name), kind):
                raise ValueError(f"{name} must be a {kind.__name__}")
        check_fields(self, (SEED_PARAMETER,))


SEED_PARAMETER = field_spec(
    SimConfig, "seed", "int", "seed of all plant and sensor randomness", low=0, high=2**31 - 1
)

#: The flat namespace: every plant, disturbance and sensor parameter and the seed.
PARAMETERS: tuple[ParamSpec, ...] = (
    PLANT_PARAMETERS + DISTURBANCE_PARAMETERS + SENSOR_PARAMETERS + (SEED_PARAMETER,)
)
_SPECS = by_name(PARAMETERS)
_GROUPS = {
    **{spec.name: "plant" for spec in PLANT_PARAMETERS},
    **{spec.name: "disturbance" for spec in DISTURBANCE_PARAMETERS},
    **{spec.name: "sensor" for spec in SENSOR_PARAMETERS},
    SEED_PARAMETER.name: "sim",
}


def config_from_overrides(
    overrides: Mapping[str, object], base: SimConfig | None = None
) -> SimConfig:
    """A :class:`SimConfig` equal to ``base`` (default: all defaults) with ``overrides`` applied.

    Parameters
    ----------
    overrides : mapping of str to object
        Parameter name -> value, either typed or a string: ``"0.05"``, ``"true"``,
        ``"0,0.05,0"`` or ``"[0, 0.05, 0]"`` for 3-vectors.
    base : SimConfig, optional

    Raises
    ------
    ValueError
        For an unknown name (the message lists the known ones) or an invalid value.
    """
    config = SimConfig() if base is None else base
    grouped: dict[str, dict] = {"plant": {}, "disturbance": {}, "sensor": {}, "sim": {}}
    for name, value in parse_overrides(_SPECS, overrides).items():
        grouped[_GROUPS[name]][name] = value
    return dataclasses.replace(
        config,
        plant=dataclasses.replace(config.plant, **grouped["plant"]),
        disturbance=dataclasses.replace(config.disturbance, **grouped["disturbance"]),
        sensor=dataclasses.replace(config.sensor, **grouped["sensor"]),
        **grouped["sim"],
    )


def config_to_flat(config: SimConfig) -> dict[str, object]:
    """Parameter name -> value of ``config``, in :data:`PARAMETERS` order."""
    groups = {
        "plant": config.plant,
        "disturbance": config.disturbance,
        "sensor": config.sensor,
        "sim": config,
    }
    return {spec.name: getattr(groups[_GROUPS[spec.name]], spec.name) for spec in PARAMETERS}
