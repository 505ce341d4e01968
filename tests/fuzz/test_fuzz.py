"""The default slice of the command-line fuzz: a few hundred seeded cases.

The full run is ``python benchmarks/bench_fuzz.py`` (BENCHMARKS.md)."""

import pytest

from .cases import make_case, run_case

SLICE = {"maze": 200, "config": 60, "argv": 100}


@pytest.mark.parametrize("kind, seed", [(k, s) for k, n in SLICE.items() for s in range(n)])
def test_a_fuzz_case_exits_cleanly(tmp_path, kind, seed):
    case = make_case(kind, seed)
    status, problems = run_case(case, tmp_path)
    assert not problems, (case.argv, case.files.keys(), problems)


def test_the_check_catches_a_traceback_and_a_file_written_on_failure(tmp_path, monkeypatch):
    import sys

    from mousesim import cli

    from .cases import Case

    case = Case("argv", ["maze", "list"])

    def crash(args):
        raise KeyError("boom")

    def half_written(args):
        (tmp_path / "b" / "half.json").write_text("{")
        print("mousesim: error: one", file=sys.stderr)
        return 2

    for folder in ("a", "b"):
        (tmp_path / folder).mkdir()
    monkeypatch.setattr(cli, "cmd_maze_list", crash)
    _, problems = run_case(case, tmp_path / "a")
    assert problems == ["traceback: KeyError: 'boom'"]
    monkeypatch.setattr(cli, "cmd_maze_list", half_written)
    status, problems = run_case(case, tmp_path / "b")
    assert status == 2 and problems == ["a file was created or changed on failure"]
