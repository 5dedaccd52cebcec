"""The rich Console of napose's commands: the terminal's width on a terminal, and a fixed wide
one otherwise (a pipe or a file), so that wide tables are written whole instead of truncated to
80 columns."""

from __future__ import annotations

from rich.console import Console


def wide_console(width: int = 170) -> Console:
    """A Console on stdout: the terminal's own width on a terminal, ``width`` columns otherwise."""
    console = Console()
    return console if console.is_terminal else Console(width=width)
