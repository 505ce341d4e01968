"""Speed profiles, free of the mouse: the shapes that motion follows.

- :class:`ArcProfile`: a smooth quarter turn whose curvature eases in and out;
- :func:`trapezoid_s`: the time of a straight driven as a trapezoid of speed;
- :class:`BrakingCurve`: the PWM that tracks ``w = sqrt(w_end² + 2 a d)`` to a mark;
- :class:`RateWindow`: a rate of change measured over the last few samples.

Nothing here knows the maze or the FSM; every number comes in as an argument.
"""

from __future__ import annotations

import math
from collections import deque

ARC_BISECTION_STEPS = 50
ARC_INTEGRATION_STEPS = 200
ARC_CURVATURE_RANGE = (1e-3, 1e4)
"""Peak curvatures (1/m) the bisection for a smooth turn's size searches between."""


class ArcProfile:
    """A smooth quarter turn that ends ``size_m`` ahead and ``size_m`` aside of where it
    starts: the curvature ramps up over the first ``EASE`` of the way, holds, and
    ramps down over the last, so that the wheels' speeds change without a step."""

    EASE = 0.25

    def __init__(self, size_m: float):
        lo, hi = ARC_CURVATURE_RANGE  # bisect on the forward displacement
        for _ in range(ARC_BISECTION_STEPS):
            self._set(math.sqrt(lo * hi))
            steps = ARC_INTEGRATION_STEPS
            ds = self.length_m / steps
            forward = sum(math.cos(self.angle((i + 0.5) * ds)) * ds for i in range(steps))
            lo, hi = (self.peak_curvature, hi) if forward > size_m else (lo, self.peak_curvature)

    def _set(self, peak_curvature: float) -> None:
        self.peak_curvature = peak_curvature
        self.length_m = math.pi / 2 / peak_curvature / (1 - self.EASE)
        self.ease_m = self.EASE * self.length_m

    def curvature(self, s: float) -> float:
        """Curvature (1/m) after ``s`` metres."""
        if not 0 <= s <= self.length_m:
            return 0.0
        return self.peak_curvature * min(1.0, s / self.ease_m, (self.length_m - s) / self.ease_m)

    def angle(self, s: float) -> float:
        """Heading change (rad) after ``s`` metres: the curvature's integral."""
        k, length, ease = self.peak_curvature, self.length_m, self.ease_m
        s = max(0.0, min(length, s))
        if s <= ease:
            return k * s * s / (2 * ease)
        if s <= length - ease:
            return k * ease / 2 + k * (s - ease)
        return math.pi / 2 - k * (length - s) ** 2 / (2 * ease)


def trapezoid_s(distance: float, v0: float, v1: float, v_max: float, accel: float,
                decel: float) -> float:
    """Seconds to drive ``distance`` from speed ``v0`` to ``v1``, accelerating and
    braking at the given rates, no faster than ``v_max``."""
    v_max = max(v_max, v0, v1)
    d_up = (v_max ** 2 - v0 ** 2) / (2 * accel)
    d_down = (v_max ** 2 - v1 ** 2) / (2 * decel)
    cruise_s = (distance - d_up - d_down) / v_max
    if cruise_s < 0:  # too short to reach v_max: a peak in between
        v_max = math.sqrt(max(v0 ** 2, v1 ** 2, (2 * accel * decel * distance + decel * v0 ** 2
                                                  + accel * v1 ** 2) / (accel + decel)))
        cruise_s = 0.0
    return (v_max - v0) / accel + (v_max - v1) / decel + cruise_s


class BrakingCurve:
    """PWM that brings a wheel to rest on a mark, or down to a speed there.

    Tracks the braking curve ``w = sqrt(w_end² + 2 a d)``: feedforward from the
    motor calibration (``offset_pwm`` plus ``pwm_per_rad_s`` per rad/s) and
    speed feedback (``speed_kp``), so that the mouse brakes actively instead of
    coasting on the motors' back-EMF, and corrects an overshoot backwards. Never
    more than ``brake_pwm`` below the back-EMF: beyond that the wheels lock and
    skid, and the encoders stop counting distance.

    Along the curve the wheels decelerate, which the steady-speed calibration alone
    does not ask of them: a wheel follows its PWM's steady speed ``lag_s`` behind, so
    the feedforward aims that much lower (``lag_s`` times the curve's deceleration).
    Without it the speed feedback alone pulls the wheel down, a steady error behind
    the curve: the classic mouse entered its turns 0.08 m/s (20%) fast at 2.64 m/s²."""

    def __init__(self, *, offset_pwm: float, pwm_per_rad_s: float, speed_kp: float,
                 brake_pwm: float, tolerance_rad: float, stopped_rad_s: float,
                 lag_s: float = 0.0):
        self.offset_pwm, self.pwm_per_rad_s, self.lag_s = offset_pwm, pwm_per_rad_s, lag_s
        self.speed_kp, self.brake_pwm = speed_kp, brake_pwm
        self.tolerance_rad, self.stopped_rad_s = tolerance_rad, stopped_rad_s

    def pwm(self, cap_pwm: float, remaining_rad: float, speed: float, decel_rad_s2: float,
            end_speed: float = 0.0, brake_pwm: float | None = None) -> float | None:
        """PWM (within ``±cap_pwm``) with ``remaining_rad`` wheel radians to go at ``speed``
        (rad/s), braking at ``decel_rad_s2`` to ``end_speed``; None once stopped on the
        mark (never when an end speed is asked for). ``brake_pwm``: this braking's own
        limit below the back-EMF (a harder braking needs more), else the curve's."""
        lead = self.lag_s * decel_rad_s2  # the steady speed the wheel lags by on the curve
        if end_speed:
            allowed = math.sqrt(end_speed ** 2 + 2 * decel_rad_s2 * max(0.0, remaining_rad))
            aimed = max(0.0, allowed - lead) if remaining_rad > 0 else allowed
        elif abs(remaining_rad) <= self.tolerance_rad and abs(speed) < self.stopped_rad_s:
            return None
        else:
            allowed = math.copysign(math.sqrt(2 * decel_rad_s2 * abs(remaining_rad)),
                                    remaining_rad)
            aimed = math.copysign(max(0.0, abs(allowed) - lead), allowed)
        pwm = (math.copysign(self.offset_pwm, allowed) + self.pwm_per_rad_s * aimed
               + self.speed_kp * (allowed - speed))
        emf = self.pwm_per_rad_s * speed
        brake = self.brake_pwm if brake_pwm is None else brake_pwm
        if speed > 0:
            pwm = max(pwm, emf - brake)
        elif speed < 0:
            pwm = min(pwm, emf + brake)
        return max(-cap_pwm, min(cap_pwm, pwm))


class RateWindow:
    """The rate of change of a value over its last ``samples`` samples."""

    def __init__(self, samples: int):
        self._history: deque[tuple[float, float]] = deque(maxlen=samples)

    def clear(self) -> None:
        self._history.clear()

    def rate(self, t: float, value: float) -> float:
        """Add the sample (``value`` at ``t`` seconds); its rate per second since the
        oldest one kept, 0 while time has not moved on."""
        history = self._history
        history.append((t, value))
        t0, v0 = history[0]
        if t <= t0:
            return 0.0
        return (value - v0) / (t - t0)
