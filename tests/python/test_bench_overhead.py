"""napose bench overhead runs end to end and writes its report (what it contains, never its
timings)."""

from __future__ import annotations

import json

from napose.tools.cli import main


def test_bench_overhead_report(tmp_path, capsys):
    out = tmp_path / "overhead.json"
    code = main(
        [
            "bench",
            "overhead",
            "--problems",
            "3",
            "--rounds",
            "1",
            "--batch-size",
            "8",
            "--methods",
            "affine+iter",
            "--json",
            str(out),
        ]
    )
    assert code == 0
    report = json.loads(out.read_text())
    assert report["command"].startswith("napose bench overhead --points 10 --methods affine+iter")
    assert set(report["overhead_us"]) == {"affine+iter", "estimate"}
    assert {"napose.solve", "napose.solve_bearings", "napose.solve_batch, per pose"} <= set(
        report["noop_us"]
    )
    assert [(row["method"], row["threads"]) for row in report["batch"]] == [
        ("affine+iter", 1),
        ("affine+iter", 2),
    ]
    assert "call overhead, affine+iter" in capsys.readouterr().out
