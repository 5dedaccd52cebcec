"""Robust estimation with outliers: napose.estimate against cv2.solvePnPRansac and PoseLib.

Synthetic scenes: a pinhole camera (f = 800 px, 640 x 480), n object points in a 2 x 2 x 2 box
(planar: its z = 0 face) 6 units in front of it, 1 px Gaussian noise, and a fraction of the points
(the outlier ratio) replaced by pixels uniform over the image. Every method gets the same data,
the same 4 px threshold, confidence 0.9999 and at most 10000 iterations (PoseLib and napose also
at least 20). A call succeeds when it returns a pose within 1 degree of the true rotation; the
accuracy columns are medians over the successes; the time is the median wall time of one call
(Python call included) on one core.

The peers: OpenCV's classic RANSAC (solvePnPRansac with SOLVEPNP_EPNP, and with its default
SOLVEPNP_ITERATIVE), OpenCV's USAC (flags USAC_DEFAULT and USAC_MAGSAC) and PoseLib's
estimate_absolute_pose (LO-RANSAC with P3P and nonlinear refinement).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

import napose
from napose.demo import rotation_error_deg

__all__ = ["METHODS", "configure", "make_scene", "run", "run_method"]

K = np.array([[800.0, 0.0, 320.0], [0.0, 800.0, 240.0], [0.0, 0.0, 1.0]])
IMAGE_SIZE = (640, 480)
THRESHOLD_PX = 4.0
CONFIDENCE = 0.9999
MAX_ITERATIONS = 10000
MIN_ITERATIONS = 20
MIN_INLIERS = 6  # napose.estimate's default
SUCCESS_DEG = 1.0
RATIOS = (0.0, 0.25, 0.5, 0.75, 0.9)
SIZES = (50, 200, 1000, 2000)
METHODS = ("napose", "opencv-epnp", "opencv-iterative", "opencv-usac-default",
           "opencv-usac-magsac", "poselib")


def make_scene(rng: np.random.Generator, n: int, outlier_ratio: float, planar: bool):
    """(object_points, pixels, R, t): see the module's description."""
    angle = rng.normal(0.0, 0.3, size=3)
    R = _rotation(angle)
    t = np.array([rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), 6.0])
    p = rng.uniform(-1.0, 1.0, size=(n, 3))
    if planar:
        p[:, 2] = 0.0
    X = p @ R.T + t
    pixels = (X @ K.T)[:, :2] / X[:, 2:] + rng.normal(0.0, 1.0, size=(n, 2))
    outliers = rng.permutation(n)[: int(round(outlier_ratio * n))]
    pixels[outliers] = rng.uniform((0.0, 0.0), IMAGE_SIZE, size=(len(outliers), 2))
    return np.ascontiguousarray(p), np.ascontiguousarray(pixels), R, t


def _rotation(w: np.ndarray) -> np.ndarray:
    angle = float(np.linalg.norm(w))
    W = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    return np.eye(3) + np.sin(angle) / angle * W + (1.0 - np.cos(angle)) / angle**2 * (W @ W)


def run_method(method: str, p: np.ndarray, pixels: np.ndarray, seed: int):
    """(R, t) of one method on one scene, or None when it returns no pose."""
    if method == "napose":
        r = napose.estimate(p, pixels, K, max_error_px=THRESHOLD_PX, confidence=CONFIDENCE,
                            min_trials=MIN_ITERATIONS, max_trials=MAX_ITERATIONS, seed=seed)
        return (r.R, r.t) if r.success else None
    if method == "poselib":
        import poselib

        camera = {"model": "PINHOLE", "width": IMAGE_SIZE[0], "height": IMAGE_SIZE[1],
                  "params": [K[0, 0], K[1, 1], K[0, 2], K[1, 2]]}
        options = {"max_reproj_error": THRESHOLD_PX, "success_prob": CONFIDENCE,
                   "max_iterations": MAX_ITERATIONS, "min_iterations": MIN_ITERATIONS,
                   "seed": seed}
        pose, info = poselib.estimate_absolute_pose(pixels, p, camera, options, {})
        if info["num_inliers"] < 3:
            return None
        return np.asarray(pose.R), np.asarray(pose.t)
    import cv2

    flags = {"opencv-epnp": cv2.SOLVEPNP_EPNP, "opencv-iterative": cv2.SOLVEPNP_ITERATIVE,
             "opencv-usac-default": cv2.USAC_DEFAULT, "opencv-usac-magsac": cv2.USAC_MAGSAC}[method]
    try:
        ok, rvec, tvec, _ = cv2.solvePnPRansac(
            p, pixels, K, None, iterationsCount=MAX_ITERATIONS, reprojectionError=THRESHOLD_PX,
            confidence=CONFIDENCE, flags=flags)
    except cv2.error:
        return None
    if not ok:
        return None
    return cv2.Rodrigues(rvec)[0], tvec.reshape(3)


