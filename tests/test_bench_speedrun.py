"""The speedrun benchmark's settings: each tried setting file loads and sets something,
and each is set against the world unset maze by maze."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import bench_speedrun  # noqa: E402
from bench_speedrun import against_unset, settings_table, speedrun_config  # noqa: E402

SETTINGS = sorted((Path(__file__).resolve().parents[1] / "benchmarks" / "settings").glob(
    "*.toml"))


def _report(maze: str, took_s: float, success: bool = True) -> dict:
    path = [(0, 0), (0, 1), (1, 1)]
    return {"maze": maze, "success": success, "touches": 0, "wall_map_errors": 0,
            "failure": None if success else "firmware: CRASHED (during the speedrun)",
            "explore": {"steps": 0, "sim_time_s": 0.0}, "shortest_path_cells": 2,
            "speedrun": {"sim_time_s": took_s, "path": path, "lower_bound_s": 1.0,
                         "max_speed_mps": 1.0}, "wall_time_s": 1.0}


@pytest.mark.parametrize("path", SETTINGS, ids=lambda p: p.stem)
def test_each_tried_setting_loads_and_changes_the_speedrun_mission(path):
    unset, setting = speedrun_config(None), speedrun_config(str(path))
    assert setting.run.speedrun_only
    assert setting != unset


def test_against_unset_takes_each_maze_over_its_own_time_where_both_race():
    unset = [_report("a", 10.0), _report("b", 20.0), _report("c", 30.0), _report("d", 5.0)]
    tried = [_report("a", 9.0), _report("b", 10.0), _report("c", 1.0, success=False),
             _report("d", 6.0)]
    # 0.9, 0.5 and 1.2; c crashed, so it is left out
    assert against_unset(tried, unset) == "0.900 (0.500-1.200, 3)"
    assert against_unset([_report("a", 1.0, success=False)], unset[:1]) == "-"


def test_the_settings_table_has_a_row_per_setting_and_maze_family(tmp_path):
    classic, half = tmp_path / "classic", tmp_path / "halfsize"
    files = [classic / "a.txt", classic / "b.txt", half / "c.txt"]
    unset = [_report("a", 10.0), _report("b", 20.0), _report("c", 40.0)]
    tried = [_report("a", 8.0), _report("b", 15.0, success=False), _report("c", 20.0)]
    lines = settings_table("cmd", files, {None: unset, "x/turn.toml": tried}, seed=0)
    rows = [line for line in lines if line.startswith("| ") and "---" not in line][1:]
    assert [row.split(" | ")[:2] for row in rows] == [
        ["| unset", "classic"], ["| unset", "half-size"], ["| turn", "classic"],
        ["| turn", "half-size"]]
    assert "| 1.000 (1.000-1.000, 2) |" in rows[0]
    assert "| 50.0% |" in rows[2] and "| 0.800 (0.800-0.800, 1) |" in rows[2]
    assert "firmware: CRASHED (1)" in rows[2]
    assert "| 0.500 (0.500-0.500, 1) |" in rows[3]
    assert bench_speedrun.family(files[2]) == "half-size"
