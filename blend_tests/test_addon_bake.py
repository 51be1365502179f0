"""Baking the photo rig: EXR frames hold exactly the live image's scene-linear pixels, PNG frames the sRGB
synthesis within quantisation; with the baked sequence on the plane, Blender without the add-on renders
frame k as the live rig did."""
import os
import pathlib
import sys

import bpy
import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from blend_support import ADDON, blender, check, empty_scene, image_pixels, install_addon, read_png, render_settings  # noqa

work = pathlib.Path(os.environ["FACESYNTH_TEST_DIR"]) / "project"
work.mkdir()
addon = install_addon()
core = addon.native.core
empty_scene()
bpy.ops.wm.save_as_mainfile(filepath=str(work / "bake.blend"))
scene = bpy.context.scene
check(bpy.ops.facesynth.setup(use_sample=True) == {"FINISHED"}, "Set up failed")
settings = scene.facesynth
model = addon.runtime.load_model(settings)
for frame, pose in ((1, "franck_02045"), (3, "franck_03979")):
    scene.frame_set(frame)
    bpy.ops.facesynth.apply_pose(prototype=pose, keyframe=True)
scene.frame_start, scene.frame_end = 1, 3

check(bpy.ops.facesynth.bake(filepath="//bake/face_####.exr") == {"FINISHED"}, "EXR bake failed")
for frame in (1, 2, 3):
    scene.frame_set(frame)
    live = image_pixels(settings.image)[..., :3]
    baked = core.read_image(work / "bake" / f"face_{frame:04d}.exr")
    check(baked.dtype == np.float32 and np.array_equal(baked, live), f"EXR frame {frame} is not the live image")
check(sorted(p.name for p in (work / "bake").iterdir()) == [f"face_{n:04d}.exr" for n in (1, 2, 3)],
      "the bake wrote other files than its frames")

check(bpy.ops.facesynth.bake(filepath="//bake_png/face_##.png", frame_start=2, frame_end=2, png_bits=16)
      == {"FINISHED"}, "PNG bake failed")
scene.frame_set(2)
points = addon.rig.read_points(scene, bpy.context.evaluated_depsgraph_get())
png = core.read_image(work / "bake_png" / "face_02.png")
check(np.abs(png - np.clip(model.synthesize(points), 0, 1)).max() <= 0.5 / 65535 + 1e-6, "16-bit PNG frame")
try:
    bpy.ops.facesynth.bake(filepath="//bake/face_####.jpg")
    check(False, "a .jpg bake did not fail")
except RuntimeError as error:
    check(".exr" in str(error) and ".png" in str(error), f"unclear message: {error}")

# Renders: the live rig at frame 2, then the baked sequence on the plane, rendered by Blender without the add-on.
render_settings(scene, samples=4)
scene.render.resolution_percentage = 50
scene.render.filepath = str(work / "live")
scene.frame_set(2)
bpy.ops.render.render(write_still=True)
live_render = read_png(work / "live.png")
check(bpy.ops.facesynth.bake(filepath="//bake/face_####.exr", use_result=True) == {"FINISHED"}, "bake and use")
check(settings.baked_sequence is not None and settings.baked_sequence.source == "SEQUENCE", "sequence not used")
check(settings.baked_sequence.filepath.startswith("//"), "the sequence's path is not relative to the .blend")
scene.render.filepath = "//baked_####"
bpy.ops.wm.save_mainfile()
# --factory-startup: the profile's add-ons are off; the expression proves it before the render.
blender("--factory-startup", str(work / "bake.blend"), "--python-expr",
        f"import addon_utils, sys; sys.exit(3) if addon_utils.check({ADDON!r})[1] else None", "-f", "2")
baked_render = read_png(work / "baked_0002.png")
difference = np.abs(baked_render - live_render).max()
print(f"frame 2 rendered from the baked sequence without the add-on vs the live rig: max difference {difference}")
check(difference <= 1 / 255 + 1e-6, "the baked sequence renders differently from the live rig")
check(bpy.ops.facesynth.use_live() == {"FINISHED"} and settings.baked_sequence is None, "back to live")
print("bake: EXR exact, PNG within quantisation, the baked sequence renders as the live rig without the add-on")
