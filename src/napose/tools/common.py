"""What napose's tools share: the benchmarks' pinhole camera, rotations and their errors, the
synthetic scenes, and the RMS.

Every scene generator of the tools draws its geometry and then calls ``observe``: the pinhole
projection of the object points plus Gaussian noise, the last draw from the generator.
``random_scene`` is the benchmarks' family (demo, bench speed, overhead and robust); the paper's
protocol (napose.tools.reproduce.protocol), the ML bench's near and far boxes and the planar
targets of bench planar are distributions of their own on the same ``observe``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

__all__ = [
    "Scene",
    "exp_so3",
    "hat",
    "log_so3",
    "make_K",
    "observe",
    "random_rotation",
    "random_scene",
    "rms",
    "rotation_angle",
    "rotation_error_deg",
]


def make_K(f: float = 800.0, width: float = 640.0, height: float = 480.0) -> np.ndarray:
    """The intrinsic matrix of a pinhole camera with focal length f (pixels) and its principal
    point at the centre of a width x height image; by default the benchmarks' camera (f = 800 px,
    640 x 480). ``make_K(1.0, 0.0, 0.0)`` is the identity: normalized image coordinates."""
    return np.array([[f, 0.0, width / 2], [0.0, f, height / 2], [0.0, 0.0, 1.0]])


def hat(w) -> np.ndarray:
    """The cross-product matrix: hat(w) @ u == cross(w, u)."""
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def exp_so3(w) -> np.ndarray:
    """exp(hat(w)): the rotation by |w| radians about w (Rodrigues' formula). w has 3 entries
    (also OpenCV's rvec of shape (3, 1))."""
    w = np.asarray(w, dtype=np.float64).reshape(3)
    angle = float(np.linalg.norm(w))
    if angle == 0.0:
        return np.eye(3)
    K = hat(w / angle)
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


def _skew_vector(R: np.ndarray) -> np.ndarray:
    """vee(R - R^T): twice the sine of R's angle times its axis."""
    return np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])


def rotation_angle(R: np.ndarray) -> float:
    """The angle of the rotation R in radians, in [0, pi]: atan2 of the norm of its skew part and
    of its trace part, accurate at every angle (acos of the trace loses precision near 0, the
    chord's asin near pi)."""
    sin = 0.5 * float(np.linalg.norm(_skew_vector(R)))
    cos = 0.5 * (float(np.trace(R)) - 1.0)
    return float(np.arctan2(sin, cos))


def log_so3(R: np.ndarray) -> np.ndarray:
    """w with exp(hat(w)) = R, |w| <= pi: rotation_angle(R) along the skew part's direction
    (accurate except near pi, where the skew part vanishes)."""
    axis = _skew_vector(R)
    norm = np.linalg.norm(axis)
    return axis * (rotation_angle(R) / norm) if norm > 0.0 else np.zeros(3)


def rotation_error_deg(R: np.ndarray, R_true: np.ndarray) -> float:
    """The angle of R R_true^T in degrees (rotation_angle: accurate near 0 and near 180)."""
    return float(np.degrees(rotation_angle(np.asarray(R) @ np.asarray(R_true).T)))


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A uniformly distributed rotation matrix (from a random unit quaternion)."""
    q = rng.standard_normal(4)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def rms(values, empty: float | None = None) -> float | None:
    """The root mean square of the values (every entry of an array), or ``empty`` when there are
    none."""
    values = np.asarray(values, dtype=np.float64)
    return float(np.sqrt(np.mean(np.square(values)))) if values.size else empty


class Scene(NamedTuple):
    """Correspondences and the true pose cam_from_world (X_cam = R p + t)."""

    object_points: np.ndarray  # (n, 3), the world frame
    image_points: np.ndarray  # (n, 2), pixels of K (normalized coordinates when K = I)
    R: np.ndarray  # (3, 3)
    t: np.ndarray  # (3,)


def observe(
    rng: np.random.Generator, object_points, R: np.ndarray, t: np.ndarray, K, noise_sd: float
) -> Scene:
    """The scene of object points seen by the pose (R, t) through the pinhole K: the projection
    of X_cam = R p + t plus Gaussian noise of standard deviation noise_sd per coordinate, drawn
    last from rng."""
    p = np.ascontiguousarray(object_points, dtype=np.float64)
    homogeneous = (p @ R.T + t) @ np.asarray(K).T
    pixels = homogeneous[:, :2] / homogeneous[:, 2:]
    pixels += rng.normal(0.0, noise_sd, size=pixels.shape)
    return Scene(p, pixels, R, t)


def random_scene(
    rng: np.random.Generator,
    n: int,
    noise_px: float,
    planar: bool = False,
    *,
    rotation: Callable[[np.random.Generator], np.ndarray] = random_rotation,
    half_width_xy: float = 0.5,
    K: np.ndarray | None = None,
) -> Scene:
    """A scene of the benchmarks: the rotation ``rotation(rng)`` (default uniformly random), the
    object's origin at (x, y, 6) with x and y uniform in [-half_width_xy, half_width_xy], n object
    points uniform in the cube [-1, 1]^3 (planar: in its face z = 0), seen through K (default
    make_K(): f = 800 px, 640 x 480) with Gaussian pixel noise of noise_px."""
    R = rotation(rng)
    t = np.array(
        [
            rng.uniform(-half_width_xy, half_width_xy),
            rng.uniform(-half_width_xy, half_width_xy),
            6.0,
        ]
    )
    p = rng.uniform(-1.0, 1.0, size=(n, 3))
    if planar:
        p[:, 2] = 0.0
    return observe(rng, p, R, t, make_K() if K is None else K, noise_px)
