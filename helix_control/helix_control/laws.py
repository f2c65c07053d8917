"""Orientation control laws: helix errors in, helix rates out (ROS-free).

Every law has the same small interface (:class:`Law`): ``reset()``, ``update(errors, dt_s)``
returning the three helix rates [Hz], and ``gains`` returning ``(kp, ki)`` in use. Errors are
the dimensionless ``E_1..E_3`` of :func:`helix_control.geometry.helix_errors` (sum zero); a
positive error asks its helix to spin up. Every law returns rates that sum to zero (a pure
rotation, eq 26) and saturates them with :func:`saturate_rates`, which scales all three
together instead of clipping them apart, so the sum stays zero and the turn keeps its axis.

Rates come back as a tuple of three floats, from the laws and from the helpers here alike:
this is the controller's per-pose path, and with the caches cold between poses the step's
numpy calls cost tens of microseconds, more than a law's arithmetic (``bench/pose_path.py``).
Wrap them in ``numpy.asarray`` for array arithmetic (``2 * rates`` repeats a tuple).

PI laws follow python-control's split between output and state update
(:func:`pi_output`, :func:`pi_state_update`) and use back-calculation anti-windup: the
integral is driven by ``(saturated - unsaturated) / antiwindup_time_s`` as well as by
``ki * error``.
"""

from __future__ import annotations

import math
from typing import Protocol

from helix_control.fuzzy import FuzzySpec, GainSurface
from helix_control.geometry import heading_error_from_errors_rad
from helix_core.validation import positive_number

Rates = tuple[float, float, float]


def saturate_rates(rates_hz, omega_max_hz: float) -> Rates:
    """``rates_hz`` scaled so that no magnitude exceeds ``omega_max_hz``.

    Scaling (not clipping) keeps the ratios, hence ``sum(rates) == 0`` and the rotation axis.

    Parameters
    ----------
    rates_hz : three numbers [Hz]
    omega_max_hz : float
        Limit of each helix rate [Hz], > 0.
    """
    w1, w2, w3 = map(float, rates_hz)
    peak = max(abs(w1), abs(w2), abs(w3))
    if peak <= omega_max_hz:
        return w1, w2, w3
    scale = omega_max_hz / peak
    return w1 * scale, w2 * scale, w3 * scale


def saturate_about(common_hz: float, deviation_hz, omega_max_hz: float) -> Rates:
    """``common + s * deviation`` with the largest ``s`` in [0, 1] that respects the limit.

    For swimming with a heading correction: ``deviation`` sums to zero, so the rate sum (the
    forward speed) stays ``3 * common``; only the correction is scaled down. ``common`` is
    clipped to ``[-omega_max_hz, omega_max_hz]`` first.
    """
    c = min(max(float(common_hz), -omega_max_hz), omega_max_hz)
    d = tuple(map(float, deviation_hz))
    if len(d) != 3:
        raise ValueError(f"deviation_hz must be 3 numbers, got {deviation_hz!r}")
    scale = 1.0
    for value in d:
        if value > 0.0:
            scale = min(scale, (omega_max_hz - c) / value)
        elif value < 0.0:
            scale = min(scale, (-omega_max_hz - c) / value)
    scale = max(scale, 0.0)
    return c + scale * d[0], c + scale * d[1], c + scale * d[2]


def in_place_rates(rates_hz, efficiency, omega_max_hz: float) -> Rates:
    """Zero-sum helix rates ``rates_hz`` [Hz] (a turn in place of the nominal helices) made
    a turn in place of the actual ones: helix ``i``'s rate times ``mean(efficiency) /
    efficiency[i]`` (actual / nominal thrust), so that the net thrust ``sum e_i w_i`` stays
    zero and the turn keeps its axis (equal efficiencies change nothing); scaled down
    together if the limit needs it (:func:`saturate_about`). A weak helix otherwise makes
    the turn swim: near the goal the robot circles it."""
    e1, e2, e3 = map(float, efficiency)
    mean = (e1 + e2 + e3) / 3.0
    w1, w2, w3 = map(float, rates_hz)
    return saturate_about(0.0, (w1 * mean / e1, w2 * mean / e2, w3 * mean / e3), omega_max_hz)


