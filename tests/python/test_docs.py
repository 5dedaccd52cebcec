"""Every ```python block of docs/*.md runs as written (each on its own, in a fresh namespace), so
that the documentation's examples stay true."""

from __future__ import annotations

import pathlib
import re

import pytest

DOCS = pathlib.Path(__file__).resolve().parents[2] / "docs"
BLOCK = re.compile(r"^```python\n(.*?)^```", re.MULTILINE | re.DOTALL)


def _blocks() -> list[tuple[str, str]]:
    found = []
    for path in sorted(DOCS.glob("*.md")):
        for k, match in enumerate(BLOCK.finditer(path.read_text())):
            found.append((f"{path.name}[{k}]", match.group(1)))
    return found


BLOCKS = _blocks()


def test_docs_have_python_examples():
    assert len(BLOCKS) >= 4


@pytest.mark.parametrize("code", [code for _, code in BLOCKS], ids=[name for name, _ in BLOCKS])
def test_docs_example_runs(code):
    exec(compile(code, "<docs>", "exec"), {"__name__": "__docs__"})


def test_reliability_says_inputs_are_read_in_place_without_the_gil():
    # Issue 13, item 6: a user sharing arrays between threads must be told that changing an input
    # during a call is undefined (the arrays are read in place with the GIL released).
    text = " ".join((DOCS / "reliability.md").read_text().split())
    assert "Inputs are read in place while the GIL is released" in text
    assert "the result of that call is undefined" in text
