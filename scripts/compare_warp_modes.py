"""Where the post-warp happens, measured (run by scripts/compare-warp-modes inside background Blender): the
sample face rig rendered with Cycles in both modes at three poses — the pixels warped by the native module
(PIXELS) and the texture in the neutral's geometry on a plane bent by the same warp's forward map (PLANE) —
side by side with their difference, and how far dlib's points on each render are from the empties."""
import pathlib
import sys

import bpy
import numpy as np
from bpy_extras.object_utils import world_to_camera_view

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from blender_script_support import start  # noqa: E402

addon, out = start()
core = addon.native.core
scene = bpy.context.scene
bpy.ops.facesynth.setup(use_sample=True)
settings = scene.facesynth
model = addon.runtime.load_model(settings)
scene.render.engine = "CYCLES"
scene.cycles.samples, scene.cycles.use_denoising = 32, False
face = model.regions() >= 0


def render(name):
    scene.render.filepath = str(out / name)
    bpy.ops.render.render(write_still=True)
    return core.read_image(out / f"{name}.png")[..., :3]


def empties_in_camera():
    depsgraph = bpy.context.evaluated_depsgraph_get()
    camera = settings.camera.evaluated_get(depsgraph)
    return np.array([(u * settings.width - 0.5, (1 - v) * settings.height - 0.5) for u, v, _ in
                     (world_to_camera_view(scene, camera, e.evaluated_get(depsgraph).matrix_world.translation)
                      for e in addon.rig.point_empties(settings))])


laugh = model.prototype_points[model.prototype_names.index("franck_03979")]
poses = {"laugh": laugh, "laugh_head_moved": laugh + (30.0, -25.0),
         "wide_smile": model.neutral_points + np.where(np.arange(68)[:, None] == 48, (-30.0, -8.0),
                                                        np.where(np.arange(68)[:, None] == 54, (30.0, -8.0), 0.0))}
rows = []
for name, points in poses.items():
    addon.rig.set_points(settings, points)
    renders, errors = {}, {}
    for mode in ("PIXELS", "PLANE"):
        settings.warp = mode
        bpy.context.view_layer.update()
        renders[mode] = render(f"{name}_{mode.lower()}")
        found = core.detect_landmarks(renders[mode])
        errors[mode] = np.linalg.norm(found - empties_in_camera(), axis=1).mean()
    cpu = model.synthesize(points)  # the CPU post-warp's own frame, as the image holds it (sRGB)
    difference = np.abs(renders["PLANE"] - renders["PIXELS"])
    to_cpu = {mode: np.abs(renders[mode] - cpu)[face].mean() * 255 for mode in renders}
    rows.append((name, difference[face].mean() * 255, np.percentile(difference[face].max(axis=1), 99) * 255,
                 to_cpu["PIXELS"], to_cpu["PLANE"], errors["PIXELS"], errors["PLANE"]))
    side = np.concatenate([renders["PIXELS"], renders["PLANE"], np.clip(8 * difference, 0, 1)], axis=1)
    core.write_image(out / f"{name}_pixels_mesh_difference.png", side)
settings.warp = "PIXELS"
print("\n| pose | mesh vs pixels render, mean /255 (face) | 99th percentile /255 | pixels render vs CPU frame "
      "| mesh render vs CPU frame | dlib vs empties, pixels | dlib vs empties, mesh |")
print("| --- | --- | --- | --- | --- | --- | --- |")
for name, mean, p99, cpu_pixels, cpu_mesh, error_pixels, error_mesh in rows:
    print(f"| {name} | {mean:.2f} | {p99:.1f} | {cpu_pixels:.2f} | {cpu_mesh:.2f} | {error_pixels:.2f} px "
          f"| {error_mesh:.2f} px |")