def bias_cancelling_rates(
    rates_hz,
    omega_bias_radps,
    plant,
    fraction: float,
    omega_max_hz: float,
    efficiency=(1.0, 1.0, 1.0),
) -> Rates:
    """``rates_hz`` [Hz] plus the zero-sum helix rates whose body turn (eqs 22-23) cancels
    ``fraction`` of the body angular-velocity bias ``omega_bias_radps`` [rad/s] about body y
    and z (the roll about x is left), each helix's share divided by its thrust
    ``efficiency`` (actual / nominal; 1 = the nominal model) so that the turn and the zero
    net thrust hold for the actual helices; the rate sum is kept and the deviation from it
    scaled down if the limit needs it (:func:`saturate_about`)."""
    w1, w2, w3 = map(float, rates_hz)
    e1, e2, e3 = map(float, efficiency)
    _, bias_y, bias_z = omega_bias_radps
    pitch_hz = -fraction * bias_y / plant.c3  # 2 d1 - d2 - d3
    yaw_hz = -fraction * bias_z / (plant.yaw_sign * plant.c4)  # d2 - d3
    common = (w1 + w2 + w3) / 3.0
    d1 = pitch_hz / 3.0
    d2, d3 = (yaw_hz - d1) / 2.0, (-yaw_hz - d1) / 2.0
    return saturate_about(
        common,
        (w1 - common + d1 / e1, w2 - common + d2 / e2, w3 - common + d3 / e3),
        omega_max_hz,
    )


def pi_output(kp_hz: float, integral_hz, error):
    """Unsaturated PI output ``kp * error + integral`` [Hz]."""
    return kp_hz * error + integral_hz


def pi_state_update(
    integral_hz, error, ki_hz_per_s, dt_s: float, saturation_excess_hz, antiwindup_time_s: float
):
    """Next integral state (forward Euler) with back-calculation anti-windup.

    ``integral += dt * (ki * error + (saturated - unsaturated) / antiwindup_time_s)``;
    ``saturation_excess_hz`` is ``saturated - unsaturated`` (zero while unsaturated, and of
    the opposite sign to the output while saturated, so it bleeds the integral off).
    """
    return integral_hz + dt_s * (ki_hz_per_s * error + saturation_excess_hz / antiwindup_time_s)


class Law(Protocol):
    """What the mission needs from an orientation law."""

    name: str

    def reset(self) -> None:
        """Forget all internal state (integrals, filters, switch state)."""

    def update(self, errors, dt_s: float) -> Rates:
        """Rates [Hz], three floats, sum zero, ``|w| <= omega_max_hz``; ``dt_s = 0`` freezes
        states."""

    @property
    def gains(self) -> tuple[float, float]:
        """``(kp [Hz], ki [Hz/s])`` used by the last update."""

    @property
    def active(self) -> str:
        """Name of the law that produced the last output (``"p"``, ``"pi"``, ``"fuzzy_pi"``)."""


def _as_errors(errors) -> tuple[float, float, float]:
    try:
        e = tuple(map(float, errors))
    except (TypeError, ValueError):
        e = None
    if e is None or len(e) != 3:
        raise ValueError(f"errors must be 3 numbers, shape (3,), got {errors!r}")
    return e


class PLaw:
    """``w_i = gain * E_i``, one gain on all three errors, then :func:`saturate_rates`.

    Parameters
    ----------
    gain_hz : float
        Rate per unit error [Hz]. ``gain = omega_max`` makes the rates reach the limit when
        ``|E_i| = 1`` (a 90 degree or larger error on helix ``i``'s axis).
    omega_max_hz : float
    """

    name = "p"

    def __init__(self, gain_hz: float, omega_max_hz: float):
        self.gain_hz = positive_number("gain_hz", gain_hz)
        self.omega_max_hz = positive_number("omega_max_hz", omega_max_hz)

    def reset(self) -> None:
        pass

    def update(self, errors, dt_s: float) -> Rates:
        gain = self.gain_hz
        e1, e2, e3 = _as_errors(errors)
        return saturate_rates((gain * e1, gain * e2, gain * e3), self.omega_max_hz)

    @property
    def gains(self) -> tuple[float, float]:
        return self.gain_hz, 0.0

    @property
    def active(self) -> str:
        return self.name


