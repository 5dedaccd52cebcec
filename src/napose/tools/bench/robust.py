"""Robust estimation with outliers: napose.estimate against OpenCV, PoseLib and pycolmap.

Synthetic scenes: a pinhole camera (f = 800 px, 640 x 480), n object points in a 2 x 2 x 2 box
(planar: its z = 0 face) 6 units in front of it, 1 px Gaussian noise, and a fraction of the points
(the outlier ratio) replaced by pixels uniform over the image. Every method gets the same data,
the same 4 px threshold, confidence 0.9999 and at most 10000 iterations (PoseLib and napose also
at least 20). A call succeeds when it returns a pose within 1 degree of the true rotation; the
accuracy columns are medians over the successes; the time is the median wall time of one call
(Python call included) on one core.

napose is napose.estimate with its defaults (min_inliers 6, max_nfa 0.01; refine="ml": LO-MSAC,
then the maximum-likelihood pose on the inliers). The peers: OpenCV's classic RANSAC (solvePnPRansac with
SOLVEPNP_EPNP, and with its default SOLVEPNP_ITERATIVE), OpenCV's USAC (flags USAC_DEFAULT and
USAC_MAGSAC), PoseLib's estimate_absolute_pose (LO-RANSAC with P3P and nonlinear refinement) and
pycolmap's estimate_and_refine_absolute_pose (COLMAP's LO-RANSAC with P3P, then its nonlinear
refinement; min_inlier_ratio 0 so that max_trials bounds its trials as it does the others', one
thread, its other options as they come).
napose-scores is napose.estimate given the match scores (PROSAC): only on the real data, whose
matches have them (1 - the ratio of the ratio test).

False successes (napose's min_inliers and max_nfa): on scenes of pure outliers and of 95 % and
90 % outliers, the same generator and threshold, how often napose.estimate claims success with a
wrong pose (rotation error >= 1 degree), and with the right one, for min_inliers 4, 5 and 6 and
max_nfa inf (no significance test), 1 and 0.01. One estimate per scene with min_inliers = 3 and
max_nfa = inf gives every row: both only decide success once the pose and its inliers are found
(from its num_inliers and log10_nfa).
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
from napose.tools.common import exp_so3, make_K, random_scene, rotation_error_deg

__all__ = ["METHODS", "configure", "make_scene", "run", "run_method"]

IMAGE_SIZE = (640, 480)
K = make_K(800.0, *IMAGE_SIZE)
THRESHOLD_PX = 4.0
CONFIDENCE = 0.9999
MAX_ITERATIONS = 10000
MIN_ITERATIONS = 20
MIN_INLIERS = 6  # napose.estimate's default
MAX_NFA = 0.01  # napose.estimate's default
SUCCESS_DEG = 1.0
FALSE_SUCCESS_RATIOS = (1.0, 0.95, 0.9)
FALSE_SUCCESS_SIZES = (20, 50, 200, 1000, 2000, 5000)
FALSE_SUCCESS_MIN_INLIERS = (4, 5, 6)
FALSE_SUCCESS_MAX_NFA = (float("inf"), 1.0, MAX_NFA)
RATIOS = (0.0, 0.25, 0.5, 0.75, 0.9, 0.95)
SIZES = (50, 200, 1000, 2000, 5000)
METHODS = (
    "napose",
    "napose-scores",
    "opencv-epnp",
    "opencv-iterative",
    "opencv-usac-default",
    "opencv-usac-magsac",
    "poselib",
    "pycolmap",
)
# The methods that need match scores, which the synthetic scenes do not have.
SCORED_METHODS = ("napose-scores",)


def _rotation(rng: np.random.Generator) -> np.ndarray:
    """exp(hat(w)), w ~ N(0, 0.3^2 I): rotations of about 30 degrees (the RMS angle)."""
    return exp_so3(rng.normal(0.0, 0.3, size=3))


def make_scene(rng: np.random.Generator, n: int, outlier_ratio: float, planar: bool):
    """(object_points, pixels, R, t): see the module's description."""
    p, pixels, R, t = random_scene(rng, n, 1.0, planar, rotation=_rotation, half_width_xy=0.3, K=K)
    outliers = rng.permutation(n)[: int(round(outlier_ratio * n))]
    pixels[outliers] = rng.uniform((0.0, 0.0), IMAGE_SIZE, size=(len(outliers), 2))
    return p, pixels, R, t


