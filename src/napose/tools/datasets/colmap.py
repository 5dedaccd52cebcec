"""A small reader of COLMAP text models: ``cameras.txt``, ``images.txt``, ``points3D.txt``.

COLMAP's conventions, kept as they are:

- An image's pose is world -> camera (cam_from_world), the same as napose's:
  ``X_cam = R(qvec) @ X_world + tvec``, with the unit quaternion ``qvec = (qw, qx, qy, qz)``.
- Pixel coordinates put the image's top-left corner at (0, 0), so the centre of the top-left
  pixel is (0.5, 0.5), and the principal point cx, cy is in the same frame. Solving a pose from
  the POINTS2D with the camera's K needs no shift; drawing them over an image whose pixel centres
  are at integers (OpenCV, matplotlib's ``imshow``) needs 0.5 subtracted.
- Lengths are in the model's own (arbitrary) unit.

Only the text format is read (COLMAP's ``model_converter --output_type TXT`` writes it).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = [
    "Camera",
    "Correspondences",
    "Image",
    "Model",
    "Points3D",
    "correspondences",
    "read_cameras",
    "read_images",
    "read_model",
    "read_points3D",
    "rotation_from_quaternion",
]

# The pinhole models whose distortion is OpenCV's radial-tangential model (k1, k2, p1, p2, k3),
# with their parameters in COLMAP's order.
_RADTAN_MODELS = {
    "SIMPLE_PINHOLE": ("f", "cx", "cy"),
    "PINHOLE": ("fx", "fy", "cx", "cy"),
    "SIMPLE_RADIAL": ("f", "cx", "cy", "k1"),
    "RADIAL": ("f", "cx", "cy", "k1", "k2"),
    "OPENCV": ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2"),
}


def rotation_from_quaternion(qvec) -> np.ndarray:
    """The rotation matrix of the quaternion ``(w, x, y, z)`` (normalized first)."""
    q = np.asarray(qvec, dtype=np.float64)
    norm = np.linalg.norm(q)
    if q.shape != (4,) or not np.isfinite(norm) or norm == 0.0:
        raise ValueError(f"qvec: expected a non-zero finite 4-vector (w, x, y, z), got {qvec!r}")
    w, x, y, z = q / norm
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


@dataclass(frozen=True, eq=False)
class Camera:
    """One line of ``cameras.txt``: ``CAMERA_ID MODEL WIDTH HEIGHT PARAMS[]``."""

    camera_id: int
    model: str
    width: int
    height: int
    params: np.ndarray  # (k,) float64, in the order COLMAP defines for the model

    def _named_params(self) -> dict[str, float]:
        names = _RADTAN_MODELS.get(self.model)
        if names is None:
            supported = ", ".join(_RADTAN_MODELS)
            raise ValueError(
                f"camera {self.camera_id}: model {self.model} is not a pinhole camera with "
                f"radial-tangential distortion (supported: {supported})"
            )
        return dict(zip(names, (float(p) for p in self.params), strict=True))

    def intrinsic_matrix(self) -> np.ndarray:
        """K (3, 3) of a pinhole-family model, in COLMAP's pixel frame (see the module doc)."""
        p = self._named_params()
        fx = p.get("fx", p.get("f"))
        fy = p.get("fy", p.get("f"))
        return np.array([[fx, 0.0, p["cx"]], [0.0, fy, p["cy"]], [0.0, 0.0, 1.0]])

    def distortion(self) -> np.ndarray:
        """OpenCV's coefficients (k1, k2, p1, p2, k3) of the model (all zero for the pinholes)."""
        p = self._named_params()
        return np.array([p.get(name, 0.0) for name in ("k1", "k2", "p1", "p2", "k3")])


@dataclass(frozen=True, eq=False)
class Image:
    """Two lines of ``images.txt``: the pose and name, then the image's POINTS2D."""

    image_id: int
    qvec: np.ndarray  # (4,) (qw, qx, qy, qz), rotation world -> camera
    tvec: np.ndarray  # (3,) translation world -> camera
    camera_id: int
    name: str
    xys: np.ndarray  # (n, 2) float64 keypoint positions (COLMAP pixel frame)
    point3D_ids: np.ndarray  # (n,) int64, the 3D point each keypoint observes, -1 for none

    @property
    def R(self) -> np.ndarray:
        """The rotation world -> camera, (3, 3)."""
        return rotation_from_quaternion(self.qvec)

    @property
    def t(self) -> np.ndarray:
        """The translation world -> camera, (3,) (the same as ``tvec``)."""
        return self.tvec


