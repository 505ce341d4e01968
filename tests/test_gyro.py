"""The gyro: the part's readings against its stated figures, and the heading the
firmware integrates from them against the truth."""

import dataclasses
import math
import statistics

import pytest
from helpers import open_maze
from kinematic import firmware_config, geometry

from controllers.config import GYRO_CALIBRATION_S, GYRO_STILL_S
from controllers.firmware import MouseFirmware
from controllers.hal import Command, Readings
from controllers.odometry import GyroRate, Odometry
from mousesim import mazegen
from mousesim.gyro import MDPS_PER_RAD_S
from mousesim.mouse import MouseDescription
from mousesim.runner import geometry_for, load_config
from mousesim.sim import SimConfig, Simulator

GYRO = MouseDescription(gyro=True)
PERIOD_S = 0.002


def gyro_sim(seed: int = 0, **figures) -> Simulator:
    return Simulator(open_maze(16, 16), SimConfig(mouse=MouseDescription(gyro=True, **figures)),
                     seed=seed)


def test_at_rest_it_reads_its_offset_with_the_stated_noise_in_whole_lsbs():
    """2.8 mdps/sqrt(Hz) sampled at 500 Hz: 44 mdps of noise; 70 mdps per count; an
    offset within +-0.5 dps."""
    sim = gyro_sim(seed=4, gyro_bias_walk_dps_rts=0.0)
    values = [sim.step(Command()).gyro_mdps for _ in range(2000)]
    assert all(v % 70 == 0 for v in values)
    assert statistics.mean(values) == pytest.approx(sim.gyro.bias_mdps, abs=5)
    assert abs(sim.gyro.bias_mdps) <= 500
    # the noise, and the quantisation's 70 / sqrt(12) on top of it
    expected = math.hypot(2.8 * math.sqrt(1 / (2 * PERIOD_S)), 70 / math.sqrt(12))
    assert statistics.pstdev(values) == pytest.approx(expected, rel=0.1)


def test_spinning_it_reads_the_true_rate():
    sim = gyro_sim()
    for _ in range(300):
        sim.step(Command(pwm_left=-60, pwm_right=60))
    readings, rates = [], []
    for _ in range(200):
        readings.append(sim.step(Command(pwm_left=-60, pwm_right=60)).gyro_mdps)
        rates.append(sim.truth().yaw_rate * MDPS_PER_RAD_S)
    offset = sim.gyro.bias_mdps
    assert statistics.mean(readings) - offset == pytest.approx(statistics.mean(rates), rel=0.01)


def test_without_a_gyro_there_is_no_reading():
    sim = Simulator(mazegen.generate(0))
    assert sim.gyro is None and sim.readings().gyro_mdps is None
    assert not geometry_for(sim, sim.maze).has_gyro


def test_the_half_size_mouse_has_one_unless_told_not_to():
    half_size = open_maze(32, 32)
    sim = Simulator(half_size)
    assert sim.scale.name == "halfsize" and sim.readings().gyro_mdps is not None
    assert geometry_for(sim, sim.maze).has_gyro
    without = Simulator(half_size, SimConfig(mouse=MouseDescription(gyro=False)))
    assert without.gyro is None and not geometry_for(without, without.maze).has_gyro


def test_the_offset_is_measured_standing_still_and_taken_out():
    gyro = GyroRate()
    for _ in range(round(GYRO_STILL_S / PERIOD_S) + 200):
        gyro.rate(350, PERIOD_S, still=True)
    assert gyro.offset_mdps == pytest.approx(350)
    assert gyro.rate(350 + 90_000, PERIOD_S, still=False) == pytest.approx(math.radians(90))
    # a later stop at another offset moves the estimate by its weight
    for _ in range(round(GYRO_STILL_S / PERIOD_S) + 250):
        gyro.rate(420, PERIOD_S, still=True)
    assert 350 < gyro.offset_mdps < 420


def test_spun_six_turns_the_gyros_heading_holds_where_the_encoders_drift():
    """Spinning in place on the contest world's drivetrain (wheels of slightly different
    size, gearboxes with play) the encoders miscount the turn by degrees; the gyro
    heading, its offset measured at rest first, stays within half a degree of the truth."""
    contest = load_config(None, "contest").sim
    for gyro in (True, False):
        sim = Simulator(open_maze(16, 16), dataclasses.replace(
            contest, mouse=MouseDescription(gyro=gyro)), seed=1)
        odometry = Odometry(geometry_for(sim, sim.maze))
        readings = sim.readings()
        start, turned = sim.truth().yaw, 0.0
        previous = start
        for i in range(round(GYRO_CALIBRATION_S / PERIOD_S) + 3000):
            odometry.update(readings)
            moving = i > GYRO_CALIBRATION_S / PERIOD_S
            readings = sim.step(Command(pwm_left=-70, pwm_right=70) if moving else Command())
            yaw = sim.truth().yaw
            turned += math.remainder(yaw - previous, 2 * math.pi)
            previous = yaw
        odometry.update(readings)
        assert turned > 6 * 2 * math.pi
        error = math.degrees(abs(odometry.theta - turned))
        if gyro:
            assert error < 0.5
        else:
            assert error > 4.0


def test_with_a_gyro_the_firmware_stands_still_at_power_on():
    maze = mazegen.generate(2, 6, 6)
    firmware = MouseFirmware(firmware_config(
        maze, geometry=dataclasses.replace(geometry(maze), has_gyro=True)))
    commands = [firmware.loop(Readings(t_ms=t, tof_mm={"front": 300, "left": 56, "right": 56},
                                       encoders=(0, 0), gyro_mdps=140))
                for t in range(0, round(1000 * GYRO_CALIBRATION_S) + 40, 2)]
    still = [c for t, c in zip(range(0, 10_000, 2), commands) if t < 1000 * GYRO_CALIBRATION_S]
    assert all((c.pwm_left, c.pwm_right) == (0, 0) for c in still)
    assert any(c.pwm_left or c.pwm_right for c in commands[len(still):])
    assert firmware.odometry.gyro.offset_mdps == pytest.approx(140)