def run_method(
    method: str,
    p: np.ndarray,
    pixels: np.ndarray,
    seed: int,
    intrinsics=K,
    image_size=IMAGE_SIZE,
    scores=None,
):
    """(R, t) of one method on one scene (pixels of the pinhole ``intrinsics``, an image of
    ``image_size``; the match scores for napose-scores), or None when it returns no pose."""
    if method in ("napose", "napose-scores"):
        r = napose.estimate(
            p,
            pixels,
            intrinsics,
            max_error_px=THRESHOLD_PX,
            confidence=CONFIDENCE,
            min_trials=MIN_ITERATIONS,
            max_trials=MAX_ITERATIONS,
            seed=seed,
            scores=scores if method == "napose-scores" else None,
        )
        return (r.R, r.t) if r.success else None
    if method == "pycolmap":
        import pycolmap

        camera = pycolmap.Camera(
            model="PINHOLE",
            width=image_size[0],
            height=image_size[1],
            params=[intrinsics[0, 0], intrinsics[1, 1], intrinsics[0, 2], intrinsics[1, 2]],
        )
        options = pycolmap.AbsolutePoseEstimationOptions()
        options.ransac.max_error = THRESHOLD_PX
        options.ransac.confidence = CONFIDENCE
        options.ransac.min_num_trials = MIN_ITERATIONS
        options.ransac.max_num_trials = MAX_ITERATIONS
        options.ransac.min_inlier_ratio = 0.0
        options.ransac.random_seed = seed
        options.ransac.num_threads = 1
        result = pycolmap.estimate_and_refine_absolute_pose(pixels, p, camera, options)
        if result is None:
            return None
        cam_from_world = result["cam_from_world"]
        return np.asarray(cam_from_world.rotation.matrix()), np.asarray(cam_from_world.translation)
    if method == "poselib":
        import poselib

        camera = {
            "model": "PINHOLE",
            "width": image_size[0],
            "height": image_size[1],
            "params": [intrinsics[0, 0], intrinsics[1, 1], intrinsics[0, 2], intrinsics[1, 2]],
        }
        options = {
            "max_reproj_error": THRESHOLD_PX,
            "success_prob": CONFIDENCE,
            "max_iterations": MAX_ITERATIONS,
            "min_iterations": MIN_ITERATIONS,
            "seed": seed,
        }
        pose, info = poselib.estimate_absolute_pose(pixels, p, camera, options, {})
        if info["num_inliers"] < 3:
            return None
        return np.asarray(pose.R), np.asarray(pose.t)
    import cv2

    flags = {
        "opencv-epnp": cv2.SOLVEPNP_EPNP,
        "opencv-iterative": cv2.SOLVEPNP_ITERATIVE,
        "opencv-usac-default": cv2.USAC_DEFAULT,
        "opencv-usac-magsac": cv2.USAC_MAGSAC,
    }[method]
    ok, rvec, tvec, _ = cv2.solvePnPRansac(
        p,
        pixels,
        intrinsics,
        None,
        iterationsCount=MAX_ITERATIONS,
        reprojectionError=THRESHOLD_PX,
        confidence=CONFIDENCE,
        flags=flags,
    )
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
        "method": method,
        "n": n,
        "outlier_ratio": ratio,
        "planar": planar,
        "scenes": scenes,
        "success_rate": successes / scenes,
        "median_rotation_deg": statistics.median(rotation) if rotation else None,
        "median_translation_rel": statistics.median(translation) if translation else None,
        "median_time_ms": 1e3 * statistics.median(times),
    }