@dataclass(frozen=True, eq=False)
class Points3D:
    """``points3D.txt`` as arrays, one row per point, sorted by id."""

    ids: np.ndarray  # (m,) int64, ascending
    xyz: np.ndarray  # (m, 3) float64
    rgb: np.ndarray  # (m, 3) uint8
    error: np.ndarray  # (m,) float64, mean reprojection error (pixels)
    tracks: tuple[np.ndarray, ...]  # m arrays (k, 2) int64 of (IMAGE_ID, POINT2D_IDX)

    def __len__(self) -> int:
        return len(self.ids)

    def rows(self, point3D_ids) -> np.ndarray:
        """The row of each id in the arrays (KeyError naming the first unknown id)."""
        wanted = np.asarray(point3D_ids, dtype=np.int64)
        rows = np.searchsorted(self.ids, wanted)
        found = rows < len(self.ids)
        found[found] = self.ids[rows[found]] == wanted[found]
        if not found.all():
            raise KeyError(f"no 3D point with id {int(wanted[~found][0])}")
        return rows


@dataclass(frozen=True, eq=False)
class Model:
    """A COLMAP reconstruction: cameras and images by id, and the 3D points."""

    cameras: dict[int, Camera]
    images: dict[int, Image]
    points3D: Points3D

    def image(self, name: str) -> Image:
        """The image with this NAME (KeyError if none)."""
        for image in self.images.values():
            if image.name == name:
                return image
        raise KeyError(f"no image named {name!r}")

    def camera(self, image: Image) -> Camera:
        """The camera of an image."""
        return self.cameras[image.camera_id]


@dataclass(frozen=True, eq=False)
class Correspondences:
    """An image's 2D-3D observations: keypoint ``point2D_idx[i]`` at ``image_points[i]``
    observes 3D point ``point3D_ids[i]`` at ``object_points[i]``."""

    image_points: np.ndarray  # (n, 2) float64, COLMAP pixel frame
    object_points: np.ndarray  # (n, 3) float64, world frame
    point2D_idx: np.ndarray  # (n,) int64
    point3D_ids: np.ndarray  # (n,) int64

    def __len__(self) -> int:
        return len(self.point2D_idx)


def correspondences(model: Model, image: Image) -> Correspondences:
    """The 2D-3D correspondences of an image: each keypoint that observes a 3D point.

    They come in keypoint order. A 3D point may be observed by two keypoints of one image (SIFT
    can return one location twice, with two orientations); both observations are kept.
    """
    idx = np.flatnonzero(image.point3D_ids != -1)
    ids = image.point3D_ids[idx]
    rows = model.points3D.rows(ids)
    return Correspondences(
        image_points=np.ascontiguousarray(image.xys[idx]),
        object_points=np.ascontiguousarray(model.points3D.xyz[rows]),
        point2D_idx=idx.astype(np.int64),
        point3D_ids=ids.astype(np.int64),
    )


def _data_lines(path: Path, keep_empty: bool = False) -> Iterator[tuple[int, str]]:
    """(line number, text) of the lines that are not comments (and not empty, unless kept)."""
    with open(path, encoding="utf-8") as file:
        for number, line in enumerate(file, start=1):
            text = line.rstrip("\r\n")
            if text.startswith("#"):
                continue
            if text.strip() or keep_empty:
                yield number, text


def _numbers(path: Path, number: int, fields: list[str], dtype, what: str) -> np.ndarray:
    try:
        return np.array(fields, dtype=dtype)
    except ValueError:
        raise ValueError(f"{path}:{number}: {what} must be numbers: {' '.join(fields)}") from None


def read_cameras(path) -> dict[int, Camera]:
    """``cameras.txt``: ``CAMERA_ID MODEL WIDTH HEIGHT PARAMS[]``, by camera id."""
    path = Path(path)
    cameras: dict[int, Camera] = {}
    for number, text in _data_lines(path):
        fields = text.split()
        if len(fields) < 4:
            raise ValueError(f"{path}:{number}: expected CAMERA_ID MODEL WIDTH HEIGHT PARAMS[]")
        camera_id, width, height = _numbers(
            path, number, [fields[0], fields[2], fields[3]], np.int64, "CAMERA_ID, WIDTH, HEIGHT"
        )
        model = fields[1]
        params = _numbers(path, number, fields[4:], np.float64, "PARAMS")
        expected = _RADTAN_MODELS.get(model)
        if expected is not None and len(params) != len(expected):
            raise ValueError(
                f"{path}:{number}: model {model} takes {len(expected)} parameters "
                f"({', '.join(expected)}), got {len(params)}"
            )
        cameras[int(camera_id)] = Camera(int(camera_id), model, int(width), int(height), params)
    return cameras


