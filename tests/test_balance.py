"""The motor balance: measured against the plant's own law, and the trim it makes."""

import pytest
from helpers import open_maze
from kinematic import DEAD_BAND, PWM_PER_RAD_S
from test_motion import Layers

from controllers.balance import BALANCE_LIMIT, BALANCE_MIN_SAMPLE_S, MotorBalance
from controllers.motion import Straight

PERIOD_S = 0.004


def cruise(factors, seconds=3.0, **config):
    """The layers after an open-ended search straight at the DRIVE base PWM on a kinematic
    mouse whose motors drive ``factors`` of the duty they are given."""
    layers = Layers(open_maze(3, 12), **config)
    layers.mouse.motor_factors = factors
    layers.motion.run(Straight(layers.config.base_pwm, layers.config.accel_pwm_per_s))
    while layers.mouse.t < seconds:
        layers.step()
    return layers


def steady_wheel_speed(factor, duty):
    """The kinematic mouse's steady wheel speed (rad/s) for a motor of ``factor``."""
    return max(0.0, factor * duty - DEAD_BAND) / PWM_PER_RAD_S


@pytest.mark.parametrize("factors", [(1.06, 0.94), (0.94, 1.06), (1.04, 0.96), (1.0, 0.9)])
def test_the_balance_measures_mismatched_motors_and_the_trim_drives_them_alike(factors):
    layers = cruise(factors)
    balance = layers.motion.balance
    assert balance.sample_s > BALANCE_MIN_SAMPLE_S
    # cruising straight, both wheels turn alike: each motor's duty above the dead band,
    # and so its measured rate, follows from its factor (duty = (speed + dead band) / f)
    speed = (steady_wheel_speed(factors[0], 70) + steady_wheel_speed(factors[1], 70)) / 2
    above = [(speed * PWM_PER_RAD_S + DEAD_BAND) / f - DEAD_BAND for f in factors]
    rates = [1 / a for a in above]
    expected = [r / (sum(rates) / 2) for r in rates]
    assert balance.gains == pytest.approx(expected, abs=0.005)
    # the duties the PIDs ask alike now drive the wheels alike, within a duty count's
    # rounding on each wheel (half a count in the 61 above the dead band: under 1% a wheel)
    left, right = balance.command((70, 70), layers.odometry.encoders, layers.odometry.t,
                                  cruising=False)
    untrimmed = [steady_wheel_speed(f, 70) for f in factors]
    trimmed = [steady_wheel_speed(factors[0], left), steady_wheel_speed(factors[1], right)]
    rounding = sum(f * 0.5 for f in factors) / (70 - DEAD_BAND)
    assert abs(untrimmed[0] / untrimmed[1] - 1) > 0.07
    assert abs(trimmed[0] / trimmed[1] - 1) < rounding


def test_matched_motors_are_left_as_they_are():
    balance = cruise((1.0, 1.0)).motion.balance
    assert balance.sample_s > BALANCE_MIN_SAMPLE_S
    assert balance.gains == pytest.approx((1.0, 1.0), abs=0.002)
    assert balance.command((70, 70), (0, 0), 0.0, cruising=False) == (70, 70)


def test_switched_off_the_duties_are_the_pids_own():
    layers = cruise((1.06, 0.94), learn_motor_balance=False)
    assert layers.motion.balance is None


def feed(balance, counts_per_period, seconds, duty=(70, 70), cruising=True):
    """Periods of ``duty`` in which the wheels turn ``counts_per_period`` each."""
    encoders, t = [0, 0], 0.0
    for _ in range(round(seconds / PERIOD_S)):
        balance.observe(tuple(encoders), t)
        balance.command(duty, tuple(encoders), t, cruising)
        encoders = [e + c for e, c in zip(encoders, counts_per_period)]
        t += PERIOD_S
    balance.observe(tuple(encoders), t)


def test_the_trim_waits_for_enough_cruising_and_samples_only_cruising():
    balance = MotorBalance(dead_band_pwm=DEAD_BAND)
    counts = (23, 20)  # a period's counts on equal duties: the left motor the stronger
    feed(balance, counts, BALANCE_MIN_SAMPLE_S / 2)
    assert balance.gains == (1.0, 1.0)  # not enough yet
    feed(balance, (30, 2), 10.0, cruising=False)  # turning, braking: not the motors' law
    assert balance.sample_s == pytest.approx(BALANCE_MIN_SAMPLE_S / 2)
    feed(balance, counts, BALANCE_MIN_SAMPLE_S / 2 + PERIOD_S)  # just enough
    gains = (23 / 21.5, 20 / 21.5)
    assert balance.gains == pytest.approx(gains, abs=0.002)
    left, right = balance.command((70, 70), (0, 0), 0.0, cruising=False)
    above = 70 - DEAD_BAND
    assert (left, right) == (round(DEAD_BAND + above / balance.gains[0]),
                             round(DEAD_BAND + above / balance.gains[1]))
    # the trim keeps the sign, and leaves a duty within the dead band alone
    assert balance.command((-70, DEAD_BAND - 5), (0, 0), 0.0, cruising=False) == (
        -left, DEAD_BAND - 5)


def test_a_blocked_wheel_is_not_trimmed_beyond_the_limit():
    balance = MotorBalance(dead_band_pwm=DEAD_BAND)
    feed(balance, (4, 0), 2 * BALANCE_MIN_SAMPLE_S)
    assert balance.gains == pytest.approx((1 + BALANCE_LIMIT, 1 - BALANCE_LIMIT))
