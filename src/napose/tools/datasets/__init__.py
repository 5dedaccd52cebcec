"""Real data shipped with napose, and readers for it.

Two data sets, each a folder with its SOURCE.txt (provenance) and license:

- ``opencv_chessboard``: OpenCV's 13 ``left*.jpg`` views of a 9x6 chessboard with their published
  calibration (K, radial-tangential distortion, per-view extrinsics); see
  :mod:`napose.tools.datasets.chessboard`.
- ``maupertuis_colmap``: a small bundle-adjusted COLMAP text model (kapture's maupertuis sample)
  with SIFT features; see :mod:`napose.tools.datasets.colmap` and :mod:`napose.tools.datasets.kapture`.

:func:`data_dir` finds them: in an installed napose they are the package folder ``napose/data``;
in a source checkout (``src/napose`` on ``sys.path``) they are the repository's ``data/`` folder.
Every reader also takes an explicit folder, so tests can point at a checkout's copy.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["DATASETS", "data_dir"]

DATASETS = ("opencv_chessboard", "maupertuis_colmap")

# The napose package folder (this file is napose/tools/datasets/__init__.py).
_PACKAGE_DIR = Path(__file__).resolve().parents[2]


def _candidates() -> tuple[Path, Path]:
    """Where the data may be: inside the installed package, or in the source checkout."""
    return (_PACKAGE_DIR / "data", _PACKAGE_DIR.parent.parent / "data")


def _holds_data(folder: Path) -> bool:
    return all((folder / name / "SOURCE.txt").is_file() for name in DATASETS)


def data_dir(dataset: str | None = None) -> Path:
    """The folder holding napose's real data, or the folder of one data set in it.

    Args:
        dataset: None for the folder holding every data set, else one of ``DATASETS``.

    Raises:
        ValueError: an unknown data set name.
        FileNotFoundError: neither the installed package nor a source checkout holds the data.
    """
    if dataset is not None and dataset not in DATASETS:
        raise ValueError(f"dataset: expected one of {', '.join(DATASETS)}, got {dataset!r}")
    for folder in _candidates():
        if _holds_data(folder):
            return folder if dataset is None else folder / dataset
    looked = ", ".join(str(folder) for folder in _candidates())
    raise FileNotFoundError(
        f"napose's real data is not installed (looked in {looked}); it ships in the napose wheel "
        "as napose/data and in the source repository as data/"
    )
