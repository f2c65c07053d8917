"""A camera-like pose sensor, ROS-free: frame rate, noise, latency, dropped frames, outages.

This is the model behind the ``camera_standin`` node, the stand-in for a real camera
localizer in front of the controller (``docs/localizer.md``). It is fed the true pose (the
simulator's, noise off) and hands back the frames a camera pipeline would deliver, each at
the time it would arrive.

Timing
------
A frame is *taken* of the first true pose whose stamp reaches the next frame time; frame
times are ``1 / rate_hz`` apart (after a gap in the input, the schedule restarts at the
next input). A frame keeps the stamp of the true pose it shows: the time the pose was true,
as a real localizer stamps a pose with the exposure time of its image. It is *released*
``latency`` later, ``latency`` uniform in ``[latency_min_s, latency_max_s]``, and never
before an earlier frame (the pipeline is first in, first out), so released stamps increase.

Losses
------
Each taken frame is lost with probability ``drop_probability`` (independently). Frames whose
stamp lies in ``[outage_start_s, outage_start_s + outage_duration_s)`` are all lost (a camera
outage: cable, exposure, tracking lost); ``outage_duration_s = 0`` means no outage and
``inf`` an outage until the parameters change.

Noise
-----
Position: ``position_noise_m`` times a standard normal per world axis [m]. Orientation: the
true quaternion times that of a body-frame rotation vector with ``angle_noise_rad`` times a
standard normal per axis [rad] (the convention of :meth:`helix_sim.plant.Plant.measure`).

Randomness
----------
``seed`` seeds three independent streams (noise, latency, drops). Every taken frame draws
from all three, dropped or not, so a change of ``drop_probability`` does not change the noise
of the frames that survive, and two models with one seed are identical.

All times are in seconds on one clock (the ROS clock of the node, simulated time under
``use_sim_time``).
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from helix_core.rotations import quat_from_rotvec, quat_multiply, quat_normalize


def _number(name: str, value, *, minimum: float | None = None, allow_inf: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} must be a number, got {value!r}")
    value = float(value)
    if math.isnan(value) or (math.isinf(value) and not (allow_inf and value > 0)):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if minimum is not None and value < minimum:
        raise ValueError(f"{name} must be >= {minimum:g}, got {value!r}")
    return value


@dataclass(frozen=True)
class CameraParams:
    """Parameters of the camera stand-in; validated on construction.

    Attributes
    ----------
    rate_hz : float
        Frame rate [Hz], > 0.
    position_noise_m : float
        Standard deviation of the position noise per world axis [m], >= 0.
    angle_noise_rad : float
        Standard deviation of each body-frame rotation-vector component of the orientation
        noise [rad], >= 0.
    latency_min_s, latency_max_s : float
        Bounds of the uniform latency from the time a pose was true to its release [s];
        ``0 <= latency_min_s <= latency_max_s``.
    drop_probability : float
        Probability that a frame is lost, in [0, 1).
    outage_start_s : float
        Start of a camera outage [s, node clock]; finite.
    outage_duration_s : float
        Length of the outage [s], >= 0 (0: none; ``inf``: until changed).
    seed : int
        Seed of all randomness, >= 0.
    """

    rate_hz: float = 30.0
    position_noise_m: float = 2.0e-6
    angle_noise_rad: float = 0.002
    latency_min_s: float = 0.020
    latency_max_s: float = 0.050
    drop_probability: float = 0.05
    outage_start_s: float = 0.0
    outage_duration_s: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        rate = _number("rate_hz", self.rate_hz)
        if rate <= 0.0:
            raise ValueError(f"rate_hz must be > 0, got {self.rate_hz!r}")
        object.__setattr__(self, "rate_hz", rate)
        for name in ("position_noise_m", "angle_noise_rad", "latency_min_s", "latency_max_s"):
            object.__setattr__(self, name, _number(name, getattr(self, name), minimum=0.0))
        if self.latency_min_s > self.latency_max_s:
            raise ValueError(
                f"latency_min_s ({self.latency_min_s:g}) must not exceed "
                f"latency_max_s ({self.latency_max_s:g})"
            )
        drop = _number("drop_probability", self.drop_probability, minimum=0.0)
        if drop >= 1.0:
            raise ValueError(f"drop_probability must be below 1, got {self.drop_probability!r}")
        object.__setattr__(self, "drop_probability", drop)
        object.__setattr__(self, "outage_start_s", _number("outage_start_s", self.outage_start_s))
        object.__setattr__(
            self,
            "outage_duration_s",
            _number("outage_duration_s", self.outage_duration_s, minimum=0.0, allow_inf=True),
        )
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {self.seed!r}")

    @property
    def period_s(self) -> float:
        """Time between frames [s]."""
        return 1.0 / self.rate_hz

    def in_outage(self, t_s: float) -> bool:
        """True if a frame stamped ``t_s`` falls in the outage."""
        return (
            self.outage_duration_s > 0.0
            and self.outage_start_s <= t_s < self.outage_start_s + self.outage_duration_s
        )

    def replace(self, **changes) -> CameraParams:
        """A validated copy with ``changes``."""
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class Frame:
    """A pose as the camera delivers it.

    Attributes
    ----------
    stamp_s : float
        Time at which the pose was true [s] (the stamp to publish).
    release_s : float
        Time at which the frame is delivered [s], ``>= stamp_s + latency_min_s``.
    position_m : np.ndarray, shape (3,)
        World position with noise [m].
    orientation_xyzw : np.ndarray, shape (4,)
        World-from-body unit quaternion with noise.
    """

    stamp_s: float
    release_s: float
    position_m: np.ndarray
    orientation_xyzw: np.ndarray

    @property
    def latency_s(self) -> float:
        """``release_s - stamp_s`` [s]."""
        return self.release_s - self.stamp_s


@dataclass
class CameraCounts:
    """What the camera did so far: frames taken, dropped at random, lost to the outage,
    released."""

    taken: int = 0
    dropped: int = 0
    outage: int = 0
    released: int = 0


class CameraModel:
    """The camera: offer it true poses, collect the frames that are due.

    Parameters
    ----------
    params : CameraParams
    """

    def __init__(self, params: CameraParams = CameraParams()) -> None:
        if not isinstance(params, CameraParams):
            raise ValueError("params must be a CameraParams")
        self._params = params
        noise_seed, latency_seed, drop_seed = np.random.SeedSequence(params.seed).spawn(3)
        self._noise_rng = np.random.default_rng(noise_seed)
        self._latency_rng = np.random.default_rng(latency_seed)
        self._drop_rng = np.random.default_rng(drop_seed)
        self._next_frame_s: float | None = None
        self._last_stamp_s = -math.inf
        self._last_release_s = -math.inf
        self._in_flight: deque[Frame] = deque()
        self.counts = CameraCounts()

    @property
    def params(self) -> CameraParams:
        return self._params

    def set_params(self, params: CameraParams) -> None:
        """Use ``params`` from the next frame on. Frames in flight, the frame schedule and
        the random streams are kept (the seed of a running camera does not change)."""
        if not isinstance(params, CameraParams):
            raise ValueError("params must be a CameraParams")
        self._params = params

    @property
    def in_flight(self) -> int:
        """Number of frames taken and not yet released."""
        return len(self._in_flight)

    @property
    def next_release_s(self) -> float | None:
        """Release time of the oldest frame in flight [s], or None."""
        return self._in_flight[0].release_s if self._in_flight else None

    def offer(self, stamp_s: float, position_m, orientation_xyzw) -> Frame | None:
        """Offer the true pose at ``stamp_s``; a frame is taken of it if one is due.

        Returns the frame put in flight, or None (no frame due, or the frame was lost).
        Stamps must increase; a stamp at or before the previous one is ignored.

        Raises
        ------
        ValueError
            For a non-finite stamp, position or orientation.
        """
        stamp_s = _number("stamp_s", stamp_s)
        position = np.array(position_m, dtype=float)
        if position.shape != (3,) or not np.all(np.isfinite(position)):
            raise ValueError(f"position_m must be 3 finite numbers, got {position_m!r}")
        orientation = quat_normalize(orientation_xyzw)
        if stamp_s <= self._last_stamp_s:
            return None
        self._last_stamp_s = stamp_s
        params = self._params
        period = params.period_s
        if self._next_frame_s is not None and stamp_s < self._next_frame_s - 1e-9:
            return None
        if self._next_frame_s is None or stamp_s >= self._next_frame_s + period:
            self._next_frame_s = stamp_s + period  # first frame, or restart after a gap
        else:
            self._next_frame_s += period
        return self._take(stamp_s, position, orientation)

    def _take(self, stamp_s: float, position: np.ndarray, orientation: np.ndarray) -> Frame | None:
        params = self._params
        self.counts.taken += 1
        position_noise = self._noise_rng.standard_normal(3)
        angle_noise = self._noise_rng.standard_normal(3)
        latency = self._latency_rng.uniform(params.latency_min_s, params.latency_max_s)
        dropped = self._drop_rng.random() < params.drop_probability
        if params.in_outage(stamp_s):
            self.counts.outage += 1
            return None
        if dropped:
            self.counts.dropped += 1
            return None
        if params.position_noise_m > 0.0:
            position = position + params.position_noise_m * position_noise
        if params.angle_noise_rad > 0.0:
            orientation = quat_normalize(
                quat_multiply(orientation, quat_from_rotvec(params.angle_noise_rad * angle_noise))
            )
        release = max(stamp_s + latency, self._last_release_s)
        self._last_release_s = release
        frame = Frame(stamp_s, release, position.copy(), orientation.copy())
        self._in_flight.append(frame)
        return frame

    def pop_due(self, now_s: float) -> list[Frame]:
        """The frames released at or before ``now_s``, oldest first (removed from flight)."""
        due = []
        while self._in_flight and self._in_flight[0].release_s <= now_s + 1e-12:
            due.append(self._in_flight.popleft())
        self.counts.released += len(due)
        return due