def false_successes(n: int, ratio: float, scenes: int, seed: int) -> list[dict]:
    """For each min_inliers in FALSE_SUCCESS_MIN_INLIERS: per max_nfa in FALSE_SUCCESS_MAX_NFA
    (keyed by str()) the share of scenes where napose claims success with a wrong pose (false)
    and with the right one (true); the largest inlier count; the least log10_nfa of a wrong pose
    with at least min_inliers inliers."""
    rng = np.random.default_rng([seed, n, int(ratio * 100), 2])
    found = []  # (num_inliers, pose accepted, rotation error, log10_nfa) per scene
    for k in range(scenes):
        p, pixels, R, _ = make_scene(rng, n, ratio, planar=False)
        r = napose.estimate(
            p,
            pixels,
            K,
            max_error_px=THRESHOLD_PX,
            confidence=CONFIDENCE,
            min_trials=MIN_ITERATIONS,
            max_trials=MAX_ITERATIONS,
            min_inliers=3,
            max_nfa=float("inf"),
            seed=seed + k,
        )
        found.append((r.num_inliers, r.success, rotation_error_deg(r.R, R), r.log10_nfa))
    rows = []
    for min_inliers in FALSE_SUCCESS_MIN_INLIERS:
        kept = [(ok, error, nfa) for count, ok, error, nfa in found if count >= min_inliers]
        false_rate, true_rate = {}, {}
        for max_nfa in FALSE_SUCCESS_MAX_NFA:
            claimed = [error for ok, error, nfa in kept if ok and nfa <= np.log10(max_nfa)]
            false_rate[str(max_nfa)] = sum(e >= SUCCESS_DEG for e in claimed) / scenes
            true_rate[str(max_nfa)] = sum(e < SUCCESS_DEG for e in claimed) / scenes
        wrong = [nfa for ok, error, nfa in kept if ok and error >= SUCCESS_DEG]
        rows.append(
            {
                "n": n,
                "outlier_ratio": ratio,
                "min_inliers": min_inliers,
                "scenes": scenes,
                "false_success_rate": false_rate,
                "true_success_rate": true_rate,
                "max_inliers": max(count for count, _, _, _ in found),
                "min_log10_nfa_wrong": min(wrong) if wrong else None,
            }
        )
    return rows


# From clean to very outlier-heavy; 1.0 is no ratio test (each keypoint's nearest descriptor).
REAL_RATIOS = (0.7, 0.8, 0.9, 0.95, 0.99, 1.0)
REAL_RUNS = 3  # seeds per image


def real_data(methods, seed: int, ratios=REAL_RATIOS) -> list[dict]:
    """The COLMAP scene's putative SIFT matches at each ratio of Lowe's ratio test
    (napose.tools.realdata.colmap_putative_matches_by_ratio: each image's keypoints against the
    3D points seen in the other images), registered by each method with REAL_RUNS seeds: per
    ratio and method, the share of calls whose rotation is within SUCCESS_DEG of the
    bundle-adjusted pose, the median rotation and relative translation differences to it over
    those, the median time of a call and the range of the images' median times."""
    from napose.tools.datasets import colmap, data_dir
    from napose.tools.realdata import colmap_putative_matches_by_ratio

    by_ratio = colmap_putative_matches_by_ratio(None, ratios)
    model = colmap.read_model(data_dir("maupertuis_colmap") / "sparse")
    rows = []
    for ratio in ratios:
        matches = by_ratio[ratio]
        outliers = [1.0 - float(np.mean(match.is_correct)) for match in matches]
        for method in methods:
            rotation, translation, times, successes = [], [], [], 0
            image_times = []
            for match in matches:
                camera = model.camera(match.image)
                mine = []
                for run in range(REAL_RUNS):
                    start = time.perf_counter()
                    pose = run_method(
                        method,
                        match.object_points,
                        match.pixels,
                        seed + run,
                        camera.intrinsic_matrix(),
                        (camera.width, camera.height),
                        match.scores,
                    )
                    mine.append(time.perf_counter() - start)
                    if pose is None:
                        continue
                    error = rotation_error_deg(pose[0], match.image.R)
                    if error < SUCCESS_DEG:
                        successes += 1
                        rotation.append(error)
                        translation.append(
                            float(
                                np.linalg.norm(pose[1] - match.image.t)
                                / np.linalg.norm(match.image.t)
                            )
                        )
                times += mine
                image_times.append(statistics.median(mine))
            rows.append(
                {
                    "method": method,
                    "ratio": ratio,
                    "images": len(matches),
                    "runs": REAL_RUNS,
                    "matches": [
                        min(len(m.pixels) for m in matches),
                        max(len(m.pixels) for m in matches),
                    ],
                    "outlier_ratio": [min(outliers), max(outliers)],
                    "success_rate": successes / len(times),
                    "median_rotation_deg": statistics.median(rotation) if rotation else None,
                    "median_translation_rel": statistics.median(translation)
                    if translation
                    else None,
                    "median_time_ms": 1e3 * statistics.median(times),
                    "image_time_ms": [1e3 * min(image_times), 1e3 * max(image_times)],
                }
            )
    return rows


