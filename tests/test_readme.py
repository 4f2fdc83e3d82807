"""The README's Python example runs as written (so that it cannot drift from the code)."""

from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_python_example_runs(capsys):
    text = README.read_text(encoding="utf-8")
    block = text.split("## Use from Python", 1)[1].split("```python", 1)[1].split("```", 1)[0]
    env: dict = {}
    exec(compile(block, "README.md", "exec"), env)  # our own documentation
    assert env["r"].rigid_angle == pytest.approx(1.0, abs=1e-12)
    assert env["loop"].stability().stable
    assert "exact" in capsys.readouterr().out
