"""Leave-one-out evaluation of the 3D rig on a folder of real meshes of one topology (scans: PLY or OBJ), run
by scripts/evaluate-meshes inside background Blender. For every expression but the neutral: the rig is set up
from the others (Set Up from Mesh, the scans' own UVs or an angle-based unwrap), the empties are put at the
held-out scan's feature vertices, and the displaced neutral is compared with the held-out scan — mean and 95th
percentile vertex error in the scans' units, and the displacement's fine detail (the offsets minus their
Laplacian-smoothed selves on the mesh) as an energy ratio against the scan's — for multi-layer, blend shape,
and the neutral itself (no synthesis) as the yardstick. Writes report.md and, per held-out scan, a Cycles
render of truth, blend shape and multi-layer side by side (with a 2x crop of the most moving part)."""
import argparse
import pathlib
import sys

import bpy
import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from blender_script_support import empty_scene, import_meshes, install_addon, orient_meshes  # noqa: E402

parser = argparse.ArgumentParser(prog="evaluate-meshes")
parser.add_argument("zip")
parser.add_argument("folder", type=pathlib.Path)
parser.add_argument("out", type=pathlib.Path)
parser.add_argument("--neutral", default="neutral")
parser.add_argument("--resolution", type=int, default=1024)
parser.add_argument("--axes", default="x,y,z",
                    help="the files' axes as Blender's X (right), Y (away from the viewer), Z (up), e.g. -x,z,y")
arguments = parser.parse_args(sys.argv[sys.argv.index("--") + 1:])
addon = install_addon(pathlib.Path(arguments.zip))
core = addon.native.core
out = arguments.out
out.mkdir(parents=True, exist_ok=True)


def coordinates(mesh):
    co = np.empty(len(mesh.vertices) * 3)
    mesh.vertices.foreach_get("co", co)
    return co.reshape(-1, 3)


def smoothed(values, edges, count, iterations=10):
    """Uniform Laplacian smoothing over the mesh's edges (half a step towards the neighbours' mean each time)."""
    degree = np.bincount(edges.ravel(), minlength=count).astype(float)[:, None]
    for _ in range(iterations):
        total = np.zeros_like(values)
        np.add.at(total, edges[:, 0], values[edges[:, 1]])
        np.add.at(total, edges[:, 1], values[edges[:, 0]])
        values = 0.5 * values + 0.5 * total / np.maximum(degree, 1)
    return values


empty_scene()
objects = import_meshes(arguments.folder, minimum=4)
neutral = orient_meshes(objects, arguments.neutral, arguments.axes, arguments.folder)
rest = coordinates(neutral.data)
edges = np.array([e.vertices[:] for e in neutral.data.edges])
extent = float(np.ptp(rest, axis=0).max())
needs_uv = neutral.data.uv_layers.active is None
print(f"== {len(objects)} scans of {len(rest)} vertices, extent {extent:.1f} units; UVs: "
      f"{'angle-based unwrap' if needs_uv else neutral.data.uv_layers.active.name}", flush=True)

scene = bpy.context.scene
scene.render.engine = "CYCLES"
scene.cycles.device, scene.cycles.samples, scene.cycles.use_denoising = "CPU", 16, False
scene.render.resolution_x = scene.render.resolution_y = 480
scene.view_settings.view_transform = "Standard"
camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
camera.data.type, camera.data.ortho_scale = "ORTHO", 1.05 * extent
camera.data.clip_end = 10 * extent
camera.location, camera.rotation_euler = (0, -3 * extent, 0), (np.pi / 2, 0, 0)
scene.collection.objects.link(camera)
scene.camera = camera
sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
sun.rotation_euler, sun.data.energy = (np.radians(60), 0, np.radians(-35)), 3.5
scene.collection.objects.link(sun)


def render(name):
    scene.render.filepath = str(out / "renders" / name)
    bpy.ops.render.render(write_still=True)
    return core.read_image(out / "renders" / f"{name}.png")[..., :3]


def set_up(training):
    """The rig from the neutral (active) and the `training` scans (selected)."""
    global needs_uv
    for obj in bpy.context.scene.objects:
        obj.select_set(False)
    for obj in training:
        obj.select_set(True)
    neutral.select_set(True)
    bpy.context.view_layer.objects.active = neutral
    result = bpy.ops.facesynth.setup_mesh(resolution=arguments.resolution, subdivision_levels=0,
                                          uv_layout="UNWRAP" if needs_uv else "UV_MAP")
    if result != {"FINISHED"}:
        raise SystemExit(f"Set Up from Mesh failed with {[o.name for o in training]}")
    needs_uv = False  # the unwrap is the neutral's UV map from now on: one layout for every model


