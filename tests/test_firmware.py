"""The firmware's FSM, driven by scripted and kinematic readings: no physics."""

import dataclasses
import math

import pytest
from kinematic import KinematicMouse, geometry

from controllers.firmware import (
    CELEBRATE,
    DONE,
    DRIVE,
    FAILED,
    IDLE,
    RACE,
    ROTATE,
    SPEEDRUN,
    WAIT,
    FirmwareConfig,
    MouseFirmware,
)
from controllers.hal import Command, Readings
from mousesim import mazegen
from mousesim.maze import Maze


def firmware_for(maze, **changes) -> MouseFirmware:
    return MouseFirmware(FirmwareConfig(geometry=geometry(maze), **changes))


def fly(maze, firmware, seconds=400.0, press_after_s=0.5):
    """Run the firmware on the kinematic mouse; the operator presses SW41 when it waits."""
    mouse = KinematicMouse(maze)
    readings = mouse.readings()
    states, cells, waited = [], [], None
    for _ in range(round(seconds / mouse.dt)):
        command = firmware.loop(readings)
        if not states or states[-1] != (firmware.state, firmware.sr_state):
            states.append((firmware.state, firmware.sr_state))
        if firmware.phase == WAIT:
            waited = waited if waited is not None else mouse.t
            if mouse.t - waited > press_after_s:
                mouse.button_until = mouse.t + 0.05
        if firmware.phase == RACE and (not cells or cells[-1] != mouse.cell):
            cells.append(mouse.cell)
        if firmware.phase in (DONE, FAILED):
            break
        readings = mouse.step(command)
    return mouse, states, cells


def test_idle_until_setup_then_drives_north():
    maze = mazegen.generate(3, 5, 5)
    firmware = firmware_for(maze)
    assert firmware.state == IDLE
    command = firmware.loop(Readings(t_ms=0, tof_mm={"front": 300, "left": 56, "right": 56},
                                     encoders=(0, 0)))
    assert firmware.state == DRIVE and firmware.heading == 0
    assert command.pwm_left > 0 and command.pwm_right > 0
    assert command.oled[0] == DRIVE and command.oled[1] == "dir N"
    # the start cell's walls were logged: east and west walls, north open
    assert firmware.walls.wall((0, 0), 1) is True and firmware.walls.wall((0, 0), 0) is False


def test_whole_mission_on_the_kinematic_mouse():
    maze = mazegen.generate(7, 6, 6)
    firmware = firmware_for(maze)
    mouse, states, cells = fly(maze, firmware)
    assert firmware.phase == DONE, firmware.message
    assert (DRIVE, "") in states and (ROTATE, "") in states
    assert (SPEEDRUN, "srDriving") in states
    assert firmware.goal_reached
    # the speedrun follows a shortest path of the true maze
    assert len(cells) - 1 == maze.shortest_path_length()
    assert cells[-1] in maze.goals
    assert list(firmware.planned_path) == [tuple(c) for c in firmware.planned_path]
    assert len(firmware.planned_path) - 1 == maze.shortest_path_length()
    # the believed walls of every visited cell are the true ones
    for cell in firmware.walls.visited:
        for d in range(4):
            assert firmware.walls.wall(cell, d) == maze.has_wall(cell, d), (cell, d)
    assert firmware.turn_log, "turn decisions are logged during exploration"


def test_speedrun_waits_for_sw41():
    maze = mazegen.generate(7, 6, 6)
    firmware = firmware_for(maze)
    mouse = KinematicMouse(maze)
    readings = mouse.readings()
    for _ in range(200_000):
        command = firmware.loop(readings)
        if firmware.phase == WAIT:
            break
        readings = mouse.step(command)
    assert firmware.phase == WAIT and firmware.state == IDLE
    assert "SW41" in firmware.message
    for _ in range(500):  # a second without the button: still waiting, motors off
        command = firmware.loop(mouse.step(command))
        assert firmware.state == IDLE and (command.pwm_left, command.pwm_right) == (0, 0)
    mouse.button_until = mouse.t + 0.05
    firmware.loop(mouse.step(command))
    assert firmware.state == SPEEDRUN and firmware.phase == RACE


