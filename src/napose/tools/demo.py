"""Solve a few random noisy scenes with every method and print rotation / translation errors.

Each scene: a random rotation, the object 6 units in front of the camera, n object points drawn
uniformly in the cube [-1, 1]^3, a 640x480 camera with f = 800 px, and Gaussian pixel noise.
The random generator is seeded, so a run is repeatable.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from rich import box
from rich.console import Console
from rich.table import Table

import napose
from napose.tools.common import make_K, random_scene, rotation_error_deg

K = make_K()


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenes", type=int, default=20, help="number of scenes (default 20)")
    parser.add_argument("--points", type=int, default=12, help="points per scene (default 12)")
    parser.add_argument(
        "--noise", type=float, default=0.5, help="pixel noise, standard deviation (default 0.5)"
    )
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")


def run(args: argparse.Namespace) -> int:
    if args.scenes < 1 or args.points < 1 or args.noise < 0:
        raise SystemExit("napose demo: --scenes and --points must be >= 1, --noise >= 0")
    rng = np.random.default_rng(args.seed)
    scenes = [random_scene(rng, args.points, args.noise) for _ in range(args.scenes)]

    table = Table(
        box=box.SIMPLE_HEAD,
        title=(
            f"napose {napose.__version__}: {args.scenes} scenes, {args.points} points, "
            f"noise {args.noise:g} px, seed {args.seed}"
        ),
        caption=(
            "over the successful solves (ok): rot: rotation error (deg); t: translation error "
            "(% of |t|); it: iterations (mean); rms: reprojection RMS (px); "
            "us: median time per solve, microseconds"
        ),
    )
    table.add_column("method", no_wrap=True)
    table.add_column("ok", justify="right", no_wrap=True)
    for header in ("rot med", "rot max", "t med", "it", "rms med", "us"):
        table.add_column(header, justify="right", no_wrap=True)

    for method in napose.METHODS:
        rot, trans, iters, rms, seconds = [], [], [], [], []
        for p, pixels, R_true, t_true in scenes:
            start = time.perf_counter()
            result = napose.solve(p, pixels, K, method=method)
            seconds.append(time.perf_counter() - start)
            if not result.success:
                continue
            rot.append(rotation_error_deg(result.R, R_true))
            trans.append(100.0 * np.linalg.norm(result.t - t_true) / np.linalg.norm(t_true))
            iters.append(result.iterations)
            rms.append(result.reprojection_rms)
        stats = (
            [np.median(rot), np.max(rot), np.median(trans), np.mean(iters), np.median(rms)]
            if rot
            else []
        )
        table.add_row(
            method,
            f"{len(rot)}/{len(scenes)}",
            *(f"{x:.1f}" if i == 3 else f"{x:.2g}" for i, x in enumerate(stats)),
            *(["-"] * (5 - len(stats))),
            f"{1e6 * np.median(seconds):.0f}",
        )

    Console().print(table)
    return 0