def measure(name, truth_object, renders=False):
    """The rig posed at the scan's feature vertices, against the scan, by each method (and no synthesis)."""
    settings = scene.facesynth
    truth = coordinates(truth_object.data)
    chosen = [e[addon.mesh_rig.VERTEX_PROPERTY] for e in addon.rig.point_empties(settings)]
    addon.rig.set_points(settings, truth[chosen])
    true_offset = truth - rest
    fine_truth = true_offset - smoothed(true_offset, edges, len(rest))
    row = {"held_out": name, "points": len(chosen), "largest": float(np.linalg.norm(true_offset, axis=1).max())}
    for method in ("NEUTRAL", "BLENDSHAPE", "MULTILAYER"):
        if method == "NEUTRAL":
            co = rest
        else:
            settings.method = method
            addon.runtime.update(scene, bpy.context.evaluated_depsgraph_get(), force=True)
            depsgraph = bpy.context.evaluated_depsgraph_get()
            depsgraph.update()
            co = coordinates(neutral.evaluated_get(depsgraph).data)
        error = np.linalg.norm(co - truth, axis=1)
        offset = co - rest
        fine = offset - smoothed(offset, edges, len(rest))
        ratio = float((fine ** 2).sum() / max((fine_truth ** 2).sum(), 1e-30))
        row[method] = (float(error.mean()), float(np.percentile(error, 95)), ratio)
        print(f"{name} {method.lower()}: vertex error mean {error.mean():.3f}, p95 {np.percentile(error, 95):.3f}; "
              f"fine-detail energy ratio {ratio:.2f}", flush=True)
        if renders and method != "NEUTRAL":
            images[(name, method)] = render(f"{name}_{method.lower()}")
    return row, true_offset


rows, in_sample, images = [], [], {}
for held_out, truth_object in objects.items():
    if truth_object is neutral:
        continue
    set_up([o for o in objects.values() if o is not neutral and o is not truth_object])
    row, true_offset = measure(held_out, truth_object, renders=True)
    neutral.hide_render, truth_object.hide_render = True, False
    images[(held_out, "TRUTH")] = render(f"{held_out}_truth")
    neutral.hide_render, truth_object.hide_render = False, True
    rows.append(row)
    # Side by side, with a 2x crop around the most moving vertex (truth, blend shape, multi-layer).
    strip = [images[(held_out, m)] for m in ("TRUTH", "BLENDSHAPE", "MULTILAYER")]
    h, w, _ = strip[0].shape
    peak = rest[int(np.argmax(np.linalg.norm(true_offset, axis=1)))]
    cx = int(np.clip((0.5 + peak[0] / camera.data.ortho_scale) * w, w // 4, w - w // 4))
    cy = int(np.clip((0.5 - peak[2] / camera.data.ortho_scale) * h, h // 4, h - h // 4))
    crops = [np.kron(i[cy - h // 4:cy + h // 4, cx - w // 4:cx + w // 4], np.ones((2, 2, 1), np.float32)) for i in strip]
    montage = np.vstack([np.hstack(strip), np.hstack(crops)])
    core.write_image(out / f"{held_out}_truth_blendshape_multilayer.png", np.ascontiguousarray(montage))

# In sample: the rig of every scan, each expression at its own feature vertices (ideally itself).
set_up([o for o in objects.values() if o is not neutral])
for name, obj in objects.items():
    if obj is not neutral:
        in_sample.append(measure(name, obj)[0])

unit = "units"
lines = [f"# Leave-one-out on {arguments.folder} ({len(rest)} vertices, map {arguments.resolution}², vertex errors "
         f"in the scans' {unit})", "",
         "| held out | feature vertices | largest offset | neutral (no synthesis): mean / p95 | blend shape: mean / p95 "
         "| multi-layer: mean / p95 | fine-detail energy ratio: blend shape / multi-layer |",
         "| --- | --- | --- | --- | --- | --- | --- |"]
for row in rows:
    n, b, m = row["NEUTRAL"], row["BLENDSHAPE"], row["MULTILAYER"]
    lines.append(f"| {row['held_out']} | {row['points']} | {row['largest']:.2f} | {n[0]:.3f} / {n[1]:.3f} | "
                 f"{b[0]:.3f} / {b[1]:.3f} | {m[0]:.3f} / {m[1]:.3f} | {b[2]:.2f} / {m[2]:.2f} |")
lines += ["", "In sample (the rig of every scan, each expression at its own feature vertices):", "",
          "| expression | feature vertices | blend shape: mean / p95 | multi-layer: mean / p95 |", "| --- | --- | --- | --- |"]
for row in in_sample:
    b, m = row["BLENDSHAPE"], row["MULTILAYER"]
    lines.append(f"| {row['held_out']} | {row['points']} | {b[0]:.3f} / {b[1]:.3f} | {m[0]:.3f} / {m[1]:.3f} |")
(out / "report.md").write_text("\n".join(lines) + "\n")
print("\n".join(lines))
