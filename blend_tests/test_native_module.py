"""The native module loads in Blender's embedded Python and works on pixels that come from bpy."""
# needs: build/python
import pathlib
import sys
import tempfile

import bpy
import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from blend_support import SAMPLE_FACES, check  # noqa: E402

import facesynth  # noqa: E402

check(len(SAMPLE_FACES) == 11, "sample faces missing: run scripts/install-deps")
image = bpy.data.images.load(str(SAMPLE_FACES[0]))
width, height = image.size
# Blender stores RGBA floats bottom row first; the module takes H x W x C top row first.
pixels = np.empty(width * height * 4, dtype=np.float32)
image.pixels.foreach_get(pixels)
rgb = np.ascontiguousarray(pixels.reshape(height, width, 4)[::-1, :, :3])

pyramid = facesynth.SteerablePyramid(rgb, levels=3, orientations=4)
error = float(np.abs(pyramid.reconstruct() - rgb).max())
check(error <= 1e-4, f"pyramid reconstruction error {error} inside Blender")

points = facesynth.detect_landmarks(rgb)
check(points.shape == (68, 2), f"landmarks shape {points.shape}")

# And back into a Blender image, saved to disk and read by the module again.
result = bpy.data.images.new("facesynth_result", width, height, alpha=True, float_buffer=False)
out = np.ones((height, width, 4), dtype=np.float32)
out[:, :, :3] = pyramid.reconstruct()[::-1]
result.pixels.foreach_set(out.ravel())
with tempfile.TemporaryDirectory() as folder:
    path = pathlib.Path(folder) / "roundtrip.png"
    result.filepath_raw = str(path)
    result.file_format = "PNG"
    result.save()
    back = facesynth.read_image(path)
    check(back.shape == rgb.shape, f"saved image shape {back.shape}")
    # A byte buffer holds display (sRGB) values as the JPEG did: only 8-bit quantisation differs.
    check(np.abs(back - rgb).max() <= 1.0 / 255 + 1e-4, "image saved from Blender differs from its pixels")
print("facesynth", facesynth.__version__, "works inside Blender", bpy.app.version_string)
