"""The one pose-sensor model (a camera localizer), ROS-free: frame rate, latency with jitter,
dropped frames, outages, position and angle noise.

The plant's sensor (:class:`helix_sim.plant.Plant`), the headless closed-loop runner
(:mod:`helix_experiments.closed_loop`) and the ``camera_standin`` node all use this model with
the parameters of :class:`helix_sim.params.SensorParams` (the flat namespace names
``pose_rate_hz``, ``latency_s``, ``latency_jitter_s``, ``frame_drop_probability``,
``position_noise_m``, ``angle_noise_rad``, ``outage_start_s``, ``outage_duration_s``). It is
offered true poses and hands back the frames a camera pipeline would deliver, each at the
time it would arrive.

Timing
------
Frames are *captured* on a grid ``t0 + k / pose_rate_hz`` (``t0`` the first offered stamp):
the frame of grid time ``t_k`` shows the first offered true pose whose stamp reaches
``t_k``, so an owner that offers the pose exactly at :attr:`CameraModel.next_capture_s`
(the headless runner does) captures exactly on the grid. After a gap in the input longer
than a period, the grid restarts at the next input. A frame keeps the stamp of the true
pose it shows (the time the pose was true, as a real localizer stamps a pose with the
exposure time of its image). It is *delivered* ``latency`` later, ``latency`` uniform in
``latency_s +- latency_jitter_s``, and never before an earlier frame (first in, first out),
so delivered stamps increase.

Losses
------
Each captured frame is lost with probability ``frame_drop_probability`` (independently).
Frames whose stamp lies in ``[outage_start_s, outage_start_s + outage_duration_s)`` are all
lost (an outage: cable, exposure, tracking lost). An outage set on a running sensor
(:meth:`CameraModel.set_params`) also loses the frames of its window still in flight, and is
refused if it would begin at or before a frame already delivered: that frame is out.

Noise
-----
Position: ``position_noise_m`` times a standard normal per world axis [m]. Orientation: the
true quaternion times that of a body-frame rotation vector with ``angle_noise_rad`` times a
standard normal per axis [rad].

Randomness
----------
The seed seeds three independent streams (noise, latency, drops). Every captured frame draws
from all three, dropped or not, so a change of ``frame_drop_probability`` does not change the
noise of the frames that survive, and two models with one seed are identical. The draws are
made in blocks of frames (numpy fills a block in the order single draws would: the same
numbers, at a fraction of the calls).

All times are in seconds on one clock (plant time headless; the ROS clock of a node).
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from helix_core.parameters import ParamSpec, check_fields
from helix_core.rotations import quat_from_rotvec, quat_multiply, quat_normalize
from helix_sim.params import SENSOR_PARAMETERS, SensorParams

_TIME_EPS_S = 1e-9
#: Frames' worth of random numbers drawn at a time.
_DRAW_BLOCK_FRAMES = 256


@dataclass(frozen=True)
class CameraParams(SensorParams):
    """The ``camera_standin`` node's parameters: the sensor of :class:`SensorParams`, under
    the same names, with a camera's defaults (30 Hz, 2 um / 2 mrad, 35 +- 15 ms, i.e. 20-50 ms,
    5 % of the frames lost), and the seed of its randomness."""

    pose_rate_hz: float = 30.0
    latency_s: float = 0.035
    latency_jitter_s: float = 0.015
    frame_drop_probability: float = 0.05
    position_noise_m: float = 2.0e-6
    angle_noise_rad: float = 0.002
    seed: int = 0

    def __post_init__(self) -> None:
        super().__post_init__()
        check_fields(self, (SEED_PARAMETER,))

    def replace(self, **changes) -> CameraParams:
        """A validated copy with ``changes``."""
        return dataclasses.replace(self, **changes)


#: The seed of a camera's randomness (read-only on the node: a restart takes a new one).
SEED_PARAMETER = ParamSpec(
    "seed", "int", 0, "seed of all randomness", low=0, high=2**31 - 1, read_only=True
)

#: The ``camera_standin`` node's parameters: the flat namespace's sensor specs (the
#: simulator's, ``experiment``'s and ``open_loop``'s names and ranges) with the camera's
#: defaults, and the seed.
CAMERA_PARAMETERS: tuple[ParamSpec, ...] = tuple(
    dataclasses.replace(spec, default=getattr(CameraParams(), spec.name))
    for spec in SENSOR_PARAMETERS
) + (SEED_PARAMETER,)


class Frame(NamedTuple):
    """A pose as the sensor delivers it (a named tuple: one per frame).

    Attributes
    ----------
    stamp_s : float
        Time at which the pose was true [s] (the stamp to publish).
    release_s : float
        Time at which the frame is delivered [s], ``>= stamp_s``.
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
    """What the sensor did so far: frames taken, dropped at random, lost to the outage,
    released."""

    taken: int = 0
    dropped: int = 0
    outage: int = 0
    released: int = 0


