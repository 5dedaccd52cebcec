"""The napose command line: without rich (its extra, napose[cli]) it says how to install it."""

from __future__ import annotations

import sys

from napose.tools.cli import main


def test_without_rich_the_command_says_how_to_install_it(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "rich", None)  # as if rich were not installed
    assert main(["demo"]) == 2
    error = capsys.readouterr().err
    assert "needs rich" in error and "pip install 'napose[cli]'" in error
