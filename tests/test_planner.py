"""The planner and the proof's time budget: legs, decisions, the speedrun's moves."""

import math

import pytest
from kinematic import KinematicMouse, firmware_config

from controllers.budget import TimeBudget
from controllers.config import FirmwareConfig, Geometry
from controllers.firmware import DONE, FAILED, RACE, WAIT, MouseFirmware
from controllers.hal import EXPLORE, RETURN
from controllers.motion import MotionStats, SmoothTurn, Spin, Straight
from controllers.odometry import Odometry
from controllers.planner import ARRIVED, Planner
from controllers.wallmap import EAST, NORTH, WEST, WallMap, straight_runs
from mousesim import mazegen

L_PATH = [(0, 0), (0, 1), (0, 2), (1, 2)]
"""North two cells, then east one."""


def planner(strategy="proven", turn_size_m=0.054, race_turn_pwm=None, **geometry):
    config = FirmwareConfig(strategy=strategy, geometry=Geometry(**geometry))
    walls = WallMap(config.geometry.maze_width, config.geometry.maze_height)
    odometry = Odometry(config.geometry)
    return (Planner(config, walls, odometry, MotionStats(), turn_size_m, race_turn_pwm),
            walls, odometry)


def test_straight_runs_of_a_path():
    assert straight_runs(L_PATH) == [(NORTH, 2), (EAST, 1)]
    assert straight_runs([(0, 0)]) == []


def test_the_first_leg_heads_for_the_goal_optimistically():
    p, walls, odo = planner(maze_width=3, maze_height=3, goals=((2, 2),))
    assert p.next_direction() == NORTH  # unknown walls open: straight on wins a tie
    assert p.phase == EXPLORE and p.flood[0][0] == 4
    walls.set_wall((0, 0), NORTH, True)
    assert p.next_direction() == EAST
    odo.cell = (2, 2)
    assert p.next_direction() == ARRIVED
    leg = p.end_leg()
    assert leg.target == "goal" and p.leg.target == "proof"


def test_the_return_leg_trusts_only_walls_seen_open():
    p, walls, odo = planner(strategy="revised", maze_width=2, maze_height=1, goals=((1, 0),))
    p.end_leg()  # at the goal; now home, optimistic for the revised strategy
    odo.cell, odo.heading = (1, 0), 3
    assert p.next_direction() == 3 and p.phase == RETURN
    p, walls, odo = planner(strategy="as-raced", maze_width=2, maze_height=1, goals=((1, 0),))
    p.end_leg()
    odo.cell = (1, 0)
    assert p.next_direction() is None  # pessimistic: the way home was never seen open
    walls.set_wall((1, 0), 3, False)
    assert p.next_direction() == 3


def test_turns_are_logged_with_their_cell_while_exploring():
    p, _, odo = planner()
    odo.cell = (2, 3)
    p.log_turn(1)
    p.phase = RACE
    p.log_turn(3)  # not while racing
    assert p.turn_log == [((2, 3), "right")]
    assert p.turn_log_snapshot() == (((2, 3), "right"),)
    assert p.turn_log_snapshot() is p.turn_log_snapshot()


def test_the_speedrun_is_straights_into_smooth_turns():
    p, _, _ = planner()
    moves = p.speedrun_moves(L_PATH)
    assert [type(m) for m in moves] == [Straight, SmoothTurn, Straight]
    first, turn, last = moves
    assert first.end_m == pytest.approx(2 * 0.18) and first.into_turn and not first.search
    assert turn.turn == 1  # right, from north to east
    assert last.end_m == pytest.approx(0.18) and not last.into_turn
    # cruising at 82% of the 1.58 m/s top speed on 16 mm wheels: 81.0 rad/s, at 2.49 PWM
    # per rad/s above the speed line's 9; ramping and braking at 38% of the tyres'
    # 13.2 m/s²
    assert first.max_pwm == round(9 + 2.49 * 0.82 * 1.58 / 0.016) == 211
    assert first.accel == pytest.approx(2.49 * 0.38 * 13.2 / 0.016)
    assert first.decel_mps2 == last.decel_mps2 == pytest.approx(0.38 * 13.2)
    p, _, _ = planner(top_speed_mps=1.0, traction_mps2=6.0)  # another mouse's limits
    slower = p.speedrun_moves(L_PATH)[0]
    assert slower.max_pwm == round(9 + 2.49 * 0.82 * 1.0 / 0.016)
    assert slower.decel_mps2 == pytest.approx(0.38 * 6.0)


