"""The motor balance: each motor's wheel speed per PWM above the dead band, measured
while cruising, and the trim that makes the two motors alike.

Two gearmotors of one batch differ by some percent in what a given duty drives.
On a straight the PIDs take the difference out, but a smooth turn steers by
feedforward and a PD on its heading lag: a weak motor leaves the turn degrees
behind its profile, and the heading it holds at the exit as far off, a few
millimetres that add up turn after turn. A careful builder measures each motor's
speed per volt and trims the duty; this does the same, in flight.

It measures the plant, not the controllers: the counts each wheel turned against
the duty it was given, summed over the settled cruise periods of the search so far
(BALANCE_SETTLE_CELLS into each straight), so it does not chase its own correction;
on matched motors it settles within a few tenths of a percent of one. It applies
once BALANCE_MIN_SAMPLE_S of cruising is summed, never beyond BALANCE_LIMIT. One
cruise duty cannot tell a gain from a dead band: a difference in gearbox drag is
trimmed as if it were a gain.
"""

from __future__ import annotations

import math

from .hal import PWM_MAX

BALANCE_MIN_SAMPLE_S = 1.0
"""Cruise seconds summed before the trim applies (a few straights of the search). Less
leaves matched motors trimmed by a percent or more at first; more leaves a half-size
mouse with motors 14% apart touching in the first turns of its search."""
BALANCE_SETTLE_CELLS = 0.5
"""A straight is sampled only this far (in cells) past its start: out of a turn the
wheels are still changing speed, and counts that lag their duty would bias the gains."""
BALANCE_LIMIT = 0.15
"""The largest trim either way: beyond it the motors are not a pair, or a wheel is
blocked, and the PIDs are left to it."""

PWM = tuple[int, int]


class MotorBalance:
    """Each motor's counts per PWM-second above ``dead_band_pwm``, and the duty trim."""

    def __init__(self, dead_band_pwm: float):
        self.dead_band_pwm = dead_band_pwm
        self.sample_s = 0.0
        """Cruise time summed so far (s)."""
        self.gains = (1.0, 1.0)
        """Each motor's speed per PWM against the pair's mean (left, right); 1, 1 until
        BALANCE_MIN_SAMPLE_S of cruising is summed."""
        self._counts = [0.0, 0.0]
        self._pwm_s = [0.0, 0.0]
        self._pending: tuple[tuple[int, int], PWM, float] | None = None

    def observe(self, encoders: tuple[int, int], t: float) -> None:
        """The encoders at the start of a period: the counts of the cruise period just
        ended, if it was one, are summed against its duty."""
        pending, self._pending = self._pending, None
        if pending is None:
            return
        before, pwm, t0 = pending
        dt = t - t0
        if dt <= 0:
            return
        for side in (0, 1):
            self._counts[side] += encoders[side] - before[side]
            self._pwm_s[side] += (pwm[side] - self.dead_band_pwm) * dt
        self.sample_s += dt
        if self.sample_s >= BALANCE_MIN_SAMPLE_S:
            rates = [self._counts[side] / self._pwm_s[side] for side in (0, 1)]
            mean = (rates[0] + rates[1]) / 2
            if mean > 0:
                self.gains = tuple(min(1 + BALANCE_LIMIT, max(1 - BALANCE_LIMIT, r / mean))
                                   for r in rates)

    def command(self, pwm: PWM, encoders: tuple[int, int], t: float, cruising: bool) -> PWM:
        """The duties ``pwm`` trimmed for the motors' gains. A cruise period (both motors
        driven forward above the dead band) is kept to be summed at the next."""
        out = tuple(self._trimmed(duty, gain) for duty, gain in zip(pwm, self.gains))
        if cruising and min(out) > self.dead_band_pwm:
            self._pending = (encoders, out, t)
        return out

    def _trimmed(self, duty: int, gain: float) -> int:
        """``duty`` for a motor of ``gain``: the part above the dead band divided by the
        gain, so that each motor drives what the mean one would."""
        above = abs(duty) - self.dead_band_pwm
        if gain == 1.0 or above <= 0:
            return duty
        trimmed = round(math.copysign(self.dead_band_pwm + above / gain, duty))
        return max(-PWM_MAX, min(PWM_MAX, trimmed))
