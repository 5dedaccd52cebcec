"""Every column of the experiment as a uniform callable: (object_points, image_points) -> Outcome.

The paper's columns run napose's implementations of the paper's methods exactly as the paper
describes them (Theorem 4, Theorem 5 with its single eigenvector, Theorem 6 with a calibrated
stopping tolerance, LHM with objpose.m's defaults). ``auto`` is napose's default solver, stopped by
the same calibrated tolerance as the +iter columns, so that its iterations are counted at the same
accuracy target. The peers (OpenCV, PoseLib) are optional imports; a peer that raises or
returns no pose refuses the trial, which then counts as erroneous.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

import napose

PAPER_METHODS = ("affine", "perspective", "affine+iter", "perspective+iter", "lhm")
NAPOSE_METHODS = ("auto",)
PEER_METHODS = ("opencv-sqpnp", "opencv-epnp", "opencv-iterative", "poselib")
ALL_METHODS = PAPER_METHODS + NAPOSE_METHODS + PEER_METHODS

# The columns each published table prints (the other paper methods are run too, and marked).
PRINTED = {
    "I": ("affine", "perspective", "affine+iter", "lhm"),
    "II": ("affine", "perspective", "perspective+iter", "lhm"),
}

ITERATIVE_METHODS = ("affine+iter", "perspective+iter")

# objpose.m iterates LHM until its own criterion holds, with no cap of its own; this cap is only a
# guard (no trial of the default protocol reaches it; the JSON reports how many did).
LHM_MAX_ITERATIONS = 10_000

# PoseLib: its RANSAC estimator turned into a plain least-squares solver (every point an inlier,
# squared loss in the final refinement). With n = 6 there are only 20 minimal samples; 100 draws
# miss a given one with probability 0.6 %, and PoseLib's default of at least 1000 draws only
# costs time.
POSELIB_RANSAC = {"max_reproj_error": 1e6, "min_iterations": 100, "max_iterations": 100}
POSELIB_BUNDLE = {"loss_type": "TRIVIAL"}

# napose statuses that come without a pose.
NO_POSE_STATUSES = ("degenerate", "planar_unsupported", "too_few_points")

_PEER_MODULES = {
    "opencv-sqpnp": ("cv2", "opencv-python-headless"),
    "opencv-epnp": ("cv2", "opencv-python-headless"),
    "opencv-iterative": ("cv2", "opencv-python-headless"),
    "poselib": ("poselib", "poselib"),
}
_OPENCV_FLAGS = {
    "opencv-sqpnp": "SOLVEPNP_SQPNP",
    "opencv-epnp": "SOLVEPNP_EPNP",
    "opencv-iterative": "SOLVEPNP_ITERATIVE",
}


@dataclass(frozen=True)
class Outcome:
    """The answer of one method on one trial.

    ``refusal`` is None when the method returned a pose, else why it did not (the trial then
    counts as erroneous). ``iterations`` is None for methods that do not report them (peers).
    ``status`` is napose's status string, "ok" for a peer that answered, "refused" otherwise.
    """

    R: np.ndarray | None
    t: np.ndarray | None
    iterations: int | None
    total_iterations: int | None
    status: str
    refusal: str | None = None


Method = Callable[[np.ndarray, np.ndarray], Outcome]


def _refused(reason: str) -> Outcome:
    return Outcome(None, None, None, None, "refused", reason)


def _finite_pose(R: np.ndarray, t: np.ndarray) -> bool:
    return bool(np.all(np.isfinite(R)) and np.all(np.isfinite(t)))


def _napose_method(method: str, tol: float | None, max_iterations: int) -> Method:
    def solve(object_points: np.ndarray, image_points: np.ndarray) -> Outcome:
        result = napose.solve(
            object_points, image_points, method=method, tol=tol, max_iterations=max_iterations
        )
        if result.status in NO_POSE_STATUSES:
            return _refused(f"napose status {result.status}")
        R, t = np.array(result.R), np.array(result.t)
        if not _finite_pose(R, t):
            return _refused("non-finite pose")
        return Outcome(R, t, result.iterations, result.total_iterations, result.status)

    return solve


def _error_reason(error: Exception) -> str:
    """A one-line summary of an exception (OpenCV's: its message, without the source path)."""
    text = " ".join(str(error).split())
    if "error: " in text:
        text = text.split("error: ", 1)[1]
    return f"{type(error).__name__}: {text}"[:200]


def _opencv_method(flag_name: str) -> Method:
    cv2 = importlib.import_module("cv2")
    flag = getattr(cv2, flag_name)
    K = np.eye(3)

    def solve(object_points: np.ndarray, image_points: np.ndarray) -> Outcome:
        # cv2.error is OpenCV's refusal of the data (counted, with why); any other exception (an
        # API that changed, say) is an error of the command, not a refused trial.
        try:
            ok, rvec, tvec = cv2.solvePnP(object_points, image_points, K, None, flags=flag)
        except cv2.error as error:
            return _refused(_error_reason(error))
        if not ok:
            return _refused("solvePnP returned false")
        R = cv2.Rodrigues(rvec)[0]
        t = np.asarray(tvec, dtype=np.float64).reshape(3)
        if not _finite_pose(R, t):
            return _refused("non-finite pose")
        return Outcome(R, t, None, None, "ok")

    return solve


def _poselib_method() -> Method:
    poselib = importlib.import_module("poselib")
    camera = {"model": "PINHOLE", "width": 2, "height": 2, "params": [1.0, 1.0, 0.0, 0.0]}

    def solve(object_points: np.ndarray, image_points: np.ndarray) -> Outcome:
        # PoseLib 2.x reports bad data in its result and raises on nothing else: an exception
        # here (an API that changed, say) is an error of the command, not a refused trial.
        pose, _info = poselib.estimate_absolute_pose(
            image_points, object_points, camera, POSELIB_RANSAC, POSELIB_BUNDLE
        )
        R = np.asarray(pose.R, dtype=np.float64)
        t = np.asarray(pose.t, dtype=np.float64).reshape(3)
        if not _finite_pose(R, t):
            return _refused("non-finite pose")
        return Outcome(R, t, None, None, "ok")

    return solve


def peer_availability() -> dict[str, str | None]:
    """For each peer: None when it can run, else why not (the package is missing)."""
    found: dict[str, str | None] = {}
    for name, (module, package) in _PEER_MODULES.items():
        try:
            importlib.import_module(module)
        except ImportError as error:
            found[name] = f"{package} is not installed ({error})"
        else:
            found[name] = None
    return found


def versions() -> dict[str, str | None]:
    """Versions of napose, numpy and the peers (None: not installed)."""
    found: dict[str, str | None] = {"napose": napose.__version__, "numpy": np.__version__}
    for module in ("cv2", "poselib"):
        try:
            found[module] = str(importlib.import_module(module).__version__)
        except ImportError:
            found[module] = None
        except AttributeError:
            found[module] = "unknown"
    return found


def build_methods(names: Sequence[str], iter_tol: float) -> dict[str, Method]:
    """The callables of the named columns; ``iter_tol`` is the +iter columns' Theorem 6 tolerance."""
    methods: dict[str, Method] = {}
    for name in names:
        if name in ("affine", "perspective"):
            methods[name] = _napose_method(name, None, 1)
        elif name in ITERATIVE_METHODS or name == "auto":
            methods[name] = _napose_method(name, iter_tol, 100)
        elif name == "lhm":
            methods[name] = _napose_method(name, None, LHM_MAX_ITERATIONS)
        elif name in _OPENCV_FLAGS:
            methods[name] = _opencv_method(_OPENCV_FLAGS[name])
        elif name == "poselib":
            methods[name] = _poselib_method()
        else:
            raise ValueError(f"unknown method {name!r} (expected one of {', '.join(ALL_METHODS)})")
    return methods
