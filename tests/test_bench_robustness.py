"""The robustness benchmark's settings: every imperfection of the contest world has a
row of its own; a run stopped part way goes on where it stopped."""

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import _common  # noqa: E402
import bench_robustness  # noqa: E402
from bench_robustness import CONTEST_PARTS, SETTINGS, config_for  # noqa: E402

from mousesim import batch, mazegen  # noqa: E402
from mousesim import maze as mazes  # noqa: E402
from mousesim.batch import TIMING_FIELDS  # noqa: E402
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


def _untimed(report: dict) -> dict:
    return {k: v for k, v in report.items() if k not in TIMING_FIELDS}


def test_a_stopped_run_goes_on_with_the_missions_it_had_not_finished(tmp_path, monkeypatch):
    files = []
    for seed in (1, 2):
        files.append(tmp_path / f"m{seed}.txt")
        mazes.save(mazegen.generate(seed, 3, 5), files[-1])
    monkeypatch.setattr(bench_robustness, "OUT", tmp_path)
    monkeypatch.setattr(_common, "OUT", tmp_path)
    ran: list[list] = []
    real_run_batch = batch.run_batch

    def counting_run_batch(todo, *args, **kwargs):
        ran.append(list(todo))
        return real_run_batch(todo, *args, **kwargs)

    monkeypatch.setattr(bench_robustness.batch, "run_batch", counting_run_batch)
    whole = bench_robustness.run_setting("defaults", {}, 0, files, jobs=1)
    store = tmp_path / "robustness-defaults.runs.jsonl"
    first, second = store.read_text().splitlines()
    first_reports = json.loads((tmp_path / "robustness-defaults.json").read_text())
    store.write_text(first + "\n" + second[: len(second) // 2])  # killed while writing

    resumed = bench_robustness.run_setting("defaults", {}, 0, files, jobs=1)
    assert ran == [files, [files[1]]]
    resumed_reports = json.loads((tmp_path / "robustness-defaults.json").read_text())
    assert [_untimed(r) for r in resumed_reports] == [_untimed(r) for r in first_reports]
    assert resumed.split("|")[:9] == whole.split("|")[:9]  # all but the wall time

    bench_robustness.run_setting("defaults", {}, 1, files, jobs=1)  # another seed: all anew
    assert ran[-1] == files
    bench_robustness.run_setting("defaults", {}, 0, files, jobs=1, fresh=True)
    assert ran[-1] == files
    # another benchmark's same missions (bench_strategies.py's, say) are found kept
    runs = len(ran)
    again = _common.run_kept(files, config_for({}), 0, 1, "another", "another benchmark")
    assert not any(ran[runs:])  # nothing run again
    assert [_untimed(r) for r in again] == [_untimed(r) for r in first_reports]
