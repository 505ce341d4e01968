"""The motion layer on the kinematic mouse: moves from the queue, checked against the
mouse's true position and heading. No FSM, no physics engine."""

import math

import pytest
from helpers import open_maze
from kinematic import CELL, TRACK, KinematicMouse, firmware_config

from controllers.config import (
    ARC_HELD_FACTOR,
    ARC_MAX_LENGTHS,
    BACK_OFF_MAX_S,
    SPEEDRUN_TURN_GRIP_SHARE,
    SPEEDRUN_TURN_SPEED_SHARE,
    FirmwareConfig,
)
from controllers.hal import Command
from controllers.motion import BackOff, Celebration, Motion, SmoothTurn, Spin, Straight
from controllers.odometry import Odometry
from controllers.sensing import WallSensing
from controllers.steering import Steering


class Layers:
    """The layers below the planner, driven from the kinematic mouse's readings."""

    def __init__(self, maze, **config):
        self.config = firmware_config(maze, **config)
        self.mouse = KinematicMouse(maze)
        self.odometry = Odometry(self.config.geometry)
        self.sensing = WallSensing(self.config)
        steering = Steering(self.config, self.odometry, self.sensing)
        self.motion = Motion(self.config, self.odometry, self.sensing, steering)
        self.readings = self.mouse.readings()
        self.read()

    def read(self):
        self.odometry.update(self.readings)
        self.sensing.update(self.readings)

    def step(self):
        left, right = self.motion.update(self.readings, self.mouse.dt)
        self.readings = self.mouse.step(Command(pwm_left=left, pwm_right=right))
        self.read()

    def run_until_idle(self, seconds=10.0):
        for _ in range(round(seconds / self.mouse.dt)):
            if self.motion.idle:
                return
            self.step()
        raise AssertionError("the moves did not end")


def test_a_straight_stops_on_its_mark():
    layers = Layers(open_maze(3, 5))
    layers.motion.run(Straight(70, 600.0, end_m=2 * CELL))
    layers.run_until_idle()
    mouse = layers.mouse
    for _ in range(100):  # idle: the motors stay off while the wheels come to rest
        layers.step()
    assert layers.motion.update(layers.readings, 0.002) == (0, 0)
    assert mouse.y == pytest.approx(2.5 * CELL, abs=0.002)  # two cells on, at the centre
    assert mouse.x == pytest.approx(0.5 * CELL, abs=0.002)  # on the centre line


@pytest.mark.parametrize("turn, heading, yaw_deg", [(1, 1, 0.0), (3, 3, 180.0),
                                                      (2, 2, -90.0)])
def test_a_spin_turns_in_place_to_the_cardinal_heading(turn, heading, yaw_deg):
    layers = Layers(open_maze(3, 3))
    layers.motion.run(Spin(turn))
    layers.run_until_idle()
    mouse = layers.mouse
    assert layers.odometry.heading == heading
    error = math.remainder(mouse.yaw - math.radians(yaw_deg), 2 * math.pi)
    assert abs(math.degrees(error)) < 1.5
    assert math.hypot(mouse.x - 0.5 * CELL, mouse.y - 0.5 * CELL) < 0.002  # in place
    assert layers.motion.stats.spins_timed == 1 and 0.1 < layers.motion.stats.longest_spin_s < 1


def test_queued_moves_run_in_order():
    layers = Layers(open_maze(3, 3))
    layers.motion.run(Spin(1), Straight(70, 600.0, end_m=CELL))
    assert isinstance(layers.motion.current, Spin) and len(layers.motion.queue) == 1
    layers.run_until_idle()
    mouse = layers.mouse
    assert layers.odometry.heading == 1  # east, one cell on
    assert mouse.x == pytest.approx(1.5 * CELL, abs=0.003)
    assert mouse.y == pytest.approx(0.5 * CELL, abs=0.003)


