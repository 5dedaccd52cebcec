"""napose bench planar: its scenes, the mirror pose it judges "right" by, OpenCV's IPPE_SQUARE
layout, and the command's output (no timings asserted)."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
import scenes

import napose
from napose.tools.bench import planar
from napose.tools.cli import main


def _sight_tilt_deg(R, sight):
    normal = R[:, 2]
    return float(np.degrees(np.arctan2(np.linalg.norm(np.cross(normal, sight)), normal @ sight)))


@pytest.mark.parametrize("target", planar.TARGETS)
def test_scenes_have_the_configured_tilt_and_distance(target):
    for k, tilt in enumerate(planar.TILTS_DEG):
        config = planar.Config(target, tilt, "far", 0.0)
        p, pixels, R, t, sight = planar.make_scene(config, np.random.default_rng(k))
        assert _sight_tilt_deg(R, sight) == pytest.approx(tilt, abs=1e-9)
        assert np.linalg.norm(t) == pytest.approx(planar.DISTANCES["far"])
        assert (pixels >= 0).all() and (pixels <= planar.IMAGE_SIZE).all()
        X = p @ R.T + t
        np.testing.assert_allclose(pixels, scenes.to_pixels(X[:, :2] / X[:, 2:], planar.K))


def test_mirror_is_the_other_minimum():
    """The mirror of the true pose is a rotation, its own inverse, about twice the tilt away,
    and on noise-free oblique views it is where napose's alternative lies."""
    rng = np.random.default_rng(3)
    for tilt in (15.0, 45.0, 75.0):
        for target in planar.TARGETS:
            p, pixels, R, _, sight = planar.make_scene(planar.Config(target, tilt, "far", 0.0), rng)
            mirror = planar.mirror_rotation(R, sight)
            np.testing.assert_allclose(mirror @ mirror.T, np.eye(3), atol=1e-12)
            assert np.linalg.det(mirror) == pytest.approx(1.0)
            np.testing.assert_allclose(planar.mirror_rotation(mirror, sight), R, atol=1e-12)
            flip = np.degrees(scenes.rotation_angle(mirror, R))
            assert flip == pytest.approx(2 * tilt, rel=1e-9)
            result = napose.solve(p, pixels, planar.K)
            assert scenes.rotation_angle(result.R, R) < 1e-8
            alternative = result.alternatives[0].R
            assert scenes.rotation_angle(alternative, mirror) < 0.1 * np.radians(flip)


def test_marker_is_in_ippe_squares_layout():
    # IPPE_SQUARE takes the corners in one order only; on noise-free views it is then exact.
    rng = np.random.default_rng(4)
    for tilt in planar.TILTS_DEG[1:]:
        p, pixels, R, _, _ = planar.make_scene(planar.Config("marker", tilt, "near", 0.0), rng)
        found, rvec, _ = cv2.solvePnP(p, pixels, planar.K, None, flags=cv2.SOLVEPNP_IPPE_SQUARE)
        assert found and scenes.rotation_angle(cv2.Rodrigues(rvec)[0], R) < 1e-8


def test_bench_planar_command(tmp_path, capsys):
    path = tmp_path / "planar.json"
    assert main(["bench", "planar", "--trials", "2", "--json", str(path)]) == 0
    out = capsys.readouterr().out
    assert "IPPE_SQ" in out and "tilted views (15 to 75 deg)" in out
    document = json.loads(path.read_text())
    assert len(document["results"]) == len(planar.configurations()) == 48
    for row in document["results"]:
        assert set(row["solvers"]) == set(planar.solvers_for(row["target"]))
        for stats in row["solvers"].values():
            assert stats["trials"] == 2 and stats["failures"] == 0
            if row["tilt_deg"] == 0.0:  # one pose, not two: nothing is right or wrong
                assert row["flip_median_deg"] < planar.MIN_FLIP_DEG
                assert stats["right_pct"] is None
            else:
                assert 0.0 <= stats["right_pct"] <= 100.0
    summary = document["summary"]
    assert summary["marker"]["napose"]["trials"] == 2 * 20
    assert summary["board"]["napose"]["time_ratio_to_napose"] == 1.0
    assert "ippe_square" not in summary["board"]
    assert document["command"] == "napose bench planar --trials 2 --seed 0"


def test_bench_planar_markdown(capsys):
    assert main(["bench", "planar", "--trials", "1", "--markdown"]) == 0
    lines = capsys.readouterr().out.splitlines()
    header = next(line for line in lines if line.startswith("| tilt | dist | noise | flip |"))
    columns = header.count("|") - 1
    rows = [line for line in lines if line.startswith("| ") and not line.startswith("| t")]
    assert len(rows) == len(planar.configurations()) + 7  # + the summary's rows
    assert all(row.count("|") - 1 == columns for row in rows[:24])