def test_speedrun_speeds_set_in_si_units_are_driven_as_set():
    config = FirmwareConfig(speedrun_speed_mps=2.0, speedrun_accel_mps2=3.0,
                            speedrun_decel_mps2=4.0)
    profile = config.speedrun_profile()
    assert (profile.cruise_mps, profile.accel_mps2, profile.decel_mps2) == (2.0, 3.0, 4.0)
    assert config.pwm_for_speed(2.0) == 255  # beyond full PWM: full PWM
    assert config.pwm_for_speed(0.5) == round(9 + 2.49 * 0.5 / 0.016)
    with pytest.raises(ValueError, match="speedrun_speed_mps"):
        FirmwareConfig(speedrun_speed_mps=0.0)


def test_without_smooth_turns_the_speedrun_stops_and_spins():
    p, _, odo = planner(turn_size_m=0.0)
    odo.heading = EAST  # facing the wrong way at the start: a spin first
    moves = p.speedrun_moves(L_PATH)
    assert [type(m) for m in moves] == [Spin, Straight, Spin, Straight]
    assert [m.turn for m in moves if isinstance(m, Spin)] == [3, 1]


@pytest.mark.parametrize("race_turn_pwm", [None, 110])
def test_the_speedrun_turns_at_its_own_speed_and_the_budget_prices_it(race_turn_pwm):
    """The straight before a smooth turn brakes to the turn's PWM, the turn is taken at
    it (the search's when unset), and a faster corner is priced shorter."""
    p, walls, _ = planner(race_turn_pwm=race_turn_pwm)
    for cell, d in (((0, 0), NORTH), ((0, 1), NORTH), ((0, 2), EAST)):
        walls.set_wall(cell, d, False)
    moves = p.speedrun_moves(L_PATH)
    expected = race_turn_pwm or p.config.search_turn_pwm
    (straight, turn, _) = moves
    assert (straight.into_turn, straight.turn_pwm, turn.max_pwm) == (True, expected, expected)
    slow, _, _ = planner()
    slow.budget.walls = walls  # the same map: only the corner speed differs
    faster = p.budget.speedrun_estimate(L_PATH) < slow.budget.speedrun_estimate(L_PATH)
    assert faster == (race_turn_pwm is not None)


def test_the_budget_gives_way_only_near_the_contest_time():
    config = FirmwareConfig(geometry=Geometry(maze_width=4, maze_height=1, goals=((3, 0),)))
    walls = WallMap(4, 1)
    for x in range(3):
        walls.set_wall((x, 0), EAST, False)
    budget = TimeBudget(config, walls, MotionStats(), 0.054)
    run = budget.speedrun_estimate([(0, 0), (1, 0), (2, 0), (3, 0)])
    assert run > 0.54 / 0.8  # 540 mm can't be raced faster than at the mouse's top speed
    # after 20 moves at t seconds the pace is t / 20 a cell; home is 3 moves from (3, 0),
    # budgeted as 4 with a 15% margin, plus the speedrun and 10 s to spare
    threshold = (600.0 - run - 10.0) / (1 + 4 * 1.15 / 20)
    assert not budget.out_of_time(threshold - 1.0, (3, 0), 20)
    assert budget.out_of_time(threshold + 1.0, (3, 0), 20)
    assert not budget.out_of_time(590.0, (3, 0), 5)  # too few moves to know the pace


def test_the_speedrun_turns_smoothly_and_the_budget_prices_it_long():
    maze = mazegen.generate(7, 6, 6)
    firmware = MouseFirmware(firmware_config(maze))
    mouse = KinematicMouse(maze)
    readings = mouse.readings()
    race_start, estimate, slowest_turning = None, None, math.inf
    for _ in range(400_000):
        command = firmware.loop(readings)
        t = firmware.telemetry()
        if t.phase == WAIT and mouse.button_until < mouse.t - 1:
            mouse.button_until = mouse.t + 0.05
        if t.phase == RACE:
            if race_start is None:
                race_start = mouse.t
                path = list(t.planned_path)
                estimate = firmware.planner.budget.speedrun_estimate(path)
            if t.sub_state == "srTurning":
                slowest_turning = min(slowest_turning, (mouse.w[0] + mouse.w[1]) / 2 * 0.016)
        if t.phase in (DONE, FAILED):
            break
        readings = mouse.step(command)
    assert t.phase == DONE and mouse.cell in maze.goals
    assert len(straight_runs(path)) > 1, "the path has turns"
    assert slowest_turning > 0.2  # m/s: no stop and spin between the runs
    took = mouse.t - race_start
    assert took < estimate < 1.4 * took  # the proof's budget errs a little long


