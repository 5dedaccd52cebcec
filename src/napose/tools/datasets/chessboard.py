"""OpenCV's chessboard sample: the board, its published calibration, and corner detection.

The board has 9 x 6 inner corners with 0.025 m squares. ``left_intrinsics.yml`` is OpenCV's
calibration of the 13 views ``left01.jpg`` ... ``left09.jpg``, ``left11.jpg`` ... ``left14.jpg``:
the intrinsic matrix K, five coefficients of OpenCV's radial-tangential distortion model
(k1, k2, p1, p2, k3), and per view the extrinsics (rvec, tvec; world -> camera, the board frame
being the world) and the RMS reprojection error.

Reading the calibration needs only numpy (a small reader of OpenCV's YAML FileStorage subset).
Corner detection needs OpenCV (``cv2``, the optional extra ``napose[peers]``), imported when
called: it is a tool for tests and demos, not part of napose's solver.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from napose.tools.datasets import data_dir

__all__ = [
    "PATTERN_SIZE",
    "SQUARE_SIZE",
    "VIEW_NAMES",
    "Calibration",
    "detect_corners",
    "import_cv2",
    "object_points",
    "read_calibration",
    "read_opencv_yaml",
]

PATTERN_SIZE = (9, 6)  # inner corners per board row, per board column (OpenCV's patternSize)
SQUARE_SIZE = 0.025  # metres
# The views of left_intrinsics.yml, in the order of its per-view rows (the sample's image list).
VIEW_NAMES = tuple(f"left{i:02d}.jpg" for i in (*range(1, 10), *range(11, 15)))

# cornerSubPix's settings: an 11 x 11 search window, no dead zone, at most 30 iterations or a
# step below 0.1 px. With them the published extrinsics reproject onto the detected corners with
# the published per-view RMS errors (tested), i.e. these are the corners the calibration used.
_SUBPIX_WINDOW = (11, 11)
_SUBPIX_ITERATIONS = 30
_SUBPIX_EPS = 0.1


def object_points(pattern_size=PATTERN_SIZE, square_size: float = SQUARE_SIZE) -> np.ndarray:
    """The board's inner corners (n, 3) in the board frame (z = 0), in the order OpenCV's
    ``findChessboardCorners`` returns them: row by row, ``x`` running along a row.

    Corner ``k`` is ``(k % columns, k // columns, 0) * square_size`` with ``columns =
    pattern_size[0]``.
    """
    columns, rows = (int(v) for v in pattern_size)
    if columns < 2 or rows < 2 or not square_size > 0:
        raise ValueError(
            f"pattern_size must be at least (2, 2) and square_size > 0, got {pattern_size}, "
            f"{square_size}"
        )
    k = np.arange(columns * rows)
    return np.column_stack([k % columns, k // columns, np.zeros(k.size)]) * float(square_size)


def _scalar(text: str) -> int | float | str:
    """An integer, a float, or else the (unquoted) string."""
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text.strip('"')


def read_opencv_yaml(path) -> dict[str, int | float | str | np.ndarray]:
    """The top-level entries of an OpenCV FileStorage YAML file: scalars, and ``!!opencv-matrix``
    entries as float64 arrays of shape (rows, cols).

    Only the subset OpenCV writes for calibration results is understood (``key: value`` lines,
    matrices with ``rows``, ``cols``, ``dt`` and a ``data: [...]`` list over one or more lines);
    anything else raises ValueError naming the line.
    """
    path = Path(path)
    with open(path, encoding="utf-8") as file:
        lines = list(enumerate(file, start=1))
    entries: dict[str, int | float | str | np.ndarray] = {}
    i = 0
    while i < len(lines):
        number, line = lines[i]
        i += 1
        text = line.rstrip()
        if not text.strip() or text.startswith(("%YAML", "---", "#")):
            continue
        if text[0].isspace() or ":" not in text:
            raise ValueError(f"{path}:{number}: expected a top-level 'key: value' line")
        key, value = (part.strip() for part in text.split(":", 1))
        if value != "!!opencv-matrix":
            entries[key] = _scalar(value)
            continue
        fields: dict[str, str] = {}
        while i < len(lines) and lines[i][1][:1].isspace():
            number, line = lines[i]
            i += 1
            name, _, rest = line.strip().partition(":")
            if name == "data":
                while "]" not in rest:
                    if i == len(lines):
                        raise ValueError(f"{path}:{number}: matrix {key}: unterminated data")
                    number, line = lines[i]
                    i += 1
                    rest += " " + line.strip()
            fields[name] = rest.strip()
        if not {"rows", "cols", "data"} <= fields.keys():
            raise ValueError(f"{path}: matrix {key} lacks rows, cols or data")
        rows, cols = int(fields["rows"]), int(fields["cols"])
        values = [v for v in fields["data"].strip("[] ").replace(",", " ").split() if v]
        if len(values) != rows * cols:
            raise ValueError(
                f"{path}: matrix {key} is {rows} x {cols} but has {len(values)} values"
            )
        entries[key] = np.array([float(v) for v in values]).reshape(rows, cols)
    return entries


@dataclass(frozen=True, eq=False)
class Calibration:
    """OpenCV's calibration of the chessboard views (``left_intrinsics.yml``)."""

    image_size: tuple[int, int]  # (width, height), pixels
    pattern_size: tuple[int, int]  # inner corners per board row, per board column
    square_size: float  # metres
    K: np.ndarray  # (3, 3)
    dist: np.ndarray  # (5,) k1, k2, p1, p2, k3
    view_names: tuple[str, ...]
    rvecs: np.ndarray  # (views, 3) world -> camera, Rodrigues
    tvecs: np.ndarray  # (views, 3) world -> camera, metres
    per_view_rms: np.ndarray  # (views,) pixels
    avg_rms: float  # pixels

    def object_points(self) -> np.ndarray:
        """The board's corners (n, 3) in metres, in detection order."""
        return object_points(self.pattern_size, self.square_size)

    def view(self, name: str) -> int:
        """The row of a view (e.g. ``"left02.jpg"``) in the per-view arrays."""
        return self.view_names.index(name)


def read_calibration(path=None, view_names=VIEW_NAMES) -> Calibration:
    """Read ``left_intrinsics.yml`` (default: the packaged copy).

    Args:
        path: the YAML file; None for ``data_dir("opencv_chessboard") / "left_intrinsics.yml"``.
        view_names: the image of each per-view row (the file does not name them).
    """
    if path is None:
        path = data_dir("opencv_chessboard") / "left_intrinsics.yml"
    entries = read_opencv_yaml(path)
    try:
        extrinsics = np.asarray(entries["extrinsic_parameters"], dtype=np.float64)
        calibration = Calibration(
            image_size=(int(entries["image_width"]), int(entries["image_height"])),
            pattern_size=(int(entries["board_width"]), int(entries["board_height"])),
            square_size=float(entries["square_size"]),
            K=np.asarray(entries["camera_matrix"], dtype=np.float64),
            dist=np.asarray(entries["distortion_coefficients"], dtype=np.float64).ravel(),
            view_names=tuple(view_names),
            rvecs=extrinsics[:, :3].copy(),
            tvecs=extrinsics[:, 3:].copy(),
            per_view_rms=np.asarray(
                entries["per_view_reprojection_errors"], dtype=np.float64
            ).ravel(),
            avg_rms=float(entries["avg_reprojection_error"]),
        )
    except KeyError as error:
        raise ValueError(f"{path}: no entry {error.args[0]}") from None
    views = len(calibration.view_names)
    if not (
        calibration.K.shape == (3, 3)
        and calibration.dist.shape == (5,)
        and extrinsics.shape == (views, 6)
        and calibration.per_view_rms.shape == (views,)
    ):
        raise ValueError(
            f"{path}: expected K 3x3, 5 distortion coefficients and {views} views, got "
            f"K {calibration.K.shape}, {calibration.dist.size} coefficients, extrinsics "
            f"{extrinsics.shape}, {calibration.per_view_rms.size} per-view errors"
        )
    return calibration


def import_cv2():
    """OpenCV's module, or ModuleNotFoundError saying which extra provides it."""
    try:
        import cv2
    except ModuleNotFoundError as error:
        raise ModuleNotFoundError(
            "this needs OpenCV: pip install 'napose[peers]' (opencv-python-headless)",
            name=error.name,
        ) from error
    return cv2


def detect_corners(image, pattern_size=PATTERN_SIZE) -> np.ndarray | None:
    """The chessboard's inner corners in an image, (n, 2) float64 pixels, or None if not found.

    ``image`` is a file path or an array (grey, or BGR as OpenCV reads it). The corners come from
    ``cv2.findChessboardCorners`` (default flags), refined by ``cv2.cornerSubPix``, in the order of
    :func:`object_points`; pixel centres are at integer coordinates (OpenCV's convention).
    """
    cv2 = import_cv2()
    if isinstance(image, (str, Path)):
        gray = cv2.imread(str(image), cv2.IMREAD_GRAYSCALE)
        if gray is None:
            raise FileNotFoundError(f"cannot read an image from {image}")
    else:
        gray = np.asarray(image)
        if gray.ndim == 3:
            gray = cv2.cvtColor(gray, cv2.COLOR_BGR2GRAY)
    pattern = tuple(int(v) for v in pattern_size)
    found, corners = cv2.findChessboardCorners(gray, pattern)
    if not found:
        return None
    criteria = (
        cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER,
        _SUBPIX_ITERATIONS,
        _SUBPIX_EPS,
    )
    corners = cv2.cornerSubPix(gray, corners, _SUBPIX_WINDOW, (-1, -1), criteria)
    return corners.reshape(-1, 2).astype(np.float64)
