"""``napose bench planar``: planar targets (square markers, boards) against OpenCV's planar solvers.

Every trial is solved on the same pixels by napose (``method="auto"``), OpenCV's IPPE, IPPE_SQUARE
(markers only) and SQPnP. A configuration is a target, a tilt, a distance and a pixel noise:

- targets: a square marker of side 1, its 4 corners in IPPE_SQUARE's order and coordinates
  ((-1/2, 1/2, 0), (1/2, 1/2, 0), (1/2, -1/2, 0), (-1/2, -1/2, 0)), and a board of 7 x 5 points
  on a grid 1 wide and 2/3 high (35 points);
- tilt: the angle between the target's normal and the sight ray of its centre, 0 (fronto-parallel)
  to 75 degrees, about a random axis of the target's plane, with a random turn about the normal;
- distance: 4 (near) or 16 (far) target widths along the sight ray: the target spans 200 or 50 px
  when fronto-parallel; its centre is drawn uniformly in the central half of the image;
- a 640 x 480 camera with f = 800 px, no distortion; Gaussian pixel noise of 0.5 or 1 px.

A planar target has two poses that explain its image almost equally well: the true one and its
mirror, the rotation reflected through the plane orthogonal to the sight ray of the target's
centre (R' = [H r1, H r2, H r1 x H r2], H = I - 2 v v^T; "flip" is the angle between the two,
about twice the tilt). A solver's pose is "right" when its rotation is nearer the true rotation
than the true pose's mirror (error < about half the flip angle): it is in the true pose's basin.
Fronto-parallel views (flip < 1 degree) have one pose, not two: "right" is not defined there
("-"); the rotation errors say how good the pose is.

For napose, ``ambiguous`` is its flag (the mirror's cost within ``1 + 6 / (2 n - 6)`` times the
best's, the likelihood-ratio rule of ``kAmbiguityStatistic`` in include/napose/pose.hpp), and "either" counts the trials where its best pose or its alternative is right; for IPPE
and IPPE_SQUARE, "either" counts the same of the two poses they return (``cv2.solvePnPGeneric``,
the first of which is ``cv2.solvePnP``'s answer). Timings are the median wall time of one call
from Python (napose.solve, cv2.solvePnPGeneric, cv2.solvePnP), including each binding's overhead.
Deterministic for a given seed: every trial draws from its own generator.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from rich import box
from rich.table import Table

import napose
from napose.tools.common import exp_so3, make_K, observe, rms, rotation_error_deg
from napose.tools.console import wide_console
from napose.tools.datasets.chessboard import import_cv2
from napose.tools.reproduce.methods import versions

TARGETS = ("marker", "board")
TILTS_DEG = (0.0, 15.0, 30.0, 45.0, 60.0, 75.0)
DISTANCES = {"near": 4.0, "far": 16.0}  # in target widths
NOISES_PX = (0.5, 1.0)
SOLVERS = ("napose", "ippe", "ippe_square", "sqpnp")
LABELS = {"napose": "napose", "ippe": "IPPE", "ippe_square": "IPPE_SQ", "sqpnp": "SQPnP"}
# Solvers that return both poses of a planar target.
TWO_POSES = ("napose", "ippe", "ippe_square")
IMAGE_SIZE = (640, 480)
K = make_K(800.0, *IMAGE_SIZE)
DEFAULT_TRIALS = 500
# Below this flip angle (deg) the true pose and its mirror are one: no pose is right or wrong.
MIN_FLIP_DEG = 1.0

# IPPE_SQUARE's required layout: corner i of a square of side 1, in this order.
MARKER = np.array([[-0.5, 0.5, 0.0], [0.5, 0.5, 0.0], [0.5, -0.5, 0.0], [-0.5, -0.5, 0.0]])
BOARD = np.array(
    [[x, y, 0.0] for y in np.linspace(-1 / 3, 1 / 3, 5) for x in np.linspace(-0.5, 0.5, 7)]
)
OBJECT_POINTS = {"marker": MARKER, "board": BOARD}


def solvers_for(target: str) -> tuple[str, ...]:
    """The solvers run on a target (IPPE_SQUARE takes markers only)."""
    return SOLVERS if target == "marker" else tuple(s for s in SOLVERS if s != "ippe_square")


def _align_z(u: np.ndarray) -> np.ndarray:
    """The smallest rotation taking the z axis to the unit vector u."""
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(z, u)
    sin = float(np.linalg.norm(axis))
    if sin < 1e-15:
        return np.eye(3)
    return exp_so3(axis / sin * np.arctan2(sin, float(u @ z)))


def mirror_rotation(R: np.ndarray, sight: np.ndarray) -> np.ndarray:
    """The mirror of a planar target's rotation (its plane z = 0): its in-plane axes reflected
    through the plane orthogonal to the unit sight ray ``sight``, the normal their cross product."""
    H = np.eye(3) - 2.0 * np.outer(sight, sight)
    m1, m2 = H @ R[:, 0], H @ R[:, 1]
    return np.column_stack([m1, m2, np.cross(m1, m2)])


@dataclass(frozen=True)
class Config:
    target: str
    tilt_deg: float
    distance: str
    noise_px: float


def configurations() -> list[Config]:
    return [
        Config(target, tilt, distance, noise)
        for target in TARGETS
        for distance in DISTANCES
        for noise in NOISES_PX
        for tilt in TILTS_DEG
    ]


def make_scene(config: Config, rng: np.random.Generator):
    """(object_points, pixels, R, t, sight): one noisy view; X_cam = R p + t; ``sight`` the unit
    sight ray of the target's centre (the object frame's origin)."""
    p = OBJECT_POINTS[config.target]
    centre = rng.uniform(
        [IMAGE_SIZE[0] / 4, IMAGE_SIZE[1] / 4], [3 * IMAGE_SIZE[0] / 4, 3 * IMAGE_SIZE[1] / 4]
    )
    sight = np.linalg.solve(K, np.append(centre, 1.0))
    sight /= np.linalg.norm(sight)
    phi, yaw = rng.uniform(-np.pi, np.pi, 2)
    tilt_axis = np.radians(config.tilt_deg) * np.array([np.cos(phi), np.sin(phi), 0.0])
    R = _align_z(sight) @ exp_so3(tilt_axis) @ exp_so3([0.0, 0.0, yaw])
    t = DISTANCES[config.distance] * sight
    return (*observe(rng, p, R, t, K, config.noise_px), sight)


@dataclass
class Answer:
    """One solver on one trial: its chosen rotation (None: it failed), the other pose it returns
    (None: none), napose's ambiguity flag, and the call's wall time."""

    R: np.ndarray | None
    alternative: np.ndarray | None
    ambiguous: bool
    seconds: float


def solve(solver: str, p: np.ndarray, pixels: np.ndarray) -> Answer:
    """One solver (one of SOLVERS) on the pixels of object points p, with the bench's K."""
    cv2 = import_cv2()
    if solver == "napose":
        start = time.perf_counter()
        result = napose.solve(p, pixels, K)
        seconds = time.perf_counter() - start
        if not result.success:
            return Answer(None, None, False, seconds)
        alternative = result.alternatives[0].R if result.alternatives else None
        return Answer(result.R, alternative, result.ambiguous, seconds)
    if solver == "sqpnp":
        start = time.perf_counter()
        found, rvec, _ = cv2.solvePnP(p, pixels, K, None, flags=cv2.SOLVEPNP_SQPNP)
        seconds = time.perf_counter() - start
        return Answer(exp_so3(rvec) if found else None, None, False, seconds)
    flag = cv2.SOLVEPNP_IPPE if solver == "ippe" else cv2.SOLVEPNP_IPPE_SQUARE
    start = time.perf_counter()
    count, rvecs, _, _ = cv2.solvePnPGeneric(p, pixels, K, None, flags=flag)
    seconds = time.perf_counter() - start
    if count < 1:
        return Answer(None, None, False, seconds)
    alternative = exp_so3(rvecs[1]) if count > 1 else None
    return Answer(exp_so3(rvecs[0]), alternative, False, seconds)