REAL_HEADER = [
    "ratio test",
    "matches",
    "outliers %",
    "method",
    "success",
    "rot. diff. deg",
    "rel. t diff.",
    "time ms",
    "per image ms",
]


def _real_rows(rows: list[dict]):
    for row in rows:
        low, high = row["outlier_ratio"]
        yield [
            f"{row['ratio']:g}",
            "{}-{}".format(*row["matches"]),
            f"{100 * low:.0f}-{100 * high:.0f}",
            row["method"],
            f"{row['success_rate']:.2f}",
            _format(row["median_rotation_deg"], ".4f"),
            _format(row["median_translation_rel"], ".2e"),
            f"{row['median_time_ms']:.2f}",
            "{:.2f}-{:.2f}".format(*row["image_time_ms"]),
        ]


def _prosac_lines(rows: list[dict]) -> list[str]:
    """Per ratio of the real data: napose's median time without scores over its time with them
    (what PROSAC bought), and the success rates of both."""
    lines = []
    for ratio in sorted({row["ratio"] for row in rows}):
        mine = {row["method"]: row for row in rows if row["ratio"] == ratio}
        if "napose" not in mine or "napose-scores" not in mine:
            continue
        plain, scored = mine["napose"], mine["napose-scores"]
        lines.append(
            f"Ratio test {ratio:g}: napose with scores (PROSAC) takes {scored['median_time_ms']:.2f} "
            f"ms against {plain['median_time_ms']:.2f} ms without (speed-up "
            f"{plain['median_time_ms'] / scored['median_time_ms']:.1f}x), success "
            f"{scored['success_rate']:.2f} against {plain['success_rate']:.2f}."
        )
    return lines


def _max_nfa_label(max_nfa: float) -> str:
    return "no test" if max_nfa == float("inf") else f"{max_nfa:g}"


_MAX_NFA_COLUMNS = " / ".join(_max_nfa_label(max_nfa) for max_nfa in FALSE_SUCCESS_MAX_NFA)
FALSE_SUCCESS_HEADER = [
    "n",
    "outliers %",
    "min_inliers",
    f"false success, max_nfa {_MAX_NFA_COLUMNS}",
    f"true success, max_nfa {_MAX_NFA_COLUMNS}",
    "most inliers",
    "least log10_nfa of a wrong pose",
]


def _false_success_rows(rows: list[dict]):
    for row in rows:
        yield [
            str(row["n"]),
            f"{100 * row['outlier_ratio']:g}",
            str(row["min_inliers"]),
            " / ".join(f"{rate:.3f}" for rate in row["false_success_rate"].values()),
            " / ".join(f"{rate:.3f}" for rate in row["true_success_rate"].values()),
            str(row["max_inliers"]),
            _format(row["min_log10_nfa_wrong"], ".2f"),
        ]


