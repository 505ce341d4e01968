"""The wheel calibration the firmware is given matches what the model does.

A builder measures the rolling radius on the bench: drive a measured straight and
compare with the encoders, spin ten turns and compare with the heading. Both
measurements are repeated here on each mouse; a change to the tyres or the
contact model that moves them fails this test until the table is updated.
"""

import math

import pytest
from helpers import encoder_distance, open_maze

from controllers.config import ROLLING_RADIUS_FACTOR
from controllers.hal import Command
from mousesim.sim import Simulator

SIZES = {"classic": 16, "halfsize": 32}


@pytest.mark.parametrize("scale", sorted(SIZES))
def test_rolling_radius_on_a_measured_straight(scale):
    sim = Simulator(open_maze(SIZES[scale], SIZES[scale]), seed=3)
    readings, y0 = sim.readings(), sim.truth().y
    length = 6.5 * sim.scale.cell
    for _ in range(3000):
        # equal counts on both wheels: a straight line on the encoders
        steer = 1.5 * (readings.encoders[1] - readings.encoders[0])
        readings = sim.step(Command(pwm_left=round(70 + steer), pwm_right=round(70 - steer)))
        if sim.truth().y - y0 > length:
            break
    measured = (sim.truth().y - y0) / encoder_distance(sim, readings)
    assert measured == pytest.approx(ROLLING_RADIUS_FACTOR[scale], abs=0.001)


@pytest.mark.parametrize("scale", sorted(SIZES))
def test_rolling_radius_from_a_spin(scale):
    sim = Simulator(open_maze(SIZES[scale], SIZES[scale]), seed=3)
    start = sim.readings().encoders
    previous, turned = sim.truth().yaw, 0.0
    for _ in range(1500):
        readings = sim.step(Command(pwm_left=-45, pwm_right=45))
        yaw = sim.truth().yaw
        turned += math.remainder(yaw - previous, 2 * math.pi)
        previous = yaw
    counts = ((readings.encoders[1] - start[1]) - (readings.encoders[0] - start[0])) / 2
    wheel_arc = counts / sim.counts_per_wheel_rev * 2 * math.pi * sim.wheel_radius
    assert turned > 4 * math.pi  # the test spins the mouse for real
    nominal = wheel_arc / (sim.track / 2)
    assert turned / nominal == pytest.approx(ROLLING_RADIUS_FACTOR[scale], abs=0.001)