def test_a_smooth_turn_at_speed_ends_on_the_new_centre_line():
    layers = Layers(open_maze(3, 3))
    layers.motion.run(Straight(70, 600.0, end_m=CELL, into_turn=True), SmoothTurn(1),
                      Straight(70, 600.0, end_m=CELL))
    slowest = math.inf
    while not layers.motion.idle and layers.mouse.t < 10:
        if isinstance(layers.motion.current, SmoothTurn):
            slowest = min(slowest, (layers.mouse.w[0] + layers.mouse.w[1]) / 2 * 0.016)
        layers.step()
    mouse = layers.mouse
    assert slowest > 0.2  # m/s: no stop in the turn
    assert layers.odometry.heading == 1
    # north one cell, round the corner, east one cell: the centre of (1, 1)
    assert mouse.x == pytest.approx(1.5 * CELL, abs=0.004)
    assert mouse.y == pytest.approx(1.5 * CELL, abs=0.004)
    assert abs(math.degrees(math.remainder(mouse.yaw, 2 * math.pi))) < 3.0
    assert layers.motion.stats.longest_arc_s > 0


@pytest.mark.parametrize("lateral_mps2", [None, 5.0])
def test_a_speedrun_turn_is_entered_at_the_speed_of_its_lateral_acceleration(lateral_mps2):
    """``speedrun_turn_lateral_mps2``: a straight at speed brakes to the turn's speed,
    which at the profile's tightest curvature gives that lateral acceleration; unset,
    to SPEEDRUN_TURN_SPEED_SHARE of the top speed (within SPEEDRUN_TURN_GRIP_SHARE of
    the grip). Either way the turn ends on the new centre line."""
    layers = Layers(open_maze(3, 4), speedrun_turn_lateral_mps2=lateral_mps2)
    config, motion = layers.config, layers.motion
    turn_pwm = motion.race_turn_pwm
    layers.motion.run(Straight(150, 1800.0, end_m=2 * CELL, into_turn=True, turn_pwm=turn_pwm),
                      SmoothTurn(1, max_pwm=turn_pwm), Straight(70, 600.0, end_m=CELL))
    entered = None
    while not layers.motion.idle and layers.mouse.t < 10:
        if entered is None and isinstance(layers.motion.current, SmoothTurn):
            entered = (layers.mouse.w[0] + layers.mouse.w[1]) / 2 * config.geometry.wheel_radius_m
        layers.step()
    per_pwm = config.geometry.wheel_radius_m / config.pwm_per_wheel_rad_s
    asked = config.wheel_speed_at(turn_pwm) * config.geometry.wheel_radius_m
    peak, g = motion.arc_profile.peak_curvature, config.geometry
    if lateral_mps2 is None:
        speed = min(SPEEDRUN_TURN_SPEED_SHARE * g.top_speed_mps,
                    math.sqrt(SPEEDRUN_TURN_GRIP_SHARE * g.traction_mps2 / peak))
    else:  # the speed that turns at that lateral acceleration
        speed = math.sqrt(lateral_mps2 / peak)
    assert abs(asked - speed) <= per_pwm  # within a PWM count
    assert turn_pwm > config.search_turn_pwm
    assert entered == pytest.approx(asked, rel=0.15)  # braked to it by the turn's start
    # two cells north, round the corner, a cell east; a turn at speed lags its profile and
    # swings wide (up to 6 mm here, with no wall to centre on after it)
    off = 0.010
    assert layers.odometry.heading == 1
    assert layers.mouse.x == pytest.approx(1.5 * CELL, abs=off)
    assert layers.mouse.y == pytest.approx(2.5 * CELL, abs=off)


def test_a_smooth_turn_that_goes_on_far_longer_than_a_turn_takes_is_held():
    """Wedged with its wheels slipping (the gyro turning nothing, the wheels' mean not
    moving on), a smooth turn never reaches its end; the stall watch, which sees the
    wheels turn, cannot tell. Once under way ARC_HELD_FACTOR times as long as its
    ARC_MAX_LENGTHS take at the turn speed it is held; a free turn ends well before."""
    free = Layers(open_maze(3, 3))
    free.motion.run(Straight(70, 600.0, end_m=CELL, into_turn=True), SmoothTurn(1),
                    Straight(70, 600.0, end_m=CELL))
    free.run_until_idle()
    motion, config = free.motion, free.config
    turn_speed_mps = config.wheel_speed_at(config.search_turn_pwm) * config.geometry.wheel_radius_m
    held_s = ARC_HELD_FACTOR * ARC_MAX_LENGTHS * motion.arc_profile.length_m / turn_speed_mps
    assert motion.arc_held_s == pytest.approx(held_s)
    assert 0 < motion.stats.longest_arc_s < held_s / ARC_HELD_FACTOR

    wedged = Layers(open_maze(3, 3))
    wedged.motion.run(Straight(70, 600.0, end_m=CELL, into_turn=True), SmoothTurn(1))
    while not isinstance(wedged.motion.current, SmoothTurn):
        wedged.step()
    turn, start = wedged.motion.current, wedged.mouse.t
    readings = wedged.readings
    for period in range(1, round((held_s + 0.1) / wedged.mouse.dt)):
        t = start + period * wedged.mouse.dt  # nothing moves: the counts stand
        wedged.readings = readings._replace(t_ms=round(t * 1000))
        wedged.read()
        wedged.motion.update(wedged.readings, wedged.mouse.dt)
        assert wedged.motion.current is turn  # it never ends
        assert turn.held(wedged.motion) == (wedged.odometry.t - turn.t0 > held_s)
    assert turn.held(wedged.motion)


