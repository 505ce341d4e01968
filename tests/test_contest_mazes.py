"""Long end-to-end missions on real contest mazes (run with: python -m pytest -m slow)."""

import pytest

from mousesim import maze as mazes
from mousesim.runner import Mission

CONTEST = ["classic/AAMC15Maze.txt", "classic/apec2019.txt",
           "classic/alljapan-033-2012-exp-fin.txt"]


@pytest.mark.slow
@pytest.mark.parametrize("name", CONTEST)
def test_contest_maze_mission_is_a_shortest_speedrun(shared_mazes, name):
    maze = mazes.load(shared_mazes / name)
    report = Mission(maze, seed=0).run()
    assert report["success"], report["failure"]
    assert len(report["speedrun"]["path"]) - 1 == maze.shortest_path_length()
    assert report["wall_map_errors"] == 0


@pytest.mark.slow
def test_unsolvable_contest_maze_reports_no_path(shared_mazes):
    report = Mission(mazes.load(shared_mazes / "classic" / "001.txt"), seed=0).run()
    assert report["failure"].startswith("firmware: NO PATH") and report["sim_time_s"] < 600