def _sensor_params(params) -> SensorParams:
    if isinstance(params, SensorParams):  # a CameraParams is one too
        return params
    raise ValueError("params must be a SensorParams or a CameraParams")


class CameraModel:
    """The sensor: offer it true poses, collect the frames that are due.

    Parameters
    ----------
    params : SensorParams or CameraParams
        A :class:`CameraParams` brings its own seed.
    seed : int or numpy.random.SeedSequence, optional
        Seed of all randomness (ignored for a :class:`CameraParams`, which has one).
    """

    def __init__(self, params: SensorParams | CameraParams = CameraParams(), seed=0) -> None:
        self._params = _sensor_params(params)
        if isinstance(params, CameraParams):
            seed = params.seed
        sequence = (
            seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        )
        noise_seed, latency_seed, drop_seed = sequence.spawn(3)
        self._rngs = tuple(np.random.default_rng(s) for s in (noise_seed, latency_seed, drop_seed))
        self._draws: list[tuple[list[float], float, float]] = []  # next frame's last
        self._grid_start_s: float | None = None
        self._grid_index = 0
        self._last_stamp_s = -math.inf
        self._last_release_s = -math.inf
        self._last_released_stamp_s = -math.inf
        self._in_flight: deque[Frame] = deque()
        self.counts = CameraCounts()

    @property
    def params(self) -> SensorParams | CameraParams:
        """The parameters as given."""
        return self._params

    def set_params(self, params: SensorParams | CameraParams) -> None:
        """Use ``params`` from the next frame on. The frame grid and the random streams are
        kept (the seed of a running sensor does not change), and so are the frames in flight,
        except those stamped inside a newly set outage.

        Raises
        ------
        ValueError
            For a changed outage window (``outage_duration_s`` > 0) that begins at or before
            the stamp of the newest frame already delivered, unless the window in force covers
            that frame too (lengthening or shortening an outage that has begun is fine).
        """
        sensor = _sensor_params(params)
        newest = self._last_released_stamp_s
        before = self._params
        window = (sensor.outage_start_s, sensor.outage_duration_s)
        if (
            sensor.outage_duration_s > 0.0
            and window != (before.outage_start_s, before.outage_duration_s)
            and sensor.outage_start_s <= newest
            and not before.in_outage(newest)
        ):
            raise ValueError(
                f"an outage from {sensor.outage_start_s:.3f} s for {sensor.outage_duration_s:g} "
                f"s would begin at or before the newest frame already delivered (stamped "
                f"{newest:.3f} s): choose a later outage_start_s"
            )
        kept = deque(frame for frame in self._in_flight if not sensor.in_outage(frame.stamp_s))
        self.counts.outage += len(self._in_flight) - len(kept)
        self._in_flight = kept
        if self._grid_start_s is not None and sensor.pose_rate_hz != before.pose_rate_hz:
            # The next capture stays where it is; the new period applies from there.
            self._grid_start_s, self._grid_index = self.next_capture_s, 0
        self._params = sensor

    @property
    def in_flight(self) -> int:
        """Number of frames taken and not yet released."""
        return len(self._in_flight)

    @property
    def next_release_s(self) -> float | None:
        """Release time of the oldest frame in flight [s], or None."""
        return self._in_flight[0].release_s if self._in_flight else None

    @property
    def next_capture_s(self) -> float | None:
        """Grid time of the next capture [s] (None before the first offer)."""
        if self._grid_start_s is None:
            return None
        return self._grid_start_s + self._grid_index * self._params.period_s

    def offer(self, stamp_s: float, position_m, orientation_xyzw) -> Frame | None:
        """Offer the true pose at ``stamp_s``; a frame is taken of it if one is due.

        Returns the frame put in flight, or None (no frame due, or the frame was lost).
        Stamps must increase; a stamp at or before the previous one is ignored.

        Raises
        ------
        ValueError
            For a non-finite stamp, position or orientation.
        """
        try:
            stamp_s = float(stamp_s)
            position = tuple(map(float, position_m))
            orientation = tuple(map(float, orientation_xyzw))
        except (TypeError, ValueError):
            stamp_s, position, orientation = math.nan, (), ()
        if not math.isfinite(stamp_s):
            raise ValueError(f"stamp_s must be finite, got {stamp_s!r}")
        if len(position) != 3 or not all(map(math.isfinite, position)):
            raise ValueError(f"position_m must be 3 finite numbers, got {position_m!r}")
        x, y, z, w = orientation if len(orientation) == 4 else (math.nan,) * 4
        if not abs(x * x + y * y + z * z + w * w - 1.0) <= 1e-12:
            orientation = tuple(quat_normalize(orientation_xyzw).tolist())  # raises if bad
        if stamp_s <= self._last_stamp_s:
            return None
        self._last_stamp_s = stamp_s
        due = self.next_capture_s
        if due is not None and stamp_s < due - _TIME_EPS_S:
            return None
        if due is None or stamp_s >= due + self._params.period_s:
            self._grid_start_s, self._grid_index = stamp_s, 1  # first frame, or after a gap
        else:
            self._grid_index += 1
        return self._take(stamp_s, position, orientation)

    def _draw(self) -> tuple[list[float], float, float]:
        """One frame's random numbers: 6 standard normals (position, rotation vector), a
        uniform in [0, 1) for the latency, one for the drop."""
        if not self._draws:
            noise_rng, latency_rng, drop_rng = self._rngs
            block = zip(
                noise_rng.standard_normal((_DRAW_BLOCK_FRAMES, 6)).tolist(),
                latency_rng.random(_DRAW_BLOCK_FRAMES).tolist(),
                drop_rng.random(_DRAW_BLOCK_FRAMES).tolist(),
            )
            self._draws = list(block)[::-1]
        return self._draws.pop()

    def _take(self, stamp_s: float, position: tuple, orientation: tuple) -> Frame | None:
        sensor = self._params
        self.counts.taken += 1
        noise, latency_u, drop_u = self._draw()
        low = sensor.latency_s - sensor.latency_jitter_s
        latency = low + (sensor.latency_s + sensor.latency_jitter_s - low) * latency_u
        dropped = drop_u < sensor.frame_drop_probability
        if sensor.in_outage(stamp_s):
            self.counts.outage += 1
            return None
        if dropped:
            self.counts.dropped += 1
            return None
        position_array = np.array(position)
        orientation_array = np.array(orientation)
        if sensor.position_noise_m > 0.0:
            position_array += sensor.position_noise_m * np.array(noise[:3])
        if sensor.angle_noise_rad > 0.0:
            orientation_array = quat_normalize(
                quat_multiply(
                    orientation, quat_from_rotvec(sensor.angle_noise_rad * np.array(noise[3:]))
                )
            )
        release = max(stamp_s + max(latency, 0.0), self._last_release_s)
        self._last_release_s = release
        frame = Frame(stamp_s, release, position_array, orientation_array)
        self._in_flight.append(frame)
        return frame

    def pop_due(self, now_s: float) -> list[Frame]:
        """The frames released at or before ``now_s``, oldest first (removed from flight)."""
        due = []
        while self._in_flight and self._in_flight[0].release_s <= now_s + 1e-12:
            due.append(self._in_flight.popleft())
        if due:
            self.counts.released += len(due)
            self._last_released_stamp_s = due[-1].stamp_s
        return due
