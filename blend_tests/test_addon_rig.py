"""The photo rig in background Blender: Set up from the sample face, live synthesis when an empty moves,
poses, keyframes, the method and outside switches, a deleted empty, undo, and a save and reload."""
import os
import pathlib
import sys

import bpy
import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from blend_support import check, empty_scene, image_pixels, install_addon  # noqa: E402

addon = install_addon()
empty_scene()
# Undo after Set up leaves the scene as it was, without errors; redo brings the rig back whole. (Background
# Blender keeps an undo stack for its start-up file only, so undo is tested before any file is loaded.)
bpy.ops.ed.undo_push(message="before Set up")
check(bpy.ops.facesynth.setup(use_sample=True) == {"FINISHED"}, "Set up failed")
check(bpy.context.scene.facesynth.point_count == 68, "no rig")
bpy.ops.ed.undo_push(message="Set up")  # the step the UI records after an operator with the UNDO option
bpy.ops.ed.undo()
check(bpy.context.scene.facesynth.point_count == 0 and "FaceSynth Plane" not in bpy.context.scene.objects,
      "undo did not remove the rig")
bpy.context.scene.frame_set(2)
bpy.ops.ed.redo()
scene = bpy.context.scene
check(scene.facesynth.point_count == 68 and addon.rig.problem(scene) is None, "redo did not restore the rig")
scene.frame_set(1)
settings = scene.facesynth
# Undo after a pose puts the empties and the texture back (undo_post synthesizes again).
before_pose = image_pixels(settings.image)
check(bpy.ops.facesynth.apply_pose(prototype="franck_03979") == {"FINISHED"}, "pose")
bpy.ops.ed.undo_push(message="pose")
check(not np.array_equal(image_pixels(settings.image), before_pose), "the pose did not change the texture")
bpy.ops.ed.undo()
scene = bpy.context.scene
settings = scene.facesynth
check(np.array_equal(image_pixels(settings.image), before_pose), "undo after a pose left another texture")
model = addon.native.core.Model.load(bpy.path.abspath(settings.model_path))
height, width, _ = model.shape

# The rig's parts and names.
check(settings.plane is not None and settings.plane.name in bpy.data.collections["FaceSynth"].objects, "no plane")
empties = addon.rig.point_empties(settings)
check(len(empties) == 68 and all(e is not None for e in empties), "not one empty per point")
check(empties[48].name == "FP.48.mouth_corner_l" and empties[8].name == "FP.08.chin", f"names: {empties[48].name}")
check(all(e.parent == settings.plane and e.lock_location[2] for e in empties), "empties not parented or Z not locked")
check(list(settings.points.objects) == empties, "points collection not in point order")
check(settings.image.is_float and tuple(settings.image.size) == (width, height) and settings.image.channels == 4,
      "synthesized image is not float RGBA at the neutral's size")
check(abs(settings.plane.dimensions.x / settings.plane.dimensions.y - width / height) < 1e-6, "plane aspect")
check(scene.camera is None or scene.camera == settings.camera, "camera")
check(scene.camera == settings.camera and (scene.render.resolution_x, scene.render.resolution_y) == (width, height),
      "Set up's camera is not the scene's, at the neutral's resolution, in a scene without a camera")
check([p.name for p in settings.poses] == model.prototype_names, "pose library")
at_points = addon.rig.read_points(scene, bpy.context.evaluated_depsgraph_get())
check(np.abs(at_points - model.neutral_points).max() < 1e-3, "empties not at the neutral's points")

# The texture at the neutral's points is the neutral (linear RGBA, rows bottom up).
neutral = image_pixels(settings.image)
expected = model.synthesize(model.neutral_points, layout="blender")[::-1]
check(np.abs(neutral - expected).max() < 1e-6, "texture at set-up is not the synthesis at the neutral's points")

# Moving the left mouth corner 25 px outwards changes pixels near it and not far from it.
corner = model.neutral_points[48]
empties[48].location.x -= 25 * (settings.plane.dimensions.y / height)
bpy.context.view_layer.update()
moved = image_pixels(settings.image)
x, y = int(round(corner[0])), int(round(corner[1]))
near = np.abs(moved[y - 15:y + 15, x - 30:x + 10, :3] - neutral[y - 15:y + 15, x - 30:x + 10, :3]).mean()
# Far away (the top-left background, 300 px off) only the head pose's sub-pixel shift shows: one point of 68
# moves the similarity fit that removes head motion.
far = np.abs(moved[:80, :80, :3] - neutral[:80, :80, :3]).mean()
print(f"moved the mouth corner: mean change near it {near:.4f}, far from it {far:.5f}")
check(near > 0.01, f"pixels near the moved point did not change ({near})")
check(far < near / 20, f"pixels far from the moved point changed ({far} against {near} near it)")
check(np.abs(addon.rig.read_points(scene, bpy.context.evaluated_depsgraph_get())[48] - (corner - (25, 0))).max() < 1e-3,
      "the empty's image position is off")