def test_unreachable_goal_says_so_and_stays_idle():
    maze = mazegen.generate(2, 5, 5)
    # wall the goal cell in completely
    g = maze.goals[0]
    h = [list(r) for r in maze.horizontal]
    v = [list(c) for c in maze.vertical]
    h[g[1]][g[0]] = h[g[1] + 1][g[0]] = True
    v[g[0]][g[1]] = v[g[0] + 1][g[1]] = True
    sealed = maze.replace(horizontal=tuple(map(tuple, h)), vertical=tuple(map(tuple, v)))
    firmware = firmware_for(sealed)
    mouse, _, _ = fly(sealed, firmware, seconds=300)
    assert firmware.phase == FAILED and firmware.state == IDLE
    assert "NO PATH" in firmware.oled_lines()
    assert mouse.t < 300  # it gave up, it did not wander until the time ran out
    command = firmware.loop(mouse.readings())
    assert (command.pwm_left, command.pwm_right) == (0, 0)


@pytest.mark.parametrize("strategy", ["as-raced", "revised", "proven"])
def test_strategies_complete_and_proven_is_optimal(strategy):
    maze = mazegen.generate(11, 7, 7, mazegen.GeneratorConfig(loops=0.2))
    firmware = firmware_for(maze, strategy=strategy)
    _, _, cells = fly(maze, firmware, seconds=900)
    assert firmware.phase == DONE
    assert cells[-1] in maze.goals
    if strategy == "proven":
        assert len(cells) - 1 == maze.shortest_path_length()


def test_command_validation():
    with pytest.raises(ValueError, match="pwm_left"):
        Command(pwm_left=300)
    with pytest.raises(ValueError, match="pwm_right"):
        Command(pwm_right=1.5)


def test_config_validation():
    with pytest.raises(ValueError, match="valid: as-raced, revised, proven"):
        FirmwareConfig(strategy="wall-follower")
    with pytest.raises(ValueError, match="base_pwm"):
        FirmwareConfig(base_pwm=0)
    config = FirmwareConfig()
    assert dataclasses.replace(config, base_pwm=90).base_pwm == 90


def test_firmware_does_not_import_the_simulator():
    import controllers.firmware as module

    with open(module.__file__) as f:
        source = f.read()
    for name in ("mujoco", "rerun", "mousesim", "dm_control"):
        assert f"import {name}" not in source and f"from {name}" not in source


def test_start_in_the_goal():
    maze = Maze.from_cell_walls(1, 1, lambda c, d: True, goals=((0, 0),))
    firmware = firmware_for(maze)
    firmware.loop(Readings(t_ms=0, tof_mm={"front": 20, "left": 56, "right": 56}, encoders=(0, 0)))
    # starting in the goal: arrived at once, and the celebration spin begins
    assert firmware.goal_reached and firmware.phase == CELEBRATE and firmware.state == ROTATE


def test_counts_through_the_outer_wall_mean_lost_not_a_crash():
    maze = mazegen.generate(3, 5, 5)
    firmware = firmware_for(maze)
    firmware.loop(Readings(t_ms=0, tof_mm={"front": 300, "left": 56, "right": 56},
                           encoders=(0, 0)))
    firmware.cell, firmware.heading = (0, 4), 0  # believes it is in the top row, facing north
    command = firmware.loop(Readings(t_ms=2000, tof_mm={"front": 300, "left": 56, "right": 56},
                                     encoders=(400, 400)))  # 168 mm on
    assert firmware.phase == FAILED and "LOST" in firmware.oled_lines()
    assert (command.pwm_left, command.pwm_right) == (0, 0)


def test_a_firmware_exception_is_a_failed_run_not_a_traceback(monkeypatch):
    from mousesim.runner import Mission

    def broken(self, readings):
        raise ZeroDivisionError("division by zero")

    monkeypatch.setattr(MouseFirmware, "loop", broken)
    report = Mission(mazegen.generate(3, 5, 5), seed=0).run()
    assert not report["success"]
    assert report["failure"] == "firmware error: ZeroDivisionError: division by zero"


def test_proof_gives_way_when_the_contest_time_runs_short():
    maze = mazegen.generate(10, 10, 10, mazegen.GeneratorConfig(loops=0.3))

    def mission(contest_time_s):
        geo = dataclasses.replace(geometry(maze), contest_time_s=contest_time_s)
        firmware = MouseFirmware(FirmwareConfig(geometry=geo))
        mouse, _, cells = fly(maze, firmware, seconds=900)
        assert firmware.phase == DONE and cells[-1] in maze.goals
        return firmware, mouse.t, cells

    firmware, full_time, cells = mission(600.0)
    assert not firmware.proof_given_up and len(cells) - 1 == maze.shortest_path_length()
    assert full_time > 30  # the proof takes long enough to be worth cutting short
    firmware, t, _ = mission(27.0)
    assert firmware.proof_given_up and t <= 27.0