@dataclass
class Tally:
    """One solver over the trials of one configuration, a list entry per trial."""

    errors_deg: list[float] = field(default_factory=list)  # NaN where the solver failed
    # None where the flip is below MIN_FLIP_DEG; a failure is not right.
    right: list[bool | None] = field(default_factory=list)
    either: list[bool | None] = field(default_factory=list)
    ambiguous: list[bool] = field(default_factory=list)
    seconds: list[float] = field(default_factory=list)

    def extend(self, other: Tally) -> None:
        for name in ("errors_deg", "right", "either", "ambiguous", "seconds"):
            getattr(self, name).extend(getattr(other, name))


def run_config(config: Config, trials: int, seed: int) -> tuple[dict[str, Tally], list[float]]:
    """Every solver on the trials of a configuration; also the flip angles (deg) of the trials."""
    index = configurations().index(config)
    tallies = {solver: Tally() for solver in solvers_for(config.target)}
    flips = []
    for trial in range(trials):
        rng = np.random.default_rng([seed, index, trial])
        p, pixels, R_true, _, sight = make_scene(config, rng)
        R_mirror = mirror_rotation(R_true, sight)
        flips.append(rotation_error_deg(R_mirror, R_true))
        defined = flips[-1] >= MIN_FLIP_DEG

        def is_right(R):
            return R is not None and (
                rotation_error_deg(R, R_true) < rotation_error_deg(R, R_mirror)
            )

        for solver, tally in tallies.items():
            answer = solve(solver, p, pixels)
            tally.seconds.append(answer.seconds)
            right = is_right(answer.R)
            tally.right.append(right if defined else None)
            tally.either.append((right or is_right(answer.alternative)) if defined else None)
            tally.ambiguous.append(answer.ambiguous)
            tally.errors_deg.append(
                np.nan if answer.R is None else rotation_error_deg(answer.R, R_true)
            )
    return tallies, flips