class PILaw:
    """Fixed-gain PI on all three errors; integrals kept summing to zero.

    Parameters
    ----------
    kp_hz : float
        Proportional gain [Hz per unit error].
    ki_hz_per_s : float
        Integral gain [Hz per unit error per second].
    omega_max_hz : float
    antiwindup_time_s : float
        Back-calculation tracking time constant [s].
    """

    name = "pi"

    def __init__(
        self, kp_hz: float, ki_hz_per_s: float, omega_max_hz: float, antiwindup_time_s: float
    ):
        self.kp_hz = positive_number("kp_hz", kp_hz)
        self.ki_hz_per_s = positive_number("ki_hz_per_s", ki_hz_per_s)
        self.omega_max_hz = positive_number("omega_max_hz", omega_max_hz)
        self.antiwindup_time_s = positive_number("antiwindup_time_s", antiwindup_time_s)
        self.reset()

    def reset(self) -> None:
        self._integral_hz = (0.0, 0.0, 0.0)

    def update(self, errors, dt_s: float) -> Rates:
        e = _as_errors(errors)
        raw = tuple(pi_output(self.kp_hz, i, ek) for i, ek in zip(self._integral_hz, e))
        rates = saturate_rates(raw, self.omega_max_hz)
        i1, i2, i3 = (
            pi_state_update(i, ek, self.ki_hz_per_s, dt_s, w - r, self.antiwindup_time_s)
            for i, ek, w, r in zip(self._integral_hz, e, rates, raw)
        )
        mean = (i1 + i2 + i3) / 3.0
        self._integral_hz = (i1 - mean, i2 - mean, i3 - mean)
        return rates

    @property
    def gains(self) -> tuple[float, float]:
        return self.kp_hz, self.ki_hz_per_s

    @property
    def active(self) -> str:
        return self.name