@pytest.mark.parametrize("turn, expected_ahead", [(3, 0.010), (1, -0.010), (2, 0.0)])
def test_a_quarter_turn_carries_the_lateral_offset_into_the_next_straight(turn, expected_ahead):
    layers = Layers(open_maze(3, 3))
    first_boundary = CELL / 2 + FirmwareConfig().sense_offset_cells * CELL
    layers.odometry.lateral.offset_m = 0.010  # 10 mm left of the corridor's centre line
    layers.motion.run(Spin(turn), Straight(70, 600.0, end_m=CELL))
    while isinstance(layers.motion.current, Spin):
        layers.step()
    straight = layers.motion.current
    # turning left, left of the line is ahead along the new corridor; right, behind
    assert straight.next_sense_m == pytest.approx(first_boundary - expected_ahead)
    assert straight.stop_m == pytest.approx(CELL - expected_ahead)


def test_an_open_straight_stops_where_it_is_told():
    layers = Layers(open_maze(3, 5))
    layers.motion.run(Straight(70, 600.0))
    for _ in range(100):
        layers.step()
    assert layers.motion.current.stop_m is None and layers.mouse.w[0] > 5
    layers.motion.stop_at(1.5 * CELL)
    layers.run_until_idle()
    assert layers.mouse.y == pytest.approx(2.0 * CELL, abs=0.002)


def test_a_celebration_spins_out_for_half_its_time_and_as_far_back():
    layers = Layers(open_maze(3, 3))
    layers.motion.run(Celebration(seconds=2.0))
    mouse, most = layers.mouse, 0.0
    while not layers.motion.idle and mouse.t < 10:
        layers.step()
        most = max(most, mouse.yaw - math.pi / 2)
        if mouse.t <= 1.0:
            assert mouse.yaw - math.pi / 2 >= 0  # anticlockwise for the first half
    assert mouse.t > 2.0
    assert most > math.pi / 2  # it spun
    assert abs(math.degrees(mouse.yaw - math.pi / 2)) < 2.0  # and all of it back
    assert layers.odometry.heading == 0 and layers.motion.stats.spins_timed == 0


def test_a_celebration_spun_back_leaves_on_the_heading_it_came_in_on():
    """Wheels 3% further apart than the firmware believes (tyre scrub) turn the body
    3% short of what the encoders count: 11 degrees in a one-way spin of one whole
    turn. The celebration spins back as far as it spun out, so the error comes back
    out."""
    scrub = 1.03
    layers = Layers(open_maze(3, 3))
    layers.mouse = KinematicMouse(open_maze(3, 3), track_m=TRACK * scrub)
    layers.readings = layers.mouse.readings()
    layers.read()
    layers.motion.run(Celebration(seconds=8.0))
    turned = []
    while not layers.motion.idle and layers.mouse.t < 20:
        layers.step()
        turned.append(layers.mouse.yaw - math.pi / 2)
    spun_out = max(turned)
    one_way_error = spun_out * (scrub - 1)  # what a one-way spin of as much would miss by
    assert math.degrees(one_way_error) > 10
    assert abs(turned[-1]) < one_way_error / 5


def test_clear_stops_the_motors():
    layers = Layers(open_maze(3, 3))
    layers.motion.run(Straight(70, 600.0), Spin(1))
    layers.step()
    layers.motion.clear()
    assert layers.motion.idle and not layers.motion.queue
    assert layers.motion.update(layers.readings, 0.002) == (0, 0)