def _cell(method: str, n: int, ratio: float, planar: bool, scenes: int, seed: int) -> dict:
    rng = np.random.default_rng([seed, n, int(ratio * 100), int(planar)])
    successes, rotation, translation, times = 0, [], [], []
    for k in range(scenes):
        p, pixels, R, t = make_scene(rng, n, ratio, planar)
        start = time.perf_counter()
        pose = run_method(method, p, pixels, seed + k)
        times.append(time.perf_counter() - start)
        if pose is None:
            continue
        error = rotation_error_deg(pose[0], R)
        if error < SUCCESS_DEG:
            successes += 1
            rotation.append(error)
            translation.append(float(np.linalg.norm(pose[1] - t) / np.linalg.norm(t)))
    return {
        "method": method, "n": n, "outlier_ratio": ratio, "planar": planar, "scenes": scenes,
        "success_rate": successes / scenes,
        "median_rotation_deg": statistics.median(rotation) if rotation else None,
        "median_translation_rel": statistics.median(translation) if translation else None,
        "median_time_ms": 1e3 * statistics.median(times),
    }


def _verdict(cells: list[dict]) -> list[str]:
    """Whether the aims hold: success at least the best peer's in every cell, and at 50 %
    outliers at least 3 times faster than PoseLib (median over the cells of the time ratio)."""
    by_key: dict[tuple, dict[str, dict]] = {}
    for cell in cells:
        by_key.setdefault((cell["planar"], cell["n"], cell["outlier_ratio"]), {})[cell["method"]] = cell
    short = []
    for (planar, n, ratio), row in sorted(by_key.items()):
        peers = [c["success_rate"] for m, c in row.items() if m != "napose"]
        if "napose" in row and peers and row["napose"]["success_rate"] < max(peers):
            short.append(f"{'planar' if planar else 'general'} n={n} {int(100 * ratio)} %: "
                         f"napose {row['napose']['success_rate']:.2f} < best peer {max(peers):.2f}")
    lines = ["Success at least the best peer's in every cell: "
             + ("yes." if not short else "no, short in " + "; ".join(short) + ".")]
    ratios = [row["poselib"]["median_time_ms"] / row["napose"]["median_time_ms"]
              for (_, _, ratio), row in by_key.items()
              if ratio == 0.5 and "napose" in row and "poselib" in row]
    if ratios:
        speedup = statistics.median(ratios)
        lines.append(f"At 50 % outliers napose is {speedup:.2f}x as fast as PoseLib (median over "
                     f"the cells; from {min(ratios):.2f}x to {max(ratios):.2f}x): the 3x aim is "
                     + ("met." if speedup >= 3.0 else "not met."))
    return lines


