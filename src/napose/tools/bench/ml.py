"""``napose bench ml``: the maximum-likelihood refinement (napose.refine) against the peers, and the
consistency of its covariance.

Accuracy: Monte Carlo scenes with 1 px Gaussian pixel noise, f = 800 (640 x 480), near and far,
n = 6, 20, 200, planar and not. On the same data: napose (solve, then refine="ml"),
cv2.solvePnP(SOLVEPNP_ITERATIVE) (its own start), cv2.solvePnPRefineLM and
poselib.refine_absolute_pose from napose's start, and that start itself (napose auto, Theorem 6).
RMS rotation error (degrees) and RMS relative translation error |t - t_true| / |t_true|.

Consistency: over >= 1000 trials per configuration, the NEES x^T Sigma^-1 x of the 6-dof pose
error x = [log(R R_true^T); t - t_true] (the chart of RefineResult.covariance) with sigma given
(1 px): chi2(6) when the covariance is right, mean 6. Also with sigma estimated from the
residuals (then 6 F(6, dof), mean 6 dof / (dof - 2)), and over the trials whose solve did not flag
the planar two-fold ambiguity (PoseResult.ambiguous; a local covariance cannot describe the other
minimum). Writes ml.json, ml.md (the tables in Markdown) and, with matplotlib, nees.png: the
empirical NEES distribution against chi2(6).
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import time
from pathlib import Path

import numpy as np

import napose
from napose.tools.bench.planar import Grid
from napose.tools.common import exp_so3, log_so3, make_K, observe, rms, rotation_error_deg
from napose.tools.console import wide_console
from napose.tools.reproduce.methods import versions

FOCAL = 800.0
WIDTH, HEIGHT = 640, 480
K = make_K(FOCAL, WIDTH, HEIGHT)
NOISE_PX = 1.0
# Camera-frame geometry: (depth of the centre, lateral half-width, depth half-thickness). The
# lateral extents fill most of the 640 x 480 image (near: +-27 degrees, far: +-8.5 degrees).
DISTANCES = {"near": (6.0, 3.0, 2.0), "far": (40.0, 6.0, 2.0)}
SIZES = (6, 20, 200)
SHAPES = ("3d", "planar")
CHI2_6_95 = 12.591587243743977  # the 0.95 quantile of chi2(6)
METHODS = ("napose ml", "napose auto", "cv2 iterative", "cv2 refineLM", "poselib refine")


def make_scene(rng: np.random.Generator, distance: str, n: int, shape: str):
    """A Scene: object points (world frame), noisy pixels, the true pose cam_from_world. 3d: points
    uniform in a camera-frame box; planar: on a square board (world z = 0) tilted by up to 40
    degrees. Every point is in front of the camera."""
    depth, lateral, thickness = DISTANCES[distance]
    centre = np.array([rng.uniform(-0.2, 0.2) * lateral, rng.uniform(-0.2, 0.2) * lateral, depth])
    if shape == "3d":
        X = centre + rng.uniform(-1.0, 1.0, size=(n, 3)) * np.array([lateral, lateral, thickness])
        R = exp_so3(rng.normal(0.0, 1.0, 3))
        t = centre + rng.normal(0.0, 0.3, 3) * np.array([lateral, lateral, thickness])
        p = (X - t) @ R
    else:
        p = np.column_stack([rng.uniform(-lateral, lateral, size=(n, 2)), np.zeros(n)])
        tilt = rng.normal(0.0, 1.0, 2)
        tilt *= math.radians(rng.uniform(0.0, 40.0)) / np.linalg.norm(tilt)
        R = exp_so3(np.array([tilt[0], tilt[1], rng.uniform(-math.pi, math.pi)]))
        t = centre
    return observe(rng, p, R, t, K, NOISE_PX)


def _cv2_iterative(cv2, p, pixels, start):
    ok, rvec, tvec = cv2.solvePnP(p, pixels, K, None, flags=cv2.SOLVEPNP_ITERATIVE)
    if not ok:
        return None
    return cv2.Rodrigues(rvec)[0], tvec.ravel()


def _cv2_refine_lm(cv2, p, pixels, start):
    rvec, tvec = cv2.solvePnPRefineLM(
        p, pixels, K, None, start.rvec.copy().reshape(3, 1), start.t.copy().reshape(3, 1)
    )
    return cv2.Rodrigues(rvec)[0], tvec.ravel()


def _poselib_refine(poselib, p, pixels, start):
    camera = {
        "model": "PINHOLE",
        "width": WIDTH,
        "height": HEIGHT,
        "params": [FOCAL, FOCAL, K[0, 2], K[1, 2]],
    }
    pose = poselib.CameraPose()
    pose.R = np.array(start.R)
    pose.t = np.array(start.t)
    # Plain least squares (PoseLib's default loss is robust): the ML estimate under Gaussian noise.
    refined, _info = poselib.refine_absolute_pose(pixels, p, pose, camera, {"loss_type": "TRIVIAL"})
    return np.asarray(refined.R), np.asarray(refined.t).ravel()


def _optional_module(name: str):
    try:
        return importlib.import_module(name)
    except ImportError:
        return None


def _cv2_error() -> type[Exception] | tuple[()]:
    """OpenCV's exception type, or an empty tuple (an except clause that catches nothing)."""
    cv2 = _optional_module("cv2")
    return () if cv2 is None else cv2.error


