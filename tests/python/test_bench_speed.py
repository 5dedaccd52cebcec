"""napose bench speed runs end to end and writes its report (what it contains, never its timings)."""

from __future__ import annotations

import json

from napose.tools.cli import main


def test_bench_speed_report(tmp_path):
    out = tmp_path / "speed.json"
    markdown = tmp_path / "speed.md"
    code = main(
        [
            "bench",
            "speed",
            "--sizes",
            "6",
            "12",
            "--problems",
            "2",
            "--rounds",
            "1",
            "--batch-size",
            "8",
            "--json",
            str(out),
            "--png",
            "",
            "--markdown",
            str(markdown),
        ]
    )
    assert code == 0
    report = json.loads(out.read_text())
    assert [(r["object"], r["n"]) for r in report["results"]] == [
        ("general", 6),
        ("general", 12),
        ("planar", 6),
        ("planar", 12),
    ]
    general, planar = report["results"][0]["methods"], report["results"][2]["methods"]
    assert {"auto", "perspective+iter", "affine+iter", "lhm", "opencv-sqpnp"} <= set(general)
    assert "lhm" not in planar and "opencv-ippe" in planar and "opencv-ippe" not in general
    for row in report["results"]:
        assert row["methods"]["auto"]["failures"] == 0
        assert row["methods"]["auto"]["rotation_error_deg_median"] < 5.0
    pairs = {(r["object"], r["n"], r["napose"], r["peer"]) for r in report["ratios"]}
    assert ("general", 6, "auto", "opencv-sqpnp") in pairs
    assert [row["call"] for row in report["batch"]] == ["solve_batch"] * 3 + ["solve loop"]
    assert "auto / sqpnp" in markdown.read_text()
