"""The agreement of napose.Camera with OpenCV, measured on the cameras of test_camera.py (which
asserts it below 1e-6 px): the numbers of docs/cameras.md.

Run from the repository (needs the test extra): python tests/python/measure_camera.py
"""

from __future__ import annotations

import numpy as np
import test_camera as cameras
from rich.console import Console
from rich.table import Table


def main() -> None:
    rng = np.random.default_rng(0)
    table = Table(
        title="napose.Camera vs OpenCV (max over a 65 x 49 grid spanning the image)",
        caption=(
            "in range: the grid's pixels in the model's valid range; project: "
            "|project() - cv2.projectPoints| (fisheye: cv2.fisheye.projectPoints) "
            "over points on their rays; unproject: vs cv2.undistortPoints (fisheye: "
            "cv2.fisheye.undistortPoints) where OpenCV converged; round trip: "
            "|project(unproject(pixel)) - pixel|; all in px"
        ),
    )
    for header in (
        "camera",
        "model",
        "dist",
        "image",
        "in range",
        "project",
        "points",
        "unproject",
        "converged",
        "round trip",
    ):
        table.add_column(header, justify="left" if header in ("camera", "model") else "right")
    for name, spec in cameras.ALL.items():
        camera, size = spec["camera"], spec["size"]
        pixels = cameras.image_grid(size)
        bearings, ok = camera.unproject(pixels, return_mask=True)
        round_trip = np.linalg.norm(camera.project(bearings[ok]) - pixels[ok], axis=1).max()
        if camera.model == "pinhole":
            cells = ["-"] * 4
        else:
            project, count = cameras.project_agreement(camera, size, rng)
            if camera.model == "radtan":
                unproject, converged = cameras.undistort_agreement(camera, size)
            else:
                unproject, converged, _ = cameras.fisheye_undistort_agreement(camera, size)
            cells = [f"{project:.1e}", str(count), f"{unproject:.1e}", f"{100 * converged:.1f} %"]
        table.add_row(
            name,
            camera.model,
            str(len(camera.dist)),
            f"{size[0]}x{size[1]}",
            f"{100 * ok.mean():.1f} %",
            *cells,
            f"{round_trip:.1e}",
        )
    console = Console(width=150)
    console.print(table)
    for name in cameras.RADTAN:
        spec = cameras.ALL[name]
        residual = cameras.opencv_default_undistort_residual(spec["camera"], spec["size"])
        console.print(
            f"{name}: cv2.undistortPoints with its default criteria (5 iterations) "
            f"leaves up to {residual:.2g} px of residual"
        )


if __name__ == "__main__":
    main()
