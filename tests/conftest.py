from pathlib import Path

import pytest

from mousesim.maze import find

ROOT = Path(__file__).resolve().parent.parent
SHARED_MAZES = ROOT.parent / "shared" / "mazes"
AAMC15 = find("AAMC15Maze")
"""A contest maze bundled with mousesim: tests that use it run everywhere."""


def maze_files(*groups: str) -> list[Path]:
    groups = groups or ("classic", "halfsize", "training")
    return sorted(p for g in groups for p in (SHARED_MAZES / g).glob("*.txt"))


@pytest.fixture
def shared_mazes() -> Path:
    if not SHARED_MAZES.is_dir():
        pytest.skip(f"no contest mazes at {SHARED_MAZES}")
    return SHARED_MAZES
