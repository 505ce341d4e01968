"""A non-editable install carries the packages and the MJCF models."""

import subprocess
import sys
import zipfile

from conftest import ROOT

PACKAGES = ("mousesim", "controllers", "viz", "models")


def test_wheel_holds_packages_and_models(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp_path), str(ROOT)],
        capture_output=True, text=True, timeout=300, check=False)
    assert result.returncode == 0, result.stderr
    (wheel,) = tmp_path.glob("mousesim-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    # every module of every package, subpackages (mousesim.mms) included
    modules = {path.relative_to(ROOT).as_posix() for package in PACKAGES
               for path in (ROOT / package).rglob("*.py") if "__pycache__" not in path.parts}
    assert "mousesim/mms/session.py" in modules
    for required in sorted(modules) + ["models/mouse.xml", "models/scene.xml",
                                       "models/README.md", "mousesim/mazes/AAMC15Maze.txt",
                                       "mousesim/mazes/README.md"]:
        assert required in names, required
    assert not any(n.startswith("tests/") for n in names)