def _min_inliers_lines(rows: list[dict]) -> list[str]:
    """Per min_inliers and max_nfa: the largest false-success rate over the rows of pure
    outliers, and the sizes with any."""
    lines = []
    pure = [row for row in rows if row["outlier_ratio"] == 1.0]
    for min_inliers in sorted({row["min_inliers"] for row in pure}):
        mine = [row for row in pure if row["min_inliers"] == min_inliers]
        for key in mine[0]["false_success_rate"]:
            worst = max(row["false_success_rate"][key] for row in mine)
            sizes = sorted({row["n"] for row in mine if row["false_success_rate"][key] > 0})
            lines.append(
                f"pure outliers, min_inliers {min_inliers}, max_nfa "
                f"{_max_nfa_label(float(key))}: "
                + (
                    "no false success."
                    if not sizes
                    else f"false successes up to {worst:.3f} of the scenes, at n = "
                    + ", ".join(map(str, sizes))
                    + "."
                )
            )
    return lines


def _cells_where(by_key: dict, fails) -> list[str]:
    """The cells (as 'general n=50 90 %: <detail>') where fails(row) gives a detail string."""
    out = []
    for (planar, n, ratio), row in sorted(by_key.items()):
        detail = fails(row) if "napose" in row else None
        if detail:
            out.append(f"{'planar' if planar else 'general'} n={n} {int(100 * ratio)} %: {detail}")
    return out


def _time_and_accuracy_lines(by_key: dict) -> list[str]:
    """The time aims (napose's median time at most 0.5x PoseLib's and at most OpenCV
    USAC_MAGSAC's) and the accuracy aim (median rotation error within 5 % of the best peer's
    where napose succeeds), each with the cells that miss it."""

    def slower(peer: str, factor: float):
        def fails(row):
            if peer not in row:
                return None
            ratio = row["napose"]["median_time_ms"] / row[peer]["median_time_ms"]
            return f"{ratio:.2f}x" if ratio > factor else None

        return fails

    def less_accurate(row):
        mine = row["napose"]["median_rotation_deg"]
        peers = [
            c["median_rotation_deg"]
            for m, c in row.items()
            if m != "napose" and c["median_rotation_deg"] is not None
        ]
        if mine is None or not peers or mine <= 1.05 * min(peers):
            return None
        return f"{mine:.4f} deg > 1.05 x {min(peers):.4f}"

    lines = []
    for label, fails in (
        ("Time at most 0.5x PoseLib's", slower("poselib", 0.5)),
        ("Time at most OpenCV USAC_MAGSAC's", slower("opencv-usac-magsac", 1.0)),
        ("Median rotation error within 5 % of the best peer's", less_accurate),
    ):
        missed = _cells_where(by_key, fails)
        lines.append(
            f"{label} in every cell: "
            + ("yes." if not missed else f"no, in {len(missed)}: " + "; ".join(missed) + ".")
        )
    return lines


def _verdict(cells: list[dict]) -> list[str]:
    """Whether the aims hold: success at least the best peer's in every cell, the time and
    accuracy aims (_time_and_accuracy_lines), and at 50 % outliers at least 3 times faster than
    PoseLib (median over the cells of the time ratio)."""
    by_key: dict[tuple, dict[str, dict]] = {}
    for cell in cells:
        by_key.setdefault((cell["planar"], cell["n"], cell["outlier_ratio"]), {})[
            cell["method"]
        ] = cell
    short = []
    for (planar, n, ratio), row in sorted(by_key.items()):
        peers = [c["success_rate"] for m, c in row.items() if m != "napose"]
        if "napose" in row and peers and row["napose"]["success_rate"] < max(peers):
            short.append(
                f"{'planar' if planar else 'general'} n={n} {int(100 * ratio)} %: "
                f"napose {row['napose']['success_rate']:.2f} < best peer {max(peers):.2f}"
            )
    lines = [
        "Success at least the best peer's in every cell: "
        + ("yes." if not short else "no, short in " + "; ".join(short) + "."),
        *_time_and_accuracy_lines(by_key),
    ]
    ratios = [
        row["poselib"]["median_time_ms"] / row["napose"]["median_time_ms"]
        for (_, _, ratio), row in by_key.items()
        if ratio == 0.5 and "napose" in row and "poselib" in row
    ]
    if ratios:
        speedup = statistics.median(ratios)
        lines.append(
            f"At 50 % outliers napose is {speedup:.2f}x as fast as PoseLib (median over "
            f"the cells; from {min(ratios):.2f}x to {max(ratios):.2f}x): the 3x aim is "
            + ("met." if speedup >= 3.0 else "not met.")
        )
    return lines


