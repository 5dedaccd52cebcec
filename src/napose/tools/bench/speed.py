"""napose bench speed: time per call and accuracy of napose against OpenCV and PoseLib.

For each number of points n and each object shape (non-planar, planar), the same problems are
solved by every method: the object 6 units in front of a 640x480 camera with f = 800 px, points
uniform in [-1, 1]^3 (planar: in the object's plane z = 0), a uniformly random rotation and 1 px
of Gaussian pixel noise (napose.tools.common.random_scene). Each method is called as a user would call it,
through Python; the rounds of the methods are interleaved, so that the load of a shared machine
falls on all alike, and the median CPU time per call of the rounds (of this thread: time spent
descheduled on a shared machine is not counted) is reported with the median rotation error. Ratios napose / peer are taken between medians of the same run. PoseLib's
refine_absolute_pose starts from OpenCV's EPnP pose (computed outside the timing). Finally
napose.solve_batch's throughput at n = 10 on 1 and 2 threads (wall-clock time: it is what
threads buy). A benchmark, not a test.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

import napose
from napose.tools.bench import command_line
from napose.tools.common import make_K, random_scene, rotation_error_deg

SIZES = (6, 10, 20, 50, 100, 1000, 10000)
NAPOSE_METHODS = ("auto", "perspective+iter", "affine+iter", "lhm")
OPENCV_FLAGS = {
    "opencv-sqpnp": "SOLVEPNP_SQPNP",
    "opencv-epnp": "SOLVEPNP_EPNP",
    "opencv-iterative": "SOLVEPNP_ITERATIVE",
    "opencv-ippe": "SOLVEPNP_IPPE",
}
_ALL_SOLVERS = NAPOSE_METHODS + tuple(OPENCV_FLAGS) + ("poselib-refine",)
_NOISE_PX = 1.0
_K = make_K()
_BATCH_N = 10


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--sizes",
        type=int,
        nargs="+",
        default=list(SIZES),
        help="numbers of points (default: 6 10 20 50 100 1000 10000)",
    )
    parser.add_argument(
        "--problems", type=int, default=20, help="problems per size and shape (default 20)"
    )
    parser.add_argument(
        "--rounds",
        type=int,
        default=9,
        help="timed rounds over the problems per method; the median is reported (default 9)",
    )
    parser.add_argument(
        "--batch-size",
        type=int,
        default=20000,
        help="problems of n = 10 in the solve_batch measurement (default 20000)",
    )
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument(
        "--json", default="bench_speed.json", help="output JSON (default bench_speed.json)"
    )
    parser.add_argument(
        "--png",
        default="bench_speed.png",
        help="output log-log plot of time against n (default bench_speed.png; '' for none)",
    )
    parser.add_argument(
        "--markdown", default="", help="also write the tables as Markdown to this file"
    )


@dataclass(frozen=True)
class Problem:
    object_points: np.ndarray
    pixels: np.ndarray
    R: np.ndarray
    t: np.ndarray


@dataclass(frozen=True)
class Solver:
    """call(problem, start) solves, as a user calls the library; pose(answer) -> R or None."""

    call: Callable[[Problem, object], object]
    pose: Callable[[object], np.ndarray | None]


def _napose_solver(method: str) -> Solver:
    def call(problem, _start):
        return napose.solve(problem.object_points, problem.pixels, _K, method=method)

    return Solver(call, lambda r: np.array(r.R) if r.status in ("ok", "not_converged") else None)


def _opencv_solver(cv2, flag: int) -> Solver:
    def call(problem, _start):
        return cv2.solvePnP(problem.object_points, problem.pixels, _K, None, flags=flag)

    def pose(answer):
        ok, rvec, _tvec = answer
        return cv2.Rodrigues(rvec)[0] if ok else None

    return Solver(call, pose)


def _poselib_solver(poselib) -> Solver:
    camera = {
        "model": "PINHOLE",
        "width": 640,
        "height": 480,
        "params": [_K[0, 0], _K[1, 1], _K[0, 2], _K[1, 2]],
    }

    def call(problem, start):
        return poselib.refine_absolute_pose(
            problem.pixels, problem.object_points, start, camera, {}
        )

    return Solver(call, lambda answer: np.array(answer[0].R))


def _solvers(planar: bool) -> dict[str, Solver]:
    solvers = {
        name: _napose_solver(name) for name in NAPOSE_METHODS if not (planar and name == "lhm")
    }
    try:
        import cv2
    except ImportError:
        cv2 = None
    if cv2 is not None:
        for name, flag in OPENCV_FLAGS.items():
            if name != "opencv-ippe" or planar:
                solvers[name] = _opencv_solver(cv2, getattr(cv2, flag))
    try:
        import poselib
    except ImportError:
        poselib = None
    if poselib is not None and cv2 is not None:
        solvers["poselib-refine"] = _poselib_solver(poselib)
    return solvers


def _poselib_starts(problems: list[Problem]) -> list[object]:
    """OpenCV's EPnP pose of each problem as a poselib.CameraPose (None without PoseLib)."""
    try:
        import cv2
        import poselib
    except ImportError:
        return [None] * len(problems)
    starts = []
    for problem in problems:
        _ok, rvec, tvec = cv2.solvePnP(
            problem.object_points, problem.pixels, _K, None, flags=cv2.SOLVEPNP_EPNP
        )
        start = poselib.CameraPose()
        start.R = cv2.Rodrigues(rvec)[0]
        start.t = np.asarray(tvec, dtype=np.float64).reshape(3)
        starts.append(start)
    return starts


