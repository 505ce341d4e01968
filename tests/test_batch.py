"""Batch runs: the same reports whatever the number of worker processes."""

import json
import subprocess
import sys

from mousesim import batch, mazegen
from mousesim import maze as mazes


def test_jobs_1_and_2_give_the_same_reports(tmp_path):
    for seed in (7, 8, 9):
        mazes.save(mazegen.generate(seed, 5, 5), tmp_path / f"m{seed}.txt")
    (tmp_path / "notes.md").write_text("not a maze")
    files = batch.maze_files([tmp_path])
    assert [f.name for f in files] == ["m7.txt", "m8.txt", "m9.txt"]
    one = batch.run_batch(files, jobs=1)
    two = batch.run_batch(files, jobs=2)
    for report in one + two:
        for key in batch.TIMING_FIELDS:
            report.pop(key)
    assert one == two
    summary = batch.summary(one)
    assert summary["runs"] == 3
    assert summary["success_rate"] == sum(r["success"] for r in one) / 3


def test_batch_command_writes_json_and_csv_and_reports_bad_files(tmp_path):
    mazes.save(mazegen.generate(7, 5, 5), tmp_path / "good.txt")
    (tmp_path / "bad.txt").write_text("o--o\n")
    out_json, out_csv = tmp_path / "out.json", tmp_path / "out.csv"
    result = subprocess.run([sys.executable, "-m", "mousesim", "batch", str(tmp_path),
                             "--jobs", "2", "--json", str(out_json), "--csv", str(out_csv)],
                            capture_output=True, text=True, timeout=600, check=False)
    assert result.returncode == 1  # one maze could not be run
    data = json.loads(out_json.read_text())
    rows = {r["maze"]: r for r in data["runs"]}
    assert rows["good"]["success"] and rows["bad"]["failure"].startswith("bad maze file")
    assert "line 1" in rows["bad"]["failure"]
    lines = out_csv.read_text().splitlines()
    assert lines[0].startswith("file,maze,size") and len(lines) == 3
    assert "success" in result.stdout and "Traceback" not in result.stderr
