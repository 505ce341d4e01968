"""A generic PID controller: output limits, anti-windup, derivative on measurement."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple


class PIDTerms(NamedTuple):
    """One update's error and terms (output units but the error)."""

    error: float = 0.0
    p: float = 0.0
    i: float = 0.0
    d: float = 0.0
    output: float = 0.0


@dataclass
class PID:
    """``output = kp e + ki ∫e dt - kd d(measurement)/dt``, with ``e = setpoint - measurement``.

    - The derivative acts on the measurement, not the error, so a setpoint step
      gives no derivative kick.
    - Anti-windup: the integral is clamped to ``integral_limit`` (in output units)
      and does not grow while the output is saturated in the error's direction.
    - The output is clamped to ``±output_limit``.
    """

    kp: float
    ki: float = 0.0
    kd: float = 0.0
    output_limit: float = math.inf
    integral_limit: float = math.inf

    def __post_init__(self) -> None:
        if self.output_limit <= 0 or self.integral_limit < 0:
            raise ValueError("output_limit must be positive and integral_limit 0 or more")
        self.reset()

    def reset(self) -> None:
        """Forget the integral and the last measurement (bumpless restart)."""
        self.integral = 0.0
        self._last_measurement: float | None = None
        self.error = self.p = self.i = self.d = self.output = 0.0
        self._snapshot: PIDTerms | None = None

    def update(self, setpoint: float, measurement: float, dt: float,
               rate: float | None = None) -> float:
        """The output for a new ``measurement``, ``dt`` seconds after the last; ``rate``,
        the measurement's rate of change, when the caller knows it better than the
        change since the last update tells (measurements of their own clocks)."""
        if dt <= 0:
            raise ValueError(f"dt must be positive, not {dt}")
        error = setpoint - measurement
        p = self.kp * error
        d = 0.0
        if rate is not None:
            d = -self.kd * rate
        elif self._last_measurement is not None:
            d = -self.kd * (measurement - self._last_measurement) / dt
        self._last_measurement = measurement
        candidate = self.integral + self.ki * error * dt
        candidate = max(-self.integral_limit, min(self.integral_limit, candidate))
        unclamped = p + candidate + d
        saturated = abs(unclamped) > self.output_limit
        # integrate only when that does not push a saturated output further out
        if not saturated or math.copysign(1, unclamped) != math.copysign(1, error):
            self.integral = candidate
        output = max(-self.output_limit, min(self.output_limit, p + self.integral + d))
        self.error, self.p, self.i, self.d, self.output = error, p, self.integral, d, output
        self._snapshot = None
        return output

    def snapshot(self) -> PIDTerms:
        """The last update's error and terms, for telemetry: the same object until the
        next update or reset."""
        if self._snapshot is None:
            self._snapshot = PIDTerms(self.error, self.p, self.i, self.d, self.output)
        return self._snapshot

    def terms(self) -> dict[str, float]:
        """The last update's error and terms by name."""
        return self.snapshot()._asdict()
