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
import math
from collections.abc import Mapping
from dataclasses import dataclass, field

from helix_core.kinematics import PlantParams
from helix_core.validation import check_number as _check_finite


def _check_vector(name: str, value, *, minimum: float | None = None) -> tuple[float, float, float]:
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != 3:
        raise ValueError(f"{name} must be a 3-vector, got {value!r}")
    return tuple(_check_finite(f"{name}[{k}]", v, minimum=minimum) for k, v in enumerate(value))


def _set(instance, name: str, value) -> None:
    object.__setattr__(instance, name, value)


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
        _set(self, "flow_mps", _check_vector("flow_mps", self.flow_mps))
        _set(
            self,
            "disturbance_omega_radps",
            _check_vector("disturbance_omega_radps", self.disturbance_omega_radps),
        )
        _set(
            self,
            "thrust_efficiency",
            _check_vector("thrust_efficiency", self.thrust_efficiency, minimum=0.0),
        )
        for name in (
            "brownian_translation_m2ps",
            "brownian_rotation_rad2ps",
            "actuator_time_constant_s",
        ):
            _set(self, name, _check_finite(name, getattr(self, name), minimum=0.0))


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
        Length of the outage [s], >= 0 (0: none; ``inf``: until the parameters change).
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
        for name in ("latency_s", "latency_jitter_s", "position_noise_m", "angle_noise_rad"):
            _set(self, name, _check_finite(name, getattr(self, name), minimum=0.0))
        rate = _check_finite("pose_rate_hz", self.pose_rate_hz, strictly_positive=True)
        if rate > MAX_POSE_RATE_HZ:
            raise ValueError(f"pose_rate_hz must be <= {MAX_POSE_RATE_HZ:g}, got {rate!r}")
        _set(self, "pose_rate_hz", rate)
        if self.latency_s > MAX_LATENCY_S:
            raise ValueError(f"latency_s must be <= {MAX_LATENCY_S:g}, got {self.latency_s!r}")
        if self.latency_jitter_s > self.latency_s:
            raise ValueError(
                f"latency_jitter_s ({self.latency_jitter_s:g}) must not exceed "
                f"latency_s ({self.latency_s:g})"
            )
        drop = _check_finite("frame_drop_probability", self.frame_drop_probability, minimum=0.0)
        if drop >= 1.0:
            raise ValueError(f"frame_drop_probability must be below 1, got {drop!r}")
        _set(self, "frame_drop_probability", drop)
        _set(self, "outage_start_s", _check_finite("outage_start_s", self.outage_start_s))
        duration = self.outage_duration_s
        if not (isinstance(duration, (int, float)) and duration == math.inf):
            duration = _check_finite("outage_duration_s", duration, minimum=0.0)
        _set(self, "outage_duration_s", float(duration))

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
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {self.seed!r}")


@dataclass(frozen=True)
class ParamSpec:
    """One entry of the flat parameter namespace.

    ``group`` is the :class:`SimConfig` field holding it (``"plant"``, ``"disturbance"``,
    ``"sensor"``) or ``"sim"`` for ``seed``; ``type_name`` is one of ``float``, ``int``,
    ``bool``, ``str``, ``float[3]``.
    """

    name: str
    type_name: str
    unit: str
    default: object
    description: str
    group: str


def _spec(group: str, name: str, type_name: str, unit: str, description: str) -> ParamSpec:
    defaults = {
        "plant": PlantParams(),
        "disturbance": DisturbanceParams(),
        "sensor": SensorParams(),
        "sim": SimConfig(),
    }
    return ParamSpec(name, type_name, unit, getattr(defaults[group], name), description, group)


