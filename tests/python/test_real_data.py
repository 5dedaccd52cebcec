"""Real cameras: OpenCV's chessboard sample and a bundle-adjusted COLMAP scene (the repository's
data/, copied from public sources: see each data set's SOURCE.txt).

The references are maximum-likelihood (ML) poses: OpenCV's calibration and COLMAP's bundle
adjustment minimized the pixel reprojection error over these very observations. napose minimizes
J of eq. 4 (pixel errors weighted by depth squared), a different cost, so it lands near the
reference, not on it. The bounds below come from two scales measured on the data itself:

- sigma: the standard deviation of the ML pose (from the reprojection Jacobian, per view; see
  napose.tools.realdata). A consistent estimator that is not the ML one differs from it by a fraction
  of sigma to about one sigma; 2 sigma is the bound for "statistically compatible".
- OpenCV's SQPnP on the same observations: it minimizes the object-space error, a cost of the
  same kind as napose's J (measured: the two minima agree to 1e-6 deg on every chessboard view
  and COLMAP image). napose must be no worse than SQPnP's difference to the reference plus a
  tenth of sigma. (OpenCV's default, iterative LM, minimizes the reference's own cost; its
  difference is about 0.01 sigma and only checks the pipeline.)

Measured with OpenCV 5.1 (SQPnP, rotation difference to the published extrinsics, deg): 0.006 to
0.040 on twelve views, 0.204 on left02 (published RMS 1.18 px; sigma 0.19 deg). The napose
chessboard tests need napose.Camera (distortion) and planar solving.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from napose.tools import realdata
from napose.tools.common import exp_so3
from napose.tools.datasets import DATASETS, chessboard, colmap, data_dir, kapture

DATA = Path(__file__).resolve().parents[2] / "data"
BOARD = DATA / "opencv_chessboard"
SCENE = DATA / "maupertuis_colmap"
PEERS = ("opencv-iterative", "opencv-sqpnp")

SIGMA_FRACTION_PIPELINE = 0.1  # ML vs ML (OpenCV LM vs the reference): a tenth of sigma
SIGMA_FRACTION_PEER = 0.1  # napose vs SQPnP's difference: a tenth of sigma more
SIGMA_COMPATIBLE = 2.0  # napose vs the reference: within 2 sigma


@pytest.fixture(scope="module")
def board_peers():
    """The chessboard views solved by OpenCV only (runs without napose's planar solver)."""
    return realdata.compare_chessboard(BOARD, solvers=PEERS)


@pytest.fixture(scope="module")
def board():
    return realdata.compare_chessboard(BOARD)


@pytest.fixture(scope="module")
def scene():
    return realdata.compare_colmap(SCENE)


@pytest.fixture(scope="module")
def model():
    return colmap.read_model(SCENE / "sparse")


# ---- the data and its readers -------------------------------------------------------------


def _files(folder: Path) -> dict[str, int]:
    return {str(p.relative_to(folder)): p.stat().st_size for p in folder.rglob("*") if p.is_file()}


def test_installed_package_ships_the_data():
    # napose.tools.datasets.data_dir() must find the data in an installed (non-editable) napose, and
    # it must be the repository's data/, file for file.
    root = data_dir()
    for name in DATASETS:
        assert data_dir(name) == root / name
        assert _files(root / name) == _files(DATA / name)
    with pytest.raises(ValueError, match="dataset"):
        data_dir("no_such_dataset")


def test_every_data_set_has_its_source_and_license():
    assert sorted(p.name for p in DATA.iterdir() if p.is_dir()) == sorted(DATASETS)
    assert (BOARD / "SOURCE.txt").is_file() and (SCENE / "SOURCE.txt").is_file()
    assert "Apache License" in (BOARD / "LICENSE").read_text()
    assert "Redistribution and use" in (SCENE / "LICENSE.kapture-BSD3").read_text()


def test_colmap_model_contents(model):
    # The counts SOURCE.txt states: 1 SIMPLE_PINHOLE camera 1919 x 1079 with f = 1847.53 px,
    # 4 images, 1039 points, 3355 2D-3D observations (611 to 989 per image).
    assert list(model.cameras) == [1]
    camera = model.cameras[1]
    assert (camera.model, camera.width, camera.height) == ("SIMPLE_PINHOLE", 1919, 1079)
    np.testing.assert_array_equal(
        camera.intrinsic_matrix(), [[1847.53, 0, 959.5], [0, 1847.53, 539.5], [0, 0, 1]]
    )
    np.testing.assert_array_equal(camera.distortion(), np.zeros(5))
    assert len(model.points3D) == 1039
    counts = {im.name: len(colmap.correspondences(model, im)) for im in model.images.values()}
    assert counts == {"00.jpg": 791, "01.jpg": 989, "02.jpg": 964, "03.jpg": 611}
    assert sum(len(track) for track in model.points3D.tracks) == 3355


def test_colmap_tracks_are_the_observations(model):
    # Every track element (IMAGE_ID, POINT2D_IDX) of points3D.txt is a keypoint of images.txt
    # observing that point, and every observation of images.txt is in its point's track.
    from_tracks = set()
    for point_id, track in zip(model.points3D.ids, model.points3D.tracks, strict=True):
        for image_id, idx in track:
            assert model.images[int(image_id)].point3D_ids[idx] == point_id
            from_tracks.add((int(image_id), int(idx)))
    from_images = {
        (image.image_id, int(idx))
        for image in model.images.values()
        for idx in np.flatnonzero(image.point3D_ids != -1)
    }
    assert from_tracks == from_images


def test_colmap_poses_reproduce_the_point_errors(model):
    # points3D.txt's ERROR is the mean reprojection error of each point over its track. Our
    # reading of the pose convention (qvec, tvec world -> camera) reproduces it to the rounding
    # of the text file's 6 significant digits.
    points = model.points3D
    errors = np.zeros(len(points))
    for image in model.images.values():
        observed = colmap.correspondences(model, image)
        camera = model.camera(image)
        pixels = realdata.project(
            observed.object_points, image.R, image.t, camera.intrinsic_matrix()
        )
        rows = points.rows(observed.point3D_ids)
        np.add.at(errors, rows, np.linalg.norm(pixels - observed.image_points, axis=1))
    errors /= [len(track) for track in points.tracks]
    np.testing.assert_allclose(errors, points.error, atol=0.01)


def test_sift_keypoints_are_the_points2d(model):
    # SOURCE.txt: keypoint i of NN.jpg.kpt is POINT2D i of that image within 0.005 px (plus the
    # float32 rounding of the keypoint file: 1.2e-4 px at x = 1919).
    folder = SCENE / "features_sift"
    for image in model.images.values():
        features = kapture.read_features(folder, image.name)
        assert features.keypoints.shape == (len(image.xys), 6)
        assert features.keypoints.dtype == np.float32
        assert features.descriptors.shape == (len(image.xys), 128)
        assert features.descriptors.dtype == np.uint8
        assert np.abs(features.xys - image.xys).max() <= 0.005 + 1.2e-4


def test_colmap_reader_edge_cases(tmp_path):
    (tmp_path / "cameras.txt").write_text("# a comment\n7 PINHOLE 640 480 500 510 320 240\n")
    (tmp_path / "images.txt").write_text(
        "# IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
        "1 1 0 0 0 0 0 5 7 a name with spaces.png\n"
        "\n"
        "2 0 0 0 2 1 2 3 7 b.png\n"
        "10.5 20.5 3 30 40 -1\n"
    )
    (tmp_path / "points3D.txt").write_text("3 0.5 -0.5 1 10 20 30 0.1 2 0\n")
    model = colmap.read_model(tmp_path)
    np.testing.assert_array_equal(
        model.cameras[7].intrinsic_matrix(), [[500, 0, 320], [0, 510, 240], [0, 0, 1]]
    )
    assert model.images[1].name == "a name with spaces.png"
    assert model.images[1].xys.shape == (0, 2)
    assert len(colmap.correspondences(model, model.images[1])) == 0
    second = model.images[2]
    np.testing.assert_allclose(second.R, np.diag([-1.0, -1.0, 1.0]), atol=1e-15)  # 180 deg about z
    observed = colmap.correspondences(model, second)
    np.testing.assert_array_equal(observed.point2D_idx, [0])
    np.testing.assert_array_equal(observed.object_points, [[0.5, -0.5, 1.0]])
    np.testing.assert_array_equal(observed.image_points, [[10.5, 20.5]])

    (tmp_path / "points3D.txt").write_text("3 0.5 -0.5 1 10 20 30 0.1 2\n")
    with pytest.raises(ValueError, match=r"points3D.txt:1: expected"):
        colmap.read_model(tmp_path)
    (tmp_path / "points3D.txt").write_text("4 0 0 1 0 0 0 0.1\n")
    without_point_3 = colmap.read_model(tmp_path)
    with pytest.raises(KeyError, match="no 3D point with id 3"):
        colmap.correspondences(without_point_3, without_point_3.images[2])
    (tmp_path / "cameras.txt").write_text("7 PINHOLE 640 480 500 510 320\n")
    with pytest.raises(ValueError, match=r"cameras.txt:1: model PINHOLE takes 4 parameters"):
        colmap.read_model(tmp_path)


def test_opencv_yaml_reader_matches_filestorage():
    path = BOARD / "left_intrinsics.yml"
    ours = chessboard.read_opencv_yaml(path)
    storage = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    try:
        for key, value in ours.items():
            node = storage.getNode(key)
            if isinstance(value, np.ndarray):
                theirs = node.mat()
                assert value.shape == theirs.shape, key
                np.testing.assert_array_equal(value.astype(theirs.dtype), theirs, err_msg=key)
            else:
                assert value == node.real(), key
    finally:
        storage.release()
    calibration = chessboard.read_calibration(path)
    assert calibration.image_size == (640, 480)
    assert calibration.pattern_size == chessboard.PATTERN_SIZE
    assert calibration.square_size == pytest.approx(chessboard.SQUARE_SIZE, rel=1e-7)
    assert len(calibration.view_names) == 13 and calibration.view("left14.jpg") == 12


def test_board_object_points():
    board = chessboard.object_points()
    assert board.shape == (54, 3)
    np.testing.assert_allclose(
        board[[0, 1, 8, 9, 53]],
        [
            [0, 0, 0],
            [0.025, 0, 0],
            [0.2, 0, 0],
            [0, 0.025, 0],
            [0.2, 0.125, 0],
        ],
    )


def test_projection_matches_opencv():
    calibration = chessboard.read_calibration(BOARD / "left_intrinsics.yml")
    board = calibration.object_points()
    for rvec, tvec in zip(calibration.rvecs, calibration.tvecs, strict=True):
        theirs, _ = cv2.projectPoints(board, rvec, tvec, calibration.K, calibration.dist)
        R = exp_so3(rvec)
        np.testing.assert_allclose(cv2.Rodrigues(rvec)[0], R, atol=1e-14)
        ours = realdata.project(board, R, tvec, calibration.K, calibration.dist)
        np.testing.assert_allclose(ours, theirs.reshape(-1, 2), atol=1e-9)


# ---- the pipeline, checked with OpenCV ------------------------------------------------------


def test_detected_corners_are_the_calibrations(board_peers):
    # The published extrinsics reproject onto our detected corners with the published per-view
    # RMS errors (measured: within 0.25 %): same corners, same order, same board frame.
    assert [c.name for c in board_peers] == list(chessboard.VIEW_NAMES)
    for c in board_peers:
        assert c.n == 54
        assert c.reference_rms_px == pytest.approx(c.published_rms_px, rel=0.01), c.name


def _within(c, estimate, fraction):
    return (
        estimate.rotation_deg <= fraction * c.sigma_rotation_deg
        and estimate.translation <= fraction * c.sigma_translation
    )


def test_opencv_lm_reproduces_the_published_extrinsics(board_peers):
    for c in board_peers:
        lm = c.estimates["opencv-iterative"]
        assert _within(c, lm, SIGMA_FRACTION_PIPELINE), (
            c.name,
            lm.rotation_deg,
            lm.translation,
            c.sigma_rotation_deg,
            c.sigma_translation,
        )


def test_opencv_lm_reproduces_the_bundle_adjustment(scene):
    for c in scene:
        lm = c.estimates["opencv-iterative"]
        assert _within(c, lm, SIGMA_FRACTION_PIPELINE), (
            c.name,
            lm.rotation_deg,
            lm.translation,
            c.sigma_rotation_deg,
            c.sigma_translation,
        )


# ---- napose ----------------------------------------------------------------------------------


def _assert_napose_near_reference(c):
    ours = c.estimates["napose"]
    sqpnp = c.estimates["opencv-sqpnp"]
    assert ours.status == "ok" and ours.has_pose, (c.name, ours.status)
    context = (
        c.name,
        ours.rotation_deg,
        sqpnp.rotation_deg,
        c.sigma_rotation_deg,
        ours.translation,
        sqpnp.translation,
        c.sigma_translation,
    )
    assert ours.rotation_deg <= sqpnp.rotation_deg + SIGMA_FRACTION_PEER * c.sigma_rotation_deg, (
        context
    )
    assert ours.translation <= sqpnp.translation + SIGMA_FRACTION_PEER * c.sigma_translation, (
        context
    )
    assert _within(c, ours, SIGMA_COMPATIBLE), context
    # The reference minimizes the reprojection error over the pose: napose cannot beat it, and
    # stays as close to it as SQPnP.
    assert ours.reprojection_rms_px >= c.reference_rms_px - 1e-9, c.name
    assert ours.reprojection_rms_px <= sqpnp.reprojection_rms_px + 1e-3, c.name


def test_napose_on_the_colmap_scene(scene):
    for c in scene:
        _assert_napose_near_reference(c)
        result = c.estimates["napose"].napose_result
        assert result.reprojection_rms == pytest.approx(
            c.estimates["napose"].reprojection_rms_px, rel=1e-9
        )


def test_napose_on_the_chessboard(board):
    for c in board:
        _assert_napose_near_reference(c)


def test_napose_chessboard_within_hundredths_of_a_degree(board):
    # The claim: a few hundredths of a degree from the published extrinsics on every view but
    # left02, the hard one (published RMS 1.18 px), which is the farthest.
    rotation = {c.name: c.estimates["napose"].rotation_deg for c in board}
    assert all(r is not None for r in rotation.values()), rotation
    others = [r for name, r in rotation.items() if name != "left02.jpg"]
    assert max(others) <= 0.05, rotation
    assert np.median(list(rotation.values())) <= 0.03, rotation
    assert rotation["left02.jpg"] > max(others), rotation


# ---- the figure ------------------------------------------------------------------------------


def test_reprojection_figure(board_peers, scene, tmp_path):
    import matplotlib.pyplot as plt

    board_view = next(c for c in board_peers if c.name == realdata.FIGURE_CHESSBOARD_VIEW)
    scene_view = next(c for c in scene if c.name == realdata.FIGURE_COLMAP_IMAGE)
    path = realdata.write_figure(
        tmp_path / "figures", board_view, scene_view, solver="opencv-sqpnp"
    )
    assert path == tmp_path / "figures" / "real_data_reprojection.png"
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    height, width, _ = plt.imread(path).shape
    assert width > 2 * height > 0
    with pytest.raises(ValueError, match="does not ship"):
        other = next(c for c in scene if c.image_path is None)
        realdata.write_figure(tmp_path, board_view, other)


def test_report_table_lists_every_view(scene):
    table = realdata.report_table(scene, "COLMAP")
    assert table.row_count == len(scene) == 4
    assert "napose rot" in [column.header for column in table.columns]
