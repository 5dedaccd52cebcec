"""The repository's code is formatted and lint-clean: clang-format (.clang-format) for C++, ruff
(pyproject.toml's [tool.ruff]) for Python. Both tools come pinned in the test extra, so that every
checkout formats alike; a failure prints the command that fixes it."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CPP_DIRS = ("include", "src", "tests", "bench", "examples")


def _cpp_files() -> list[str]:
    files = []
    for d in CPP_DIRS:
        files += sorted(str(p) for p in (ROOT / d).rglob("*") if p.suffix in (".cpp", ".hpp"))
    return files


def _tool(name: str) -> str:
    path = Path(sys.executable).parent / name
    if not path.exists():
        pytest.fail(f"{name} is not installed beside {sys.executable}: install the test extra")
    return str(path)


def test_cpp_is_clang_formatted():
    files = _cpp_files()
    assert len(files) > 30, "the C++ sources were not found"
    proc = subprocess.run(
        [_tool("clang-format"), "--dry-run", "--Werror", *files],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, (
        "C++ not formatted; run `clang-format -i` on these files:\n" + proc.stderr[-4000:]
    )


def test_python_is_ruff_formatted():
    proc = subprocess.run(
        [_tool("ruff"), "format", "--check", "."], cwd=ROOT, capture_output=True, text=True
    )
    assert proc.returncode == 0, "Python not formatted; run `ruff format .`:\n" + proc.stdout


def test_python_passes_ruff_check():
    proc = subprocess.run([_tool("ruff"), "check", "."], cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, "ruff check failed (`ruff check --fix .`):\n" + proc.stdout
