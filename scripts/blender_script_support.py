"""Shared by the scripts that run inside background Blender (demo_blender.py, demo_mesh_blender.py,
compare_warp_modes.py, addon_latency.py, mesh_latency.py, evaluate_meshes.py): the add-on installed from its zip
into the running profile and enabled, and meshes of one topology imported from a folder."""
import pathlib
import statistics
import sys
import time

import addon_utils
import bpy
import numpy as np
from mathutils import Matrix


def install_addon(zip_path):
    """Installs and enables the add-on; returns its module (module.native.core is the native module)."""
    bpy.ops.preferences.addon_install(filepath=str(zip_path), overwrite=True)
    addon = addon_utils.enable("facesynth_blender", default_set=True)
    if addon is None or addon.native.core is None:
        raise RuntimeError(f"the add-on from {zip_path} did not load: {addon and addon.native.error}")
    return addon


def empty_scene():
    """The factory scene without its objects: the demo's renders and the benchmarks show the rig alone."""
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj)


def start():
    """For a script run as `blender -b --python SCRIPT -- ADDON.zip OUT_DIR`: installs the add-on, empties the
    scene and makes OUT_DIR; returns (the add-on module, OUT_DIR)."""
    zip_path, out = pathlib.Path(sys.argv[-2]), pathlib.Path(sys.argv[-1])
    out.mkdir(parents=True, exist_ok=True)
    addon = install_addon(zip_path)
    empty_scene()
    return addon, out


def median_ms(function, repeats=15):
    """The median wall time of `repeats` calls of `function`, in milliseconds (benchmarks on a shared machine
    quote medians)."""
    samples = []
    for _ in range(repeats):
        begin = time.perf_counter()
        function()
        samples.append(time.perf_counter() - begin)
    return 1e3 * statistics.median(samples)


def animate_poses(scene, poses, out, step=12):
    """Keyframes the rig's empties through `poses` (one every `step` frames at 24 fps), sets Cycles up for
    frames in out/frames (8 samples, no denoiser: Debian's Blender has no OpenImageDenoise) and saves the file."""
    for i, pose in enumerate(poses):
        scene.frame_set(1 + step * i)
        bpy.ops.facesynth.apply_pose(prototype=pose, keyframe=True)
    scene.frame_start, scene.frame_end = 1, 1 + step * (len(poses) - 1)
    scene.render.fps = 24
    scene.render.engine = "CYCLES"
    scene.cycles.samples, scene.cycles.use_denoising = 8, False
    scene.render.image_settings.file_format = "PNG"
    scene.render.filepath = str(out / "frames" / "frame_####")
    bpy.ops.wm.save_mainfile()


def axes_matrix(text):
    """'-y,z,-x' -> the rotation taking a file's axes to Blender's X (right), Y (away from the viewer), Z (up)."""
    rows = []
    for item in text.split(","):
        name = item.strip().lstrip("+-")
        if name not in ("x", "y", "z"):
            raise SystemExit(f"--axes {text}: each of the three items is x, y or z with an optional sign")
        row = [0.0, 0.0, 0.0, 0.0]
        row["xyz".index(name)] = -1.0 if item.strip().startswith("-") else 1.0
        rows.append(row)
    if len(rows) != 3:
        raise SystemExit(f"--axes {text}: three items, for Blender's X, Y and Z")
    matrix = Matrix(rows + [[0.0, 0.0, 0.0, 1.0]])
    if abs(matrix.to_3x3().determinant() - 1) > 1e-9:
        raise SystemExit(f"--axes {text}: not a rotation (a mirror or a repeated axis)")
    return matrix


def import_meshes(folder, minimum):
    """Every PLY and OBJ file in `folder` as an object named by its stem: {stem: object}."""
    paths = sorted(p for p in pathlib.Path(folder).iterdir() if p.suffix.lower() in (".ply", ".obj"))
    if len(paths) < minimum:
        raise SystemExit(f"{folder}: needs at least {minimum} meshes (.ply, .obj), found {len(paths)}")
    objects = {}
    for path in paths:
        before = set(bpy.data.objects)
        if path.suffix.lower() == ".ply":
            bpy.ops.import_mesh.ply(filepath=str(path))
        else:
            bpy.ops.wm.obj_import(filepath=str(path), forward_axis="Y", up_axis="Z")
        (obj,) = set(bpy.data.objects) - before
        obj.name = path.stem
        objects[path.stem] = obj
    return objects


def orient_meshes(objects, neutral_name, axes, folder):
    """Checks one topology, turns every mesh by `axes` (axes_matrix) and centres all on the neutral's mean,
    smooth-shaded; only the neutral renders. Returns the neutral object."""
    if neutral_name not in objects:
        raise SystemExit(f"{folder}: no neutral mesh '{neutral_name}' (have: {', '.join(objects)})")
    neutral = objects[neutral_name]
    counts = {name: len(o.data.vertices) for name, o in objects.items()}
    if len(set(counts.values())) != 1:
        raise SystemExit(f"{folder}: the meshes' vertex counts differ ({counts}): they need one topology")
    for obj in objects.values():
        obj.data.transform(axes_matrix(axes))
    co = np.empty(len(neutral.data.vertices) * 3)
    neutral.data.vertices.foreach_get("co", co)
    centre = co.reshape(-1, 3).mean(axis=0)
    for obj in objects.values():
        obj.data.transform(Matrix.Translation(tuple(-centre)))
        obj.data.polygons.foreach_set("use_smooth", [True] * len(obj.data.polygons))
        obj.hide_render = obj is not neutral
    return neutral