def test_a_quarter_turn_carries_the_lateral_offset_into_the_next_straight():
    maze = mazegen.generate(3, 5, 5)
    cell = geometry(maze).cell_m
    first_boundary = cell / 2 + FirmwareConfig().sense_offset_cells * cell
    for turn, expected_ahead in ((3, 0.010), (1, -0.010), (2, 0.0)):
        firmware = firmware_for(maze)
        firmware._lateral = 0.010  # 10 mm left of the corridor's centre line
        firmware._begin_spin(turn, then=lambda f=firmware: f._begin_straight(70, 600.0, cell))
        firmware._finish_motion()
        straight = firmware._straight
        # turning left, left of the line is ahead along the new corridor; right, behind
        assert straight.next_cell_m == pytest.approx(first_boundary - expected_ahead)
        assert straight.stop_m == pytest.approx(cell - expected_ahead)


def test_where_the_side_walls_end_the_mouse_straightens_up():
    """The wall PID steers the mouse back to the centre line; where the walls end,
    the encoder PID must bring it back to the corridor's heading, not hold the
    angle it was steering at (which would carry it sideways across the open maze)."""
    from mousesim.maze import EAST, NORTH, SOUTH, WEST

    width, height = 3, 7

    def walls(c, d):  # a wall on the start cell's left, open floor beyond
        boundary = ((d == WEST and c[0] == 0) or (d == EAST and c[0] == width - 1)
                    or (d == SOUTH and c[1] == 0) or (d == NORTH and c[1] == height - 1))
        return boundary or (c == (1, 0) and d == WEST)

    maze = Maze.from_cell_walls(width, height, walls, start=(1, 0), goals=((1, height - 1),))
    firmware = MouseFirmware(FirmwareConfig(geometry=geometry(maze)))
    cell = geometry(maze).cell_m
    mouse = KinematicMouse(maze)
    mouse.x = 1.5 * cell + 0.015  # 15 mm right of the centre line: the wall PID turns it left
    readings, track = mouse.readings(), {}
    while mouse.y < 5.0 * cell and mouse.t < 20:
        readings = mouse.step(firmware.loop(readings))
        for mark in (2.5, 4.5):
            if mark not in track and mouse.y >= mark * cell:
                track[mark] = mouse.x
    assert set(track) == {2.5, 4.5}
    # over two open cells the mouse holds its line to within 3 mm
    assert abs(track[4.5] - track[2.5]) < 0.003


def test_the_smooth_turns_profile_ends_a_quarter_turn_on_the_new_centre_line():
    from controllers.firmware import ArcProfile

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


@pytest.mark.parametrize("size", [0.19, 0.40])
def test_a_smooth_turn_that_does_not_fit_is_refused(size):
    with pytest.raises(ValueError, match="search_turn_radius_cells"):
        FirmwareConfig(search_turn_radius_cells=size)


def _corner_maze():
    """North one cell from the start, then the only way on is east."""
    from mousesim.maze import EAST, NORTH, SOUTH, WEST

    def walls(c, d):
        x, y = c
        open_ = {((0, 0), NORTH), ((0, 1), SOUTH), ((0, 1), EAST), ((1, 1), WEST),
                 ((1, 1), EAST), ((2, 1), WEST)}
        return (c, d) not in open_
    return Maze.from_cell_walls(3, 2, walls, start=(0, 0), goals=((2, 1),))


@pytest.mark.parametrize("radius_cells", [0.30, 0.0])
def test_quarter_turns_while_exploring_are_smooth_unless_switched_off(radius_cells):
    maze = _corner_maze()
    firmware = firmware_for(maze, search_turn_radius_cells=radius_cells)
    mouse = KinematicMouse(maze)
    readings = mouse.readings()
    slowest_in_corner, turned_in = math.inf, None
    while not firmware.goal_reached and mouse.t < 10:
        command = firmware.loop(readings)
        readings = mouse.step(command)
        if mouse.cell == (0, 1):
            speed = (mouse.w[0] + mouse.w[1]) / 2 * 0.016
            slowest_in_corner = min(slowest_in_corner, speed)
        if mouse.cell == (1, 1) and turned_in is None:
            turned_in = (mouse.y - 1.5 * 0.18, math.degrees(mouse.yaw), mouse.t)
    assert firmware.goal_reached and turned_in is not None
    lateral, yaw, _ = turned_in
    assert firmware.turn_log == [((0, 1), "right")]
    if radius_cells:
        assert slowest_in_corner > 0.2  # m/s: it turns at speed
        assert abs(lateral) < 0.006 and abs(yaw) < 4.0  # on the new centre line, heading east
    else:
        assert slowest_in_corner < 0.01  # it stops and turns in place


