"""Renders of the 3D rig with Cycles: a farm's `blender -b file.blend -a` / `-f N` (the add-on enabled in the
profile) displaces the mesh by each frame's own synthesized map, frame N alone the same as in a sequence, the
expression's pose rendering like its shape key; and after Bake and Use, Blender without the add-on renders the
baked map sequence as the live rig did."""
import os
import pathlib
import sys

import bpy
import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
sys.path.insert(0, str(pathlib.Path(__file__).parent.parent / "scripts"))
from blend_support import ADDON, blender, check, empty_scene, install_addon, read_png, render_settings  # noqa: E402
from procedural_mesh import face_scene  # noqa: E402

work = pathlib.Path(os.environ["FACESYNTH_TEST_DIR"]) / "project"
work.mkdir()
addon = install_addon()
bpy.ops.wm.save_userpref()  # the profile a farm worker starts with: the add-on enabled
empty_scene()
scene = bpy.context.scene
face, s, t, base = face_scene()
check(bpy.ops.facesynth.setup_mesh(resolution=256, subdivision_levels=1) == {"FINISHED"}, "setup_mesh failed")
settings = scene.facesynth

# Seen from the front (-Y) under a grazing light, so bulges and ripples shade.
camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
camera.data.type = "ORTHO"
camera.data.ortho_scale = 1.05
camera.location = (0.5, -3.0, 0.5)
camera.rotation_euler = (np.pi / 2, 0, 0)
scene.collection.objects.link(camera)
scene.camera = camera
sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
sun.rotation_euler = (np.radians(80), 0, np.radians(-60))
sun.data.energy = 4
scene.collection.objects.link(sun)
render_settings(scene, samples=4)
scene.render.resolution_x = scene.render.resolution_y = 128


def render(name):
    scene.render.filepath = str(work / name)
    bpy.ops.render.render(write_still=True)
    return read_png(work / f"{name}.png")[..., :3]


def difference(a, b):
    return float(np.abs(a - b).mean())


scene.frame_start, scene.frame_end = 1, 3
for frame, pose in ((1, "left_strong"), (3, "right_strong")):
    scene.frame_set(frame)
    check(bpy.ops.facesynth.apply_pose(prototype=pose, keyframe=True) == {"FINISHED"}, f"pose {pose}")
scene.frame_set(3)
live = render("live_0003")

# The truth: the shape key itself, through the same (simple) subdivision, the Displace modifier off.
displace = face.modifiers["FaceSynth Displace"]
displace.show_render = False
face.data.shape_keys.key_blocks["right_strong"].value = 1.0
truth = render("truth_right_strong")
face.data.shape_keys.key_blocks["right_strong"].value = 0.0
neutral = render("neutral")
displace.show_render = True
print(f"frame 3 (right_strong's pose) vs its shape key: mean {difference(live, truth):.4f}; the neutral vs the "
      f"shape key: {difference(neutral, truth):.4f}")
check(difference(live, truth) < 0.25 * difference(neutral, truth), "the pose does not render like its shape key")

# A farm: the saved file rendered by other Blender processes with only the profile's add-on.
bpy.ops.wm.save_as_mainfile(filepath=str(work / "farm.blend"))
blender(str(work / "farm.blend"), "-o", str(work / "sequence_####"), "-a")
blender(str(work / "farm.blend"), "-o", str(work / "alone_####"), "-f", "2")
frames = [read_png(work / f"sequence_{n:04d}.png")[..., :3] for n in (1, 2, 3)]
alone = read_png(work / "alone_0002.png")[..., :3]
check(np.array_equal(alone, frames[1]), f"frame 2 alone differs from frame 2 of the sequence "
                                        f"(max {np.abs(alone - frames[1]).max()})")
changes = [difference(frames[i + 1], frames[i]) for i in range(2)]
print(f"farm render: mean change frame 1->2 {changes[0]:.4f}, 2->3 {changes[1]:.4f}; frame 3 vs the in-process "
      f"render {difference(frames[2], live):.2e}")
check(min(changes) > 0.002, "rendered frames do not follow the animation")
check(difference(frames[2], live) < 1e-3, "the farm's frame 3 differs from the in-process render")

# Bake and Use: the Displace texture reads the baked EXR sequence; Blender without the add-on renders it.
check(bpy.ops.facesynth.bake(filepath="//bake/map_####.exr", use_result=True) == {"FINISHED"}, "bake and use")
texture = face.modifiers["FaceSynth Displace"].texture
check(texture.image == settings.baked_sequence and texture.image.source == "SEQUENCE", "the sequence is not used")
scene.render.filepath = "//baked_####"
bpy.ops.wm.save_mainfile()
# --factory-startup: the profile's add-ons are off; the expression proves it before the render.
blender("--factory-startup", str(work / "farm.blend"), "--python-expr",
        f"import addon_utils, sys; sys.exit(3) if addon_utils.check({ADDON!r})[1] else None", "-a")
for frame in (1, 2, 3):
    baked = read_png(work / f"baked_{frame:04d}.png")[..., :3]
    gap = np.abs(baked - frames[frame - 1]).max()
    print(f"frame {frame} from the baked maps without the add-on vs the live rig's farm render: max {gap:.4f}")
    check(gap <= 1 / 255 + 1e-6, f"frame {frame}: the baked maps render differently from the live rig")
check(bpy.ops.facesynth.use_live() == {"FINISHED"} and texture.image == settings.image, "back to the live map")
print("mesh renders: poses like their shape keys, farm frames follow the keys, frame N deterministic, the baked "
      "maps render without the add-on")
