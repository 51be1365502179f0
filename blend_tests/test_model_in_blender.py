"""Analysis and synthesis from Blender's Python: a model of three sample stills, a synthesised expression written
into a Blender image through a preallocated buffer, with progress reported while the GIL is released."""
# needs: build/python
import pathlib
import shutil
import sys
import tempfile

import bpy
import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from blend_support import SAMPLE_FACES, check  # noqa: E402

import facesynth  # noqa: E402

with tempfile.TemporaryDirectory() as folder:
    folder = pathlib.Path(folder)
    (folder / "set").mkdir()
    for face in SAMPLE_FACES[:3]:
        shutil.copy(face, folder / "set")
    stages = []
    model = facesynth.Model.analyze(folder / "set", grid=32, progress=lambda f, s: stages.append(s))
    check(stages[-1] == "done", f"progress ended with {stages[-1]!r}")
    model.save(folder / "face.fsm")
    model = facesynth.Model.load(folder / "face.fsm")
    height, width, channels = model.shape
    points = 0.5 * (model.prototype_points[1] + model.prototype_points[2])
    out = np.empty(model.shape, np.float32)
    model.synthesize(points, out=out)
    check(np.isfinite(out).all() and 0.05 < out.mean() < 0.95, "synthesised image out of range")

    image = bpy.data.images.new("facesynth_expression", width, height, alpha=True)
    rgba = np.ones((height, width, 4), np.float32)
    rgba[:, :, :3] = out[::-1]  # Blender's rows run bottom to top
    image.pixels.foreach_set(rgba.ravel())
    back = np.empty(width * height * 4, np.float32)
    image.pixels.foreach_get(back)
    check(np.abs(back.reshape(height, width, 4)[::-1, :, :3] - np.clip(out, 0, 1)).max() < 1 / 255 + 1e-3,
          "pixels did not survive the trip into a Blender image")
print("facesynth analysis and synthesis work inside Blender", bpy.app.version_string)