def _pct(flags: np.ndarray) -> float | None:
    return 100.0 * float(np.mean(flags)) if flags.size else None


def _median(values: np.ndarray) -> float | None:
    return float(np.median(values)) if values.size else None


def summarize(solver: str, tally: Tally) -> dict:
    """The statistics of one solver over a set of trials (JSON-ready: None for no value). Rotation
    errors are over the trials it solved; "rms_right_deg" over those where it was right; the %
    right, % either and the flags of the wrong picks over the trials where "right" is defined."""
    errors = np.array(tally.errors_deg)
    defined = np.array([r is not None for r in tally.right], dtype=bool)
    right = np.array([bool(r) for r in tally.right], dtype=bool)
    stats = {
        "trials": int(errors.size),
        "failures": int(np.isnan(errors).sum()),
        "rms_deg": rms(errors[~np.isnan(errors)]),
        "median_deg": _median(errors[~np.isnan(errors)]),
        "right_pct": _pct(right[defined]),
        "rms_right_deg": rms(errors[right]),
        "median_us": 1e6 * float(np.median(tally.seconds)),
    }
    if solver in TWO_POSES:
        stats["either_pct"] = _pct(np.array([bool(e) for e in tally.either])[defined])
    if solver == "napose":
        ambiguous = np.array(tally.ambiguous, dtype=bool)
        stats["ambiguous_pct"] = _pct(ambiguous)
        stats["wrong_flagged_pct"] = _pct(ambiguous[defined & ~right])
        stats["right_flagged_pct"] = _pct(ambiguous[right])
    return stats


def run_bench(trials: int = DEFAULT_TRIALS, seed: int = 0) -> dict:
    """Every configuration: per solver its statistics; and per target the statistics over its
    tilted configurations (tilt > 0, where the two poses differ), with the timing ratios to
    napose."""
    results = []
    totals: dict[str, dict[str, Tally]] = {
        target: {solver: Tally() for solver in solvers_for(target)} for target in TARGETS
    }
    for config in configurations():
        tallies, flips = run_config(config, trials, seed)
        if config.tilt_deg > 0.0:
            for solver, tally in tallies.items():
                totals[config.target][solver].extend(tally)
        results.append(
            {
                "target": config.target,
                "tilt_deg": config.tilt_deg,
                "distance": config.distance,
                "distance_widths": DISTANCES[config.distance],
                "noise_px": config.noise_px,
                "flip_median_deg": float(np.median(flips)),
                "solvers": {solver: summarize(solver, tally) for solver, tally in tallies.items()},
            }
        )
    summary = {}
    for target, tallies in totals.items():
        stats = {solver: summarize(solver, tally) for solver, tally in tallies.items()}
        for solver_stats in stats.values():
            solver_stats["time_ratio_to_napose"] = (
                solver_stats["median_us"] / stats["napose"]["median_us"]
            )
        summary[target] = stats
    return {"results": results, "summary": summary}


def _cell(value: float | None, digits: int) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


@dataclass
class Grid:
    """A table's cells, printed as a rich Table or as Markdown (docs/planar.md)."""

    title: str
    caption: str
    headers: list[str]  # "\n" splits a header over two lines
    rows: list[list[str]]
    text_columns: int = 0  # the leading columns that are text (left-aligned)

    def rich(self) -> Table:
        table = Table(box=box.SIMPLE_HEAD, title=self.title, caption=self.caption)
        for k, header in enumerate(self.headers):
            table.add_column(
                header, justify="left" if k < self.text_columns else "right", no_wrap=True
            )
        for row in self.rows:
            table.add_row(*row)
        return table

    def markdown(self) -> str:
        align = [":--" if k < self.text_columns else "--:" for k in range(len(self.headers))]
        lines = [
            f"**{self.title}**",
            "",
            "| " + " | ".join(h.replace("\n", " ") for h in self.headers) + " |",
            "|" + "|".join(align) + "|",
        ]
        lines += ["| " + " | ".join(row) + " |" for row in self.rows]
        return "\n".join([*lines, "", self.caption, ""])


