"""Tests of the facesynth Python module on real photos (Debian's /usr/bin/python3)."""
import shutil
import threading

import numpy as np
import pytest

import facesynth


def test_version_and_docstrings():
    assert facesynth.__version__.count(".") == 2
    for name in facesynth.__all__:
        item = getattr(facesynth, name)
        if callable(item):
            assert item.__doc__, name


def test_pyramid_reconstructs_a_real_rgb_photo(sample_faces):
    image = facesynth.read_image(sample_faces[0])
    assert image.shape == (576, 720, 3) and image.dtype == np.float32
    pyramid = facesynth.SteerablePyramid(image, levels=3, orientations=4)
    assert pyramid.levels == 3 and pyramid.orientations == 4
    assert np.abs(pyramid.reconstruct() - image).max() <= 1e-4
    assert pyramid.band(0, 0).shape == (576, 720, 3)
    assert pyramid.band(1, 3).shape == (288, 360, 3)
    assert pyramid.highpass_band(2).shape == (576, 720, 3)
    assert pyramid.lowpass.shape == (72, 90, 3)
    assert pyramid.level_shape(3) == (72, 90)
    highpass = sum(pyramid.highpass_band(k) for k in range(4))
    assert np.allclose(highpass, pyramid.highpass, atol=1e-6)


def test_pyramid_on_gray_odd_sizes_and_float64_input(sample_faces):
    gray = facesynth.read_image(sample_faces[1]).mean(axis=2)[:301, :257].astype(np.float64)
    pyramid = facesynth.SteerablePyramid(gray, levels=4, orientations=6)
    out = pyramid.reconstruct()
    assert out.shape == gray.shape and out.dtype == np.float32
    assert np.abs(out - gray).max() <= 1e-4
    assert pyramid.band(0, 5).shape == gray.shape


def test_pyramid_argument_errors_state_the_limit():
    image = np.zeros((40, 50), np.float32)
    with pytest.raises(ValueError, match=r"\[1, 3\]"):
        facesynth.SteerablePyramid(image, levels=4)
    with pytest.raises(ValueError, match="orientations"):
        facesynth.SteerablePyramid(image, orientations=0)
    with pytest.raises(ValueError, match="shape"):
        facesynth.SteerablePyramid(np.zeros((4, 4, 2), np.float32))
    pyramid = facesynth.SteerablePyramid(image, levels=2)
    with pytest.raises(ValueError, match="level"):
        pyramid.band(2, 0)


def test_detect_landmarks_on_a_real_photo(sample_faces):
    image = facesynth.read_image(sample_faces[2])
    points = facesynth.detect_landmarks(image)
    assert points.shape == (68, 2) and points.dtype == np.float64
    assert points[0, 0] < points[16, 0]  # jaw runs left to right in the image
    with pytest.raises(ValueError, match="no face"):
        facesynth.detect_landmarks(np.random.default_rng(1).random((200, 300, 3), dtype=np.float32))
    with pytest.raises(OSError, match="model.dat"):
        facesynth.detect_landmarks(image, shape_predictor="/nonexistent/model.dat")


def test_pts_round_trip_and_errors(tmp_path):
    points = np.array([[1.5, 2.25], [300.125, -4.0], [7.0, 8.0]])
    facesynth.write_pts(tmp_path / "a.pts", points)
    assert np.array_equal(facesynth.read_pts(tmp_path / "a.pts"), points)
    (tmp_path / "bad.pts").write_text("version: 1\nn_points: 3\n{\n1 2\n}\n")
    with pytest.raises(OSError, match="bad.pts"):
        facesynth.read_pts(tmp_path / "bad.pts")
    with pytest.raises(OSError, match="no such file"):
        facesynth.read_pts(tmp_path / "missing.pts")
    with pytest.raises(ValueError, match=r"\(N, 2\)"):
        facesynth.write_pts(tmp_path / "c.pts", np.zeros((3, 3)))


def test_image_round_trip_keeps_float_range(tmp_path):
    displacement = np.linspace(-2.0, 5.0, 24 * 32, dtype=np.float32).reshape(24, 32)
    facesynth.write_image(tmp_path / "d.exr", displacement, bits=32)
    back = facesynth.read_image(tmp_path / "d.exr")
    assert back.shape == (24, 32, 1)
    assert np.array_equal(back[..., 0], displacement)
    facesynth.write_image(tmp_path / "default.exr", displacement)  # EXR defaults to float, keeping the range
    assert np.array_equal(facesynth.read_image(tmp_path / "default.exr")[..., 0], displacement)
    with pytest.raises(ValueError):
        facesynth.write_image(tmp_path / "d.png", displacement, bits=12)
    with pytest.raises(OSError, match="folder"):
        facesynth.write_image(tmp_path / "missing" / "d.png", displacement)