def _format(value, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def _rows(cells: list[dict]):
    for cell in cells:
        yield [
            "planar" if cell["planar"] else "general", str(cell["n"]),
            f"{int(100 * cell['outlier_ratio'])}", cell["method"],
            f"{cell['success_rate']:.2f}", _format(cell["median_rotation_deg"], ".4f"),
            _format(cell["median_translation_rel"], ".2e"), f"{cell['median_time_ms']:.3f}",
        ]


HEADER = ["object", "n", "outliers %", "method", "success", "rot. err. deg", "rel. t err.",
          "time ms"]


def _markdown(cells: list[dict], command: str, machine: str, versions: dict) -> str:
    lines = [
        "# Robust estimation: napose.estimate against OpenCV and PoseLib",
        "",
        (__doc__ or "").split("\n\n", 1)[1].strip(),
        "",
        f"Command: `{command}`",
        "",
        f"Machine: {machine}. Versions: "
        + ", ".join(f"{name} {version}" for name, version in versions.items()) + ".",
        "",
        "## Verdict",
        "",
        *[f"- {line}" for line in _verdict(cells)],
        "",
        "## Notes",
        "",
        f"- napose reports success only with at least {MIN_INLIERS} inliers (napose.estimate's "
        "min_inliers, so that pure outliers are no success): at n = 50 and 90 % outliers a scene "
        "holds about 5 inliers, and napose declines there by design where the peers return a pose "
        "fitted to 5 points.",
        f"- A cell holds {cells[0]['scenes']} scenes: one scene moves its success rate by "
        f"{1.0 / cells[0]['scenes']:.2f}.",
        "- napose's final pose minimizes J (eq. 4 of the paper) on the inliers, not the reprojection "
        "error; on small planar targets, whose rotation errors come near the 1 degree bound, a "
        "maximum-likelihood refinement of the inliers (PoseLib's) stays under it a little more "
        "often.",
        "- Times are of single calls from Python on a machine shared with other jobs: compare the "
        "methods within a cell, not across runs.",
        "",
        "## Results",
        "",
        "| " + " | ".join(HEADER) + " |",
        "|" + "|".join("---" for _ in HEADER) + "|",
        *["| " + " | ".join(row) + " |" for row in _rows(cells)],
        "",
    ]
    return "\n".join(lines)


def _versions() -> dict:
    versions = {"napose": napose.__version__, "numpy": np.__version__}
    try:
        import cv2

        versions["opencv"] = cv2.__version__
    except ImportError:
        pass
    try:
        from importlib.metadata import version

        versions["poselib"] = version("poselib")
    except Exception:  # noqa: BLE001 - the version is informative only
        pass
    return versions


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--sizes", type=int, nargs="+", default=list(SIZES), help="values of n")
    parser.add_argument("--ratios", type=float, nargs="+", default=list(RATIOS),
                        help="outlier ratios in [0, 1)")
    parser.add_argument("--scenes", type=int, default=20, help="scenes per cell")
    parser.add_argument("--methods", nargs="+", choices=METHODS, default=list(METHODS))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, default=None, help="write every cell to this file")
    parser.add_argument("--markdown", type=Path, default=None,
                        help="write the report (verdict and table) to this file, e.g. docs/robust.md")
    parser.add_argument("--from-json", type=Path, default=None,
                        help="run nothing: print and report the cells of a JSON file written before")
    parser.add_argument("--machine", default=f"{platform.machine()}, {os.cpu_count()} cores",
                        help="the machine, as written in the report")


def _command(args: argparse.Namespace) -> str:
    """The command that reproduces these cells."""
    words = ["napose bench robust", "--sizes", *map(str, args.sizes), "--ratios",
             *(f"{r:g}" for r in args.ratios), "--scenes", str(args.scenes), "--seed", str(args.seed)]
    if list(args.methods) != list(METHODS):
        words += ["--methods", *args.methods]
    return " ".join(words)


def run(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.table import Table

    if not all(0.0 <= r < 1.0 for r in args.ratios) or min(args.sizes) < 6 or args.scenes < 1:
        print("napose bench robust: ratios must lie in [0, 1), sizes be >= 6, scenes >= 1",
              file=sys.stderr)
        return 2
    console = Console(width=max(Console().width, 110))
    if args.from_json:
        saved = json.loads(args.from_json.read_text())
        cells, command, machine, versions = (saved["cells"], saved["command"], saved["machine"],
                                             saved["versions"])
    else:
        cells = []
        for planar in (False, True):
            for n in args.sizes:
                for ratio in args.ratios:
                    for method in args.methods:
                        cells.append(_cell(method, n, ratio, planar, args.scenes, args.seed))
                    console.print(f"{'planar' if planar else 'general'} n={n} "
                                  f"{int(100 * ratio)} % outliers done", style="dim")
        command, machine, versions = _command(args), args.machine, _versions()
    table = Table(title="Robust estimation (success: rotation error < 1 deg)")
    for name in HEADER:
        table.add_column(name, justify="left" if name in ("object", "method") else "right")
    for row in _rows(cells):
        table.add_row(*row, style="bold" if row[3] == "napose" else None)
    console.print(table)
    for line in _verdict(cells):
        console.print(line)
    if args.json:
        args.json.write_text(json.dumps({"command": command, "machine": machine,
                                         "versions": versions, "cells": cells}, indent=1))
    if args.markdown:
        args.markdown.write_text(_markdown(cells, command, machine, versions))
    return 0