def _problems(rng: np.random.Generator, n: int, count: int, planar: bool) -> list[Problem]:
    return [Problem(*random_scene(rng, n, _NOISE_PX, planar)) for _ in range(count)]


def _measure(
    problems: list[Problem], starts: list[object], solvers: dict[str, Solver], rounds: int
) -> dict[str, dict]:
    """Median microseconds per call and median rotation error (degrees) of every solver."""
    pairs = list(zip(problems, starts))
    errors: dict[str, list[float]] = {}
    for name, solver in solvers.items():  # the first call of each is also the warm-up
        poses = [solver.pose(solver.call(problem, start)) for problem, start in pairs]
        errors[name] = [
            np.inf if R is None or not np.all(np.isfinite(R)) else rotation_error_deg(R, problem.R)
            for R, problem in zip(poses, problems)
        ]
    times: dict[str, list[float]] = {name: [] for name in solvers}
    for _ in range(rounds):
        for name, solver in solvers.items():
            call = solver.call
            start_ns = time.thread_time_ns()
            for problem, start in pairs:
                call(problem, start)
            times[name].append((time.thread_time_ns() - start_ns) / len(pairs) / 1e3)
    return {
        name: {
            "median_us": float(np.median(times[name])),
            "rotation_error_deg_median": float(np.median(errors[name])),
            "failures": int(np.sum(~np.isfinite(errors[name]))),
        }
        for name in solvers
    }


def _batch_throughput(rng: np.random.Generator, size: int, repeats: int = 5) -> list[dict]:
    """Poses per second of napose.solve_batch (auto, n = 10) on 1, 2 and the default threads,
    with a plain loop of napose.solve over the same problems for comparison."""
    problems = _problems(rng, _BATCH_N, size, planar=False)
    P = np.stack([p.object_points for p in problems])
    D = np.stack([p.pixels for p in problems])
    rows = []
    for threads in (1, 2, None):
        seconds = []
        for _ in range(repeats):
            start = time.perf_counter()
            napose.solve_batch(P, D, _K, threads=threads)
            seconds.append(time.perf_counter() - start)
        rows.append(
            {
                "call": "solve_batch",
                "threads": threads or f"None ({os.cpu_count()})",
                "poses_per_second": size / float(np.median(seconds)),
            }
        )
    start = time.perf_counter()
    for b in range(size):
        napose.solve(P[b], D[b], _K)
    rows.append(
        {
            "call": "solve loop",
            "threads": 1,
            "poses_per_second": size / (time.perf_counter() - start),
        }
    )
    return rows


def _ratios(results: list[dict]) -> list[dict]:
    """napose / peer time and error, pair by pair, for every size and shape of the run."""
    ratios = []
    for row in results:
        for ours in NAPOSE_METHODS:
            if ours not in row["methods"]:
                continue
            for peer, theirs in row["methods"].items():
                if peer in NAPOSE_METHODS:
                    continue
                mine = row["methods"][ours]
                ratios.append(
                    {
                        "object": row["object"],
                        "n": row["n"],
                        "napose": ours,
                        "peer": peer,
                        "time_ratio": mine["median_us"] / theirs["median_us"],
                        "error_ratio": (
                            mine["rotation_error_deg_median"] / theirs["rotation_error_deg_median"]
                            if theirs["rotation_error_deg_median"] > 0
                            else float("nan")
                        ),
                    }
                )
    return ratios