def test_align_undoes_head_motion(sample_faces):
    image = facesynth.read_image(sample_faces[0])
    points = facesynth.detect_landmarks(image)
    shifted = np.roll(image, (7, -5), axis=(0, 1))
    result = facesynth.align(shifted, points + [-5, 7], image, points, equalize=False)
    assert result["image"].shape == image.shape
    assert result["motion"].shape == image.shape[:2] + (2,)
    assert np.abs(result["points"] - points).max() < 1e-6
    inside = (slice(200, 400), slice(250, 450))
    assert np.abs(result["image"][inside] - image[inside]).mean() < 0.01
    assert np.abs(result["motion"][inside]).max() < 0.05


def test_long_calls_release_the_gil(sample_faces):
    """Pyramids built from 4 threads at once give exactly the serial result (and do not deadlock)."""
    image = facesynth.read_image(sample_faces[3]).mean(axis=2)
    serial = facesynth.SteerablePyramid(image).reconstruct()
    results = [None] * 4

    def work(i):
        results[i] = facesynth.SteerablePyramid(image).reconstruct()

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for r in results:
        assert np.array_equal(r, serial)


def test_landmarks_and_pyramid_on_debian_test_photos(test_photos):
    """python3-skimage's photos: the astronaut (Eileen Collins, NASA, public domain) and the gray cameraman."""
    astronaut = facesynth.read_image(test_photos / "astronaut.png")
    assert astronaut.shape == (512, 512, 3)
    points = facesynth.detect_landmarks(astronaut)
    # Her face spans about x 180-270, y 60-180 of the 512 x 512 frame (looked at: points drawn on the photo).
    assert 170 < points[0, 0] < 190 and 262 < points[16, 0] < 282  # the jaw line's ends
    eyes, nose, mouth, chin = points[36:48, 1].mean(), points[30, 1], points[48:68, 1].mean(), points[8, 1]
    assert eyes < nose < mouth < chin
    assert 50 < np.linalg.norm(points[45] - points[36]) < 70  # outer eye corners
    cameraman = facesynth.read_image(test_photos / "camera.png")
    assert cameraman.shape == (512, 512, 1)
    for image in (astronaut, cameraman):  # every channel separately, exactly
        assert np.abs(facesynth.SteerablePyramid(image).reconstruct() - image).max() < 1e-4


def test_uv_maps_rasterise_islands_and_fill_the_gaps_between():
    # Two quads (four triangles) side by side in UV space, a linear vector field on them.
    def quad(u0, u1, v0, v1):
        corners = [(u0, v0), (u1, v0), (u1, v1), (u0, v0), (u1, v1), (u0, v1)]
        return np.array(corners, np.float64)

    uvs = np.concatenate([quad(0.05, 0.45, 0.1, 0.9), quad(0.55, 0.95, 0.1, 0.9)])
    values = np.stack([uvs[:, 0], uvs[:, 1], uvs[:, 0] - uvs[:, 1]], axis=1)
    texels, coverage, overlaps = facesynth.rasterize_uv(uvs, values, 64, 32)
    assert texels.shape == (32, 64, 3) and texels.dtype == np.float32 and coverage.shape == (32, 64)
    assert overlaps == [] and coverage[16, 16] == 255 and coverage[16, 32] == 0
    assert abs(texels[16, 16, 0] - 16.5 / 64) < 1e-5 and abs(texels[16, 16, 1] - (1 - 16.5 / 32)) < 1e-5
    filled = facesynth.push_pull_fill(texels, coverage)
    assert np.array_equal(filled[coverage > 0], texels[coverage > 0])
    assert texels[16, 28, 0] <= filled[16, 32, 0] <= texels[16, 36, 0]  # between the islands' values
    folded = np.concatenate([uvs, quad(0.1, 0.3, 0.2, 0.4)])
    _, _, overlaps = facesynth.rasterize_uv(folded, np.ones((len(folded), 1)), 64, 32)
    assert overlaps and all(t >= 4 for _, t in overlaps)
    with pytest.raises(ValueError, match="3 rows per triangle"):
        facesynth.rasterize_uv(uvs[:4], values[:4], 64, 32)
    with pytest.raises(ValueError, match="map size"):
        facesynth.rasterize_uv(uvs, values, 0, 32)
