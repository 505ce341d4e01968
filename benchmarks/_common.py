"""What the benchmark scripts share: timing medians, writing BENCHMARKS.md sections and
keeping a long benchmark's missions as they finish."""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import platform
import re
import statistics
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BENCHMARKS = ROOT / "BENCHMARKS.md"
SHARED = ROOT.parent / "shared" / "mazes"
OUT = ROOT / "out"
HEADER = "# Benchmarks\n\nEach section is written by the script it names; rerun it to refresh.\n"


def no_options(doc: str | None) -> None:
    """The command line of a benchmark that takes no options: ``--help`` prints what it
    measures and stops, before it runs or writes anything; anything else is an error."""
    argparse.ArgumentParser(description=doc,
                            formatter_class=argparse.RawDescriptionHelpFormatter).parse_args()


def machine() -> str:
    import mujoco

    return (f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
            f"Python {platform.python_version()}, MuJoCo {mujoco.__version__}")


CODE_FOLDERS = ("controllers", "mousesim", "models")
"""What a mission's outcome depends on, beside its maze, config and seed."""


def code_fingerprint() -> str:
    """A hash of every file in CODE_FOLDERS and of the Python and MuJoCo versions: two
    missions with the same maze, config and seed and the same fingerprint are the same
    mission, bit for bit."""
    import mujoco

    digest = hashlib.sha256(f"{platform.python_version()} {mujoco.__version__}".encode())
    for folder in CODE_FOLDERS:
        for path in sorted((ROOT / folder).rglob("*")):
            if path.is_file() and "__pycache__" not in path.parts:
                digest.update(str(path.relative_to(ROOT)).encode())
                digest.update(path.read_bytes())
    return digest.hexdigest()


STORE_SUFFIX = ".runs.jsonl"


class MissionStore:
    """Mission reports kept as they finish, one JSON line each, so that a benchmark
    stopped part way (interrupted, killed, out of time) goes on where it stopped. A
    kept report is used again only for a maze file of the same content, run with the
    same ``setting`` (the config and seed, as text) on the same code; it is found in
    any store of OUT, whichever benchmark ran it (the same mission is the same run)."""

    def __init__(self, path: Path, setting: str):
        self.path = path
        self._setting = hashlib.sha256(f"{code_fingerprint()}\n{setting}".encode()).hexdigest()
        if path.exists() and not path.read_bytes().endswith(b"\n") and path.stat().st_size:
            with path.open("a") as out:  # a kill cut the last line short: start a new one
                out.write("\n")

    def key(self, maze_file: Path) -> str:
        return hashlib.sha256(self._setting.encode() + maze_file.read_bytes()).hexdigest()

    def kept(self, files: list[Path]) -> dict[Path, dict]:
        """The kept reports of ``files``, by file. A line cut short by a kill is skipped."""
        wanted = {self.key(f): f for f in files}
        found: dict[Path, dict] = {}
        for store in sorted(self.path.parent.glob("*" + STORE_SUFFIX)):
            for line in store.read_text().splitlines():
                try:
                    entry = json.loads(line)
                except json.JSONDecodeError:
                    continue
                if entry.get("key") in wanted:
                    found[wanted[entry["key"]]] = entry["report"]
        return found

    def add(self, maze_file: Path, report: dict) -> None:
        """Keep ``report`` at once: written and flushed to the disk before the next."""
        with self.path.open("a") as out:
            out.write(json.dumps({"key": self.key(maze_file), "report": report}) + "\n")
            out.flush()
            os.fsync(out.fileno())


def run_kept(files: list[Path], config, seed: int, jobs: int, store_name: str, label: str,
             strategy: str | None = None, fresh: bool = False) -> list[dict]:
    """The reports of ``files`` run under ``config`` and ``seed`` (and ``strategy``), in
    order: each kept in OUT/``store_name``.runs.jsonl as it finishes, and those kept
    from before (by any benchmark, on the same code) not run again unless ``fresh``.
    A progress bar under ``label`` on a terminal (none in a log)."""
    import sys

    from tqdm import tqdm

    from mousesim import batch

    if strategy is not None:  # in the config, so that the setting names it
        config = config.with_firmware(strategy=strategy)
    store = MissionStore(OUT / f"{store_name}{STORE_SUFFIX}", f"{config!r} seed={seed}")
    kept = {} if fresh else store.kept(files)
    todo = [f for f in files if f not in kept]
    by_name = {str(f): f for f in todo}
    if kept:
        print(f"{label}: {len(kept)} of {len(files)} missions kept from before", file=sys.stderr)
    bar = tqdm(total=len(files), initial=len(kept), desc=label, unit="mission", disable=None)

    def progress(report):
        store.add(by_name[report["file"]], report)
        bar.update()

    with bar:
        new = iter(batch.run_batch(todo, config, seed=seed, jobs=jobs, progress=progress))
        return [kept[f] if f in kept else next(new) for f in files]


def failure_reasons(reports: list[dict]) -> str:
    """The commonest failures, shortened to their kind."""
    kinds = Counter()
    for r in reports:
        if not r["success"]:
            reason = (r.get("failure") or "speedrun off the goal").split(" (")[0]
            kinds[reason.split(" reached")[0]] += 1
    return "; ".join(f"{k} ({n})" for k, n in kinds.most_common(3)) or "-"


def write_section(name: str, body: str) -> None:
    text = BENCHMARKS.read_text() if BENCHMARKS.exists() else HEADER
    start, end = f"<!-- {name} -->", f"<!-- /{name} -->"
    block = f"{start}\n{body.strip()}\n{end}"
    pattern = re.compile(re.escape(start) + ".*?" + re.escape(end), re.S)
    text = pattern.sub(lambda _: block, text) if pattern.search(text) else (
        text.rstrip() + "\n\n" + block + "\n")
    write_atomic(BENCHMARKS, text)


def write_atomic(path: Path, text: str) -> None:
    """``path`` holds ``text`` whole or is left as it was: written beside it, then
    renamed over it, keeping the old file's permissions (or the umask's)."""
    part = path.with_name(path.name + ".part")
    part.write_text(text)
    if path.exists():
        os.chmod(part, path.stat().st_mode & 0o7777)
    os.replace(part, path)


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


SAMPLES = ("quick", "stated", "full")


def maze_sample(name: str) -> list[Path]:
    """A fixed, sorted list of mazes (SAMPLES): ``quick`` every 12th classic file, every
    3rd half-size file, 10 generated; ``stated`` every 5th classic file, every half-size
    file, 20 generated; ``full`` every solvable shared maze and 50 generated."""
    classic = solvable(sorted((SHARED / "classic").glob("*.txt")))
    half = solvable(sorted((SHARED / "halfsize").glob("*.txt")))
    if name == "quick":
        return classic[::12] + half[::3] + generated(10)
    if name == "stated":
        return classic[::5] + half + generated(20)
    return classic + half + generated(50)
