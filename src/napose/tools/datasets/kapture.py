"""Reading kapture's binary keypoint and descriptor files (the maupertuis sample's SIFT features).

kapture stores, per image, ``<image name>.kpt`` and ``<image name>.desc``: raw C-order arrays with
one row per feature, and no header. The element type and row length are in the folder's
``keypoints.txt`` / ``descriptors.txt``, whose first data line reads ``NAME, DTYPE, DSIZE[, ...]``
(e.g. ``SIFT, float32, 6``: x, y and a 2x2 affine shape per keypoint; ``SIFT, uint8, 128, SIFT,
L2``: 128 bytes per descriptor, compared with the L2 distance).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["Features", "read_array", "read_features"]


@dataclass(frozen=True, eq=False)
class Features:
    """An image's keypoints (n, k) and descriptors (n, d), row i describing feature i."""

    keypoints: np.ndarray
    descriptors: np.ndarray

    @property
    def xys(self) -> np.ndarray:
        """The keypoint positions (n, 2) as float64, in the image's pixel frame."""
        return self.keypoints[:, :2].astype(np.float64)


def _layout(config: Path) -> tuple[np.dtype, int]:
    """(dtype, row length) from a kapture ``keypoints.txt`` / ``descriptors.txt``."""
    with open(config, encoding="utf-8") as file:
        for line in file:
            if line.startswith("#") or not line.strip():
                continue
            fields = [field.strip() for field in line.split(",")]
            if len(fields) < 3:
                break
            try:
                return np.dtype(fields[1]), int(fields[2])
            except (TypeError, ValueError):
                break
    raise ValueError(f"{config}: expected a line NAME, DTYPE, DSIZE")


def read_array(path, config) -> np.ndarray:
    """The rows of a kapture binary file, typed and shaped by its configuration file."""
    path = Path(path)
    dtype, row_length = _layout(Path(config))
    flat = np.fromfile(path, dtype=dtype)
    if flat.size % row_length != 0:
        raise ValueError(f"{path}: {flat.size} values of {dtype} do not make rows of {row_length}")
    return flat.reshape(-1, row_length)


def read_features(folder, image_name: str) -> Features:
    """The features of one image from ``folder`` (holding ``keypoints.txt``,
    ``descriptors.txt``, ``<image_name>.kpt`` and ``<image_name>.desc``).

    Raises:
        ValueError: malformed files, or keypoints and descriptors of different counts.
    """
    folder = Path(folder)
    keypoints = read_array(folder / f"{image_name}.kpt", folder / "keypoints.txt")
    descriptors = read_array(folder / f"{image_name}.desc", folder / "descriptors.txt")
    if len(keypoints) != len(descriptors):
        raise ValueError(
            f"{folder}: {image_name} has {len(keypoints)} keypoints but {len(descriptors)} "
            "descriptors"
        )
    return Features(keypoints, descriptors)