def config_grid(document: dict, target: str) -> Grid:
    """One row per configuration of a target: per solver the median and RMS rotation error (deg)
    and the % right; for napose also its % ambiguous; for the solvers of two poses, % either."""
    solvers = solvers_for(target)
    headers = ["tilt", "dist", "noise", "flip"]
    for solver in solvers:
        names = (
            ["med", "rms", "ok"]
            + (["amb"] if solver == "napose" else [])
            + (["eith"] if solver in TWO_POSES else [])
        )
        headers += [f"{LABELS[solver]}\n{name}" for name in names]
    rows = []
    for row in document["results"]:
        if row["target"] != target:
            continue
        cells = [
            f"{row['tilt_deg']:.0f}",
            row["distance"],
            f"{row['noise_px']:g}",
            f"{row['flip_median_deg']:.1f}",
        ]
        for solver in solvers:
            stats = row["solvers"][solver]
            cells += [
                _cell(stats["median_deg"], 2),
                _cell(stats["rms_deg"], 2),
                _cell(stats["right_pct"], 1),
            ]
            if solver == "napose":
                cells.append(_cell(stats["ambiguous_pct"], 1))
            if solver in TWO_POSES:
                cells.append(_cell(stats["either_pct"], 1))
        rows.append(cells)
    return Grid(
        title=(
            f"{target} ({len(OBJECT_POINTS[target])} points), {document['trials']} trials per row"
        ),
        caption=(
            "flip: median angle between the true pose and its mirror (deg); med, rms: "
            "rotation error vs truth (deg); ok: % right (nearer the truth than its mirror); "
            "amb: % flagged ambiguous; eith: % one of the two poses returned right"
        ),
        headers=headers,
        rows=rows,
    )


def summary_grid(document: dict) -> Grid:
    """Per target and solver, over its tilted configurations: accuracy, % right, timings."""
    rows = []
    for target, stats in document["summary"].items():
        for solver, s in stats.items():
            rows.append(
                [
                    target,
                    LABELS[solver],
                    str(s["failures"]),
                    _cell(s["median_deg"], 3),
                    _cell(s["rms_deg"], 2),
                    _cell(s["rms_right_deg"], 3),
                    _cell(s["right_pct"], 1),
                    _cell(s.get("either_pct"), 1),
                    _cell(s.get("ambiguous_pct"), 1),
                    _cell(s.get("wrong_flagged_pct"), 1),
                    _cell(s.get("right_flagged_pct"), 1),
                    _cell(s["median_us"], 1),
                    _cell(s["time_ratio_to_napose"], 2),
                ]
            )
    return Grid(
        title=(
            f"tilted views ({TILTS_DEG[1]:.0f} to {TILTS_DEG[-1]:.0f} deg), every distance "
            "and noise"
        ),
        caption=(
            "rms ok: RMS rotation error over the trials where the pose is right; amb: % "
            "flagged, and of napose's wrong / right picks the % flagged; us: median time of "
            "one call from Python; x napose: that time over napose's"
        ),
        headers=[
            "target",
            "solver",
            "failed",
            "med",
            "rms",
            "rms ok",
            "ok %",
            "either %",
            "amb %",
            "amb of wrong %",
            "amb of right %",
            "us",
            "x napose",
        ],
        rows=rows,
        text_columns=2,
    )


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--trials",
        type=int,
        default=DEFAULT_TRIALS,
        help=f"trials per configuration (default {DEFAULT_TRIALS})",
    )
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument(
        "--json",
        type=Path,
        default=None,
        metavar="PATH",
        help="also write everything as JSON to PATH",
    )
    parser.add_argument(
        "--markdown",
        action="store_true",
        help="print the tables as Markdown (as in docs/planar.md)",
    )


def run(args: argparse.Namespace) -> int:
    if args.trials < 1:
        raise SystemExit("napose bench planar: --trials must be >= 1")
    try:
        import_cv2()
    except ModuleNotFoundError as error:
        print(f"napose bench planar: {error}")
        return 2
    started = time.perf_counter()
    document = {
        "command": f"napose bench planar --trials {args.trials} --seed {args.seed}",
        "trials": args.trials,
        "seed": args.seed,
        "camera": {"K": K.tolist(), "image_size": list(IMAGE_SIZE)},
        "tilts_deg": list(TILTS_DEG),
        "distances_widths": DISTANCES,
        "noises_px": list(NOISES_PX),
        "machine": {
            "platform": platform.platform(),
            "processor": platform.processor(),
            "python": platform.python_version(),
        },
        "versions": versions(),
        **run_bench(args.trials, args.seed),
    }
    document["seconds"] = time.perf_counter() - started
    console = wide_console(200)
    grids = [config_grid(document, target) for target in TARGETS] + [summary_grid(document)]
    for grid in grids:
        if args.markdown:
            console.print(grid.markdown(), markup=False, highlight=False, soft_wrap=True)
        else:
            console.print(grid.rich())
    console.print(f"{document['command']}: {document['seconds']:.0f} s")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(document, indent=2, allow_nan=False) + "\n")
        console.print(f"wrote {args.json}")
    return 0