def _peers() -> dict:
    """The peers' pose functions f(p, pixels, start) -> (R, t) or None, by column name; a missing
    package leaves its columns out."""
    peers = {}
    cv2 = _optional_module("cv2")
    if cv2 is not None:
        peers["cv2 iterative"] = lambda p, u, s: _cv2_iterative(cv2, p, u, s)
        peers["cv2 refineLM"] = lambda p, u, s: _cv2_refine_lm(cv2, p, u, s)
    poselib = _optional_module("poselib")
    if poselib is not None:
        peers["poselib refine"] = lambda p, u, s: _poselib_refine(poselib, p, u, s)
    return peers


def _errors(R, t, R_true, t_true) -> tuple[float, float]:
    """Rotation error (degrees) and relative translation error."""
    return rotation_error_deg(R, R_true), float(np.linalg.norm(t - t_true) / np.linalg.norm(t_true))


def pixel_cost(R, t, p, pixels) -> float:
    """sum_i |project(R p_i + t) - u_i|^2 in pixels (K, no distortion); inf if a point is behind."""
    X = p @ R.T + t
    if not np.all(X[:, 2] > 0.0):
        return float("inf")
    return float(np.sum(((X[:, :2] / X[:, 2:3]) * FOCAL + K[:2, 2] - pixels) ** 2))


def accuracy(config, trials: int, rng: np.random.Generator, peers: dict) -> dict:
    """RMS errors of every method over `trials` scenes of one configuration: over the trials where
    every method succeeded (the same data for all), and over each method's own successes; failures
    (no pose, a non-finite one, or one with an error above 10 degrees) counted."""
    distance, n, shape = config
    names = [name for name in METHODS if name.startswith("napose") or name in peers]
    rotation = np.full((trials, len(names)), np.nan)
    translation = np.full((trials, len(names)), np.nan)
    cost = np.full((trials, len(names)), np.nan)
    for trial in range(trials):
        p, pixels, R_true, t_true = make_scene(rng, distance, n, shape)
        ml = napose.solve(p, pixels, K, refine="ml")
        start = ml.start
        poses = {
            "napose ml": (ml.R, ml.t) if ml.success else None,
            "napose auto": (start.R, start.t) if start.success else None,
        }
        for name, peer in peers.items():
            # OpenCV's refusal of the data (cv2.error) fails the trial (counted); any other
            # exception of a peer (an API that changed, say) is an error of the command.
            try:
                poses[name] = (
                    peer(p, pixels, start) if start.success or name == "cv2 iterative" else None
                )
            except _cv2_error():
                poses[name] = None
        for column, name in enumerate(names):
            pose = poses[name]
            if pose is None or not (np.all(np.isfinite(pose[0])) and np.all(np.isfinite(pose[1]))):
                continue
            cost[trial, column] = pixel_cost(np.asarray(pose[0]), np.asarray(pose[1]), p, pixels)
            errors = _errors(np.asarray(pose[0]), np.asarray(pose[1]), R_true, t_true)
            if errors[0] <= 10.0:
                rotation[trial, column], translation[trial, column] = errors
    ok = np.isfinite(rotation)
    common = np.all(ok, axis=1)
    ml_cost = cost[:, names.index("napose ml")]
    return {
        name: {
            "rms_rotation_deg": rms(rotation[common, column], math.nan),
            "rms_translation_rel": rms(translation[common, column], math.nan),
            "rms_rotation_deg_own": rms(rotation[ok[:, column], column], math.nan),
            "rms_translation_rel_own": rms(translation[ok[:, column], column], math.nan),
            "failures": int(trials - np.sum(ok[:, column])),
            # Trials where the method's reprojection cost exceeds napose ml's, or is below it,
            # by more than 1e-9 of it.
            "higher_cost_than_ml": int(np.sum(cost[:, column] > ml_cost * (1.0 + 1e-9))),
            "lower_cost_than_ml": int(np.sum(cost[:, column] < ml_cost * (1.0 - 1e-9))),
            "common_trials": int(np.sum(common)),
            "trials": trials,
        }
        for column, name in enumerate(names)
    }


