"""Speed profiles: the smooth turn's curvature, the trapezoid's time, the braking curve,
the rate window. Each checked against an independent integration."""

import math

import pytest

from controllers.profile import ArcProfile, BrakingCurve, RateWindow, trapezoid_s


def test_the_smooth_turns_profile_ends_a_quarter_turn_on_the_new_centre_line():
    size = 0.054
    profile = ArcProfile(size)
    # integrate the curvature independently, in small steps
    x = y = heading = 0.0
    steps = 20000
    ds = profile.length_m / steps
    for i in range(steps):
        heading += profile.curvature((i + 0.5) * ds) * ds
        x += math.cos(heading) * ds
        y += math.sin(heading) * ds
    assert heading == pytest.approx(math.pi / 2, abs=1e-4)
    assert profile.angle(profile.length_m) == pytest.approx(math.pi / 2)
    assert x == pytest.approx(size, abs=2e-4) and y == pytest.approx(size, abs=2e-4)
    # no step in the wheel speeds: the curvature starts and ends at zero
    assert profile.curvature(0.0) == 0.0 and profile.curvature(profile.length_m) == 0.0
    assert 1 / profile.peak_curvature > 0.074 / 2  # the inner wheel keeps rolling forwards


@pytest.mark.parametrize("distance", [0.05, 1.0])
def test_the_trapezoid_time_matches_a_stepped_drive(distance):
    v0, v1, v_max, accel, decel = 0.3, 0.2, 0.8, 3.0, 1.5
    # drive it in small time steps: accelerate, cruise, brake just in time for v1
    x, v, t, dt = 0.0, v0, 0.0, 1e-5
    while x < distance:
        braking_distance = (v * v - v1 * v1) / (2 * decel)
        if distance - x <= braking_distance:
            v = max(v1, v - decel * dt)
        else:
            v = min(v_max, v + accel * dt)
        x += v * dt
        t += dt
    assert trapezoid_s(distance, v0, v1, v_max, accel, decel) == pytest.approx(t, rel=2e-3)


def _wheel(curve, start_speed, distance, decel, end_speed=0.0, seconds=3.0):
    """A wheel whose speed follows PWM through the same motor calibration, with a
    40 ms lag: (distance left, speed) after ``seconds``, and the braking trace."""
    lag, dt = 0.04, 0.002
    pos, speed, trace = 0.0, start_speed, []
    for _ in range(round(seconds / dt)):
        pwm = curve.pwm(255, distance - pos, speed, decel, end_speed)
        if pwm is None:
            break
        steady = max(0.0, abs(pwm) - curve.offset_pwm) / curve.pwm_per_rad_s
        speed += (math.copysign(steady, pwm) - speed) * dt / lag
        pos += speed * dt
        trace.append((distance - pos, speed))
    return distance - pos, speed, trace


CURVE = dict(offset_pwm=9.0, pwm_per_rad_s=2.49, speed_kp=4.0, brake_pwm=35.0,
             tolerance_rad=0.05, stopped_rad_s=1.0)


def test_the_braking_curve_brings_a_wheel_to_rest_on_its_mark():
    curve = BrakingCurve(**CURVE)
    left, speed, trace = _wheel(curve, start_speed=25.0, distance=20.0, decel=100.0)
    assert abs(left) <= CURVE["tolerance_rad"] and abs(speed) < CURVE["stopped_rad_s"]
    # it brakes along the curve: never much faster than sqrt(2 a d) allows (the last
    # fraction of a radian is the dead band's, where it creeps onto the mark)
    braking = [(d, w) for d, w in trace if 0.2 < d < 2.0]
    assert braking and all(w <= math.sqrt(2 * 100.0 * d) + 3.0 for d, w in braking)


def test_the_braking_curve_reaches_an_end_speed_without_stopping():
    curve = BrakingCurve(**CURVE)
    assert curve.pwm(255, 0.0, 10.0, 100.0, end_speed=10.0) is not None
    left, speed, _ = _wheel(curve, start_speed=25.0, distance=8.0, decel=100.0,
                            end_speed=10.0, seconds=0.4)
    assert left < 0 and speed == pytest.approx(10.0, abs=2.0)  # on past the mark at speed


def test_the_braking_curve_leads_a_lagging_wheel_onto_its_end_speed():
    """A wheel LAG_S behind its PWM brakes along the curve that much behind it: aimed
    lower by the lag times the curve's deceleration, it crosses the mark at the end
    speed; aimed at the curve itself, the speed feedback alone is left to pull it down
    and it crosses the mark fast."""
    lag = 0.04  # _wheel's
    crossings = {}
    for lag_s in (0.0, lag):
        curve = BrakingCurve(**CURVE, lag_s=lag_s)
        _, _, trace = _wheel(curve, start_speed=40.0, distance=6.0, decel=150.0,
                             end_speed=20.0, seconds=0.5)
        crossings[lag_s] = next(w for d, w in trace if d <= 0)
    assert crossings[lag] == pytest.approx(20.0, rel=0.05)
    assert crossings[0.0] > 1.1 * 20.0


def test_braking_is_no_harder_than_brake_pwm_below_the_back_emf():
    curve = BrakingCurve(**CURVE)
    speed = 30.0  # rad/s, with almost nothing left: the curve wants a hard brake
    pwm = curve.pwm(255, 0.5, speed, 100.0)
    assert pwm == pytest.approx(CURVE["pwm_per_rad_s"] * speed - CURVE["brake_pwm"])


def test_the_rate_window_measures_over_its_last_samples():
    window = RateWindow(5)
    assert window.rate(0.0, 0.0) == 0.0  # no time has passed
    rates = [window.rate(i * 0.002, 3.0 * (i * 0.002) ** 2) for i in range(1, 20)]
    # a parabola's slope over the last four intervals is its derivative at their middle
    t = 19 * 0.002
    assert rates[-1] == pytest.approx(6.0 * (t - 2 * 0.002))
    window.clear()
    assert window.rate(1.0, 5.0) == 0.0