PARAMETERS: tuple[ParamSpec, ...] = (
    _spec("plant", "c1", "float", "mm/s/Hz", "forward speed per unit rate sum (eq 21)"),
    _spec("plant", "c2", "float", "rad/s/Hz", "roll rate per unit rate sum (eq 22)"),
    _spec("plant", "c3", "float", "rad/s/Hz", "pitch rate per unit (2 w1 - w2 - w3) (eq 23)"),
    _spec("plant", "c4", "float", "rad/s/Hz", "yaw rate per unit (w2 - w3) (eq 24, sign fixed)"),
    _spec("plant", "helix_offset_mm", "float", "mm", "helix axis distance a from body X"),
    _spec("plant", "omega_max_hz", "float", "Hz", "limit of each helix rate"),
    _spec("plant", "model", "str", "", "rigid (SO(3)) or euler (eqs 21-25 literally)"),
    _spec("plant", "printed_yaw_sign", "bool", "", "use eq 24 as printed: C4 (w3 - w2)"),
    _spec("disturbance", "flow_mps", "float[3]", "m/s", "background flow, world frame"),
    _spec(
        "disturbance",
        "disturbance_omega_radps",
        "float[3]",
        "rad/s",
        "disturbance angular velocity, body frame",
    ),
    _spec("disturbance", "thrust_efficiency", "float[3]", "", "per-helix efficiency (mismatch)"),
    _spec(
        "disturbance", "brownian_translation_m2ps", "float", "m^2/s", "translational diffusion D_t"
    ),
    _spec(
        "disturbance", "brownian_rotation_rad2ps", "float", "rad^2/s", "rotational diffusion D_r"
    ),
    _spec(
        "disturbance",
        "actuator_time_constant_s",
        "float",
        "s",
        "first-order lag of the helix rates (0 = none)",
    ),
    _spec("sensor", "pose_rate_hz", "float", "Hz", "sensor frame rate (sim time)"),
    _spec("sensor", "latency_s", "float", "s", "mean sensor latency (pose true -> delivered)"),
    _spec(
        "sensor",
        "latency_jitter_s",
        "float",
        "s",
        "latency uniform in latency_s +- this (<= latency_s); frames stay in order",
    ),
    _spec("sensor", "frame_drop_probability", "float", "", "probability a frame is lost"),
    _spec("sensor", "position_noise_m", "float", "m", "pose position noise std, per axis"),
    _spec("sensor", "angle_noise_rad", "float", "rad", "pose angle noise std, per axis"),
    _spec("sensor", "outage_start_s", "float", "s", "start of a sensor outage"),
    _spec("sensor", "outage_duration_s", "float", "s", "length of the outage (0 = none)"),
    _spec("sim", "seed", "int", "", "seed of all plant and sensor randomness"),
)

_SPECS = {spec.name: spec for spec in PARAMETERS}
_TRUE = ("true", "1", "yes", "on")
_FALSE = ("false", "0", "no", "off")


def _parse(spec: ParamSpec, value):
    """Convert a string (or pass a typed value through) for ``spec``; dataclasses validate."""
    if not isinstance(value, str):
        return value
    text = value.strip()
    try:
        if spec.type_name == "float":
            return float(text)
        if spec.type_name == "int":
            return int(text)
        if spec.type_name == "bool":
            if text.lower() in _TRUE + _FALSE:
                return text.lower() in _TRUE
            raise ValueError
        if spec.type_name == "float[3]":
            parts = text.strip("[]()").replace(",", " ").split()
            return tuple(float(part) for part in parts)
    except ValueError:
        raise ValueError(f"{spec.name}: cannot read {value!r} as {spec.type_name}") from None
    return text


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
    unknown = sorted(set(overrides) - set(_SPECS))
    if unknown:
        raise ValueError(f"unknown parameter(s) {', '.join(unknown)}; known: {', '.join(_SPECS)}")
    grouped: dict[str, dict[str, object]] = {
        "plant": {},
        "disturbance": {},
        "sensor": {},
        "sim": {},
    }
    for name, value in overrides.items():
        spec = _SPECS[name]
        grouped[spec.group][name] = _parse(spec, value)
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
    return {spec.name: getattr(groups[spec.group], spec.name) for spec in PARAMETERS}
