"""Outputs are written whole, with the mode the user expects, and never over what the
user did not name."""

import os
import stat
from pathlib import Path

import pytest

from mousesim import cli, mazegen, output
from mousesim.errors import InputError
from mousesim.maze import save

SMALL = mazegen.generate(1, 5, 5)


def _run(capsys, *args) -> tuple[int, str, str]:
    status = cli.main([str(a) for a in args])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


@pytest.fixture
def umask_027():
    old = os.umask(0o027)
    yield
    os.umask(old)


def test_a_new_file_gets_the_umask_mode(tmp_path, umask_027):
    path = tmp_path / "new.json"
    output.write(path, b"{}")
    assert stat.S_IMODE(path.stat().st_mode) == 0o640
    assert output.umask() == 0o027


def test_an_existing_file_keeps_its_mode_and_gets_the_new_content(tmp_path, umask_027):
    path = tmp_path / "old.json"
    path.write_text("old")
    path.chmod(0o664)
    output.write(path, b"new")
    assert path.read_text() == "new"
    assert stat.S_IMODE(path.stat().st_mode) == 0o664


def test_a_symlink_is_written_through(tmp_path):
    target = tmp_path / "real" / "report.json"
    target.parent.mkdir()
    target.write_text("old")
    link = tmp_path / "link.json"
    link.symlink_to(target)
    output.write(link, b"new")
    assert link.is_symlink() and target.read_text() == "new"
    assert sorted(p.name for p in target.parent.iterdir()) == ["report.json"]


def test_a_device_is_written_to_not_replaced(tmp_path):
    output.check({"--json": "/dev/null"})
    output.write("/dev/null", b"{}")
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    if Path("/dev/full").exists():
        with pytest.raises(InputError, match="cannot write here"):
            output.write("/dev/full", b"{}")
        assert stat.S_ISCHR(os.stat("/dev/full").st_mode)


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    path = tmp_path / "keep.txt"
    path.write_text("old")

    def full_disk(*args):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", full_disk)
    with pytest.raises(InputError, match="No space left"):
        output.write(path, b"new")
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["keep.txt"]


def test_the_run_refuses_to_write_over_its_maze_and_changes_nothing(tmp_path, capsys):
    maze = tmp_path / "m.txt"
    save(SMALL, maze)
    before = maze.read_bytes()
    status, _, err = _run(capsys, "run", "--maze", maze, "--json", maze)
    assert status == 2 and "would overwrite an input" in err and err.count("\n") == 1
    status, _, err = _run(capsys, "world", "export", "--maze", maze, "-o", maze)
    assert status == 2 and "would overwrite an input" in err
    assert maze.read_bytes() == before


def test_two_outputs_on_one_file_or_an_empty_name_are_refused(tmp_path, capsys):
    out = tmp_path / "same"
    status, _, err = _run(capsys, "run", "--seed", 1, "--size", "5x5", "--json", out,
                          "--rrd", out)
    assert status == 2 and "name the same file" in err
    status, _, err = _run(capsys, "run", "--seed", 1, "--size", "5x5", "--json", "")
    assert status == 2 and "--json: an empty file name" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("args", [
    ["run", "--seed", 1, "--size", "5x5", "--rrd", "{d}"],
    ["run", "--seed", 1, "--size", "5x5", "--rrd", "{d}/no/such/folder/r.rrd"],
    ["maze", "generate", "--seed", 1, "-o", "{d}"],
    ["batch", "{maze}", "--csv", "{d}"],
])
def test_an_output_that_cannot_be_written_is_refused_before_any_work(tmp_path, capsys, args):
    maze = tmp_path / "m.txt"
    save(SMALL, maze)
    folder = tmp_path / "d"
    folder.mkdir()
    args = [str(a).format(d=folder, maze=maze) for a in args]
    status, out, err = _run(capsys, *args)
    assert status == 2 and err.startswith("mousesim: error: ") and err.count("\n") == 1
    assert out == "" and list(folder.iterdir()) == []


def test_a_maz_file_of_the_wrong_size_is_a_clean_error(tmp_path, capsys):
    status, _, err = _run(capsys, "maze", "generate", "--seed", 1, "--size", "5x5",
                          "-o", tmp_path / "g.maz")
    assert status == 2 and ".maz holds 16x16 mazes only" in err
    assert list(tmp_path.iterdir()) == []
