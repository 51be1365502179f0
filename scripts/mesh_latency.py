"""Latency of the add-on's 3D rig, run by scripts/bench-mesh-latency inside background Blender: from moving a
feature-vertex empty until the displaced mesh holds the new frame (the depsgraph handler's synthesis of the
vector map, foreach_set into the float image, the mesh tagged, then the Displace modifier evaluated), median
of many moves, on the procedural mesh of scripts/procedural_mesh.py (48 by 48 quads, four expressions) at each
map size, with Set Up from Mesh's defaults (no subdivision). Also the parts: synthesis alone (gutter padding
and seam stitching included), the copy into Blender's image, and the modifier's evaluation."""
import os
import pathlib
import statistics
import sys
import time

import bpy
import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from blender_script_support import empty_scene, install_addon, median_ms  # noqa: E402
from procedural_mesh import face_scene  # noqa: E402

arguments = sys.argv[sys.argv.index("--") + 1:]
zip_path = pathlib.Path(arguments[0])
sizes = [int(s) for s in arguments[1].split(",")] if len(arguments) > 1 else [512, 1024]
moves = int(os.environ.get("FACESYNTH_LATENCY_MOVES", "41"))
addon = install_addon(zip_path)


def evaluated_vertices(obj):
    mesh = obj.evaluated_get(bpy.context.evaluated_depsgraph_get()).data
    co = np.empty(len(mesh.vertices) * 3, np.float32)
    mesh.vertices.foreach_get("co", co)
    return co


results = []
for size in sizes:
    bpy.ops.wm.read_homefile(use_empty=True)
    empty_scene()
    face, s, t, base = face_scene()
    start = time.perf_counter()
    bpy.ops.facesynth.setup_mesh(resolution=size)
    setup_seconds = time.perf_counter() - start
    scene = bpy.context.scene
    settings = scene.facesynth
    model = addon.runtime.load_model(settings)
    empties = addon.rig.point_empties(settings)
    # The empty whose vertex an expression moves most, dragged along that expression's motion (against it,
    # the weights stay on the neutral and nothing changes).
    neutral = model.prototype_positions[model.prototype_names.index(model.neutral)]
    motions = np.array([p - neutral for p in model.prototype_positions])  # m by N by 3
    strongest, index = np.unravel_index(np.argmax(np.linalg.norm(motions, axis=2)), motions.shape[:2])
    moved, direction = empties[int(index)], motions[strongest, index]
    rest = np.array(moved.location)
    move_times, changed = [], 0
    for i in range(moves):  # a drag: a little further each event
        before = evaluated_vertices(face)  # (evaluated_depsgraph_get updates: read before the move)
        moved.location = tuple(rest + direction * (0.1 + 0.08 * (i % 10)))
        begin = time.perf_counter()
        bpy.context.view_layer.update()  # the handler: synthesis, image, mesh tagged
        bpy.context.view_layer.update()  # the modifier reads the new map
        after = evaluated_vertices(face)
        move_times.append(time.perf_counter() - begin)
        changed += not np.array_equal(after, before)
    vertex_count = len(after) // 3
    points = addon.rig.read_points(scene)
    out = np.empty((size, size, 4), np.float32)

    synthesis = median_ms(lambda: model.synthesize(points, out=out, layout="blender"))
    hwc = np.empty((size, size, 3), np.float32)
    synthesis_hwc = median_ms(lambda: model.synthesize(points, out=hwc))
    copy = median_ms(lambda: (settings.image.pixels.foreach_set(out.ravel()), settings.image.update()))

    def modifiers():
        face.update_tag()
        bpy.context.view_layer.update()

    settings.live_update = False
    evaluation = median_ms(modifiers)
    settings.live_update = True
    move_ms = 1e3 * statistics.median(move_times)
    results.append((size, move_ms, synthesis, synthesis_hwc, copy, evaluation, vertex_count, setup_seconds))
    print(f"{size}²: move -> displaced mesh median {move_ms:.1f} ms ({changed}/{moves} moves changed "
          f"the mesh)", flush=True)

print("\n| map | move -> displaced mesh (median) | synthesis into Blender's layout | synthesis (H, W, 3) | "
      "foreach_set + update | modifiers (Displace) | evaluated vertices | Set Up from Mesh |")
print("| --- | --- | --- | --- | --- | --- | --- | --- |")
for size, move, synthesis, synthesis_hwc, copy, evaluation, vertex_count, setup in results:
    print(f"| {size}² | {move:.1f} ms | {synthesis:.1f} ms | {synthesis_hwc:.1f} ms | {copy:.1f} ms | {evaluation:.1f} ms | {vertex_count} | "
          f"{setup:.1f} s |")