def nees(config, trials: int, rng: np.random.Generator) -> dict:
    """NEES with sigma given (1 px) and estimated, over `trials` scenes."""
    distance, n, shape = config
    given, estimated, ambiguous, failures = [], [], [], 0
    for _ in range(trials):
        p, pixels, R_true, t_true = make_scene(rng, distance, n, shape)
        solved = napose.solve(p, pixels, K)
        if not solved.success:
            failures += 1
            continue
        known = napose.refine(p, pixels, K, solved.R, solved.t, sigma_px=NOISE_PX)
        free = napose.refine(p, pixels, K, solved.R, solved.t)
        if not (known.success and free.success):
            failures += 1
            continue
        x = np.concatenate([log_so3(known.R @ R_true.T), known.t - t_true])
        given.append(float(x @ np.linalg.solve(known.covariance, x)))
        estimated.append(float(x @ np.linalg.solve(free.covariance, x)))
        ambiguous.append(solved.ambiguous)
    given_array = np.array(given)
    clear = given_array[~np.array(ambiguous, dtype=bool)]
    dof = 2 * n - 6
    m = len(given)
    return {
        "trials": trials,
        "failures": failures,
        "mean_nees": float(np.mean(given_array)),
        # The 95 % band of the mean of m chi2(6) draws (normal approximation, variance 12 / m).
        "band_95": [6.0 - 1.96 * math.sqrt(12.0 / m), 6.0 + 1.96 * math.sqrt(12.0 / m)],
        "fraction_below_chi2_95": float(np.mean(given_array < CHI2_6_95)),
        "ks_statistic": ks_statistic(given_array),
        "num_ambiguous": int(m - len(clear)),
        "mean_nees_not_ambiguous": float(np.mean(clear)) if len(clear) else float("nan"),
        "mean_nees_sigma_estimated": float(np.mean(estimated)),
        "expected_sigma_estimated": 6.0 * dof / (dof - 2) if dof > 2 else float("inf"),
        "nees": given,
    }


def chi2_6_cdf(x: np.ndarray) -> np.ndarray:
    half = np.asarray(x) / 2.0
    return 1.0 - np.exp(-half) * (1.0 + half + half * half / 2.0)


def ks_statistic(samples: np.ndarray) -> float:
    """Kolmogorov-Smirnov distance between the samples' empirical CDF and chi2(6)."""
    x = np.sort(samples)
    m = len(x)
    cdf = chi2_6_cdf(x)
    return float(max(np.max(np.arange(1, m + 1) / m - cdf), np.max(cdf - np.arange(m) / m)))


def plot(results: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4), dpi=80)
    pooled = np.concatenate([np.array(r["nees"]) for r in results.values()])
    bins = np.linspace(0.0, 30.0, 61)
    left.hist(
        pooled,
        bins=bins,
        density=True,
        color="tab:blue",
        alpha=0.6,
        label=f"napose ML, {len(pooled)} trials (all configurations)",
    )
    x = np.linspace(0.0, 30.0, 301)
    half = x / 2.0
    left.plot(x, half * half * np.exp(-half) / 4.0, "k-", label="chi2(6) density")
    left.set_xlabel("NEES (sigma given, 1 px)")
    left.set_ylabel("density")
    left.legend()
    for label, r in results.items():
        samples = np.sort(np.array(r["nees"]))
        right.plot(samples, np.arange(1, len(samples) + 1) / len(samples), lw=0.8, label=label)
    right.plot(x, chi2_6_cdf(x), "k--", lw=1.5, label="chi2(6)")
    right.set_xlim(0.0, 30.0)
    right.set_xlabel("NEES")
    right.set_ylabel("empirical CDF")
    right.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


def _label(config) -> str:
    distance, n, shape = config
    return f"{distance} {shape} n={n}"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--trials", type=int, default=1000, help="accuracy trials per configuration (default 1000)"
    )
    parser.add_argument(
        "--nees-trials", type=int, default=1000, help="NEES trials per configuration (default 1000)"
    )
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("bench-ml"),
        help="directory for ml.json and nees.png (default ./bench-ml)",
    )