def test_a_straight_a_long_turn_ran_past_drives_a_period_before_it_hands_over():
    """A turn that ran on into the short straight after it: the straight's sense point
    and its own turn's start are both behind the mouse when it begins. It still drives
    one period, so that the planner sees it and counts its cell, before it hands over."""
    layers = Layers(open_maze(3, 3))
    motion = layers.motion
    motion.ahead_m = 0.8 * CELL  # past the sense point (0.64 cells) and the turn (0.70)
    motion.run(Straight(70, 600.0, end_m=CELL, into_turn=True), SmoothTurn(1))
    straight = motion.current
    assert straight.next_sense_m <= 0 and straight.turn_m <= 0
    assert motion.update(layers.readings, 0.002) != (0, 0)
    assert motion.current is straight
    motion.update(layers.readings, 0.002)
    assert isinstance(motion.current, SmoothTurn)


@pytest.mark.parametrize("factors", [(1.0, 0.8), (0.8, 1.0)])
def test_a_back_off_goes_straight_back_on_unequal_motors(factors):
    """The wheel that has gone further back is the one slowed: the mouse backs off
    straight, not into a spin that never covers the distance."""
    layers = Layers(open_maze(3, 3), learn_motor_balance=False)
    layers.mouse.motor_factors = factors
    layers.mouse.y = 0.6 * CELL
    layers.motion.run(BackOff(0.05, 37))
    layers.run_until_idle(seconds=2.5)
    mouse = layers.mouse
    assert mouse.y == pytest.approx(0.6 * CELL - 0.05, abs=0.004)
    assert abs(math.degrees(mouse.yaw) - 90) < 3


def test_a_back_off_held_by_a_wall_ends_in_its_time():
    layers = Layers(open_maze(3, 3))
    layers.mouse.motor_factors = (0.0, 0.0)  # the wheels do not turn
    layers.motion.run(BackOff(0.05, 37))
    layers.run_until_idle(seconds=BACK_OFF_MAX_S + 1)
    assert BACK_OFF_MAX_S < layers.mouse.t < BACK_OFF_MAX_S + 0.5


def test_a_speedrun_straight_fits_its_heading_to_a_side_wall():
    """The encoders' heading 3 degrees off (out of a staircase, whose steps are too short
    to fit it): a speedrun straight, steered through that heading, along a wall on one
    side only, has the wall's slope correct it: five cells on, the believed heading is
    within a degree of the true one (not fitted, they were 2.9 degrees apart)."""
    layers = Layers(open_maze(3, 6))
    layers.odometry.theta += math.radians(3.0)
    layers.motion.run(Straight(120, 1000.0, end_m=5 * CELL, search=False, by_heading=True))
    layers.run_until_idle()
    mouse, odo = layers.mouse, layers.odometry
    believed_deg = math.degrees(odo.heading_error())  # anticlockwise of north, believed
    true_deg = math.degrees(mouse.yaw - math.pi / 2)
    assert abs(believed_deg - true_deg) < 1.0


def test_a_hurried_straight_speeds_up_and_is_back_at_its_speed_where_told():
    """``Motion.hurry``: through a known run the straight speeds up to the PWM asked, at
    the speedrun's ramp, and brakes back to its own cruise by the mark; past it, it
    cruises at its own speed. The speeds are the wheel speeds, against the motor
    calibration's."""
    layers = Layers(open_maze(1, 8))
    config, mouse = layers.config, layers.mouse
    r = config.geometry.wheel_radius_m
    cruise, fast = config.wheel_speed_at(70) * r, config.wheel_speed_at(130) * r
    layers.motion.run(Straight(70, 600.0))
    while mouse.y < 1.0 * CELL:
        layers.step()
    until_m = 4.5 * CELL  # from the straight's start, the first cell's centre
    layers.motion.hurry(until_m, 130)
    peak, at_mark = 0.0, None
    while mouse.y < 6.0 * CELL:
        layers.step()
        speed = (mouse.w[0] + mouse.w[1]) / 2 * config.geometry.wheel_radius_m
        peak = max(peak, speed)
        if at_mark is None and mouse.y >= 0.5 * CELL + until_m:
            at_mark = speed
    assert peak > cruise + 0.5 * (fast - cruise)  # well above its own cruise
    assert at_mark == pytest.approx(cruise, rel=0.15)  # the wheels lag the PWM a little
    assert layers.motion.current.hurry_pwm is None
    assert speed == pytest.approx(cruise, rel=0.05)
