"""The 3D rig on the procedural mesh of scripts/procedural_mesh.py: a grid of skin in two UV islands (a seam) with
shape keys that raise bulges (left, outwards) and press dents (right, inwards), each carrying ripples that
follow it. Set up from the mesh; the modified mesh must equal the neutral displaced by the map the module
returns, an inward offset included; poses, keyframes, an EXR bake, Bake to Shape Key and bad input."""
import os
import pathlib
import sys

import bpy
import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
sys.path.insert(0, str(pathlib.Path(__file__).parent.parent / "scripts"))
from blend_support import check, empty_scene, install_addon, native_module  # noqa: E402
from procedural_mesh import DEPTH, EXPRESSIONS, grid_mesh, offsets, with_keys  # noqa: E402

work = pathlib.Path(os.environ["FACESYNTH_TEST_DIR"])
install_addon()
empty_scene()
core = native_module()
def select_only(*objects):
    for o in bpy.context.scene.objects:
        o.select_set(False)
    for o in objects:
        o.select_set(True)
    bpy.context.view_layer.objects.active = objects[0]


def fails(expected, **arguments):
    try:
        bpy.ops.facesynth.setup_mesh(**arguments)
    except RuntimeError as error:
        check(expected in str(error), f"setup_mesh failed with an unclear message: {error}")
        print(f"as expected: {str(error).strip()}")
        return
    check(False, f"setup_mesh with {arguments} did not fail (expected: {expected})")


def evaluated_vertices(obj):
    depsgraph = bpy.context.evaluated_depsgraph_get()
    depsgraph.update()
    mesh = obj.evaluated_get(depsgraph).to_mesh()
    co = np.empty(len(mesh.vertices) * 3, np.float64)
    mesh.vertices.foreach_get("co", co)
    uv = np.empty(len(mesh.loops) * 2, np.float64)
    mesh.uv_layers.active.data.foreach_get("uv", uv)
    loop_vertex = np.empty(len(mesh.loops), np.int64)
    mesh.loops.foreach_get("vertex_index", loop_vertex)
    obj.evaluated_get(depsgraph).to_mesh_clear()
    return co.reshape(-1, 3), uv.reshape(-1, 2), loop_vertex


def bilinear(offset_map, uv):
    """The map read at UVs as a renderer does (texel centres at (j + 0.5) / W, edge texels extended)."""
    h, w, _ = offset_map.shape
    x = np.clip(uv[:, 0] * w - 0.5, 0, w - 1)
    y = np.clip((1 - uv[:, 1]) * h - 0.5, 0, h - 1)
    x0, y0 = np.minimum(np.floor(x).astype(int), w - 2), np.minimum(np.floor(y).astype(int), h - 2)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    return ((1 - fy) * ((1 - fx) * offset_map[y0, x0] + fx * offset_map[y0, x0 + 1]) +
            fy * ((1 - fx) * offset_map[y0 + 1, x0] + fx * offset_map[y0 + 1, x0 + 1]))


# --- bad input -------------------------------------------------------------------------------------------------
bare, s, t = grid_mesh("NoUV", with_uv=False)
with_keys(bare, s, t, list(EXPRESSIONS))
select_only(bare)
fails("has no UV map")
for layout in ("FRONT", "UNWRAP"):  # a layout made first: the rig works (a small map: this is about the UVs)
    check(bpy.ops.facesynth.setup_mesh(resolution=128, uv_layout=layout) == {"FINISHED"}, f"uv_layout {layout}")
    check(bare.data.uv_layers.active.name == {"FRONT": "FaceSynth Front", "UNWRAP": "FaceSynth Unwrap"}[layout],
          f"uv_layout {layout}: not the active UV map")
    check(bpy.context.scene.facesynth.mesh == bare and bpy.ops.facesynth.apply_pose(prototype="left_strong") ==
          {"FINISHED"}, f"uv_layout {layout}: no working rig")