def read_images(path) -> dict[int, Image]:
    """``images.txt``: per image a line ``IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME`` and a
    line of POINTS2D ``X Y POINT3D_ID ...`` (empty when the image has none), by image id."""
    path = Path(path)
    images: dict[int, Image] = {}
    lines = _data_lines(path, keep_empty=True)
    for number, header in lines:
        if not header.strip():
            continue
        fields = header.split(maxsplit=9)
        if len(fields) != 10:
            raise ValueError(
                f"{path}:{number}: expected IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME"
            )
        image_id, camera_id = _numbers(
            path, number, [fields[0], fields[8]], np.int64, "IMAGE_ID, CAMERA_ID"
        )
        pose = _numbers(path, number, fields[1:8], np.float64, "QW QX QY QZ TX TY TZ")
        number_2d, points_text = next(lines, (number + 1, ""))
        values = points_text.split()
        if len(values) % 3 != 0:
            raise ValueError(f"{path}:{number_2d}: POINTS2D must be triples X Y POINT3D_ID")
        xs = _numbers(path, number_2d, values[0::3], np.float64, "X")
        ys = _numbers(path, number_2d, values[1::3], np.float64, "Y")
        ids = _numbers(path, number_2d, values[2::3], np.int64, "POINT3D_ID")
        images[int(image_id)] = Image(
            image_id=int(image_id),
            qvec=pose[:4],
            tvec=pose[4:],
            camera_id=int(camera_id),
            name=fields[9].strip(),
            xys=np.column_stack([xs, ys]),
            point3D_ids=ids,
        )
    return images


def read_points3D(path) -> Points3D:
    """``points3D.txt``: ``POINT3D_ID X Y Z R G B ERROR TRACK[]`` with TRACK[] pairs
    ``IMAGE_ID POINT2D_IDX``."""
    path = Path(path)
    ids, xyz, rgb, error, tracks = [], [], [], [], []
    for number, text in _data_lines(path):
        fields = text.split()
        if len(fields) < 8 or (len(fields) - 8) % 2 != 0:
            raise ValueError(
                f"{path}:{number}: expected POINT3D_ID X Y Z R G B ERROR and TRACK[] pairs"
            )
        ids.append(int(_numbers(path, number, fields[:1], np.int64, "POINT3D_ID")[0]))
        xyz.append(_numbers(path, number, fields[1:4], np.float64, "X Y Z"))
        rgb.append(_numbers(path, number, fields[4:7], np.int64, "R G B"))
        error.append(float(_numbers(path, number, fields[7:8], np.float64, "ERROR")[0]))
        tracks.append(_numbers(path, number, fields[8:], np.int64, "TRACK[]").reshape(-1, 2))
    order = np.argsort(np.array(ids, dtype=np.int64), kind="stable")
    sorted_ids = np.array(ids, dtype=np.int64)[order]
    if np.any(np.diff(sorted_ids) == 0):
        duplicate = int(sorted_ids[np.flatnonzero(np.diff(sorted_ids) == 0)[0]])
        raise ValueError(f"{path}: POINT3D_ID {duplicate} appears twice")
    return Points3D(
        ids=sorted_ids,
        xyz=np.array(xyz, dtype=np.float64).reshape(-1, 3)[order],
        rgb=np.array(rgb, dtype=np.uint8).reshape(-1, 3)[order],
        error=np.array(error, dtype=np.float64)[order],
        tracks=tuple(tracks[i] for i in order),
    )


def read_model(folder) -> Model:
    """The COLMAP text model in ``folder`` (``cameras.txt``, ``images.txt``, ``points3D.txt``).

    Raises:
        ValueError: a malformed line (the message names the file and line), or an image whose
            camera is not in ``cameras.txt``.
    """
    folder = Path(folder)
    cameras = read_cameras(folder / "cameras.txt")
    images = read_images(folder / "images.txt")
    for image in images.values():
        if image.camera_id not in cameras:
            raise ValueError(
                f"{folder / 'images.txt'}: image {image.image_id} ({image.name}) uses camera "
                f"{image.camera_id}, which cameras.txt does not define"
            )
    return Model(cameras, images, read_points3D(folder / "points3D.txt"))
