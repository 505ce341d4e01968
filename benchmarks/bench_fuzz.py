"""The full command-line fuzz run: seeded malformed mazes, configs and argument vectors
through the command line's entry point, in this process.

    python benchmarks/bench_fuzz.py [--cases 2000]

Prints a Markdown table (cases, exit statuses, tracebacks, hangs, files left behind
or changed, time) for BENCHMARKS.md, and each problem found; exits 1 if any.
The default test run holds a slice of the same cases (tests/fuzz/test_fuzz.py).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT))

from fuzz.cases import KINDS, make_case, run_case  # noqa: E402

SHARES = {"maze": 0.5, "config": 0.25, "argv": 0.25}
"""How the cases are split between the kinds."""


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=2000)
    parser.add_argument("--first-seed", type=int, default=0)
    args = parser.parse_args()
    rows, found = [], []
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        def tqdm(iterable, **_):
            return iterable
    for kind in KINDS:
        n = round(args.cases * SHARES[kind])
        statuses: Counter = Counter()
        problems: Counter = Counter()
        start = time.perf_counter()
        for seed in tqdm(range(args.first_seed, args.first_seed + n), desc=kind, unit="case",
                         disable=None):
            case = make_case(kind, seed)
            with tempfile.TemporaryDirectory() as folder:
                status, bad = run_case(case, Path(folder))
            statuses[status] += 1
            for problem in bad:
                problems[problem.split(":")[0]] += 1
                found.append((kind, seed, case.argv, problem))
        rows.append((kind, n, statuses, problems, time.perf_counter() - start))
    print("| cases | kind | exit 0 | exit 1 | exit 2 | tracebacks | hangs | files left or "
          "changed | other problems | wall time (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for kind, n, statuses, problems, seconds in rows:
        tracebacks = problems["traceback"] + problems["traceback on stderr"]
        files = (problems["a file was created or changed on failure"]
                 + problems["temporary files left"])
        other = sum(problems.values()) - tracebacks - problems["hang"] - files
        print(f"| {n} | {kind} | {statuses[0]} | {statuses[1]} | {statuses[2]} | {tracebacks} "
              f"| {problems['hang']} | {files} | {other} | {seconds:.0f} |")
    for kind, seed, argv, problem in found:
        print(f"{kind} seed {seed}: {' '.join(argv)}: {problem}", file=sys.stderr)
    return 1 if found else 0


if __name__ == "__main__":
    raise SystemExit(main())
