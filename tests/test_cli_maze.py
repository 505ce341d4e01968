"""The maze commands through the real command line, bad input included."""

import json
import subprocess
import sys

import pytest
from conftest import AAMC15

from mousesim import maze as mz
from mousesim import mazegen

GOOD = mz.format_text(mazegen.generate(0, 3, 5))
LINES = GOOD.splitlines()


def run(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "mousesim", *map(str, args)],
        capture_output=True, text=True, cwd=cwd, timeout=120, check=False,
    )


def test_info_json(shared_mazes):
    files = [AAMC15, shared_mazes / "classic" / "001.txt"]
    result = run("maze", "info", *files, "--json")
    assert result.returncode == 0, result.stderr
    info = json.loads(result.stdout)
    assert [e["file"] for e in info] == [str(f) for f in files]
    assert info[0]["size"] == [16, 16] and info[0]["start"] == [0, 0]
    assert sorted(map(tuple, info[0]["goal"])) == [(7, 7), (7, 8), (8, 7), (8, 8)]
    assert info[0]["shortest_path_cells"] == mz.load(files[0]).shortest_path_length()
    assert info[1]["shortest_path_cells"] is None


def test_show_marks_the_path():
    result = run("maze", "show", AAMC15)
    assert result.returncode == 0
    moves = mz.load(AAMC15).shortest_path_length()
    # the path's cells less the start (S) and the goal cell it ends in (G)
    drawing = result.stdout.splitlines()[:33]
    assert sum(line.count("*") for line in drawing) == moves - 1
    assert f"{moves} cell moves" in result.stdout


def test_check_exit_status(shared_mazes, tmp_path):
    legal = tmp_path / "legal.txt"
    assert run("maze", "generate", "--seed", 4, "-o", legal).returncode == 0
    ok = run("maze", "check", legal)
    assert ok.returncode == 0 and "legal" in ok.stdout
    bad = run("maze", "check", legal, shared_mazes / "classic" / "001.txt")
    assert bad.returncode == 1
    assert "001.txt: no path from the start to the goal" in bad.stdout


def test_convert_between_all_formats(tmp_path):
    source = AAMC15
    maze = mz.load(source)
    for suffix in (".num", ".maz", ".txt"):
        out = tmp_path / f"m{suffix}"
        assert run("maze", "convert", source, out).returncode == 0
        back = mz.load(out)
        assert (back.horizontal, back.vertical) == (maze.horizontal, maze.vertical)


def test_generate_stdout_is_deterministic():
    a = run("maze", "generate", "--seed", 11, "--size", "7x9")
    b = run("maze", "generate", "--seed", 11, "--size", "7x9")
    assert a.returncode == 0 and a.stdout == b.stdout
    maze = mz.parse_text(a.stdout)
    assert maze.size == (7, 9)


BAD_TEXT = {
    "empty": ("", None, "empty"),
    "blank lines only": ("\n\n  \n", None, "empty"),
    "truncated": ("\n".join(GOOD.splitlines()[:4]) + "\n", "line 4", "truncated"),
    "ragged": ("\n".join([LINES[0], LINES[1][:5] + LINES[1][6:], *LINES[2:]]), "line 2", "ragged"),
    "wrong character": (GOOD.replace("---", "-#-", 1), "line 1, column 3", "'#'"),
    "missing post": (GOOD[:4] + " " + GOOD[5:], "line 1, column 5", "missing post"),
    "bad wall": (GOOD.replace("---", "-- ", 1), "line 1, column 2", "horizontal wall"),
    "two marks": (GOOD.replace(" S ", "SG ", 1), "column", "one mark"),
}


@pytest.mark.parametrize("case", sorted(BAD_TEXT))
def test_bad_text_gives_one_line_and_exit_2(tmp_path, case):
    text, where, words = BAD_TEXT[case]
    bad = tmp_path / "bad.txt"
    bad.write_text(text)
    out = tmp_path / "out.num"
    result = run("maze", "convert", bad, out)
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert str(bad) in result.stderr and words in result.stderr
    if where:
        assert where in result.stderr
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [bad]


def test_binary_text_file(tmp_path):
    bad = tmp_path / "bad.txt"
    bad.write_bytes(GOOD.encode()[:10] + bytes([0xFF, 0x00, 0x13]))
    result = run("maze", "show", bad)
    assert result.returncode == 2 and "byte 11" in result.stderr and "binary" in result.stderr


@pytest.mark.parametrize("size", [0, 255, 257])
def test_maz_of_the_wrong_size(tmp_path, size):
    bad = tmp_path / "bad.maz"
    bad.write_bytes(bytes(size))
    result = run("maze", "info", bad)
    assert result.returncode == 2
    assert f"has {size}" in result.stderr and "Traceback" not in result.stderr


def test_inconsistent_maz_names_the_byte(tmp_path):
    data = bytearray(mz.format_maz(mz.parse_text(run("maze", "generate", "--seed", 1).stdout)))
    data[5 * 16 + 5] ^= 2  # flip the east wall of (5, 5) only
    bad = tmp_path / "bad.maz"
    bad.write_bytes(bytes(data))
    result = run("maze", "show", bad)
    assert result.returncode == 2 and f"byte {5 * 16 + 5 + 1}" in result.stderr


def test_missing_file_and_unknown_format(tmp_path):
    result = run("maze", "show", tmp_path / "nope.txt")
    assert result.returncode == 2 and "nope.txt" in result.stderr
    result = run("maze", "show", tmp_path / "maze.bmp")
    assert result.returncode == 2 and "unknown maze format" in result.stderr


def test_usage_errors_are_one_line():
    result = run("maze", "generate", "--seed", "x")
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    result = run("maze", "generate", "--seed", 1, "--size", "2x2")
    assert result.returncode == 2 and "Traceback" not in result.stderr


def test_unwritable_output_is_one_line(tmp_path):
    maze = AAMC15
    for args in (("maze", "convert", maze, tmp_path / "no" / "m.num"),
                 ("world", "export", "--maze", maze, "-o", tmp_path / "no" / "w.xml"),
                 ("run", "--maze", maze, "--json", tmp_path / "no" / "r.json")):
        result = run(*args)
        assert result.returncode == 2 and "cannot write here" in result.stderr, args
        assert "Traceback" not in result.stderr