def test_the_lateral_offset_is_dead_reckoned_and_a_ranging_past_a_post_is_ignored():
    maze = mazegen.generate(3, 5, 5)
    cell = geometry(maze).cell_m
    firmware = firmware_for(maze)
    firmware._range_lateral(0.030, "left")  # one wall, far off the line: a post
    assert firmware._lateral is None
    firmware._range_lateral(0.004, "left")
    assert firmware._lateral == pytest.approx(0.004)  # the first plausible ranging
    firmware._range_lateral(0.030, "right")  # one wall, 26 mm off the estimate: a post
    assert firmware._lateral == pytest.approx(0.004)
    firmware._range_lateral(0.008, "right")  # close: averaged in
    assert firmware._lateral == pytest.approx(0.006)
    firmware._range_lateral(0.020, "both")  # both walls: taken as it is
    assert firmware._lateral == pytest.approx(0.020)
    firmware._range_lateral(0.2 * cell + 0.001, "both")  # beyond any real offset
    assert firmware._lateral == pytest.approx(0.020)
    # heading 2 degrees left of the corridor for 100 mm: 3.5 mm further left
    firmware.theta = firmware._cardinal(firmware.heading) + math.radians(2)
    firmware._lateral_travelled = 0.0
    firmware._dead_reckon_lateral(0.100)
    assert firmware._lateral == pytest.approx(0.020 + 0.1 * math.sin(math.radians(2)))
    # two cells on without a ranging, the estimate is dropped
    firmware._dead_reckon_lateral(0.100 + 2 * cell)
    assert firmware._lateral is None


def test_the_speedrun_turns_smoothly_and_the_budget_prices_it_long():
    maze = mazegen.generate(7, 6, 6)
    firmware = firmware_for(maze)
    mouse = KinematicMouse(maze)
    readings = mouse.readings()
    race_start, estimate, slowest_turning = None, None, math.inf
    for _ in range(400_000):
        command = firmware.loop(readings)
        if firmware.phase == WAIT and mouse.button_until < mouse.t - 1:
            mouse.button_until = mouse.t + 0.05
        if firmware.phase == RACE:
            if race_start is None:
                race_start = firmware.t
                path = list(firmware.planned_path)
                estimate = firmware._speedrun_estimate(path)
            if firmware.sr_state == "srTurning":
                slowest_turning = min(slowest_turning, (mouse.w[0] + mouse.w[1]) / 2 * 0.016)
        if firmware.phase in (DONE, FAILED):
            break
        readings = mouse.step(command)
    assert firmware.phase == DONE and mouse.cell in maze.goals
    moves = [(b[0] - a[0], b[1] - a[1]) for a, b in zip(path, path[1:])]
    assert any(a != b for a, b in zip(moves, moves[1:])), "the path has turns"
    assert slowest_turning > 0.2  # m/s: no stop and spin between the runs
    took = firmware.t - race_start
    assert took < estimate < 1.4 * took  # the proof's budget errs a little long


def test_a_stop_is_placed_by_the_last_trusted_front_ranging():
    """Ranged from inside the trusted window, then from too close: the stop still comes
    from the trusted ranging and where the mouse was when it was taken."""
    maze = mazegen.generate(3, 5, 5)
    firmware = firmware_for(maze)
    firmware._begin_straight(70, 600.0, 1.0)
    straight = firmware._straight
    low, high = firmware._front_window_mm()
    firmware.walls.set_wall(firmware.cell, firmware.heading, True)
    for front, counts in ((int(low) + 15, 100), (int(low) - 10, 130)):
        firmware.encoders = (counts, counts)
        firmware._front_fresh = True
        firmware._track_cells(Readings(t_ms=0, tof_mm={"front": front}, encoders=(counts, counts)))
    travelled_then = 100 * firmware.m_per_count
    expected = travelled_then + (int(low) + 15 - firmware.front_at_centre_mm) / 1000
    assert straight.front_ranging == (int(low) + 15, pytest.approx(travelled_then))
    assert straight.stop_m == pytest.approx(expected)


@pytest.mark.parametrize("distance", [0.05, 1.0])
def test_the_trapezoid_time_matches_a_stepped_drive(distance):
    from controllers.firmware import _trapezoid_s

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
    assert _trapezoid_s(distance, v0, v1, v_max, accel, decel) == pytest.approx(t, rel=2e-3)