def test_a_wall_corrected_on_the_way_home_sends_the_mouse_back_to_prove():
    """The path was proven through the top row (the bottom row's east wall believed);
    on the way home that wall is doubted (unknown again): a shorter route may exist, so
    the proof goes on, to the cell that could shorten it, before going home."""
    p, walls, odo = planner(maze_width=3, maze_height=2, goals=((2, 0),))
    # every wall known: the bottom row closed between (1, 0) and (2, 0), the top open
    for cell, d, present in (((0, 0), EAST, False), ((1, 0), EAST, True),
                             ((0, 0), NORTH, False), ((1, 0), NORTH, True),
                             ((2, 0), NORTH, False), ((0, 1), EAST, False),
                             ((1, 1), EAST, False)):
        walls.set_wall(cell, d, present)
    p.end_leg()  # the goal reached: the proof leg, with nothing to prove
    odo.cell, odo.heading = (2, 0), 2
    assert p.next_direction() == NORTH and p.phase == RETURN  # home the long way
    walls.set_wall((1, 0), EAST, None)
    assert p.next_direction() == WEST and p.phase == EXPLORE and p.leg.target == "proof"
    assert not p.proof_given_up
    walls.set_wall((1, 0), EAST, False)  # seen open: proven, and home the short way
    odo.cell = (1, 0)
    assert p.next_direction() == WEST and p.phase == RETURN


def test_a_speedrun_straight_through_open_cells_cruises_at_the_search_speed():
    """Three cells in a row with no side wall, on a mouse without a gyro: no faster than
    the search (``base_pwm``), and the budget prices it so; with a wall beside the
    middle one (two open cells, then one), or with a gyro, at the speedrun's cruise."""
    path = [(1, y) for y in range(5)]
    p, walls, _ = planner(start=(1, 0))
    for y in range(5):
        walls.set_wall((1, y), EAST, False)
        walls.set_wall((1, y), WEST, False)
    capped = p.speedrun_moves(path)[0]
    capped_s = p.budget.speedrun_estimate(path)
    assert capped.max_pwm == FirmwareConfig().base_pwm
    walls.set_wall((1, 2), EAST, True)
    assert walls.open_stretch((1, 0), NORTH, 4) == 2
    assert p.speedrun_moves(path)[0].max_pwm == 211
    assert p.budget.speedrun_estimate(path) < capped_s
    g, gyro_walls, _ = planner(start=(1, 0), has_gyro=True)
    for y in range(5):
        gyro_walls.set_wall((1, y), EAST, False)
        gyro_walls.set_wall((1, y), WEST, False)
    assert g.speedrun_moves(path)[0].max_pwm == 211


def test_a_staircase_steps_are_driven_as_the_search_drives_them():
    """One-cell runs between two smooth turns are a staircase's steps: the search's
    speed and ramps, steered by the walls; the runs into the staircase and out of it are
    the speedrun's, steered through the heading."""
    path = [(0, 0), (0, 1), (1, 1), (1, 2), (2, 2), (2, 3), (2, 4)]
    p, _, _ = planner()
    straights = [m for m in p.speedrun_moves(path) if isinstance(m, Straight)]
    assert [s.end_m / 0.18 for s in straights] == pytest.approx([1, 1, 1, 1, 2])
    first, *steps, last = straights
    config = FirmwareConfig()
    for step in steps:
        assert (step.max_pwm, step.accel, step.decel_mps2) == (
            config.base_pwm, config.accel_pwm_per_s, None)
        assert step.into_turn and not step.by_heading
    assert first.by_heading and last.by_heading and first.max_pwm == last.max_pwm == 211
    # a two-cell run between turns is no step
    p, _, _ = planner()
    longer = [(0, 0), (0, 1), (1, 1), (2, 1), (2, 2)]
    middle = [m for m in p.speedrun_moves(longer) if isinstance(m, Straight)][1]
    assert middle.by_heading and middle.max_pwm == 211


def test_a_known_run_is_the_visited_cells_the_plan_goes_straight_through():
    """A 1x6 corridor north to the goal at its end: the cells ahead count while each is
    visited with every wall known and the flood goes on north through it; an unknown
    wall, an unvisited cell or the leg's target ends the run."""
    p, walls, odo = planner(maze_width=1, maze_height=6, goals=((0, 5),))
    for y in range(6):
        for d in range(4):
            if walls.wall((0, y), d) is None:
                walls.set_wall((0, y), d, True)
    for y in range(6):
        walls.set_wall((0, y), NORTH, y == 5)
        if y < 5:
            walls.visit((0, y))
    assert p.next_direction() == NORTH
    assert p.known_run() == 4  # (0, 1) to (0, 4); the goal (0, 5) is the leg's target
    walls.set_wall((0, 3), NORTH, None)  # a wall doubted: nothing beyond is sure
    assert p.known_run() == 2
    walls.set_wall((0, 3), NORTH, False)
    walls.visited.discard((0, 2))
    assert p.known_run() == 1
