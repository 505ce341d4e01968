"""The speedrun's lower bound: a point mass's time, against closed forms and the model."""

import math

import pytest
from helpers import open_maze

from controllers.hal import PWM_MAX, Command
from mousesim.bound import PointMass, centre_line, lower_bound_s, path_moves
from mousesim.sim import Simulator

CELL = 0.18
ACCEL_WINDOW_PERIODS = 25
"""50 ms: at a hard start the tyres stick and slip, and their soft contact stores and
returns momentum over a few milliseconds (20 m/s² over 10 ms); over 50 ms the
speed gained is what the grip allows."""
GRIP = 10.0  # m/s²
ONLY_GRIP = PointMass(top_speed_mps=1e3, push_mps2=1e6, traction_mps2=GRIP)
"""A point mass whose motors never limit it: only the grip does."""


def column(cells: int) -> list[tuple[int, int]]:
    return [(0, y) for y in range(cells + 1)]


def test_a_straight_from_rest_takes_what_the_grip_allows():
    distance = 7.5 * CELL  # from the start's centre into the eighth cell
    assert lower_bound_s(column(8), CELL, ONLY_GRIP) == pytest.approx(
        math.sqrt(2 * distance / GRIP), rel=0.003)


def test_a_long_straight_cruises_at_the_top_speed():
    mass = PointMass(top_speed_mps=1.5, push_mps2=1e6, traction_mps2=GRIP)
    distance = 15.5 * CELL
    expected = 1.5 / GRIP + (distance - 1.5 ** 2 / (2 * GRIP)) / 1.5
    assert lower_bound_s(column(16), CELL, mass) == pytest.approx(expected, rel=0.002)


def test_motors_that_weaken_with_speed_follow_their_exponential():
    """Acceleration p (1 - v / V): v = V (1 - exp(-p t / V)), so the distance is
    V t - V² / p (1 - exp(-p t / V)); solved for the time by bisection."""
    top, push = 1.6, 8.0
    mass = PointMass(top_speed_mps=top, push_mps2=push, traction_mps2=1e6)
    distance = 10.5 * CELL
    lo, hi = 0.0, 100.0
    for _ in range(100):
        t = (lo + hi) / 2
        x = top * t - top ** 2 / push * (1 - math.exp(-push * t / top))
        lo, hi = (t, hi) if x < distance else (lo, t)
    assert lower_bound_s(column(11), CELL, mass) == pytest.approx(lo, rel=0.003)


def test_a_quarter_turn_is_taken_at_the_speed_the_grip_holds_on_half_a_cell():
    """Half a cell to the turn, braking into it, a quarter circle of half a cell at
    sqrt(grip r), then two cells to the goal's side, accelerating out of it."""
    path = [(0, 0), (0, 1), (1, 1), (2, 1), (3, 1)]
    radius = CELL / 2
    corner = math.sqrt(GRIP * radius)
    approach, arc, after = 0.5 * CELL, math.pi / 2 * radius, 2.0 * CELL
    peak = math.sqrt(GRIP * approach + corner ** 2 / 2)  # accelerate, then brake to it
    expected = (peak / GRIP + (peak - corner) / GRIP + arc / corner
                + (math.sqrt(corner ** 2 + 2 * GRIP * after) - corner) / GRIP)
    assert lower_bound_s(path, CELL, ONLY_GRIP) == pytest.approx(expected, rel=0.003)


def test_the_centre_line_cuts_each_quarter_turn_to_a_quarter_circle():
    staircase = [(0, 0), (0, 1), (1, 1), (1, 2), (2, 2), (2, 3)]
    pieces = centre_line(staircase, CELL)
    turns = sum(radius is not None for _, radius in pieces)
    assert turns == 4
    polyline = (len(staircase) - 1.5) * CELL
    assert sum(length for length, _ in pieces) == pytest.approx(
        polyline - turns * (1 - math.pi / 4) * CELL)
    assert path_moves(staircase) == {"straights": 5, "right_turns": 2, "left_turns": 2,
                                     "turns_back": 0, "diagonals": 0}


def test_moves_count_turns_by_their_side():
    # north, then east (right), then north (left), then west (left), then back east
    path = [(0, 0), (0, 1), (1, 1), (1, 2), (0, 2), (1, 2)]
    assert path_moves(path) == {"straights": 5, "right_turns": 1, "left_turns": 2,
                                "turns_back": 1, "diagonals": 0}
    assert lower_bound_s([(0, 0)], CELL, ONLY_GRIP) is None


def test_the_mouse_cannot_beat_its_point_mass():
    """Full duty on both wheels from rest down an open column: the model's mouse never
    goes faster than the point mass's top speed, and comes within a few percent of it;
    it never gains speed faster than the tyres' grip allows."""
    sim = Simulator(open_maze(16, 16), seed=0)  # motors within 0.5% of each other
    mass = sim.point_mass()
    assert 0.5 < mass.traction_mps2 / (1.5 * 9.81) < 1  # the skids carry some weight
    speeds, readings = [0.0], sim.readings()
    for _ in range(300):  # 0.6 s: several time constants of the motors, 0.7 m of the column
        # the wheel ahead on its counts eased off: a straight line on the encoders
        steer = round(1.5 * (readings.encoders[1] - readings.encoders[0]))
        readings = sim.step(Command(pwm_left=max(0, PWM_MAX - max(0, -steer)),
                                    pwm_right=max(0, PWM_MAX - max(0, steer))))
        speeds.append(sim.truth().speed)
    fastest = max(speeds)
    window = ACCEL_WINDOW_PERIODS
    hardest = max(b - a for a, b in zip(speeds, speeds[window:])) / (
        window * sim.config.control_period_s)
    assert fastest <= mass.top_speed_mps
    assert fastest > 0.95 * mass.top_speed_mps
    assert hardest <= mass.traction_mps2
