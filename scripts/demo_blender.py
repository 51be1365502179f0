"""The demo's Blender part (run by scripts/demo inside background Blender, the add-on installed from its zip
into the demo's own profile): Set up the sample face, keyframe the empties through poses of the pose
library, render the animation with Cycles, save the .blend, and render one in-between frame by blend shape
and by multi-layer side by side (with 3x crops of the eyes and the mouth)."""
import pathlib
import sys

import bpy
import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from blender_script_support import animate_poses, start  # noqa: E402

addon, out = start()
core = addon.native.core
bpy.ops.wm.save_as_mainfile(filepath=str(out / "face_rig.blend"))  # the model is cached beside it
scene = bpy.context.scene
bpy.ops.facesynth.setup(use_sample=True)
settings = scene.facesynth

poses = ["franck_01829", "franck_02045", "franck_03979", "franck_02683", "franck_04000", "franck_04117",
         "franck_01829"]
step = 12
animate_poses(scene, poses, out, step)
print(f"== rendering frames {scene.frame_start}-{scene.frame_end} with Cycles -> {out / 'frames'}", flush=True)
bpy.ops.render.render(animation=True)

# One in-between frame (from the laugh towards franck_02683) by both methods.
scene.frame_set(1 + step * 2 + step // 2)
shots = {}
for method in ("BLENDSHAPE", "MULTILAYER"):
    settings.method = method
    scene.render.filepath = str(out / f"in_between_{method.lower()}")
    bpy.ops.render.render(write_still=True)
    shots[method] = core.read_image(out / f"in_between_{method.lower()}.png")[..., :3]
settings.method = "MULTILAYER"
points = addon.rig.read_points(scene, bpy.context.evaluated_depsgraph_get())


def crop(image, centre, half=(32, 60)):
    x, y = int(round(centre[0])), int(round(centre[1]))
    patch = image[y - half[0]:y + half[0], x - half[1]:x + half[1]]
    return np.repeat(np.repeat(patch, 3, axis=0), 3, axis=1)


columns = []
for method in ("BLENDSHAPE", "MULTILAYER"):
    zooms = np.concatenate([crop(shots[method], points[36:42].mean(axis=0)),   # the left eye, its crow's feet
                            crop(shots[method], points[48:68].mean(axis=0))], axis=0)
    pad = np.ones((shots[method].shape[0] - zooms.shape[0] if zooms.shape[0] < shots[method].shape[0] else 0,
                   zooms.shape[1], 3), np.float32)
    columns.append(np.concatenate([shots[method], np.concatenate([zooms, pad], axis=0)[:shots[method].shape[0]]],
                                  axis=1))
core.write_image(out / "blendshape_vs_multilayer.png", np.concatenate(columns, axis=1))
bpy.ops.wm.save_mainfile()
print(f"== saved {out / 'face_rig.blend'} and {out / 'blendshape_vs_multilayer.png'}", flush=True)