def run(args: argparse.Namespace) -> int:
    if args.trials < 1 or args.nees_trials < 2:
        raise SystemExit("napose bench ml: --trials must be >= 1 and --nees-trials >= 2")
    console = wide_console(200)
    peers = _peers()
    configs = [(d, n, s) for d in DISTANCES for s in SHAPES for n in SIZES]
    rng = np.random.default_rng(args.seed)
    started = time.perf_counter()
    accuracy_results = {}
    for config in configs:
        accuracy_results[_label(config)] = accuracy(config, args.trials, rng, peers)
    nees_results = {}
    for config in configs:
        nees_results[_label(config)] = nees(config, args.nees_trials, rng)
    elapsed = time.perf_counter() - started

    columns = [name for name in METHODS if name in next(iter(accuracy_results.values()))]
    accuracy_title = (
        f"RMS rotation error (deg) / RMS relative translation error (%) over the "
        f"trials where every method succeeded (out of {args.trials} per "
        f"configuration), 1 px noise, f = {FOCAL:g} [failures: no pose or an "
        "error above 10 degrees]"
    )
    accuracy_rows = []
    for label, row in accuracy_results.items():
        cells = [f"{label} ({next(iter(row.values()))['common_trials']})"]
        for name in columns:
            r = row[name]
            cell = f"{r['rms_rotation_deg']:.4f} / {100 * r['rms_translation_rel']:.3f}"
            if r["failures"]:
                cell += f" [{r['failures']}]"
            cells.append(cell)
        accuracy_rows.append(cells)
    cost_title = (
        f"Trials (out of {args.trials}) where the method's reprojection cost is above / "
        "below napose ml's by more than 1e-9 of it"
    )
    cost_rows = [
        [
            label,
            *(
                f"{row[name]['higher_cost_than_ml']} / {row[name]['lower_cost_than_ml']}"
                for name in columns[1:]
            ),
        ]
        for label, row in accuracy_results.items()
    ]
    nees_title = (
        f"NEES of napose ML, {args.nees_trials} trials per configuration "
        "(chi2(6): mean 6, 95 % below 12.59)"
    )
    nees_header = [
        "configuration",
        "mean, sigma given",
        "95 % band of the mean",
        "fraction < 12.59",
        "KS distance",
        "mean, not ambiguous (count ambiguous)",
        "mean, sigma estimated",
        "6 dof / (dof - 2)",
        "failures",
    ]
    nees_rows = [
        [
            label,
            f"{r['mean_nees']:.3f}",
            f"[{r['band_95'][0]:.3f}, {r['band_95'][1]:.3f}]",
            f"{r['fraction_below_chi2_95']:.3f}",
            f"{r['ks_statistic']:.3f}",
            f"{r['mean_nees_not_ambiguous']:.3f} ({r['num_ambiguous']})",
            f"{r['mean_nees_sigma_estimated']:.3f}",
            f"{r['expected_sigma_estimated']:.3f}",
            str(r["failures"]),
        ]
        for label, r in nees_results.items()
    ]
    grids = [
        Grid(accuracy_title, "", ["configuration", *columns], accuracy_rows, 1),
        Grid(cost_title, "", ["configuration", *columns[1:]], cost_rows, 1),
        Grid(nees_title, "", nees_header, nees_rows, 1),
    ]
    for grid in grids:
        console.print(grid.rich())

    args.out.mkdir(parents=True, exist_ok=True)
    summary = {
        "command": f"napose bench ml --trials {args.trials} --nees-trials {args.nees_trials} "
        f"--seed {args.seed}",
        "versions": versions(),
        "seconds": elapsed,
        "focal_px": FOCAL,
        "noise_px": NOISE_PX,
        "geometry": DISTANCES,
        "accuracy": accuracy_results,
        "nees": {
            label: {k: v for k, v in r.items() if k != "nees"} for label, r in nees_results.items()
        },
    }
    (args.out / "ml.json").write_text(json.dumps(summary, indent=2))
    (args.out / "ml.md").write_text("\n".join(grid.markdown() for grid in grids))
    console.print(f"wrote {args.out / 'ml.json'} ({elapsed:.0f} s)")
    if _optional_module("matplotlib") is None:
        console.print("matplotlib is not installed: no plot (pip install 'napose[plot]')")
    else:
        plot(nees_results, args.out / "nees.png")
        console.print(f"wrote {args.out / 'nees.png'}")
    return 0
