"""A non-editable install carries the packages and the MJCF models."""

import subprocess
import sys
import zipfile

from conftest import ROOT


def test_wheel_holds_packages_and_models(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp_path), str(ROOT)],
        capture_output=True, text=True, timeout=300, check=False)
    assert result.returncode == 0, result.stderr
    (wheel,) = tmp_path.glob("mousesim-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for required in ("mousesim/cli.py", "mousesim/sim.py", "controllers/firmware.py",
                     "viz/recorder.py", "models/mouse.xml", "models/scene.xml",
                     "models/README.md", "models/__init__.py", "mousesim/mazes/AAMC15Maze.txt",
                     "mousesim/mazes/README.md"):
        assert required in names, required
    assert not any(n.startswith("tests/") for n in names)
