"""The add-on's Blender-free maths (addon/facesynth_blender/rig_maths.py), by plain pytest outside Blender."""
import importlib.util
import pathlib

import numpy as np
import pytest

# Loaded by path: importing the add-on's package would import bpy.
_spec = importlib.util.spec_from_file_location(
    "rig_maths", pathlib.Path(__file__).parents[1] / "facesynth_blender" / "rig_maths.py")
rig_maths = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(rig_maths)


def test_image_corners_are_the_plane_corners_and_the_maps_invert():
    width, height = 720, 576
    plane_w, plane_h = rig_maths.plane_size(width, height)
    assert (plane_w, plane_h) == pytest.approx((2.0 * 720 / 576, 2.0))
    corners = np.array([[-0.5, -0.5], [width - 0.5, height - 0.5]])
    local = rig_maths.image_to_local(corners, width, height)
    np.testing.assert_allclose(local, [[-plane_w / 2, plane_h / 2], [plane_w / 2, -plane_h / 2]])
    points = np.random.default_rng(1).uniform(-100, 800, (50, 2))
    np.testing.assert_allclose(rig_maths.local_to_image(rig_maths.image_to_local(points, width, height),
                                                        width, height), points, atol=1e-9)


def test_the_grid_spans_the_image_bottom_row_first():
    rest = rig_maths.grid_rest_positions(4, 3, 40, 30)
    assert rest.shape == (5 * 4, 2)
    np.testing.assert_allclose(rest[0], [-0.5, 29.5])    # the bottom-left vertex: the image's last row
    np.testing.assert_allclose(rest[-1], [39.5, -0.5])   # top right
    np.testing.assert_allclose(np.diff(rest[:5, 0]), 10.0)


def test_region_colours_flip_rows_and_leave_the_outside_clear():
    labels = np.full((4, 3), -1)
    labels[0, :] = 0   # top row: region 0
    labels[3, 1] = 2
    rgba = rig_maths.region_pixels(labels)
    assert rgba.shape == (4, 3, 4) and rgba.dtype == np.float32
    assert (rgba[3, :, 3] == 0.5).all()                  # Blender's last row is the image's first
    assert rgba[0, 1, 3] == 0.5 and rgba[0, 0, 3] == 0 and (rgba[1:3, :, 3] == 0).all()
    assert not np.allclose(rgba[3, 0, :3], rgba[0, 1, :3])  # regions 0 and 2 differ in colour


def test_feature_vertices_spread_over_the_moving_ones():
    neutral = np.stack([np.arange(10.0), np.zeros(10), np.zeros(10)], axis=1)
    offsets = [np.zeros((10, 3)), np.zeros((10, 3))]
    offsets[0][:, 2] = [0, 0, 0.1, 1, 2, 3, 2, 1, 0.1, 0]  # vertices 3-7 move at least a quarter of the most
    offsets[1][9, 2] = 1.0                                  # and vertex 9 in the other expression
    chosen = rig_maths.spread_moving_vertices(offsets, neutral, 3, 0.25)
    assert chosen == [3, 5, 9]  # the most moved (5), then the farthest from it (9), then from both (3)
    assert rig_maths.spread_moving_vertices(offsets, neutral, 24, 0.25) == [3, 4, 5, 6, 7, 9]
    assert rig_maths.spread_moving_vertices([np.zeros((10, 3))], neutral, 3, 0.25) == []


def test_the_cache_key_follows_every_byte_option_and_version(tmp_path):
    (tmp_path / "a.jpg").write_bytes(b"photo")
    (tmp_path / "a.pts").write_text("points")
    key = rig_maths.folder_key(tmp_path, {"grid": 64}, "0.1.0")
    assert len(key) == 16 and key == rig_maths.folder_key(tmp_path, {"grid": 64}, "0.1.0")
    assert key != rig_maths.folder_key(tmp_path, {"grid": 48}, "0.1.0")
    assert key != rig_maths.folder_key(tmp_path, {"grid": 64}, "0.2.0")
    (tmp_path / "a.pts").write_text("points!")
    assert key != rig_maths.folder_key(tmp_path, {"grid": 64}, "0.1.0")


@pytest.mark.parametrize("path, frame, expected", [
    ("/p/bake/face_####.exr", 7, "/p/bake/face_0007.exr"),
    ("/p/bake/face.png", 12, "/p/bake/face_0012.png"),
    ("/p/##/f_#.exr", 123, "/p/##/f_123.exr"),      # the last run of '#' is the frame
    ("/p/take#2/f_###.exr", 5, "/p/take#2/f_005.exr"),
])
def test_baked_frames_are_numbered_by_the_last_hashes(path, frame, expected):
    assert rig_maths.numbered_path(path, frame) == pathlib.Path(expected)
