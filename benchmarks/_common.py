"""What the benchmark scripts share: timing medians and writing BENCHMARKS.md sections."""

from __future__ import annotations

import platform
import re
import statistics
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BENCHMARKS = ROOT / "BENCHMARKS.md"
SHARED = ROOT.parent / "shared" / "mazes"
OUT = ROOT / "out"
HEADER = "# Benchmarks\n\nEach section is written by the script it names; rerun it to refresh.\n"


def machine() -> str:
    import os

    import mujoco

    return (f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
            f"Python {platform.python_version()}, MuJoCo {mujoco.__version__}")


def write_section(name: str, body: str) -> None:
    text = BENCHMARKS.read_text() if BENCHMARKS.exists() else HEADER
    start, end = f"<!-- {name} -->", f"<!-- /{name} -->"
    block = f"{start}\n{body.strip()}\n{end}"
    pattern = re.compile(re.escape(start) + ".*?" + re.escape(end), re.S)
    text = pattern.sub(lambda _: block, text) if pattern.search(text) else (
        text.rstrip() + "\n\n" + block + "\n")
    BENCHMARKS.write_text(text)


def median_time(fn, repeats: int) -> float:
    """Median wall time (s) of ``repeats`` calls of ``fn``."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def generated(count: int) -> list[Path]:
    """The first ``count`` generated 16x16 mazes (seeds 0, 1, ...), written to out/."""
    from mousesim import maze as mazes
    from mousesim import mazegen

    folder = OUT / "generated16"
    folder.mkdir(parents=True, exist_ok=True)
    files = []
    for seed in range(count):
        path = folder / f"gen16-{seed:03d}.txt"
        if not path.exists():
            mazes.save(mazegen.generate(seed).replace(name=path.stem), path)
        files.append(path)
    return files


def solvable(files):
    from mousesim import maze as mazes

    return [f for f in files if mazes.load(f).shortest_path_length() is not None]
