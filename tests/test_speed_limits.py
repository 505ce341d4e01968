"""The speedrun's speed profile comes from the mouse's limits, and the mouse holds it:
the top speed the firmware is given is what ``drive`` measures at full PWM, its ramp
does not make the encoders over-count (a full-PWM start does), and its cruise leaves
the PIDs headroom below the top speed."""

import dataclasses
import math

import numpy as np
import pytest
from helpers import open_maze

from controllers.config import FirmwareConfig
from controllers.hal import PWM_MAX, Command
from mousesim.drive import drive
from mousesim.mouse import MouseDescription
from mousesim.runner import geometry_for, rolling_radius
from mousesim.sim import SimConfig, Simulator

STEADY_S = 0.2
"""The last stretch of a drive over which its speed is taken."""
SLIP_FREE = 0.003
"""Encoders within 0.3% of the true distance: no slip (the rolling radius is
calibrated, the rest is the counts' quantisation)."""
SLIPPING = 0.01
LAG_STEP_PWM = 130
"""A PWM step the tyres hold from rest."""


def _mouse(scale: str) -> tuple[Simulator, FirmwareConfig]:
    size = 16 if scale == "classic" else 32
    sim = Simulator(open_maze(size, size), SimConfig(motor_mismatch=0.0, scale=scale))
    maze = open_maze(size, size)
    return sim, FirmwareConfig(geometry=geometry_for(sim, maze))


def _over_count(sim: Simulator, pwm_at, seconds: float) -> float:
    """How much further the encoders say the mouse went than it did, driven straight at
    ``pwm_at(t)`` from rest."""
    start, readings = sim.truth(), None
    dt = sim.config.control_period_s
    for k in range(round(seconds / dt)):
        pwm = round(pwm_at(k * dt))
        readings = sim.step(Command(pwm, pwm))
    end = sim.truth()
    true_m = math.hypot(end.x - start.x, end.y - start.y)
    counted = sum(readings.encoders) / 2 / sim.counts_per_wheel_rev * 2 * math.pi
    return counted * rolling_radius(sim) / true_m - 1


@pytest.mark.parametrize("scale", ["classic", "halfsize"])
def test_the_top_speed_the_firmware_is_given_is_what_drive_measures(scale):
    sim, config = _mouse(scale)
    size = 16 if scale == "classic" else 32
    log = drive(open_maze(size, size), (PWM_MAX, PWM_MAX), 1.2,
                SimConfig(motor_mismatch=0.0, scale=scale))
    steady = round(STEADY_S / log["control_period_s"])
    (x0, y0, _), (x1, y1, _) = log["pose"][-steady], log["pose"][-1]
    measured = math.hypot(x1 - x0, y1 - y0) / ((steady - 1) * log["control_period_s"])
    assert config.geometry.top_speed_mps == pytest.approx(measured, rel=0.03)
    # the speedrun cruises below it, with room to steer
    cruise = config.speedrun_profile().cruise_mps
    assert 0.5 * measured < cruise < 0.9 * measured


@pytest.mark.parametrize("scale", ["classic", "halfsize"])
def test_the_motor_calibration_gives_the_wheel_speeds_drive_measures(scale):
    """The firmware's PWM to speed line (``speed_offset_pwm``, ``pwm_per_wheel_rad_s``)
    is the one the mouse holds at steady PWMs, from a crawl to full PWM, and so is the
    time the mouse takes to follow a PWM step (``Geometry.motor_lag_s``)."""
    _, config = _mouse(scale)
    size = 16 if scale == "classic" else 32
    for pwm in (30, 70, 130, 200, PWM_MAX):
        log = drive(open_maze(size, size), (pwm, pwm), 0.8,
                    SimConfig(motor_mismatch=0.0, scale=scale))
        steady = round(STEADY_S / log["control_period_s"])
        measured = sum(sum(w) / 2 for w in log["wheel_speed_rad_s"][-steady:]) / steady
        assert config.wheel_speed_at(pwm) == pytest.approx(measured, rel=0.03), pwm
        assert config.pwm_for_speed(measured * config.geometry.wheel_radius_m) == \
            pytest.approx(pwm, abs=2)
    # the time constant: 63% of a step's steady speed reached in motor_lag_s (the
    # mouse's own speed, from rest, at a PWM whose start does not slip)
    log = drive(open_maze(size, size), (LAG_STEP_PWM, LAG_STEP_PWM), 0.8,
                SimConfig(motor_mismatch=0.0, scale=scale))
    dt, pose = log["control_period_s"], log["pose"]
    speeds = [math.hypot(b[0] - a[0], b[1] - a[1]) / dt for a, b in zip(pose, pose[1:])]
    steady_speed = sum(speeds[-steady:]) / steady
    reached = next(k for k, v in enumerate(speeds) if v >= (1 - math.exp(-1)) * steady_speed)
    assert (reached + 1) * dt == pytest.approx(config.geometry.motor_lag_s, rel=0.15)
    # and turning in place, the wheels' difference: its yaw rate's 63% in turn_lag_s
    log = drive(open_maze(size, size), (-LAG_STEP_PWM, LAG_STEP_PWM), 0.8,
                SimConfig(motor_mismatch=0.0, scale=scale))
    yaw = np.unwrap([p[2] for p in log["pose"]])
    rates = np.diff(yaw) / dt
    steady_rate = rates[-steady:].mean()
    reached = next(k for k, v in enumerate(rates) if v >= (1 - math.exp(-1)) * steady_rate)
    assert (reached + 1) * dt == pytest.approx(config.geometry.turn_lag_s, rel=0.15)
    assert config.geometry.turn_lag_s < config.geometry.motor_lag_s


@pytest.mark.parametrize("scale", ["classic", "halfsize"])
def test_the_speedrun_ramp_holds_the_grip_where_a_full_pwm_start_slips(scale):
    sim, config = _mouse(scale)
    profile = config.speedrun_profile()
    cruise_pwm, ramp = config.pwm_for_speed(profile.cruise_mps), config.pwm_rate_for(
        profile.accel_mps2)
    assert profile.accel_mps2 < config.geometry.traction_mps2 / 2
    speedrun = _over_count(sim, lambda t: min(cruise_pwm, config.min_pwm + ramp * t), 0.6)
    assert abs(speedrun) < SLIP_FREE
    sim, _ = _mouse(scale)
    assert _over_count(sim, lambda t: PWM_MAX, 0.6) > SLIPPING


def test_the_limits_follow_the_mouse_as_built():
    """Larger wheels on the same motors: a higher top speed, the same grip."""
    _, config = _mouse("classic")
    big = Simulator(open_maze(16, 16), SimConfig(
        motor_mismatch=0.0, mouse=dataclasses.replace(MouseDescription(), wheel_diameter_m=0.040)))
    faster = geometry_for(big, open_maze(16, 16))
    ratio = faster.top_speed_mps / config.geometry.top_speed_mps
    assert ratio == pytest.approx(faster.wheel_radius_m / config.geometry.wheel_radius_m,
                                  rel=0.1)
    assert ratio > 1.15