# Blend shape differs from multi-layer; switching back restores the frame exactly.
settings.method = "BLENDSHAPE"
blend = image_pixels(settings.image)
check(np.abs(blend - moved).max() > 0.01, "the method switch did not re-synthesize")
settings.method = "MULTILAYER"
check(np.array_equal(image_pixels(settings.image), moved), "multi-layer frame not reproduced")

# The mesh post-warp: the texture in the neutral's geometry on a plane bent by the warp's forward map; back
# to the pixel post-warp, the plane is flat again and the frame the same as before.
def plane_vertices():
    mesh = settings.plane.data
    co = np.empty(len(mesh.vertices) * 3, np.float32)
    mesh.vertices.foreach_get("co", co)
    return co.reshape(-1, 3)


flat = plane_vertices()
points = addon.rig.read_points(scene, bpy.context.evaluated_depsgraph_get())
settings.warp = "PLANE"
texture = model.synthesize(points, post_warp=False, layout="blender")[::-1]
check(np.abs(image_pixels(settings.image) - texture).max() < 1e-6, "PLANE mode does not show the neutral-geometry texture")
expected_vertices = addon.rig_maths.image_to_local(model.warp_positions(points, addon.rig.of(scene).rest_positions()),
                                              width, height)
bent = plane_vertices()
check(np.abs(bent[:, :2] - expected_vertices).max() < 1e-5 and np.abs(bent[:, 2]).max() == 0,
      "the bent plane is not the forward map of its rest grid")
check(np.abs(bent - flat).max() > 1e-3, "the plane did not bend")
settings.warp = "PIXELS"
check(np.array_equal(plane_vertices(), flat), "the plane is not flat again in PIXELS mode")
check(np.array_equal(image_pixels(settings.image), moved), "PIXELS frame not reproduced after PLANE mode")
# A .blend stores the enum's number: files saved when PLANE was called MESH (number 1) read as PLANE.
settings["warp"] = 1
check(settings.warp == "PLANE", f"a stored warp of 1 reads as {settings.warp}, not PLANE")
settings.warp = "PIXELS"

# The regions overlay mixes the model's region map over the face, and goes away again.
overlay = settings.plane.active_material.node_tree.nodes["FaceSynth Overlay"]
settings.show_regions = True
check(overlay.inputs[1].default_value == 1.0 and settings.regions_image.size[0] == width, "regions overlay not shown")
settings.show_regions = False
check(overlay.inputs[1].default_value == 0.0, "regions overlay not hidden")

# Live update off: moving does nothing until Update.
settings.live_update = False
empties[48].location.x += 25 * (settings.plane.dimensions.y / height)
bpy.context.view_layer.update()
check(np.array_equal(image_pixels(settings.image), moved), "synthesized with live update off")
check(bpy.ops.facesynth.update() == {"FINISHED"}, "Update failed")
check(np.abs(image_pixels(settings.image) - neutral).max() < 1e-5, "Update did not synthesize the neutral")
settings.live_update = True

# Poses and keyframes: two prototypes keyed at frames 1 and 20, the texture follows the frame.
scene.frame_set(1)
check(bpy.ops.facesynth.apply_pose(prototype="franck_03979", keyframe=True) == {"FINISHED"}, "apply_pose")
laugh = image_pixels(settings.image)
index = model.prototype_names.index("franck_03979")
check(np.abs(addon.rig.read_points(scene, bpy.context.evaluated_depsgraph_get()) - model.prototype_points[index]).max()
      < 1e-3, "pose not applied")
scene.frame_set(20)
check(bpy.ops.facesynth.apply_pose(prototype="franck_02683", keyframe=True) == {"FINISHED"}, "apply_pose 2")
other = image_pixels(settings.image)
check(np.abs(other - laugh).mean() > 0.005, "two poses gave the same texture")
scene.frame_set(1)
check(np.array_equal(image_pixels(settings.image), laugh), "frame 1 does not show its keyed pose again")
scene.frame_set(10)
between = image_pixels(settings.image)
check(not np.array_equal(between, laugh) and not np.array_equal(between, other), "frame 10 is not in between")
try:  # an operator's ERROR report reaches a script as a RuntimeError carrying the message
    bpy.ops.facesynth.apply_pose(prototype="nobody")
    check(False, "an unknown pose did not fail")