def _format(value, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def _rows(cells: list[dict]):
    for cell in cells:
        yield [
            "planar" if cell["planar"] else "general",
            str(cell["n"]),
            f"{int(100 * cell['outlier_ratio'])}",
            cell["method"],
            f"{cell['success_rate']:.2f}",
            _format(cell["median_rotation_deg"], ".4f"),
            _format(cell["median_translation_rel"], ".2e"),
            f"{cell['median_time_ms']:.3f}",
        ]


HEADER = [
    "object",
    "n",
    "outliers %",
    "method",
    "success",
    "rot. err. deg",
    "rel. t err.",
    "time ms",
]


def _grid_markdown(cells: list[dict]) -> list[str]:
    """The synthetic grid's sections of the report: verdict, notes, results."""
    return [
        "## Verdict",
        "",
        *[f"- {line}" for line in _verdict(cells)],
        "",
        "## Notes",
        "",
        f"- napose reports success only with at least {MIN_INLIERS} inliers and a number of false "
        f"alarms of at most {MAX_NFA:g} (napose.estimate's min_inliers and max_nfa, so that pure "
        "outliers are no success at any n; the false-success table below is the evidence): at "
        "n = 50 and 90 % outliers a scene holds about 5 inliers, and napose declines there by "
        "design where the peers return a pose fitted to 5 points; min_inliers=5 lets napose "
        "answer there too, at the price of the false successes that the table below shows for 5 "
        "(5 points fitted by the refinement look as tight as 5 true inliers with 1 px noise).",
        "- napose's times include its final maximum-likelihood refinement on the inliers "
        "(Levenberg-Marquardt in C++).",
        f"- A cell holds {cells[0]['scenes']} scenes: one scene moves its success rate by "
        f"{1.0 / cells[0]['scenes']:.2f}.",
        "- napose's final pose is the maximum-likelihood pose on its inliers (least squares on "
        'their reprojection errors in pixels, napose.estimate\'s default refine="ml"), as '
        "PoseLib's is; on small planar targets the rotation errors come near the 1 degree bound, "
        "so a success rate there measures the noise as much as the method.",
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


def _markdown(
    cells: list[dict],
    false_success: list[dict],
    real: list[dict],
    command: str,
    machine: str,
    versions: dict,
    seconds: float | None,
) -> str:
    lines = [
        "# Robust estimation: napose.estimate against OpenCV, PoseLib and pycolmap",
        "",
        (__doc__ or "").split("\n\n", 1)[1].strip(),
        "",
        f"Command: `{command}`",
        "",
        f"Machine: {machine}. Versions: "
        + ", ".join(f"{name} {version}" for name, version in versions.items())
        + "."
        + ("" if seconds is None else f" Run time: {seconds / 60:.0f} min."),
        "",
    ]
    if cells:
        lines += _grid_markdown(cells)
    if false_success:
        lines += [
            "## False successes: min_inliers and the significance test",
            "",
            "Non-planar scenes of pure outliers and of 95 % and 90 % outliers; a false success is "
            "a success claimed with a rotation error of 1 degree or more, a true one a success "
            "within it, each for max_nfa inf (no significance test: min_inliers alone), 1 and "
            f"{MAX_NFA:g} (the default); most inliers is the largest inlier count napose found "
            f"over the scenes ({false_success[0]['scenes']} per row), and the last column the "
            "least log10_nfa of a wrong pose that min_inliers lets through.",
            "",
            "| " + " | ".join(FALSE_SUCCESS_HEADER) + " |",
            "|" + "|".join("---" for _ in FALSE_SUCCESS_HEADER) + "|",
            *["| " + " | ".join(row) + " |" for row in _false_success_rows(false_success)],
            "",
            *[f"- {line}" for line in _min_inliers_lines(false_success)],
            "",
        ]
    if real:
        lines += [
            "## Real data: the COLMAP scene from SIFT matches",
            "",
            f"For each of the {real[0]['images']} images of data/maupertuis_colmap, putative 2D-3D "
            "matches: each SIFT keypoint's nearest descriptor among those of the 3D points seen in "
            "the other images (the image's own observations are not among them), kept by Lowe's "
            "ratio test at the row's ratio (napose.tools.realdata.colmap_putative_matches_by_ratio;"
            " 1 is no ratio test: each keypoint's nearest descriptor); napose-scores gets 1 - the "
            "ratio of each match as its score. Outliers: the share of "
            "the matches that COLMAP's tracks do not confirm (the range over the images). Each "
            f"image is registered with {real[0]['runs']} seeds; success: a rotation within "
            f"{SUCCESS_DEG:g} degree of the bundle-adjusted pose; the differences to it are medians "
            "over the successes; time: the median of the calls, and the range of the images' "
            "medians (the same 4 px threshold in the 1919 x 1079 images).",
            "",
            "| " + " | ".join(REAL_HEADER) + " |",
            "|" + "|".join("---" for _ in REAL_HEADER) + "|",
            *["| " + " | ".join(row) + " |" for row in _real_rows(real)],
            "",
            *[f"- {line}" for line in _prosac_lines(real)],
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
    from importlib.metadata import PackageNotFoundError, version

    for peer in ("poselib", "pycolmap"):
        try:
            versions[peer] = version(peer)
        except PackageNotFoundError:
            pass
    return versions


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--sizes", type=int, nargs="+", default=list(SIZES), help="values of n")
    parser.add_argument(
        "--ratios", type=float, nargs="+", default=list(RATIOS), help="outlier ratios in [0, 1)"
    )
    parser.add_argument("--scenes", type=int, default=20, help="scenes per cell")
    parser.add_argument("--methods", nargs="+", choices=METHODS, default=list(METHODS))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--false-success-scenes",
        type=int,
        default=100,
        help="scenes per row of the false-success study (0: skip it)",
    )
    parser.add_argument(
        "--false-success-sizes",
        type=int,
        nargs="+",
        default=list(FALSE_SUCCESS_SIZES),
        help="values of n of the false-success study",
    )
    parser.add_argument(
        "--no-real-data", action="store_true", help="skip the COLMAP scene's SIFT matches"
    )
    parser.add_argument(
        "--real-ratios",
        type=float,
        nargs="+",
        default=list(REAL_RATIOS),
        help="ratios of the real data's ratio test, in (0, 1]",
    )
    parser.add_argument(
        "--no-synthetic", action="store_true", help="skip the synthetic scenes (sizes x ratios)"
    )
    parser.add_argument("--json", type=Path, default=None, help="write every cell to this file")
    parser.add_argument(
        "--markdown",
        type=Path,
        default=None,
        help="write the report (verdict and table) to this file, e.g. docs/robust.md",
    )
    parser.add_argument(
        "--from-json",
        type=Path,
        default=None,
        help="run nothing: print and report the cells of a JSON file written before",
    )
    parser.add_argument(
        "--machine",
        default=f"{platform.machine()}, {os.cpu_count()} cores",
        help="the machine, as written in the report",
    )


def _command(args: argparse.Namespace) -> str:
    """The command that reproduces these cells."""
    words = [
        "napose bench robust",
        "--sizes",
        *map(str, args.sizes),
        "--ratios",
        *(f"{r:g}" for r in args.ratios),
        "--scenes",
        str(args.scenes),
        "--seed",
        str(args.seed),
        "--false-success-scenes",
        str(args.false_success_scenes),
    ]
    if args.false_success_scenes and list(args.false_success_sizes) != list(FALSE_SUCCESS_SIZES):
        words += ["--false-success-sizes", *map(str, args.false_success_sizes)]
    if args.no_real_data:
        words.append("--no-real-data")
    elif list(args.real_ratios) != list(REAL_RATIOS):
        words += ["--real-ratios", *(f"{r:g}" for r in args.real_ratios)]
    if args.no_synthetic:
        words.append("--no-synthetic")
    if list(args.methods) != list(METHODS):
        words += ["--methods", *args.methods]
    return " ".join(words)


def run(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.table import Table

    if (
        not all(0.0 <= r < 1.0 for r in args.ratios)
        or min(args.sizes) < 6
        or min(args.false_success_sizes) < 6
        or args.scenes < 1
        or args.false_success_scenes < 0
        or not all(0.0 < r <= 1.0 for r in args.real_ratios)
    ):
        print(
            "napose bench robust: ratios must lie in [0, 1), sizes be >= 6, scenes >= 1, "
            "false-success scenes >= 0, real ratios lie in (0, 1]",
            file=sys.stderr,
        )
        return 2
    console = Console(width=max(Console().width, 110))
    if args.from_json:
        saved = json.loads(args.from_json.read_text())
        cells, command, machine, versions = (
            saved["cells"],
            saved["command"],
            saved["machine"],
            saved["versions"],
        )
        false_success, seconds = saved.get("false_success", []), saved.get("seconds")
        real = saved.get("real_data", [])
    else:
        start = time.perf_counter()
        cells, false_success = [], []
        for planar in () if args.no_synthetic else (False, True):
            for n in args.sizes:
                for ratio in args.ratios:
                    for method in args.methods:
                        if method not in SCORED_METHODS:
                            cells.append(_cell(method, n, ratio, planar, args.scenes, args.seed))
                    console.print(
                        f"{'planar' if planar else 'general'} n={n} "
                        f"{int(100 * ratio)} % outliers done",
                        style="dim",
                    )
        if args.false_success_scenes:
            for n in args.false_success_sizes:
                for ratio in FALSE_SUCCESS_RATIOS:
                    false_success += false_successes(n, ratio, args.false_success_scenes, args.seed)
                console.print(f"false successes n={n} done", style="dim")
        real = [] if args.no_real_data else real_data(args.methods, args.seed, args.real_ratios)
        command, machine, versions = _command(args), args.machine, _versions()
        seconds = time.perf_counter() - start
    if cells:
        table = Table(title="Robust estimation (success: rotation error < 1 deg)")
        for name in HEADER:
            table.add_column(name, justify="left" if name in ("object", "method") else "right")
        for row in _rows(cells):
            table.add_row(*row, style="bold" if row[3] == "napose" else None)
        console.print(table)
    if false_success:
        table = Table(title="False successes (rotation error >= 1 deg) by min_inliers and max_nfa")
        for name in FALSE_SUCCESS_HEADER:
            table.add_column(name, justify="right")
        for row in _false_success_rows(false_success):
            table.add_row(*row)
        console.print(table)
        for line in _min_inliers_lines(false_success):
            console.print(line)
    if real:
        table = Table(
            title="The COLMAP scene from SIFT matches at each ratio of the ratio test "
            "(success: rotation within 1 deg of the bundle-adjusted pose)"
        )
        for name in REAL_HEADER:
            table.add_column(name, justify="left" if name == "method" else "right")
        for row in _real_rows(real):
            table.add_row(*row, style="bold" if row[3].startswith("napose") else None)
        console.print(table)
        for line in _prosac_lines(real):
            console.print(line)
    for line in _verdict(cells) if cells else []:
        console.print(line)
    console.print(f"Command: {command}")
    console.print(
        f"Machine: {machine}; run time "
        + ("unknown" if seconds is None else f"{seconds / 60:.1f} min")
    )
    if args.json:
        args.json.write_text(
            json.dumps(
                {
                    "command": command,
                    "machine": machine,
                    "versions": versions,
                    "seconds": seconds,
                    "cells": cells,
                    "false_success": false_success,
                    "real_data": real,
                },
                indent=1,
            )
        )
    if args.markdown:
        args.markdown.write_text(
            _markdown(cells, false_success, real, command, machine, versions, seconds)
        )
    return 0