def _tables(
    results: list[dict], ratios: list[dict], batch: list[dict]
) -> list[tuple[str, list[str], list[list[str]]]]:
    """The run as (title, column names, rows of cells): per shape, the times (with auto's ratio to
    OpenCV SQPnP) and the rotation errors; then the batch throughput."""
    tables = []
    for shape in ("general", "planar"):
        rows = [r for r in results if r["object"] == shape]
        if not rows:
            continue
        names = list(rows[0]["methods"])
        sqpnp = {
            r["n"]: r
            for r in ratios
            if r["object"] == shape and r["napose"] == "auto" and r["peer"] == "opencv-sqpnp"
        }
        tables.append(
            (
                f"{shape} objects: median us per call",
                ["n", *names, "auto / sqpnp"],
                [
                    [
                        str(row["n"]),
                        *(f"{row['methods'][m]['median_us']:.1f}" for m in names),
                        f"{sqpnp[row['n']]['time_ratio']:.3f}" if row["n"] in sqpnp else "-",
                    ]
                    for row in rows
                ],
            )
        )
        tables.append(
            (
                f"{shape} objects: median rotation error, deg",
                ["n", *names, "auto / sqpnp"],
                [
                    [
                        str(row["n"]),
                        *(f"{row['methods'][m]['rotation_error_deg_median']:.4f}" for m in names),
                        f"{sqpnp[row['n']]['error_ratio']:.3f}" if row["n"] in sqpnp else "-",
                    ]
                    for row in rows
                ],
            )
        )
    tables.append(
        (
            f"napose.solve_batch, auto, n = {_BATCH_N}",
            ["call", "threads", "poses / s"],
            [
                [row["call"], str(row["threads"]), f"{row['poses_per_second']:,.0f}"]
                for row in batch
            ],
        )
    )
    return tables


def _print_tables(tables: list[tuple[str, list[str], list[list[str]]]]) -> None:
    from rich import box
    from rich.console import Console
    from rich.table import Table

    console = Console(width=220)
    for title, columns, rows in tables:
        table = Table(box=box.SIMPLE_HEAD, title=title)
        for column in columns:
            table.add_column(column, justify="right", no_wrap=True)
        for row in rows:
            table.add_row(*row)
        console.print(table)


def _markdown(tables: list[tuple[str, list[str], list[list[str]]]]) -> str:
    lines = []
    for title, columns, rows in tables:
        lines += [
            f"**{title}**",
            "",
            "| " + " | ".join(columns) + " |",
            "|---:" * len(columns) + "|",
        ]
        lines += ["| " + " | ".join(row) + " |" for row in rows]
        lines.append("")
    return "\n".join(lines)


def _plot(results: list[dict], path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), sharey=True)
    for ax, shape in zip(axes, ("general", "planar")):
        rows = [r for r in results if r["object"] == shape]
        if not rows:
            continue
        for name in rows[0]["methods"]:
            ns = [r["n"] for r in rows]
            ax.plot(
                ns,
                [r["methods"][name]["median_us"] for r in rows],
                marker="o",
                color=f"C{_ALL_SOLVERS.index(name)}",  # the same colour in both panels
                linestyle="-" if name in NAPOSE_METHODS else "--",
                label=name,
            )
        ax.legend(fontsize="small")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("n (points)")
        ax.set_title(f"{shape} objects")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("median CPU time per call through Python (us)")
    fig.suptitle("napose bench speed: f = 800 px, 1 px noise (2-core shared VM)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def run(args: argparse.Namespace) -> int:
    if args.problems < 1 or args.rounds < 1 or min(args.sizes) < 4 or args.batch_size < 1:
        raise SystemExit(
            "napose bench speed: --problems, --rounds, --batch-size >= 1 and --sizes >= 4"
        )
    from napose.tools.reproduce.methods import versions

    rng = np.random.default_rng(args.seed)
    results = []
    for planar in (False, True):
        solvers = _solvers(planar)
        for n in args.sizes:
            problems = _problems(rng, n, args.problems, planar)
            starts = _poselib_starts(problems)
            results.append(
                {
                    "object": "planar" if planar else "general",
                    "n": n,
                    "methods": _measure(problems, starts, solvers, args.rounds),
                }
            )
            print(f"napose bench speed: {results[-1]['object']} n = {n} done", flush=True)
    ratios = _ratios(results)
    batch = _batch_throughput(rng, args.batch_size)
    tables = _tables(results, ratios, batch)
    _print_tables(tables)
    report = {
        "command": command_line(args),
        "machine": {
            "platform": platform.platform(),
            "processor": platform.processor(),
            "cpu_count": os.cpu_count(),
        },
        "versions": versions(),
        "settings": {
            "noise_px": _NOISE_PX,
            "f_px": float(_K[0, 0]),
            "problems": args.problems,
            "rounds": args.rounds,
            "seed": args.seed,
        },
        "results": results,
        "ratios": ratios,
        "batch": batch,
    }
    with open(args.json, "w") as f:
        json.dump(report, f, indent=1)
    print(f"napose bench speed: wrote {args.json}")
    if args.markdown:
        with open(args.markdown, "w") as f:
            f.write(_markdown(tables))
        print(f"napose bench speed: wrote {args.markdown}")
    if args.png:
        _plot(results, args.png)
        print(f"napose bench speed: wrote {args.png}")
    return 0
