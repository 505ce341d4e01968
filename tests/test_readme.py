"""The README's Python example runs as written and does what it says."""

import contextlib
import io
import re

from conftest import ROOT


def test_readme_policy_example_runs():
    text = (ROOT / "README.md").read_text()
    block = re.search(r"```python\n(from mousesim import mazegen\n.*?)```", text, re.S).group(1)
    assert len(block.strip().splitlines()) <= 13
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(block, "README.md", "exec"), {})
    match = re.match(r"stopped (\d+) mm from the wall in cell \((\d+), (\d+)\)", out.getvalue())
    assert match, out.getvalue()
    assert 40 <= int(match.group(1)) < 60  # stopped short of the wall, not on it
    assert (int(match.group(2)), int(match.group(3))) == (0, 4)  # the end of the start corridor


def test_readme_mms_example_runs():
    text = (ROOT / "README.md").read_text()
    block = re.search(r"```python\n(from mousesim import mazegen, mms\n.*?)```", text,
                      re.S).group(1)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(block, "README.md", "exec"), {})
    assert out.getvalue().strip() == "30.0 cells, 0 touches"