folded, s, t = grid_mesh("Folded", overlap=True)
with_keys(folded, s, t, list(EXPRESSIONS))
select_only(folded)
fails("overlaps itself (faces")
few, s, t = grid_mesh("Few")
with_keys(few, s, t, ["left_weak"])
select_only(few)
fails("needs at least 3 expressions")
small = bpy.data.objects.new("Small", bpy.data.meshes.new("Small"))
small.data.from_pydata([(0, 0, 0), (1, 0, 0), (0, 0, 1)], [], [(0, 1, 2)])
bpy.context.scene.collection.objects.link(small)
select_only(few, small)
fails("'Small' has 3 vertices")
grouped, s, t = grid_mesh("Grouped")
with_keys(grouped, s, t, list(EXPRESSIONS))
grouped.vertex_groups.new(name="FaceSynth points").add([0, 1], 1.0, "REPLACE")
select_only(grouped)
fails("has 2 vertices; feature points need at least 4")
check(bpy.context.scene.facesynth.mesh == bare, "a failed set-up replaced the rig")

# --- the rig ---------------------------------------------------------------------------------------------------
face, s, t = grid_mesh("Face")
base = with_keys(face, s, t, list(EXPRESSIONS))
select_only(face)
check(bpy.ops.facesynth.setup_mesh(resolution=256, subdivision_levels=1) == {"FINISHED"}, "setup_mesh failed")
check(not [m for m in bare.modifiers if m.name.startswith("FaceSynth")], "the replaced rig's modifiers stayed on its mesh")
scene = bpy.context.scene
settings = scene.facesynth
check(settings.rig_kind == "MESH" and settings.mesh == face, "scene.facesynth.mesh is not the rigged mesh")
empties = sorted(settings.points.objects, key=lambda o: o["facesynth_point"])
check(len(empties) == settings.point_count >= 4, f"{len(empties)} empties for {settings.point_count} points")
for empty in empties:
    vertex = empty["facesynth_vertex"]
    check(isinstance(vertex, int) and empty.parent == face, f"{empty.name}: no vertex index or not parented")
    check(np.allclose(empty.location, base[vertex], atol=1e-6), f"{empty.name} is not on vertex {vertex}")
check(settings.image is not None and tuple(settings.image.size) == (256, 256), "no 256² map image")
modifiers = [m.type for m in face.modifiers]
check(modifiers[-1] == "DISPLACE", f"modifiers {modifiers}")
model = core.Model.load(bpy.path.abspath(settings.model_path))
check(model.kind == "uv_map" and model.description == "vector map", f"model {model.kind} {model.description}")

# The neutral pose: the mesh rests where it was.
co, _, _ = evaluated_vertices(face)
face.modifiers["FaceSynth Displace"].show_viewport = False
rest, rest_uv, rest_loops = evaluated_vertices(face)
face.modifiers["FaceSynth Displace"].show_viewport = True
# Exactly: the region weights' ties go to the neutral (region_weights.h), so no expression that acts
# elsewhere leaks its tails in.
print(f"neutral pose: the mesh moves by {np.abs(co - rest).max():.2e} at most")
check(np.abs(co - rest).max() < 1e-6, f"the neutral pose moves the mesh by {np.abs(co - rest).max()}")

