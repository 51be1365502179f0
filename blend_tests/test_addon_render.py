"""Renders of the photo rig with Cycles, set up in Blender's start-up scene as it is (its cube stands at the 3D
cursor, its camera looks at the cube): the neutral pose renders as the neutral photo (colour), the face's
features land on the empties, and a farm's `blender -b file.blend -a` / `-f N` (the add-on enabled in the
profile, not in the file) renders each frame with its own texture, frame N alone the same as in a sequence."""
import os
import pathlib
import sys

import bpy
import numpy as np
from mathutils import Vector
from bpy_extras.object_utils import world_to_camera_view

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from blend_support import blender, check, install_addon, read_png, render_settings  # noqa: E402

work = pathlib.Path(os.environ["FACESYNTH_TEST_DIR"])
addon = install_addon()
bpy.ops.wm.save_userpref()  # the profile a farm worker starts with: the add-on enabled
scene = bpy.context.scene
cube = scene.objects.get("Cube")
check(cube is not None and scene.camera is not None, "not the start-up scene")
check(bpy.ops.facesynth.setup(use_sample=True) == {"FINISHED"}, "Set up failed")
settings = scene.facesynth
cube_front = min((cube.matrix_world @ Vector(corner)).y for corner in cube.bound_box)
print(f"start-up scene: the plane stands at y = {settings.plane.matrix_world.translation.y:.3f}, the cube's front "
      f"at {cube_front:.3f}")
check(settings.plane.matrix_world.translation.y < cube_front, "the plane is not in front of the start-up cube")
check(scene.camera == settings.camera, "the scene does not render through the rig's camera")
core = addon.native.core
model = core.Model.load(bpy.path.abspath(settings.model_path))
height, width, _ = model.shape
render_settings(scene, samples=16)


def render(name):
    scene.render.filepath = str(work / name)
    bpy.ops.render.render(write_still=True)
    return read_png(work / f"{name}.png")


# Colour: the neutral pose through Set up's camera is the neutral photo, over the face.
neutral_photo = core.read_image(addon.rig.SAMPLE_FACES / f"{model.neutral}.jpg")
rendered = render("neutral")
face = model.regions() >= 0
difference = (rendered[..., :3] - neutral_photo)[face] * 255
signed, absolute = difference.mean(axis=0), np.abs(difference).mean(axis=0)
print(f"neutral render vs photo over the face, /255: mean signed {np.round(signed, 3)}, mean absolute "
      f"{np.round(absolute, 3)} (view transform {scene.view_settings.view_transform}, "
      f"pixel filter {scene.cycles.pixel_filter_type} {scene.cycles.filter_width:.2f} px)")
check(np.abs(signed).max() <= 2 and absolute.max() <= 4, "the neutral does not render as its photo")


def projected_empties():
    depsgraph = bpy.context.evaluated_depsgraph_get()
    camera = settings.camera.evaluated_get(depsgraph)
    points = []
    for obj in addon.rig.point_empties(settings):
        u, v, _ = world_to_camera_view(scene, camera, obj.evaluated_get(depsgraph).matrix_world.translation)
        points.append((u * width - 0.5, (1 - v) * height - 0.5))
    return np.array(points)


# The features land on the empties: dlib finds the rendered face's points where the camera sees the empties.
# A pure head motion (every point moved by one similarity) is reproduced exactly by the warp, so what remains
# is dlib's own scatter; a prototype's pose adds the warp's round trip (issue 17).
def dlib_points(name):
    """dlib's points on a render, or None where dlib's model is not installed (a Blender-only system has the
    zip's sample .pts, and no libdlib-data)."""
    try:
        return core.detect_landmarks(render(name)[..., :3])
    except OSError as error:
        if "shape predictor model not found" not in str(error):
            raise
        print(f"SKIPPED the features-on-the-empties check: {error}")
        return None


shifted = model.neutral_points + (35.0, -20.0)
addon.rig.set_points(settings, shifted)
bpy.context.view_layer.update()
check(np.abs(projected_empties() - shifted).max() < 0.05, "empties do not project to their image points")
found = dlib_points("shifted")
if found is not None:
    error = np.linalg.norm(found - shifted, axis=1)
    print(f"head moved (35, -20) px: dlib on the render vs the empties: mean {error.mean():.2f} px, "
          f"95th percentile {np.percentile(error, 95):.2f} px")
    check(error.mean() < 2.0, "the rendered face is not where the empties are")
check(bpy.ops.facesynth.apply_pose(prototype="franck_03979") == {"FINISHED"}, "pose")
found = dlib_points("laugh")
if found is not None:
    error = np.linalg.norm(found - projected_empties(), axis=1)
    print(f"franck_03979's pose: dlib on the render vs the empties: mean {error.mean():.2f} px, "
          f"95th percentile {np.percentile(error, 95):.2f} px")
    check(error.mean() < 5.0, "the rendered laugh is not where the empties are")

# A farm: keyframes, a saved file, then other Blender processes with only the profile's add-on.
scene.frame_start, scene.frame_end = 1, 3
for frame, pose in ((1, "franck_02045"), (3, "franck_03979")):
    scene.frame_set(frame)
    check(bpy.ops.facesynth.apply_pose(prototype=pose, keyframe=True) == {"FINISHED"}, "pose")
scene.render.resolution_percentage = 50
scene.cycles.samples = 4
bpy.ops.wm.save_as_mainfile(filepath=str(work / "farm.blend"))
blender(str(work / "farm.blend"), "-o", str(work / "sequence_####"), "-a")
blender(str(work / "farm.blend"), "-o", str(work / "alone_####"), "-f", "2")
frames = [read_png(work / f"sequence_{n:04d}.png") for n in (1, 2, 3)]
alone = read_png(work / "alone_0002.png")
check(np.array_equal(alone, frames[1]), f"frame 2 alone differs from frame 2 of the sequence "
                                        f"(max {np.abs(alone - frames[1]).max()})")
changes = [np.abs(frames[i + 1] - frames[i]).mean() for i in range(2)]
print(f"farm render: mean change frame 1->2 {changes[0]:.4f}, 2->3 {changes[1]:.4f}; frame 2 alone identical")
check(min(changes) > 0.002, "rendered frames do not follow the animation")
print("renders: colour true, features on the empties, farm frames follow the keys, frame N deterministic")