class FuzzyPILaw:
    """The paper's fuzzy-PI: two PI controllers on ``E1`` and ``E2``, ``w3 = -w1 - w2``.

    Each controller gets its own ``Kp`` and ``Ki`` from the fuzzy system at every step, from
    ``|E_i|`` and a filtered ``d|E_i|/dt``. The integrals start at zero after :meth:`reset`
    (the mission and :class:`SwitchedLaw` reset on entry); anti-windup by back-calculation.

    Parameters
    ----------
    spec : FuzzySpec
        Input universes, output ranges (the paper's) and implication.
    kp_scale, ki_scale : float
        Factors on the fuzzy ``Kp`` and ``Ki`` outputs (1 = the paper's ranges).
    omega_max_hz : float
    derivative_filter_time_s : float
        Time constant of the first-order filter on ``d|E|/dt`` [s].
    antiwindup_time_s : float
    surface : GainSurface, optional
        The fast path to use (built from ``spec`` if omitted).
    reset_at_first_crossing : bool
        Zero each controller's integral the first time its error changes sign after
        :meth:`reset`: what it wound up on the way in would otherwise carry the robot past
        the goal and then hold it back for ``Kp / Ki`` seconds (the mission sets this with
        its estimator only).
    """

    name = "fuzzy_pi"

    def __init__(
        self,
        spec: FuzzySpec,
        kp_scale: float,
        ki_scale: float,
        omega_max_hz: float,
        derivative_filter_time_s: float,
        antiwindup_time_s: float,
        surface: GainSurface | None = None,
        reset_at_first_crossing: bool = False,
    ):
        self.spec = spec
        self.kp_scale = positive_number("kp_scale", kp_scale)
        self.ki_scale = positive_number("ki_scale", ki_scale)
        self.omega_max_hz = positive_number("omega_max_hz", omega_max_hz)
        self.derivative_filter_time_s = positive_number(
            "derivative_filter_time_s", derivative_filter_time_s
        )
        self.antiwindup_time_s = positive_number("antiwindup_time_s", antiwindup_time_s)
        self.surface = GainSurface(spec) if surface is None else surface
        self.reset_at_first_crossing = bool(reset_at_first_crossing)
        self.reset()

    def reset(self) -> None:
        self._integral_hz = [0.0, 0.0]
        self._rate_per_s = [0.0, 0.0]
        self._previous_abs: list[float] | None = None
        self._kp = [0.0, 0.0]
        self._ki = [0.0, 0.0]
        # Sign of each error so far (0: none yet; None: crossed, no more resets).
        self._error_sign: list[float | None] = [0.0, 0.0]

    def _reset_integral_at_crossing(self, errs) -> None:
        """Zero integral ``k`` when ``errs[k]`` first takes the other sign (once per reset)."""
        for k in range(2):
            sign = self._error_sign[k]
            if sign is None or errs[k] == 0.0:
                continue
            sign_now = math.copysign(1.0, errs[k])
            if sign * sign_now < 0.0:
                self._integral_hz[k] = 0.0
                self._error_sign[k] = None
            else:
                self._error_sign[k] = sign_now

    def update(self, errors, dt_s: float) -> Rates:
        e = _as_errors(errors)
        errs = e[:2]
        if self.reset_at_first_crossing:
            self._reset_integral_at_crossing(errs)
        magnitudes = (abs(errs[0]), abs(errs[1]))
        if self._previous_abs is not None and dt_s > 0.0:
            alpha = dt_s / (self.derivative_filter_time_s + dt_s)
            for k in range(2):
                raw = (magnitudes[k] - self._previous_abs[k]) / dt_s
                self._rate_per_s[k] += alpha * (raw - self._rate_per_s[k])
        if self._previous_abs is None or dt_s > 0.0:
            self._previous_abs = list(magnitudes)
        raw_rates = [0.0, 0.0]
        for k in range(2):
            kp, ki = self.surface.gains(magnitudes[k], self._rate_per_s[k])
            self._kp[k], self._ki[k] = kp * self.kp_scale, ki * self.ki_scale
            raw_rates[k] = pi_output(self._kp[k], self._integral_hz[k], errs[k])
        commanded = (raw_rates[0], raw_rates[1], -raw_rates[0] - raw_rates[1])
        rates = saturate_rates(commanded, self.omega_max_hz)
        if dt_s > 0.0:
            for k in range(2):
                self._integral_hz[k] = pi_state_update(
                    self._integral_hz[k],
                    errs[k],
                    self._ki[k],
                    dt_s,
                    rates[k] - commanded[k],
                    self.antiwindup_time_s,
                )
        return rates

    @property
    def gains(self) -> tuple[float, float]:
        """Mean ``(Kp, Ki)`` of the two controllers at the last update."""
        return 0.5 * (self._kp[0] + self._kp[1]), 0.5 * (self._ki[0] + self._ki[1])

    @property
    def gains_per_controller(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """``((Kp1, Ki1), (Kp2, Ki2))`` at the last update."""
        return (self._kp[0], self._ki[0]), (self._kp[1], self._ki[1])

    @property
    def integrals_hz(self) -> tuple[float, float]:
        return self._integral_hz[0], self._integral_hz[1]

    @property
    def active(self) -> str:
        return self.name


class SwitchedLaw:
    """The proposed controller: P above ``switch_angle_rad``, fuzzy-PI inside.

    The heading error is recovered from the errors themselves
    (:func:`helix_control.geometry.heading_error_from_errors_rad`). The fuzzy-PI takes over
    below ``switch_angle_rad`` (reset on every entry, so its integrals start at zero) and
    hands back to P only above ``switch_angle_rad + hysteresis_rad``, so noise at the
    boundary does not chatter.

    Parameters
    ----------
    coarse : PLaw
    fine : FuzzyPILaw
    switch_angle_rad : float
    hysteresis_rad : float
    """

    name = "proposed"

    def __init__(
        self, coarse: PLaw, fine: FuzzyPILaw, switch_angle_rad: float, hysteresis_rad: float
    ):
        self.coarse = coarse
        self.fine = fine
        self.switch_angle_rad = positive_number("switch_angle_rad", switch_angle_rad)
        if (
            isinstance(hysteresis_rad, bool)
            or not math.isfinite(hysteresis_rad)
            or hysteresis_rad < 0
        ):
            raise ValueError(f"hysteresis_rad must be finite and >= 0, got {hysteresis_rad!r}")
        self.hysteresis_rad = float(hysteresis_rad)
        self._fine_active = False

    def reset(self) -> None:
        self._fine_active = False
        self.coarse.reset()
        self.fine.reset()

    def update(self, errors, dt_s: float) -> Rates:
        angle = heading_error_from_errors_rad(_as_errors(errors))
        if self._fine_active and angle > self.switch_angle_rad + self.hysteresis_rad:
            self._fine_active = False
        elif not self._fine_active and angle < self.switch_angle_rad:
            self._fine_active = True
            self.fine.reset()
        if self._fine_active:
            return self.fine.update(errors, dt_s)
        return self.coarse.update(errors, dt_s)

    @property
    def gains(self) -> tuple[float, float]:
        return self.fine.gains if self._fine_active else self.coarse.gains

    @property
    def active(self) -> str:
        return self.fine.name if self._fine_active else self.coarse.name
