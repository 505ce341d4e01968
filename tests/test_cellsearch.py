"""The cell-level search: the firmware's planner walked cell by cell, checked against the
firmware's own missions on the kinematic mouse and against the maze's shortest path."""

import pytest
from kinematic import KinematicMouse, firmware_config

from controllers.firmware import MouseFirmware
from controllers.hal import WAIT
from controllers.strategies import STRATEGIES
from mousesim import mazegen
from mousesim.cellsearch import search

LOOPS = mazegen.GeneratorConfig(loops=0.3)
"""Mazes with more than one way to the goal, where the proof has something to prove."""


def firmware_search_moves(maze, strategy: str, seconds: float = 400.0) -> int:
    """The firmware's cell moves up to the end of its search (waiting at the start) on
    the kinematic mouse, whose readings are geometry's."""
    firmware = MouseFirmware(firmware_config(maze, strategy=strategy))
    mouse = KinematicMouse(maze)
    readings = mouse.readings()
    for _ in range(round(seconds / mouse.dt)):
        command = firmware.loop(readings)
        if firmware.telemetry().phase == WAIT:
            return firmware.planner.cell_moves
        readings = mouse.step(command)
    raise AssertionError("the search did not end")


@pytest.mark.parametrize("seed,strategy", [(3, "proven"), (11, "proven"), (5, "revised")])
def test_the_cell_level_search_moves_as_the_firmware_does(seed, strategy):
    maze = mazegen.generate(seed, 6, 6, LOOPS)
    assert firmware_search_moves(maze, strategy) == search(maze, strategy).moves


def test_every_strategy_finds_a_path_and_the_proven_one_a_shortest():
    for seed in range(40):
        maze = mazegen.generate(seed, 8, 8, LOOPS)
        for strategy, legs in STRATEGIES.items():
            result = search(maze, strategy)
            assert result.speedrun_cells is not None
            assert [target for target, _ in result.leg_moves] == [leg.target for leg in legs]
            assert sum(moves for _, moves in result.leg_moves) == result.moves
        # the optimistic floodfill to the goal can take any route; the proof's speedrun
        # is a shortest one, by the maze's own breadth-first count
        assert search(maze, "proven").speedrun_cells == maze.shortest_path_length()
