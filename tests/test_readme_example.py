"""The README's library example runs as written: its python block is extracted and executed."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def python_blocks(text: str) -> list[str]:
    """The bodies of the ```python fenced blocks of a markdown text, in order."""
    return re.findall(r"^```python\n(.*?)^```$", text, flags=re.MULTILINE | re.DOTALL)


def test_readme_has_one_python_example():
    assert len(python_blocks(README.read_text(encoding="utf-8"))) == 1


def test_readme_example_runs_and_completes_an_orbit(capsys):
    (block,) = python_blocks(README.read_text(encoding="utf-8"))
    namespace: dict = {"__name__": "readme_example"}
    exec(compile(block, str(README), "exec"), namespace)  # noqa: S102 - the README's own code
    # The example asserts the completion itself; check what it printed and left behind too.
    printed = capsys.readouterr().out
    assert "suggested:" in printed and "accepted:" in printed and "completed:" in printed
    assert namespace["kinds"].index("suggested") < namespace["kinds"].index("accepted") \
        < namespace["kinds"].index("completed")
    assert namespace["assistant"].dropped == 0
