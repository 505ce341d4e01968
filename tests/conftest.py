from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SHARED_MAZES = ROOT.parent / "shared" / "mazes"


def maze_files(*groups: str) -> list[Path]:
    groups = groups or ("classic", "halfsize", "training")
    return sorted(p for g in groups for p in (SHARED_MAZES / g).glob("*.txt"))


@pytest.fixture
def shared_mazes() -> Path:
    if not SHARED_MAZES.is_dir():
        pytest.skip(f"no contest mazes at {SHARED_MAZES}")
    return SHARED_MAZES
