"""Threads and determinism: napose's functions release the GIL and share no state, so 8 Python
threads calling them at once on distinct problems get results bit-identical to serial calls, and
the same inputs give bit-identical results in every run, also in a fresh interpreter.

CALLS is the table of what is checked: one entry per public function (and per way of calling it),
each a maker of the i-th problem, returning a call without arguments. A new function is one more
entry.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import threading
from collections.abc import Callable

import numpy as np
import pytest
import scenes

import napose

NUM_THREADS = 8
PROBLEMS_PER_THREAD = 6
ROUNDS = 3  # each thread solves its problems this many times

Call = Callable[[], object]


def _scene(i: int, n: int = 12, **kwargs) -> scenes.Scene:
    rng = np.random.default_rng(1000 + i)
    distance = scenes.DISTANCES[i % 2]
    return scenes.make_scene(rng, n, distance=distance, fov="wide", relative_noise=1e-3, **kwargs)


def _solve_K(i: int) -> Call:
    scene = _scene(i, weights=i % 3 == 0)
    K = scenes.make_K()
    pixels = scenes.to_pixels(scene.image_points, K)
    method = scenes.ALL_METHODS[i % len(scenes.ALL_METHODS)]
    return lambda: napose.solve(
        scene.object_points, pixels, K, weights=scene.weights, method=method
    )


def _solve_normalized(i: int) -> Call:
    scene = _scene(i, n=6 + i % 10)
    return lambda: napose.solve(scene.object_points, scene.image_points)


def _solve_planar(i: int) -> Call:
    rng = np.random.default_rng(2000 + i)
    scene = scenes.make_scene(rng, 10, distance="near", fov="wide", relative_noise=1e-3)
    # The same pixels from a flattened copy of the object: a planar target, with its alternative.
    p = scene.object_points.copy()
    p[:, 2] = 0.0
    X = scenes.camera_points(scene.R, scene.t, p)
    keep = X[:, 2] > 0.1
    d = X[keep, :2] / X[keep, 2:3] + rng.normal(0.0, 1e-3, size=(int(keep.sum()), 2))
    return lambda: napose.solve(p[keep], d, method="auto")


def _solve_camera(i: int) -> Call:
    scene = _scene(i)
    if i % 2:
        camera = napose.Camera(
            800.0, 790.0, 320.0, 240.0, dist=[-0.2, 0.05, 1e-3, -1e-3], model="radtan"
        )
    else:
        camera = napose.Camera(
            400.0, 400.0, 320.0, 240.0, dist=[0.02, -0.01, 0.003, -0.001], model="fisheye"
        )
    X = scenes.camera_points(scene.R, scene.t, scene.object_points)
    pixels = camera.project(X)
    return lambda: napose.solve(scene.object_points, pixels, camera)


def _solve_bearings(i: int) -> Call:
    scene = _scene(i, weights=i % 2 == 0)
    bearings = np.column_stack([scene.image_points, np.ones(scene.n)]) * (1.0 + i)
    method = scenes.ALL_METHODS[i % (len(scenes.ALL_METHODS) - 1)]  # every one but "lhm"
    return lambda: napose.solve_bearings(
        scene.object_points, bearings, weights=scene.weights, method=method
    )


def _with_outliers(i: int):
    """The i-th scene in pixels with a quarter of its 40 points moved by 20 to 100 px."""
    scene = _scene(i, n=40)
    K = scenes.make_K()
    pixels = scenes.to_pixels(scene.image_points, K)
    rng = np.random.default_rng(3000 + i)
    moved = rng.choice(scene.n, size=scene.n // 4, replace=False)
    pixels[moved] += rng.uniform(20.0, 100.0, size=(len(moved), 2)) * rng.choice(
        [-1, 1], (len(moved), 2)
    )
    return scene, K, pixels


def _estimate(i: int) -> Call:
    scene, K, pixels = _with_outliers(i)
    return lambda: napose.estimate(scene.object_points, pixels, K, seed=i)


def _refine(i: int) -> Call:
    scene, K, pixels = _with_outliers(i)
    loss = napose.LOSSES[i % len(napose.LOSSES)]
    return lambda: napose.refine(
        scene.object_points, pixels, K, scene.R, scene.t, loss=loss, loss_scale_px=2.0
    )


def _solve_ml(i: int) -> Call:
    scene = _scene(i, n=20)
    K = scenes.make_K()
    pixels = scenes.to_pixels(scene.image_points, K)
    return lambda: napose.solve(scene.object_points, pixels, K, refine="ml")


def _solve_batch(i: int) -> Call:
    problems = [_scene(4 * i + k, n=8 + k) for k in range(4)]
    K = scenes.make_K()
    pixels = [scenes.to_pixels(s.image_points, K) for s in problems]
    return lambda: napose.solve_batch([s.object_points for s in problems], pixels, K, threads=2)


def _estimate_batch(i: int) -> Call:
    problems = [_with_outliers(3 * i + k) for k in range(3)]
    return lambda: napose.estimate_batch(
        [scene.object_points for scene, _, _ in problems],
        [pixels for _, _, pixels in problems],
        problems[0][1],
        seed=i,
        threads=2,
    )


CALLS: dict[str, Callable[[int], Call]] = {
    "solve(K)": _solve_K,
    "solve(normalized)": _solve_normalized,
    "solve(planar)": _solve_planar,
    "solve(Camera)": _solve_camera,
    "solve_bearings": _solve_bearings,
    "estimate": _estimate,
    "refine": _refine,
    "solve(refine='ml')": _solve_ml,
    "solve_batch": _solve_batch,
    "estimate_batch": _estimate_batch,
}


_FIELDS = (
    "R",
    "t",
    "rvec",
    "cost",
    "reprojection_rms",
    "covariance",
    "camera_center_covariance",
    "sigma",
    "inlier_mask",
    "success",
    "status",
    "iterations",
)
_LABELS = (
    "status",
    "method",
    "iterations",
    "total_iterations",
    "ambiguous",
    "num_inliers",
    "num_trials",
    "dof",
    "loss",
)


def fingerprint(result) -> bytes:
    """Every field of the result (PoseResult, RobustResult, RefineResult or BatchResult), as
    bytes: equal fingerprints are bit-identical results."""
    parts = [
        np.asarray(getattr(result, name)).tobytes() for name in _FIELDS if hasattr(result, name)
    ]
    parts.append(repr([getattr(result, name, None) for name in _LABELS]).encode())
    parts += [fingerprint(alternative) for alternative in getattr(result, "alternatives", ())]
    return b"|".join(parts)


def _problems(name: str) -> list[Call]:
    return [CALLS[name](i) for i in range(NUM_THREADS * PROBLEMS_PER_THREAD)]


def digest(name: str) -> str:
    """SHA-256 of the fingerprints of the serial results of CALLS[name] on its problems."""
    h = hashlib.sha256()
    for call in _problems(name):
        h.update(fingerprint(call()))
    return h.hexdigest()


@pytest.mark.parametrize("name", list(CALLS))
def test_threads_match_serial(name):
    problems = _problems(name)
    serial = [fingerprint(call()) for call in problems]
    got: list[list[bytes | None]] = [[None] * len(problems) for _ in range(ROUNDS)]
    errors: list[BaseException] = []
    start = threading.Barrier(NUM_THREADS)

    def worker(k: int) -> None:
        try:
            start.wait()
            mine = range(k, len(problems), NUM_THREADS)  # interleaved: neighbours differ
            for r in range(ROUNDS):
                for i in mine:
                    got[r][i] = fingerprint(problems[i]())
        except BaseException as error:  # re-raised in the main thread below
            errors.append(error)

    threads = [threading.Thread(target=worker, args=(k,)) for k in range(NUM_THREADS)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert not errors, errors
    assert len(set(serial)) == len(serial)  # distinct problems, distinct results
    for r in range(ROUNDS):
        mismatched = [i for i in range(len(problems)) if got[r][i] != serial[i]]
        assert not mismatched, f"{name}: round {r}, problems {mismatched} differ from serial"


@pytest.mark.parametrize("name", list(CALLS))
def test_repeated_calls_bit_identical(name):
    first = [fingerprint(call()) for call in _problems(name)]
    for _ in range(2):
        assert [fingerprint(call()) for call in _problems(name)] == first


def test_fresh_interpreter_bit_identical():
    """A new process (its own allocations, addresses and import order) gives the same bits."""
    here = os.path.dirname(os.path.abspath(__file__))
    code = (
        "import sys; sys.path.insert(0, sys.argv[1]); import test_threads as t; "
        "print('\\n'.join(f'{name} {t.digest(name)}' for name in t.CALLS))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code, here], check=True, capture_output=True, text=True, timeout=300
    ).stdout
    fresh = dict(line.split(" ", 1) for line in out.strip().splitlines())
    assert fresh == {name: digest(name) for name in CALLS}
