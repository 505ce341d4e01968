"""The robustness benchmark's settings: every imperfection of the contest world has a
row of its own."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from bench_robustness import CONTEST_PARTS, SETTINGS, config_for  # noqa: E402

from mousesim.runner import load_config  # noqa: E402
from mousesim.worlds import world_tables  # noqa: E402

OWN_ROWS = {"tof.rays", "tof.dropout_probability"}
"""The contest world's imperfections with rows of their own (the cone, lost rangings)."""


def _keys(table: dict, prefix: str = "") -> set[str]:
    keys = set()
    for key, value in table.items():
        keys |= _keys(value, f"{prefix}{key}.") if isinstance(value, dict) else {prefix + key}
    return keys


def test_each_contest_imperfection_is_in_one_group():
    grouped = [key for keys in CONTEST_PARTS.values() for key in keys]
    assert len(grouped) == len(set(grouped))
    assert set(grouped) | OWN_ROWS == _keys(world_tables("contest")["sim"])


def test_a_group_alone_changes_only_its_settings_from_the_ideal_world():
    ideal = load_config(None, "ideal").sim
    contest = load_config(None, "contest").sim
    drivetrain = config_for(SETTINGS["drivetrain"][0]).sim
    assert (drivetrain.backlash_deg, drivetrain.wheel_radius_spread) == (
        contest.backlash_deg, contest.wheel_radius_spread)
    assert drivetrain.tof == ideal.tof and drivetrain.maze == ideal.maze
    twice = config_for(SETTINGS["maze geometry x2"][0]).sim
    assert twice.maze.wall_offset_mm == 2 * contest.maze.wall_offset_mm
    assert twice.maze.reflectance_spread == ideal.maze.reflectance_spread
    assert twice.tof == ideal.tof and twice.backlash_deg == ideal.backlash_deg
    assert "ranging latency x2" not in SETTINGS  # a switch has no twice
