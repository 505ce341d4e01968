"""Pure unit tests: the PID, the wall map's floodfill and the strategies."""

import pytest

from controllers.pid import PID
from controllers.strategies import unproven_cells
from controllers.wallmap import EAST, NORTH, SOUTH, UNREACHABLE, WEST, WallMap, direction
from mousesim import mazegen
from mousesim.maze import Maze

# -- PID -------------------------------------------------------------------------------


def test_pid_proportional_integral_derivative_terms():
    pid = PID(kp=2.0, ki=0.5, kd=0.1)
    out = pid.update(setpoint=1.0, measurement=0.0, dt=0.1)
    assert pid.p == pytest.approx(2.0) and pid.i == pytest.approx(0.05) and pid.d == 0.0
    assert out == pytest.approx(2.05)
    out = pid.update(setpoint=1.0, measurement=0.5, dt=0.1)
    assert pid.p == pytest.approx(1.0)
    assert pid.i == pytest.approx(0.05 + 0.025)
    assert pid.d == pytest.approx(-0.1 * 0.5 / 0.1)  # on the measurement
    assert out == pytest.approx(pid.p + pid.i + pid.d)


def test_pid_setpoint_step_gives_no_derivative_kick():
    pid = PID(kp=0.0, kd=1.0)
    pid.update(0.0, 0.0, 0.01)
    pid.update(100.0, 0.0, 0.01)
    assert pid.d == 0.0


def test_pid_derivative_from_a_rate_the_caller_knows():
    """A measurement made of parts on clocks of their own: the caller's rate, not the
    change since the last update, gives the derivative term."""
    pid = PID(kp=0.0, kd=2.0)
    pid.update(0.0, 0.0, dt=0.025)
    assert pid.update(0.0, 0.001, dt=0.002, rate=0.04) == pytest.approx(-2.0 * 0.04)
    assert pid.update(0.0, 0.002, dt=0.023) == pytest.approx(-2.0 * 0.001 / 0.023)


def test_pid_output_limit_and_anti_windup():
    pid = PID(kp=1.0, ki=10.0, output_limit=1.0)
    for _ in range(100):
        out = pid.update(10.0, 0.0, 0.01)
    assert out == 1.0
    # the integral did not wind up while saturated: the output leaves the limit
    # as soon as the error reverses
    assert pid.integral < 1.0
    out = pid.update(-0.5, 0.0, 0.01)
    assert out < 1.0


def test_pid_integral_limit_and_reset():
    pid = PID(kp=0.0, ki=1.0, integral_limit=0.3)
    for _ in range(100):
        pid.update(1.0, 0.0, 0.1)
    assert pid.integral == pytest.approx(0.3)
    pid.reset()
    assert pid.integral == 0 and pid.terms()["output"] == 0


def test_pid_closes_a_loop_on_a_first_order_plant():
    pid = PID(kp=4.0, ki=8.0, output_limit=10.0)
    y, dt = 0.0, 0.01
    for _ in range(500):
        u = pid.update(1.0, y, dt)
        y += (u - y) * dt / 0.1  # first-order plant, gain 1, 100 ms
    assert y == pytest.approx(1.0, abs=1e-3)  # the integral removes the offset


def test_pid_rejects_bad_arguments():
    with pytest.raises(ValueError):
        PID(kp=1.0, output_limit=0)
    with pytest.raises(ValueError):
        PID(kp=1.0).update(0, 0, 0)


# -- floodfill -----------------------------------------------------------------------------


def believe_all(maze: Maze) -> WallMap:
    walls = WallMap(maze.width, maze.height)
    for cell in maze.cells():
        for d in range(4):
            walls.set_wall(cell, d, maze.has_wall(cell, d))
        walls.visited.add(cell)
    return walls


def test_unknown_walls_open_optimistically_and_closed_pessimistically():
    walls = WallMap(4, 4)
    optimistic = walls.flood([(3, 3)], optimistic=True)
    assert optimistic[0][0] == 6  # Manhattan distance in an open maze
    pessimistic = walls.flood([(3, 3)], optimistic=False)
    assert pessimistic[0][0] == UNREACHABLE and pessimistic[3][3] == 0
    walls.set_wall((0, 0), NORTH, False)
    walls.set_wall((0, 1), EAST, False)
    assert walls.flood([(1, 1)], optimistic=False)[0][0] == 2


def test_flood_equals_bfs_on_a_fully_known_maze():
    for seed in range(5):
        maze = mazegen.generate(seed)
        walls = believe_all(maze)
        flood = walls.flood(maze.goals, optimistic=False)
        truth = maze.distances(maze.goals)
        for cell in maze.cells():
            assert flood[cell[0]][cell[1]] == truth[cell]


def test_flood_32x32_and_odd_goal_sets():
    maze = mazegen.generate(4, 32, 32)
    walls = believe_all(maze)
    odd_goals = [(0, 31), (31, 0), (17, 13)]
    flood = walls.flood(odd_goals, optimistic=True)
    truth = maze.distances(odd_goals)
    assert all(flood[c[0]][c[1]] == truth[c] for c in maze.cells())
    assert flood[31][0] == 0 and flood[17][13] == 0


