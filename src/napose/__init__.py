"""napose: camera pose from 2D-3D point correspondences (PnP).

Frames and units: a pose is cam_from_world, ``X_cam = R @ p + t`` for an object point ``p`` given
in the world (object) frame. ``t`` is in the length unit of the object points; ``R`` and ``rvec``
(axis * angle, radians, OpenCV's Rodrigues convention) rotate world into camera coordinates. Image
points are pixels when a ``camera`` (an intrinsic matrix ``K`` or a ``napose.Camera``) is given,
and normalized coordinates ``(x / z, y / z)`` of the camera frame (focal length 1) when it is not. Bearings (``solve_bearings``,
any central camera) are directions of the sight rays in the camera frame, of any non-zero length.

``refine`` / ``refine_bearings`` (and ``solve(..., refine="ml")``, ``estimate(...,
covariance=True)``) give the maximum-likelihood pose under image noise, with robust losses, and
its covariance (see ``RefineResult``). ``REFINEMENTS`` names the refinements that ``refine=``
selects: "none", "object_space" (``estimate`` only) and "ml".
"""

from importlib.metadata import version as _version

import numpy as np

from napose import _core
from napose._core import (
    LOSSES,
    METHODS,
    REFINEMENTS,
    STATUSES,
    Camera,
    FocalResult,
    PoseResult,
    RefineResult,
    RobustResult,
)
from napose._options import check_refine, refine_arguments, refine_defaults
from napose.batch import BatchResult, EstimateBatchResult, estimate_batch, solve_batch

__version__ = _version("napose")

# The values of solve()'s refine= (estimate()'s are all of REFINEMENTS).
_SOLVE_REFINEMENTS = ("none", "ml")

__all__ = [
    "LOSSES",
    "METHODS",
    "REFINEMENTS",
    "STATUSES",
    "BatchResult",
    "Camera",
    "EstimateBatchResult",
    "FocalResult",
    "PoseResult",
    "RefineResult",
    "RobustResult",
    "__version__",
    "estimate",
    "estimate_batch",
    "estimate_bearings",
    "refine",
    "refine_bearings",
    "refine_focal",
    "solve",
    "solve_batch",
    "solve_bearings",
    "solve_focal",
    "solve_upright",
    "solve_upright_bearings",
]


def solve(
    object_points,
    image_points,
    camera=None,
    *,
    weights=None,
    method: str = "auto",
    tol: float | None = None,
    max_iterations: int = 100,
    refine: str = "none",
) -> PoseResult | RefineResult:
    """Camera pose from n 2D-3D correspondences.

    Args:
        object_points: (n, 3) points p_i in the world (object) frame, any length unit.
        image_points: (n, 2) their images: pixels when ``camera`` is given, normalized
            coordinates (focal length 1, ``(x / z, y / z)`` in the camera frame) when it is None.
        camera: optional (3, 3) intrinsic matrix K ``[[fx, s, cx], [0, fy, cy], [0, 0, 1]]``, fx, fy > 0,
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
        refine: "none" (default) returns the solve's ``PoseResult``; "ml" finishes with
            ``napose.refine()`` (squared loss, sigma estimated) from the solved pose, in pixels
            through the camera (normalized units without one), and returns its
            ``RefineResult`` (with the covariance; ``result.start`` is the solve's
            ``PoseResult``). A solve that fails (status other than "ok" or "not_converged") is
            not refined: the RefineResult carries its status.

    Returns:
        A read-only ``PoseResult`` (a ``RefineResult`` with refine="ml"): the pose
        cam_from_world (``X_cam = R @ p + t``) with ``R``
        (3, 3), ``t`` (3,) in the unit of the object points, ``rvec`` (3,), ``success``,
        ``status``, ``method``, ``iterations``, ``total_iterations``, ``cost`` (J of eq. 4 in
        normalized coordinates) and ``reprojection_rms`` (pixels when a camera is given).
        Too few points or degenerate / coplanar geometry give ``success=False`` and a status,
        not an exception.

    Raises:
        ValueError: invalid input (the message names the argument): wrong shape, dtype or row
            count, NaN / Inf, negative or all-zero weights, a K that is not upper triangular with
            last row [0, 0, 1] or not invertible, an unknown method, tol <= 0, max_iterations < 1,
            refine other than "none" or "ml".

    Arrays that are already C-contiguous float64 are read in place, without a copy; the solve
    itself runs with the GIL released.
    """
    if (refine == "none") is True and (camera is None or type(camera) is np.ndarray):
        return _core.solve(  # the common call, with the fewest checks in Python
            object_points, image_points, camera, weights, method, tol, max_iterations
        )
    check_refine(refine, _SOLVE_REFINEMENTS)
    if isinstance(camera, Camera):
        result = _core.solve_camera(
            object_points, image_points, camera, weights, method, tol, max_iterations
        )
    else:
        result = _core.solve(
            object_points, image_points, camera, weights, method, tol, max_iterations
        )
    if refine == "none":
        return result
    if camera is None:
        camera = Camera(1.0, 1.0, 0.0, 0.0)
    elif not isinstance(camera, Camera):
        camera = Camera.from_K(camera)
    return _core.refine(
        object_points, image_points, camera, result.R, result.t, weights, start=result
    )


