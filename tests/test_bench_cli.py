"""Every benchmark script answers ``--help`` with what it measures and stops, before it
runs a mission or rewrites its section of BENCHMARKS.md."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCHMARKS = ROOT / "benchmarks"
SCRIPTS = sorted(BENCHMARKS.glob("bench_*.py")) + [BENCHMARKS / "golden_trace.py"]


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.stem)
def test_a_benchmark_asked_for_help_prints_it_and_writes_nothing(script):
    record = ROOT / "BENCHMARKS.md"
    before = record.read_bytes()
    done = subprocess.run([sys.executable, str(script), "--help"], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("usage:")
    assert record.read_bytes() == before
