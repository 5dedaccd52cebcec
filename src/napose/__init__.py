"""napose: camera pose from 2D-3D point correspondences (PnP).

Frames and units: a pose is cam_from_world, ``X_cam = R @ p + t`` for an object point ``p`` given
in the world (object) frame. ``t`` is in the length unit of the object points; ``R`` and ``rvec``
(axis * angle, radians, OpenCV's Rodrigues convention) rotate world into camera coordinates. Image
points are pixels when an intrinsic matrix ``K`` is given, and normalized coordinates
``(x / z, y / z)`` of the camera frame (focal length 1) when it is not. Bearings (``solve_bearings``,
any central camera) are directions of the sight rays in the camera frame, of any non-zero length.
"""

from importlib.metadata import version as _version

import numpy as np

from napose import _core
from napose._core import METHODS, STATUSES, Camera, PoseResult

__version__ = _version("napose")

__all__ = ["METHODS", "STATUSES", "Camera", "PoseResult", "__version__", "solve", "solve_bearings"]

_FLOAT64 = np.dtype(np.float64)
_REAL_KINDS = "iuf"


def _as_float64(value, name: str, shape: tuple[int | None, ...]) -> np.ndarray:
    """``value`` as a C-contiguous float64 array of the given shape (a leading None: any length).

    Returns the input itself when it already is such an array (no copy).
    """
    if type(value) is np.ndarray:
        array = value
    else:
        try:
            array = np.asarray(value)
        except (TypeError, ValueError) as error:
            raise ValueError(f"{name}: cannot be read as an array of numbers ({error})") from None
    array_shape = array.shape
    if not (
        len(array_shape) == len(shape)
        and array_shape[1:] == shape[1:]
        and (shape[0] is None or array_shape[0] == shape[0])
    ):
        expected = ", ".join("n" if s is None else str(s) for s in shape)
        expected = f"({expected},)" if len(shape) == 1 else f"({expected})"
        raise ValueError(f"{name}: expected shape {expected}, got {array_shape}")
    dtype = array.dtype
    if dtype is _FLOAT64 or dtype == _FLOAT64:
        if array.flags.c_contiguous:
            return array
    elif dtype.kind not in _REAL_KINDS:
        raise ValueError(f"{name}: must hold real numbers, got dtype {dtype}")
    return np.ascontiguousarray(array, dtype=_FLOAT64)


def solve(
    object_points,
    image_points,
    K=None,
    *,
    weights=None,
    method: str = "auto",
    tol: float | None = None,
    max_iterations: int = 100,
) -> PoseResult:
    """Camera pose from n 2D-3D correspondences.

    Args:
        object_points: (n, 3) points p_i in the world (object) frame, any length unit.
        image_points: (n, 2) their images: pixels when ``K`` is given, normalized coordinates
            (focal length 1, ``(x / z, y / z)`` in the camera frame) when ``K`` is None.
        K: optional (3, 3) intrinsic matrix ``[[fx, s, cx], [0, fy, cy], [0, 0, 1]]``, fx, fy > 0,
            or a ``napose.Camera`` (with distortion: radial-tangential pixels are undistorted and
            solved in the normalized plane, fisheye pixels as bearings; ``reprojection_rms`` is
            then measured through the camera model, in pixels; a pixel the camera cannot
            unproject raises ValueError naming its row; a pose that puts a point outside the
            model's valid range has status "behind_camera").
        weights: optional (n,) non-negative weights, not all zero (default: all ones).
        method: one of ``napose.METHODS``: "auto", "affine", "perspective", "affine+iter",
            "perspective+iter", "lhm".
        tol: stopping tolerance of the iteration (> 0); None for the method's default.
        max_iterations: at most this many iterations (>= 1).

    Returns:
        A read-only ``PoseResult``: the pose cam_from_world (``X_cam = R @ p + t``) with ``R``
        (3, 3), ``t`` (3,) in the unit of the object points, ``rvec`` (3,), ``success``,
        ``status``, ``method``, ``iterations``, ``total_iterations``, ``cost`` (J of eq. 4 in
        normalized coordinates) and ``reprojection_rms`` (pixels when ``K`` is given).
        Too few points or degenerate / coplanar geometry give ``success=False`` and a status,
        not an exception.

    Raises:
        ValueError: invalid input (the message names the argument): wrong shape, dtype or row
            count, NaN / Inf, negative or all-zero weights, a K that is not upper triangular with
            last row [0, 0, 1] or not invertible, an unknown method, tol <= 0, max_iterations < 1.

    Arrays that are already C-contiguous float64 are read in place, without a copy; the solve
    itself runs with the GIL released.
    """
    object_points = _as_float64(object_points, "object_points", (None, 3))
    image_points = _as_float64(image_points, "image_points", (None, 2))
    if weights is not None:
        weights = _as_float64(weights, "weights", (None,))
    if isinstance(K, Camera):
        if K.model != "pinhole":
            return _core.solve_camera(object_points, image_points, K, weights, method, tol,
                                      max_iterations)
        K = K.K
    if K is not None:
        K = _as_float64(K, "K", (3, 3))
    return _core.solve(object_points, image_points, K, weights, method, tol, max_iterations)


def solve_bearings(
    object_points,
    bearings,
    *,
    weights=None,
    method: str = "auto",
    tol: float | None = None,
    max_iterations: int = 100,
) -> PoseResult:
    """Camera pose from n object points and the bearings of their sight rays (any central camera:
    fisheye, omnidirectional).

    Minimizes the object-space cost ``J = sum_i w_i |(I - b_i b_i^T) X_i|^2``, ``X_i = R p_i + t``,
    the cost of Lu-Hager-Mjolsness and SQPnP, with the same methods as ``solve()`` (Theorems 5 and
    6 hold unchanged for it). A point is in front of the camera when ``b_i . X_i > 0``; bearings may
    point anywhere, also behind the image plane (z <= 0).

    Args:
        object_points: (n, 3) points p_i in the world (object) frame, any length unit.
        bearings: (n, 3) directions b_i of their sight rays in the camera frame (the camera looks
            along +z), of any non-zero length: napose normalizes them.
        weights: optional (n,) non-negative weights, not all zero (default: all ones).
        method: one of ``napose.METHODS`` but "lhm": "auto", "affine", "perspective",
            "affine+iter", "perspective+iter". The affine methods apply Theorem 4 to the central
            projection of the bearings onto the plane at unit distance along their principal
            direction.
        tol: stopping tolerance of the iteration (> 0); None for the default.
        max_iterations: at most this many iterations (>= 1).

    Returns:
        A read-only ``PoseResult`` as for ``solve()``, except that ``cost`` is the object-space J
        above (units of the object points squared) and ``reprojection_rms`` the weighted RMS of the
        angle between b_i and X_i, in radians (over every point, also those behind).

    Raises:
        ValueError: invalid input (the message names the argument and the row): wrong shape, dtype
            or row count, NaN / Inf, a bearing of zero length, negative or all-zero weights, an
            unknown method or "lhm", tol <= 0, max_iterations < 1.

    Arrays that are already C-contiguous float64 are read in place, without a copy; the solve
    itself runs with the GIL released.
    """
    object_points = _as_float64(object_points, "object_points", (None, 3))
    bearings = _as_float64(bearings, "bearings", (None, 3))
    if weights is not None:
        weights = _as_float64(weights, "weights", (None,))
    return _core.solve_bearings(object_points, bearings, weights, method, tol, max_iterations)