for pose in ("right_strong", "left_strong"):
    check(bpy.ops.facesynth.apply_pose(prototype=pose) == {"FINISHED"}, f"apply_pose {pose} failed")
    positions = np.array([tuple(e.location) for e in empties])
    co, uv, loop_vertex = evaluated_vertices(face)
    offset_map = model.synthesize(positions)
    vertex_uv = np.zeros((len(co), 2))
    vertex_uv[loop_vertex] = uv  # any of a seam vertex's UVs: both islands hold its offset
    expected = rest + bilinear(offset_map, vertex_uv)
    error = np.linalg.norm(co - expected, axis=1)
    largest = np.linalg.norm(co - rest, axis=1).max()
    print(f"{pose}: modified mesh vs neutral + map: mean {error.mean():.2e}, p95 {np.percentile(error, 95):.2e}, "
          f"max {error.max():.2e}, offsets up to {largest:.4f}")
    # Blender's texture lookup is not exactly this bilinear read: measured mean 0.1 %, p95 0.5 %, the
    # largest (5 %) at island-border vertices, whose footprint reaches into the filled gutter.
    check(error.mean() < 0.005 * largest and np.percentile(error, 95) < 0.02 * largest and error.max() < 0.1 * largest,
          f"{pose}: the modified mesh is {error.mean()} (mean) / {error.max()} (max) from the neutral displaced by "
          f"the module's map (offsets up to {largest})")
    if pose == "right_strong":
        inward = (co - rest)[:, 1].max()
        check(inward > 0.03, f"the dent does not push vertices inward (+Y): largest {inward}")
    # At its own pose the expression comes back: the base vertices against the shape key.
    truth = base + offsets(EXPRESSIONS[pose], s, t)
    subdivision = face.modifiers.get("FaceSynth Subdivision")
    if subdivision:
        subdivision.show_viewport = False
    own, _, _ = evaluated_vertices(face)
    if subdivision:
        subdivision.show_viewport = True
    miss = np.linalg.norm(own - truth, axis=1)
    print(f"{pose}: against its shape key: mean {miss.mean():.2e}, max {miss.max():.2e}")
    check(miss.mean() < 0.02 * DEPTH and miss.max() < 0.1 * DEPTH, f"{pose}: the pose misses its shape key by {miss.max()}")

# Seam: vertices on s = 0.5 have a UV in each island; read from either, the map gives the same offset.
offset_map = model.synthesize(np.array([tuple(e.location) for e in empties]))
mesh = face.data
seam_uvs = {}
for loop in mesh.loops:
    if abs(mesh.vertices[loop.vertex_index].co.x - 0.5) < 1e-6:
        seam_uvs.setdefault(loop.vertex_index, set()).add(tuple(np.round(mesh.uv_layers.active.data[loop.index].uv, 5)))
steps = []
for vertex, uvs in seam_uvs.items():
    values = bilinear(offset_map, np.array(sorted(uvs)))
    check(len(uvs) == 2, f"seam vertex {vertex} has {len(uvs)} UVs")
    steps.append(np.linalg.norm(values[0] - values[1]))
print(f"seam: largest step {max(steps):.2e} between a seam vertex's two UVs")
check(max(steps) < 0.05 * np.abs(offset_map).max(), f"the seam steps by {max(steps)}")

# Keyframes, a bake of the map sequence (raw offsets) and Bake to Shape Key.
bpy.ops.facesynth.apply_pose(prototype="left_weak", keyframe=True)
scene.frame_set(5)
bpy.ops.facesynth.apply_pose(prototype="right_weak", keyframe=True)
check(bpy.ops.facesynth.bake(filepath=str(work / "map_####.exr"), frame_start=1, frame_end=5) == {"FINISHED"},
      "bake failed")
baked = core.read_image(str(work / "map_0005.exr"))
scene.frame_set(5)
frame5 = model.synthesize(np.array([tuple(e.matrix_local.translation) for e in empties]))
check(np.abs(baked - frame5).max() < 1e-6, f"the baked frame 5 differs from the map by {np.abs(baked - frame5).max()}")
try:
    bpy.ops.facesynth.bake(filepath=str(work / "map_####.png"), frame_start=1, frame_end=1)
    check(False, "a mesh rig baked to PNG")
except RuntimeError as error:
    check(".exr" in str(error), f"unclear: {error}")
check(bpy.ops.facesynth.bake_shape_key(name="Sculpt me") == {"FINISHED"}, "bake_shape_key failed")
key = face.data.shape_keys.key_blocks["Sculpt me"]
key_co = np.array([k.co[:] for k in key.data])
truth = base + offsets(EXPRESSIONS["right_weak"], s, t)
check(np.linalg.norm(key_co - truth, axis=1).mean() < 0.02 * DEPTH, "the baked shape key is not the frame's mesh")
print("mesh rig: OK")