except RuntimeError as error:
    check("no prototype 'nobody'" in str(error), f"unclear error: {error}")
scene.frame_set(1)
# At a pose, Outside: Dominant hands the outside of the face to that prototype; Neutral restores the frame.
settings.outside = "DOMINANT"
whole = image_pixels(settings.image)
at_pose = addon.rig.read_points(scene, bpy.context.evaluated_depsgraph_get())
expected = model.synthesize(at_pose, layout="blender", outside="dominant")[::-1]
difference = np.abs(whole - expected).max()
check(difference < 1e-6, f"Outside: Dominant is not the dominant synthesis ({difference})")
check(np.abs(whole - laugh).max() > 0.05, "Outside: Dominant did not change the pose's frame")
settings.outside = "NEUTRAL"
check(np.array_equal(image_pixels(settings.image), laugh), "Outside: Neutral did not restore the frame")
# The settings are the module's options table (synthesize's keywords): name, description, range, default.
rna = settings.bl_rna.properties
for row in addon.native.core.synthesis_options():
    if row["name"] == "post_warp":  # the rig's own Post-warp setting (pixels or the plane's mesh) stands in
        continue
    prop = rna[row["name"]]
    check(prop.name == row["label"] and prop.description == row["help"], f"{row['name']}: not the table's text")
    if row["type"] == "choice":
        check([item.identifier for item in prop.enum_items] == [c["name"].upper() for c in row["choices"]],
              f"{row['name']}: not the table's choices")
    elif row["type"] in ("float", "int"):
        check(prop.hard_min == row["min"] and (row["max"] is None or prop.hard_max == row["max"]),
              f"{row['name']}: range {prop.hard_min}..{prop.hard_max}, the table's {row['min']}..{row['max']}")
# The rim, once a constructor argument only, is a setting that changes the frame like the others.
settings.rim_fraction = 0.0
rimless = image_pixels(settings.image)
expected = model.synthesize(at_pose, layout="blender", rim_fraction=0.0)[::-1]
check(np.abs(rimless - expected).max() < 1e-6, "Rim fraction 0 is not the rimless synthesis")
settings.rim_fraction = 0.07
check(np.array_equal(image_pixels(settings.image), laugh), "Rim fraction 0.07 did not restore the frame")

# A deleted empty: a clear message for the panel, quiet handlers, unavailable operators; undo brings it back.
bpy.ops.ed.undo_push(message="before delete")
victim = addon.rig.point_empties(settings)[30]
bpy.ops.object.select_all(action="DESELECT")
victim.select_set(True)
bpy.context.view_layer.objects.active = victim
bpy.ops.object.delete()
bpy.ops.ed.undo_push(message="deleted")
scene.frame_set(1)  # handlers run: no exception escapes
problem = addon.rig.problem(scene)
check(problem is not None and "missing" in problem and "30" in problem, f"no clear message: {problem}")
check(not bpy.ops.facesynth.update.poll(), "Update available with an empty missing")
bpy.ops.ed.undo()
scene = bpy.context.scene
check(addon.rig.problem(scene) is None, f"undo did not restore the rig: {addon.rig.problem(scene)}")
settings = scene.facesynth
scene.frame_set(20)
check(np.abs(image_pixels(settings.image) - other).max() < 1e-6, "texture after undo is not frame 20's")
scene.frame_set(1)

# Save, reload: settings, animation and texture come back (recomputed from the points by load_post).
path = pathlib.Path(os.environ["FACESYNTH_TEST_DIR"]) / "project" / "rig.blend"
path.parent.mkdir()
bpy.ops.wm.save_as_mainfile(filepath=str(path))
bpy.ops.wm.open_mainfile(filepath=str(path))
scene = bpy.context.scene
settings = scene.facesynth
check(settings.method == "MULTILAYER" and settings.point_count == 68 and settings.plane is not None, "settings lost")
# Set up in an unsaved file put the model in the temporary folder; saving copied it beside the .blend.
check(settings.model_path.startswith("//facesynth_cache/") and (path.parent / "facesynth_cache").is_dir(),
      f"the model was not moved beside the saved .blend: {settings.model_path}")
check(np.abs(image_pixels(settings.image) - laugh).max() < 1e-6, "texture not recomputed after reload")
regions = image_pixels(settings.regions_image)
check(settings.regions_image.packed_file is not None and (regions[..., 3] > 0).mean() > 0.1,
      "the regions overlay's image did not survive the reload")
scene.frame_set(20)
check(np.abs(image_pixels(settings.image) - other).max() < 1e-6, "animation lost after reload")

print("photo rig: set up, live, poses, keyframes, reload, deletion and undo all behave")
