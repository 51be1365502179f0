"""Bad input through the add-on: a missing folder, photos without a face, a damaged cached model, a deleted
plane. Each is an operator report carrying the module's message (the file and the problem); handlers stay
quiet, log a problem once and keep the last good texture."""
import os
import pathlib
import shutil
import sys

import bpy
import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from blend_support import TEST_PHOTOS, check, empty_scene, image_pixels, install_addon  # noqa: E402

work = pathlib.Path(os.environ["FACESYNTH_TEST_DIR"])
addon = install_addon()
empty_scene()


def fails(expected, **arguments):
    """bpy.ops.facesynth.setup(**arguments) must fail with an ERROR report containing `expected`."""
    try:
        bpy.ops.facesynth.setup(**arguments)
    except RuntimeError as error:  # how an operator's ERROR report reaches a script
        check(expected in str(error), f"Set up failed with an unclear message: {error}")
        print(f"as expected: {str(error).strip()}")
        return
    check(False, f"Set up with {arguments} did not fail")


fails("no such folder", directory=str(work / "missing"))
no_faces = work / "no_faces"
no_faces.mkdir()
for name in ("coffee", "chelsea"):  # a cup of coffee, a cat: no human face
    shutil.copy(TEST_PHOTOS / f"{name}.png", no_faces / f"{name}.png")
# Where dlib's model is not installed (a Blender-only system), the message says how to get feature points.
dlib_model = pathlib.Path(os.environ.get("FACESYNTH_SHAPE_PREDICTOR") or
                          "/usr/share/dlib/shape_predictor_68_face_landmarks.dat")
fails("chelsea.png: no face found" if dlib_model.is_file() else "give the photos .pts files", directory=str(no_faces))
check(bpy.context.scene.facesynth.point_count == 0, "a failed Set up left a rig")

check(bpy.ops.facesynth.setup(use_sample=True) == {"FINISHED"}, "Set up failed")
scene = bpy.context.scene
settings = scene.facesynth
good = image_pixels(settings.image)

# An empty dragged to infinity: Update and the frame handler refuse it, naming the point and the limit, and
# the texture stays (it used to become a flat grey frame).
far = addon.rig.read_points(scene)
far[5] = (1e30, -1e30)
addon.rig.set_points(settings, far)
try:
    bpy.ops.facesynth.update()
    check(False, "Update with a point at (1e30, -1e30) did not fail")
except RuntimeError as error:
    check("point 5" in str(error) and "lies far outside the 720 by 576 image" in str(error), f"unclear: {error}")
    print(f"as expected: {str(error).strip()}")
scene.frame_set(2)
message = addon.runtime.message(scene)
check(message is not None and "lies far outside" in message, f"the panel's message: {message}")
check(np.array_equal(image_pixels(settings.image), good), "a refused frame changed the texture")
check(bpy.ops.facesynth.reset() == {"FINISHED"}, "Reset to Neutral")
scene.frame_set(1)

# A damaged model file: Update reports the module's message, a frame change logs once, the texture stays.
model_file = pathlib.Path(bpy.path.abspath(settings.model_path))
data = bytearray(model_file.read_bytes())
data[len(data) // 2] ^= 0xFF
model_file.write_bytes(bytes(data))
addon.runtime._models.clear()  # as in a new session: the model is read from its file again
addon.rig.set_points(settings, addon.rig.read_points(scene) + (5.0, 0.0))
try:
    bpy.ops.facesynth.update()
    check(False, "Update with a damaged model did not fail")
except RuntimeError as error:
    check(str(model_file) in str(error) and "checksum" in str(error), f"unclear message: {error}")
    print(f"as expected: {str(error).strip()}")
for frame in (2, 3, 4):
    scene.frame_set(frame)  # the handler fails quietly every frame
check(np.array_equal(image_pixels(settings.image), good), "a failed frame changed the texture")
message = addon.runtime.message(scene)
check(message is not None and "checksum" in message, f"the panel's message: {message}")

# The plane deleted by hand: a clear message for the panel, no exception from the handlers.
plane = settings.plane
bpy.context.scene.collection.children["FaceSynth"].objects.unlink(plane)  # as the Delete operator leaves it
scene.frame_set(5)
problem = addon.rig.problem(scene)
check(problem is not None and "plane" in problem, f"no message for a deleted plane: {problem}")
check(not bpy.ops.facesynth.update.poll() and not bpy.ops.facesynth.apply_pose.poll(), "operators still available")
print("bad input: clear reports, quiet handlers, the last good texture kept")