def solve_bearings(
    object_points,
    bearings,
    *,
    weights=None,
    method: str = "auto",
    tol: float | None = None,
    max_iterations: int = 100,
    refine: str = "none",
) -> PoseResult | RefineResult:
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
        refine: "none" (default), or "ml": finish with ``napose.refine_bearings()`` and return its
            ``RefineResult``, as for ``solve()``.

    Returns:
        A read-only ``PoseResult`` as for ``solve()``, except that ``cost`` is the object-space J
        above (units of the object points squared) and ``reprojection_rms`` the weighted RMS of the
        angle between b_i and X_i, in radians (over every point, also those behind).

    Raises:
        ValueError: invalid input (the message names the argument and the row): wrong shape, dtype
            or row count, NaN / Inf, a bearing of zero length, negative or all-zero weights, an
            unknown method or "lhm", tol <= 0, max_iterations < 1, refine other than "none" or
            "ml".

    Arrays that are already C-contiguous float64 are read in place, without a copy; the solve
    itself runs with the GIL released.
    """
    if (refine == "none") is True:  # all of it in C++
        return _core.solve_bearings(object_points, bearings, weights, method, tol, max_iterations)
    check_refine(refine, _SOLVE_REFINEMENTS)
    result = _core.solve_bearings(object_points, bearings, weights, method, tol, max_iterations)
    return _core.refine_bearings(object_points, bearings, result.R, result.t, weights, start=result)


def solve_upright(
    object_points,
    image_points,
    camera,
    gravity_cam,
    *,
    up_world=(0.0, 0.0, 1.0),
    weights=None,
) -> PoseResult:
    """Camera pose when the camera's vertical is known (gravity from an IMU): closed form, global.

    The rotation is constrained to take the world's up direction to minus the gravity in the
    camera frame, ``R @ up_world / |up_world| = -gravity_cam / |gravity_cam|``, which leaves the
    angle about the vertical and the translation free. Of those poses, the one of least J (the
    cost of ``solve()``, eq. 4, with t eliminated) is found without iteration or start: J is a
    quadratic form in (cos theta, sin theta, 1), and its stationary angles are the real roots of a
    quartic (docs/math.md, section 10). A pose with every point in front of the camera is
    preferred to one of lower J with a point behind. Works from 3 points, planar or not.

    Args:
        object_points: (n, 3) points in the world frame, n >= 3.
        image_points: (n, 2) their images: pixels when ``camera`` is given, normalized
            coordinates when it is None.
        camera: None, a (3, 3) intrinsic matrix or a ``napose.Camera`` (distorted pixels are
            unprojected, as for ``solve()``; reprojection_rms is then through the camera model).
        gravity_cam: (3,) the direction gravity points in (down), in the camera frame, any
            non-zero length (an accelerometer at rest reads minus it).
        up_world: (3,) the world's up direction, any non-zero length (default +z).
        weights: optional (n,) non-negative weights, not all zero.

    Returns:
        A read-only ``PoseResult`` with ``method`` "upright" and ``iterations`` 0;
        ``success=False`` with status "too_few_points" (fewer than 3 points of positive weight),
        "degenerate" (one sight ray, or points that leave the angle undetermined, e.g. all on the
        vertical through the camera) or "behind_camera" (no stationary pose has every point in
        front).

    Raises:
        ValueError: naming the argument: as ``solve()`` for the arrays and the camera, and a
            gravity_cam or up_world that is not a finite, non-zero (3,) vector.
    """
    if isinstance(camera, Camera):
        return _core.solve_upright_camera(
            object_points, image_points, camera, gravity_cam, up_world, weights
        )
    return _core.solve_upright(object_points, image_points, camera, gravity_cam, up_world, weights)


def solve_upright_bearings(
    object_points,
    bearings,
    gravity_cam,
    *,
    up_world=(0.0, 0.0, 1.0),
    weights=None,
) -> PoseResult:
    """``solve_upright()`` on object points and the bearings of their sight rays (any central
    camera), minimizing the object-space J of ``solve_bearings()``; a point is in front when
    ``b_i . X_i > 0``. The arguments, result and errors are those of ``solve_upright()``
    (reprojection_rms in radians)."""
    return _core.solve_upright_bearings(object_points, bearings, gravity_cam, up_world, weights)


def estimate(
    object_points,
    image_points,
    camera,
    *,
    max_error_px: float = 4.0,
    confidence: float = 0.9999,
    min_trials: int = 20,
    max_trials: int = 10000,
    min_inliers: int = 6,
    max_nfa: float = 0.01,
    seed: int = 0,
    weights=None,
    scores=None,
    refine: str = "ml",
    refine_options: dict | None = None,
    covariance: bool = False,
    gravity_cam=None,
    up_world=None,
) -> RobustResult | RefineResult:
    """Camera pose from 2D-3D correspondences with outliers (wrong matches): LO-MSAC.

    Hypotheses come from 3 points at a time (P3P, Lambda Twist), are scored with MSAC's truncated
    quadratic ``sum min(e_i^2, max_error_px^2)`` of the reprojection errors e_i in pixels, and each
    new best is locally optimized by napose's solver (Theorem 6) on its inliers; the loop stops
    adaptively once the inlier ratio eps gives ``1 - (1 - eps^3)^k >= confidence`` (within
    [min_trials, max_trials]). The final pose (``refine="ml"``, the default) is the
    maximum-likelihood pose on the inliers: least squares on their reprojection errors in pixels (Levenberg-Marquardt,
    in C++), with the inliers then taken again from the refined pose, repeated while they change.
    The same seed gives the same answer.

    The error e_i: with a pinhole K (or a pinhole ``napose.Camera``), the exact reprojection error
    in pixels; with radial-tangential distortion, the first-order reprojection error in the
    undistorted image plane (each pixel undistorted once, with the camera's 2x2 metric there:
    docs/math.md, section 9.3.1); with a fisheye camera, the first-order reprojection error through
    the camera's Jacobian at the unprojected pixel (both within a few per cent of the exact one
    inside a few pixels). A point is an inlier when e_i < max_error_px and it lies in front of the
    camera. Hypotheses that are clearly wrong are rejected after a few dozen points (Chum and
    Matas's SPRT, section 9.3.2).

    Args:
        object_points: (n, 3) points in the world (object) frame, n >= 3.
        image_points: (n, 2) their pixels.
        camera: a (3, 3) intrinsic matrix or a ``napose.Camera``.
        max_error_px: the inlier threshold in pixels (> 0).
        confidence: in (0, 1): the probability of drawing at least one all-inlier sample.
        min_trials, max_trials: bounds on the number of samples (1 <= min_trials <= max_trials).
        min_inliers: fewer inliers than this (>= 3) is no success (default 6; see below and
            docs/robust.md).
        max_nfa: a pose whose number of false alarms (below) exceeds this (> 0) is no success
            (default 0.01; ``float("inf")`` turns the test off).
        seed: the sampler's seed, an integer in [0, 2**64).
        weights: optional (n,) non-negative weights: points of weight 0 are never sampled nor
            inliers; the others weigh in the solves on the inliers.
        scores: optional (n,) finite match scores, higher for a match more likely right (e.g.
            ``1 - ratio`` of the descriptor ratio test). With them the samples are drawn by
            PROSAC (Chum and Matas, CVPR 2005): from progressively larger sets of the best-scored
            matches, uniformly from all of them after max_trials samples, stopping once a set of
            best-scored matches (or all of them, as without scores) has had enough samples for
            ``confidence`` at its inlier ratio (docs/robust.md, "PROSAC"). Without them the
            samples are uniform. Scores only order the matches: their scale does not matter.
        refine: the final refinement on the inliers, one of ``napose.REFINEMENTS``: "ml"
            (default): the maximum-likelihood pose (above); "object_space": ``solve()`` on the
            inliers, the pose of least J (eq. 4 of the paper), repeated while the inliers change;
            "none": the best locally optimized pose.
        refine_options: optional dict of ``napose.refine()``'s options for the "ml" refinement
            (and for ``covariance``): "loss", "loss_scale_px", "max_iterations", "sigma_px";
            the keys not given keep ``refine()``'s defaults (squared loss).
        covariance: False (default) returns the ``RobustResult``. True finishes a successful
            estimate with ``napose.refine()`` (with ``refine_options``) on its inliers from its
            pose and returns that ``RefineResult`` with the pose's covariance, whose ``start`` is
            the ``RobustResult`` (``inlier_mask``, ``num_trials``); after refine="ml" it moves
            a pinhole or radial-tangential pose by rounding only (the estimate's refinement is
            already through the camera model), and with a fisheye camera it gives the exact
            maximum-likelihood pose through the model (the estimate's is through the camera's
            Jacobian at each pixel). An estimate that did not succeed is returned as it is.
        gravity_cam: optional (3,) the direction gravity points in (down), in the camera frame,
            any non-zero length, as for ``solve_upright()``: every pose tried and returned then
            has ``R @ up_world / |up_world| = -gravity_cam / |gravity_cam|`` (a known vertical,
            e.g. from an IMU). Hypotheses come from 2 points at a time (up2p: docs/math.md,
            sec. 10.5), so far fewer samples are needed (the stopping rule with eps^2 for
            eps^3); the local optimization and refine="object_space" run ``solve_upright()``
            on the inliers (the pose of least J that holds the prior, in closed form), and
            refine="ml" is the maximum-likelihood pose among those that hold it (4 degrees of
            freedom: the angle about the vertical and t). The result's ``method`` is then
            "upright". covariance=True is not available with it.
        up_world: optional (3,) the world's up direction, any non-zero length (default +z);
            only with gravity_cam.

    Returns:
        A ``RobustResult``: the ``PoseResult`` fields (cost and reprojection_rms over the inliers,
        pixels) plus ``inlier_mask`` (n,) bool, ``num_inliers``, ``num_trials``,
        ``num_unprojectable`` (the pixels the camera could not unproject, all outliers) and
        ``log10_nfa``. ``success`` needs at least min_inliers inliers, a significant pose and a
        pose that the final refinement accepted; otherwise the status says why
        ('too_few_points' when too few inliers were found, 'not_significant' when they are no
        more than chance gathers, 'degenerate' when they do not determine the pose,
        'not_converged').

        Significance: a random hypothesis gathers about n pi max_error_px^2 / A chance inliers
        besides its own 3 (A the area of the image points' bounding box), and the best of
        thousands of hypotheses more, so no fixed count tells a pose from chance at every n (with
        min_inliers 6 alone, pure outliers in 640 x 480 px gave a pose in 44 % of the scenes at
        n = 1000, 97 % at n = 2000 and all at n = 5000). ``log10_nfa`` is log10 of the number of false
        alarms: the poses tried times the counts tested times the least probability, over j,
        that the j - 3 points beyond a sample's 3 fall by chance within the j-th smallest
        inlier error (a binomial tail; docs/math.md, sec. 9.7). With the default max_nfa 0.01
        no pure-outlier scene gave a success at n = 20 to 5000 (docs/robust.md, "False
        successes"). min_inliers stays a floor: 4 or 5 inliers fit by the refinement are too
        few for the test (pure outliers reached log10_nfa -2.6 with 5).

    Raises:
        ValueError: invalid input or options (the message names the argument): wrong shapes,
            NaN / Inf, fewer than 3 points, negative or all-zero weights, a bad K, max_error_px
            <= 0, confidence outside (0, 1), min_trials < 1, max_trials < min_trials,
            min_inliers < 3, max_nfa <= 0 or NaN, refine not in ``napose.REFINEMENTS``,
            refine_options not a dict of refine()'s options or with a value refine() refuses,
            covariance not a bool, scores not of n entries or with NaN / Inf, gravity_cam or
            up_world not a finite non-zero (3,) vector, up_world without gravity_cam,
            covariance=True with gravity_cam. A pixel
            the camera cannot unproject (outside a distorting camera's valid range) is no error
            but a wrong match: an outlier, counted in ``num_unprojectable``.

    Arrays that are already C-contiguous float64 are read in place; the work runs with the GIL
    released.
    """
    refinement = (
        _REFINE_ARGUMENTS
        if refine_options is None
        else refine_arguments(refine_options, _REFINE_DEFAULTS)
    )
    options = (confidence, min_trials, max_trials, min_inliers, max_nfa, seed, refine, refinement)
    if covariance is not False:
        _check_covariance(covariance, gravity_cam)
    prior = (gravity_cam, up_world)
    if isinstance(camera, Camera):
        result = _core.estimate_camera(
            object_points, image_points, camera, weights, max_error_px, *options, scores, *prior
        )
    else:
        if camera is None:
            raise ValueError("camera: a (3, 3) intrinsic matrix or a napose.Camera is required")
        result = _core.estimate(
            object_points, image_points, camera, weights, max_error_px, *options, scores, *prior
        )
    if not covariance or not result.success:
        return result
    if not isinstance(camera, Camera):
        camera = Camera.from_K(camera)
    return _core.refine(
        object_points,
        image_points,
        camera,
        result.R,
        result.t,
        _inlier_weights(result, weights),
        *refinement,
        start=result,
    )


def _check_covariance(covariance, gravity_cam) -> None:
    if not isinstance(covariance, (bool, np.bool_)):
        raise ValueError(f"covariance: must be True or False, got {covariance!r}")
    if covariance and gravity_cam is not None:
        raise ValueError(
            "covariance: not available with gravity_cam (its refinement would drop the prior)"
        )


def _inlier_weights(result, weights) -> np.ndarray:
    """The weights of a refinement on the inliers of a robust result: the weights (or 1) of its
    inliers, 0 elsewhere."""
    inlier_weights = np.asarray(result.inlier_mask, dtype=np.float64)
    if weights is not None:
        inlier_weights *= np.asarray(weights, dtype=np.float64)
    return inlier_weights


def estimate_bearings(
    object_points,
    bearings,
    *,
    max_error_rad: float = 5e-3,
    confidence: float = 0.9999,
    min_trials: int = 20,
    max_trials: int = 10000,
    min_inliers: int = 6,
    max_nfa: float = 0.01,
    seed: int = 0,
    weights=None,
    scores=None,
    refine: str = "ml",
    refine_options: dict | None = None,
    covariance: bool = False,
    gravity_cam=None,
    up_world=None,
) -> RobustResult | RefineResult:
    """``estimate()`` on object points and the bearings of their sight rays (any central camera).

    The error of a point is the chord ``|X_i / |X_i| - b_i|`` between the unit vectors, which is
    the angle between them to first order (2 sin(angle / 2)); a point is an inlier when it is below
    ``max_error_rad`` (radians, > 0) and ``b_i . X_i > 0``. For a camera of focal length f pixels,
    ``max_error_rad = max_error_px / f`` matches a pixel threshold at the image centre. Bearings
    may have any non-zero length. The default final refinement is the maximum-likelihood pose on
    the inliers for the tangent-plane residuals of ``napose.refine_bearings()`` (angles to first
    order). The other arguments (``scores``: PROSAC), the result (reprojection_rms in radians)
    and the errors are those of ``estimate()``. ``refine_options`` holds
    ``napose.refine_bearings()``'s options ("loss", "loss_scale_rad", "max_iterations",
    "sigma_rad"); covariance=True finishes with ``napose.refine_bearings()`` on the inliers (the
    covariance). gravity_cam (in the frame of the bearings) and up_world: the gravity prior of
    ``estimate()``.
    """
    refinement = (
        _REFINE_BEARINGS_ARGUMENTS
        if refine_options is None
        else refine_arguments(refine_options, _REFINE_BEARINGS_DEFAULTS)
    )
    options = (confidence, min_trials, max_trials, min_inliers, max_nfa, seed, refine, refinement)
    if covariance is not False:
        _check_covariance(covariance, gravity_cam)
    result = _core.estimate_bearings(
        object_points, bearings, weights, max_error_rad, *options, scores, gravity_cam, up_world
    )
    if not covariance or not result.success:
        return result
    return _core.refine_bearings(
        object_points,
        bearings,
        result.R,
        result.t,
        _inlier_weights(result, weights),
        *refinement,
        start=result,
    )


def refine(
    object_points,
    image_points,
    camera,
    R,
    t,
    *,
    weights=None,
    loss: str = "squared",
    loss_scale_px: float = 1.0,
    max_iterations: int = 100,
    sigma_px: float | None = None,
) -> RefineResult:
    """Maximum-likelihood pose from pixels, refined from a start (R, t) by Levenberg-Marquardt.

    Minimizes ``sum_i w_i rho(|r_i|^2)``, ``r_i = project(camera, R p_i + t) - u_i`` in pixels
    through the camera model (distortion included), with an analytic Jacobian; robust losses by
    iteratively reweighted least squares. Stops when a step is below 1e-10 (radians, and relative
    to the points' distance) or lowers the cost by less than 1e-12 of it.

    Args:
        object_points: (n, 3) points p_i in the world frame.
        image_points: (n, 2) their pixels u_i.
        camera: a ``napose.Camera`` or a (3, 3) intrinsic matrix (pinhole).
        R: (3, 3) start rotation cam_from_world (a rotation to 1e-6).
        t: (3,) start translation.
        weights: optional (n,) non-negative weights, not all zero: point i's noise has standard
            deviation sigma / sqrt(w_i).
        loss: 'squared', 'huber' (rho(s) = s for s <= c^2, 2 c sqrt(s) - c^2
            beyond), 'cauchy' (c^2 log(1 + s / c^2)) or 'truncated' (min(s, c^2); it needs a start
            whose inliers' residuals are below c); s = |r_i|^2, c the loss scale.
        loss_scale_px: c of the robust losses, pixels (> 0).
        max_iterations: at most this many Levenberg-Marquardt steps (>= 1).
        sigma_px: the image noise's standard deviation in pixels (> 0), or None to estimate it.

    Returns:
        A read-only ``RefineResult``: ``R``, ``t``, ``rvec``, ``success``, ``status``,
        ``iterations`` (Levenberg-Marquardt steps tried), ``cost`` (sum_i w_i rho(|r_i|^2)),
        ``reprojection_rms``, ``covariance`` (6, 6), ``camera_center_covariance`` (3, 3),
        ``sigma``, ``sigma_estimated``, ``dof``, ``num_inliers``, ``loss``.

        ``covariance`` is sigma^2 (J^T W J)^-1 at the optimum for the pose error x = [dw; dt] in
        the left-perturbation chart ``R = exp(hat(dw)) @ R_hat``, ``t = t_hat + dt``: dw a
        rotation vector in radians and dt a translation in the unit of the object points, both
        in the camera frame, in the order [dw_x, dw_y, dw_z, dt_x, dt_y, dt_z]. W holds the final
        IRLS weights w_i rho'(|r_i|^2). sigma is the one given, or estimated as
        sqrt(sum_i W_i |r_i|^2 / dof) with dof = 2 * num_inliers - 6 (NaN covariance when
        dof = 0). ``camera_center_covariance`` is that of C = -R^T t (world frame).
        A start with a point of positive weight behind the camera (or outside the camera model's
        valid range) gives status "behind_camera"; fewer than 3 points of positive weight
        "too_few_points"; a singular J^T W J "degenerate"; max_iterations reached
        "not_converged".

    Raises:
        ValueError: naming the argument: wrong shape, dtype or row count, NaN / Inf, negative or
            all-zero weights, a bad K, R not a rotation, an unknown loss, loss_scale_px <= 0,
            sigma_px <= 0, max_iterations < 1.
    """
    if camera is None:
        raise ValueError("camera: a napose.Camera or a (3, 3) intrinsic matrix is required")
    camera = camera if isinstance(camera, Camera) else Camera.from_K(camera)
    return _core.refine(
        object_points,
        image_points,
        camera,
        R,
        t,
        weights,
        loss,
        loss_scale_px,
        max_iterations,
        sigma_px,
    )


def refine_bearings(
    object_points,
    bearings,
    R,
    t,
    *,
    weights=None,
    loss: str = "squared",
    loss_scale_rad: float = 1e-3,
    max_iterations: int = 100,
    sigma_rad: float | None = None,
) -> RefineResult:
    """Maximum-likelihood pose from bearings (any central camera), refined from a start (R, t).

    As ``refine()``, with the tangent-plane residual ``r_i = E_i^T X_i / (b_i . X_i)``,
    X_i = R p_i + t, E_i an orthonormal basis of the plane orthogonal to b_i: the tangents of the
    angle between b_i and X_i along two fixed orthogonal directions (tangent units, equal to
    radians to first order). A point is in front when b_i . X_i > 0.

    Args:
        object_points: (n, 3) points p_i in the world frame.
        bearings: (n, 3) directions b_i of their sight rays in the camera frame, any non-zero
            length.
        R, t: the start pose cam_from_world (R a rotation to 1e-6).
        weights: optional (n,) non-negative weights, not all zero.
        loss: one of ``napose.LOSSES``, as for ``refine()``.
        loss_scale_rad: c of the robust losses, tangent units ~ radians (> 0).
        max_iterations: at most this many Levenberg-Marquardt steps (>= 1).
        sigma_rad: the bearings' noise per tangent direction (> 0), or None to estimate it.

    Returns:
        A read-only ``RefineResult`` as ``refine()`` returns it, with ``cost``, ``sigma`` and
        ``reprojection_rms`` in tangent units (~ radians) instead of pixels.

    Raises:
        ValueError: as for ``refine()`` (loss_scale_rad, sigma_rad), and a bearing of zero length.
    """
    return _core.refine_bearings(
        object_points, bearings, R, t, weights, loss, loss_scale_rad, max_iterations, sigma_rad
    )


def refine_focal(
    object_points,
    image_points,
    R,
    t,
    focal_px,
    *,
    principal_point,
    refine_radial: bool = False,
    k1: float = 0.0,
    weights=None,
    loss: str = "squared",
    loss_scale_px: float = 1.0,
    max_iterations: int = 100,
    sigma_px: float | None = None,
) -> FocalResult:
    """Maximum-likelihood pose and focal length (and optionally k1) from pixels, from a start.

    The camera has square pixels, the given principal point pp and the unknown focal length f
    (COLMAP's SIMPLE_PINHOLE; SIMPLE_RADIAL with k1): ``u_i = f (1 + k1 |m_i|^2) m_i + pp``,
    ``m_i = (X_x, X_y) / X_z``, ``X_i = R p_i + t``. ``refine()``'s Levenberg-Marquardt (the same
    stop rules, losses and degeneracy test) minimizes ``sum_i w_i rho(|r_i|^2)`` of the
    reprojection errors r_i in pixels over the pose, log f (f stays positive) and, with
    ``refine_radial``, k1 (docs/math.md, section 11).

    Args:
        object_points: (n, 3) points p_i in the world frame.
        image_points: (n, 2) their pixels u_i.
        R: (3, 3) start rotation cam_from_world (a rotation to 1e-6).
        t: (3,) start translation.
        focal_px: the start focal length in pixels (finite, > 0).
        principal_point: (2,) the principal point in pixels (e.g. the image centre).
        refine_radial: also refine k1 (else k1 is held at its value).
        k1: the radial coefficient: the start when refined, else the value held (default 0:
            the pinhole).
        weights, loss, loss_scale_px, max_iterations, sigma_px: as for ``refine()``.

    Returns:
        A read-only ``FocalResult``: ``R``, ``t``, ``rvec``, ``focal_px``, ``k1``, ``camera``
        (the ``napose.Camera`` they make), ``success``, ``status``, ``iterations``, ``cost``,
        ``reprojection_rms`` (pixels), ``covariance`` (8, 8) of [dw; dt; df; dk1] (the pose as in
        ``RefineResult.covariance``, df in pixels; k1's row and column zero when it is held),
        ``camera_center_covariance``, ``sigma``, ``sigma_estimated``, ``dof`` (2 * num_inliers - 7,
        - 8 with k1), ``num_inliers``, ``loss``. Status "degenerate" when the data do not
        determine the focal length (e.g. a planar object seen frontally: f trades against its
        depth) or the pose; "too_few_points" below 4 points of positive weight (5 with k1);
        "behind_camera" when a point is behind the camera at the start; "not_converged".

    Raises:
        ValueError: naming the argument: as for ``refine()``, and a principal_point that is not
            a finite (2,) array, a focal_px that is not a finite number > 0, a k1 that is not
            finite, a refine_radial that is not a bool.
    """
    return _core.refine_focal(
        object_points,
        image_points,
        R,
        t,
        focal_px,
        principal_point,
        refine_radial,
        k1,
        weights,
        loss,
        loss_scale_px,
        max_iterations,
        sigma_px,
    )


def solve_focal(
    object_points,
    image_points,
    *,
    principal_point,
    refine_radial: bool = False,
    weights=None,
) -> FocalResult:
    """Pose and focal length (and optionally k1) from outlier-free pixels, without a start.

    The maximum-likelihood pose and focal length of ``refine_focal()`` (squared loss), started
    by a search over log f: for each focal length of a geometric grid (ratio 1.25, f / s from 0.1
    to 1000, s the RMS distance of the pixels from the principal point), ``solve()``'s pose on
    the pixels normalized by that focal length and its RMS reprojection error; refine_focal()
    from the three lowest local minima of that profile, the best kept (docs/math.md, section
    11.3). With ``refine_radial``, k1 is then freed from there (starting at 0).

    Args:
        object_points: (n, 3) points in the world frame (n >= 4, 5 with k1), planar or not.
        image_points: (n, 2) their pixels.
        principal_point: (2,) the principal point in pixels (e.g. the image centre).
        refine_radial: also estimate k1 (COLMAP's SIMPLE_RADIAL).
        weights: optional (n,) non-negative weights, not all zero.

    Returns:
        A read-only ``FocalResult`` as ``refine_focal()`` returns it (sigma estimated). Status
        "degenerate" also when every pixel is the principal point or no focal length of the grid
        gives a pose in front of the camera.

    Raises:
        ValueError: naming the argument: as for ``solve()`` for the arrays, and as for
            ``refine_focal()`` for principal_point and refine_radial.
    """
    return _core.solve_focal(object_points, image_points, principal_point, refine_radial, weights)


# The keys and defaults of estimate()'s and estimate_bearings()' refine_options: the options of
# refine() and refine_bearings() (the names refine and refine_bearings are arguments inside them).
_REFINE_DEFAULTS = refine_defaults(refine)
_REFINE_BEARINGS_DEFAULTS = refine_defaults(refine_bearings)
_REFINE_ARGUMENTS = tuple(_REFINE_DEFAULTS.values())
_REFINE_BEARINGS_ARGUMENTS = tuple(_REFINE_BEARINGS_DEFAULTS.values())