def test_unreachable_goal():
    walls = WallMap(3, 3)
    for d in range(4):
        walls.set_wall((1, 1), d, True)
    assert walls.flood([(1, 1)], optimistic=True)[0][0] == UNREACHABLE
    assert walls.path((0, 0), NORTH, [(1, 1)], optimistic=True) is None


def test_the_walls_around_what_is_reachable_close_it_off():
    walls = WallMap(3, 3)
    for d in range(4):
        walls.set_wall((1, 1), d, True)  # the middle cell walled in
    walls.set_wall((0, 2), EAST, True)
    outside = walls.reachable((0, 0), optimistic=True)
    assert outside == set(walls_cells(3, 3)) - {(1, 1)}
    around = walls.walls_around(outside)
    # the middle cell's four walls, each once from its side outside; not (0, 2)'s east
    assert sorted(around) == [((0, 1), EAST), ((1, 0), NORTH), ((1, 2), SOUTH), ((2, 1), WEST)]
    assert walls.walls_around({(1, 1)}) == [((1, 1), d) for d in range(4)]
    assert walls.reachable((1, 1), optimistic=True) == {(1, 1)}
    assert walls.walls_around(walls.reachable((0, 0), optimistic=False)) == []


def walls_cells(width: int, height: int) -> list[tuple[int, int]]:
    return [(x, y) for x in range(width) for y in range(height)]


def test_boundary_stays_closed_whatever_a_sensor_says():
    walls = WallMap(2, 2)
    walls.set_wall((0, 0), WEST, False)
    walls.set_wall((0, 0), SOUTH, False)
    assert walls.wall((0, 0), WEST) is True and walls.wall((0, 0), SOUTH) is True


def test_best_direction_prefers_straight_on():
    walls = WallMap(3, 3)
    flood = walls.flood([(2, 2)], optimistic=True)
    # from (0, 0) north and east are both one step closer: heading east keeps east
    assert walls.best_direction((0, 0), EAST, flood, True) == EAST
    assert walls.best_direction((0, 0), NORTH, flood, True) == NORTH


def test_path_is_shortest_and_prefers_fewer_turns():
    walls = WallMap(4, 4)
    path = walls.path((0, 0), NORTH, [(3, 3)], optimistic=True)
    assert len(path) - 1 == 6
    turns = sum(1 for a, b, c in zip(path, path[1:], path[2:])
                if (b[0] - a[0], b[1] - a[1]) != (c[0] - b[0], c[1] - b[1]))
    assert turns == 1


# -- strategies ---------------------------------------------------------------------------------


def test_proof_is_done_when_costs_agree():
    maze = mazegen.generate(6)
    walls = believe_all(maze)
    optimistic = walls.flood(maze.goals, True)[maze.start[0]][maze.start[1]]
    pessimistic = walls.flood(maze.goals, False)[maze.start[0]][maze.start[1]]
    assert optimistic == pessimistic == maze.shortest_path_length()
    assert unproven_cells(walls, maze.start, maze.goals) == set()


def test_unproven_cells_are_the_candidate_routes_unknown_walls():
    walls = WallMap(5, 5)
    cells = unproven_cells(walls, (0, 0), [(4, 4)])
    # nothing known: every shortest route crosses 8 unknown walls; the first in N, E, S,
    # W order goes north up the west column, then east along the top row
    assert cells == {(0, y) for y in range(5)} | {(x, 4) for x in range(5)}
    walls2 = WallMap(5, 1)
    cells = unproven_cells(walls2, (0, 0), [(4, 0)])
    assert cells == {(x, 0) for x in range(5)}
    # an unknown 5x1 corridor: four moves optimistic, no route pessimistic
    assert walls2.flood([(4, 0)], True)[0][0] == 4
    assert walls2.flood([(4, 0)], False)[0][0] == UNREACHABLE


def _seen_open(walls: WallMap, route: list[tuple[int, int]]) -> None:
    for a, b in zip(route, route[1:]):
        walls.set_wall(a, direction(a, b), False)


def test_the_proof_looks_at_the_route_nearest_to_seen_whole():
    walls = WallMap(3, 3)
    _seen_open(walls, [(0, 0), (1, 0), (2, 0), (2, 1)])
    # east then north crosses one unknown wall, (2, 1) to (2, 2); any other route more
    assert unproven_cells(walls, (0, 0), [(2, 2)]) == {(2, 1), (2, 2)}


def test_a_route_seen_open_as_short_as_any_is_proven():
    walls = WallMap(3, 3)
    _seen_open(walls, [(0, 0), (1, 0), (2, 0), (2, 1), (2, 2)])
    # the other shortest routes are unknown, and none of them can be shorter
    assert walls.flood([(2, 2)], False)[0][0] == walls.flood([(2, 2)], True)[0][0] == 4
    assert unproven_cells(walls, (0, 0), [(2, 2)]) == set()
