"""The demo's 3D part (run by scripts/demo inside background Blender): the procedural mesh of
scripts/procedural_mesh.py — or your own meshes of one topology (FACESYNTH_DEMO_MESHES: a folder of PLY/OBJ,
the neutral named neutral.*; FACESYNTH_DEMO_MESH_AXES: their axes as Blender's X right, Y away, Z up) — set up
as a 3D rig (Set Up from Mesh), keyframed through its poses, rendered with Cycles, its maps baked to an EXR
sequence and one frame baked to a shape key; the .blend is saved beside the frames.
Usage: blender -b --python demo_mesh_blender.py -- ADDON.zip OUT_DIR"""
import os
import pathlib
import sys

import bpy
import numpy as np
from mathutils import Vector

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from blender_script_support import animate_poses, import_meshes, orient_meshes, start  # noqa: E402
from procedural_mesh import face_scene  # noqa: E402

addon, out = start()
scene = bpy.context.scene
own = os.environ.get("FACESYNTH_DEMO_MESHES")
if own:
    objects = import_meshes(own, minimum=3)
    face = orient_meshes(objects, "neutral", os.environ.get("FACESYNTH_DEMO_MESH_AXES", "x,y,z"), own)
    for obj in scene.objects:
        obj.select_set(obj.name in objects)
    bpy.context.view_layer.objects.active = face
    layout = "UV_MAP" if face.data.uv_layers.active is not None else "UNWRAP"
    print(f"== your meshes: {', '.join(objects)} (neutral: {face.name}; UVs: {layout.lower()})", flush=True)
else:
    face, _, _, _ = face_scene()
    layout = "UV_MAP"
    print("== the procedural mesh (two UV islands, bulges and dents with ripples)", flush=True)
bpy.ops.wm.save_as_mainfile(filepath=str(out / "mesh_rig.blend"))  # the model is cached beside it
check = bpy.ops.facesynth.setup_mesh(resolution=1024, uv_layout=layout)
if check != {"FINISHED"}:
    raise SystemExit("Set Up from Mesh failed")
settings = scene.facesynth
for obj in objects.values() if own else ():
    obj.hide_viewport = obj is not face  # the expressions are in the maps now

# Seen from the front under a grazing light, so the relief shades.
dimensions = np.array(face.dimensions)
camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
camera.data.type, camera.data.ortho_scale = "ORTHO", 1.1 * max(dimensions[0], dimensions[2])
corners = np.array([face.matrix_world @ Vector(c) for c in face.bound_box])
centre = corners.mean(axis=0)
camera.location = (centre[0], centre[1] - 4 * max(dimensions), centre[2])
camera.rotation_euler = (np.pi / 2, 0, 0)
camera.data.clip_end = 10 * max(dimensions)
scene.collection.objects.link(camera)
scene.camera = camera
sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
sun.rotation_euler, sun.data.energy = (np.radians(65), 0, np.radians(-40)), 3.5
scene.collection.objects.link(sun)

poses = [settings.neutral] + [p.name for p in settings.poses if p.name != settings.neutral] + [settings.neutral]
step = 12
scene.render.resolution_x = scene.render.resolution_y = 360
scene.view_settings.view_transform = "Standard"  # grey shading, not a photo: no Filmic
animate_poses(scene, poses, out, step)
print(f"== rendering the poses {', '.join(poses)}: frames {scene.frame_start}-{scene.frame_end} -> {out / 'frames'}",
      flush=True)
bpy.ops.render.render(animation=True)
print(f"== baking the maps (float EXR offsets) -> {out / 'bake'}", flush=True)
bpy.ops.facesynth.bake(filepath=str(out / "bake" / "map_####.exr"))
scene.frame_set(1 + step + step // 2)
bpy.ops.facesynth.bake_shape_key(name=f"FaceSynth frame {scene.frame_current}")
bpy.ops.wm.save_mainfile()
print(f"== saved {out / 'mesh_rig.blend'} (with a shape key baked at frame {scene.frame_current})", flush=True)
