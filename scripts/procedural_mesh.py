"""A procedural face-like mesh for the 3D rig's tests, benchmark and demo (no outside data): a unit square of
skin in the XZ plane seen from -Y, its UVs in two islands (a seam down the middle, x = 0.5), with shape keys
that raise bulges (left, outwards) and press dents (right, inwards), each carrying fine ripples whose
amplitude follows the bulge and whose phase differs between expressions — detail a blend of the others
cannot make."""
import math

import bpy
import numpy as np

EXPRESSIONS = {"left_weak": [(0.27, 0.5, 0.6, 0.0)], "left_strong": [(0.27, 0.5, 1.0, 2.6)],
               "right_weak": [(0.73, 0.5, -0.6, 1.3)], "right_strong": [(0.73, 0.5, -1.0, 4.1)]}
DEPTH = 0.05  # a full bulge's height, in the mesh's units


def offsets(bulges, s, t):
    """(V, 3) offsets at the grid's parameters (s, t): -Y is out of the skin, so a positive height bulges out."""
    out = np.zeros((len(s), 3))
    for cs, ct, height, phase in bulges:
        bump = height * np.exp(-((s - cs) ** 2 + (t - ct) ** 2) / (2 * 0.12 ** 2))
        ripple = 0.12 * bump * np.sin(2 * math.pi * 20 * (s + 0.3 * t) + phase)
        out[:, 1] -= DEPTH * (bump + ripple)
        out[:, 0] += 0.3 * DEPTH * bump * (s - cs)
    return out


def grid_mesh(name, quads=48, with_uv=True, overlap=False):
    """The object (linked to the scene) and its vertices' parameters (s, t). UVs: u in [0.02, 0.47] for
    s < 0.5 and [0.53, 0.98] after; `overlap` folds the right half onto the left (a bad layout)."""
    s, t = np.meshgrid(np.linspace(0, 1, quads + 1), np.linspace(0, 1, quads + 1))
    s, t = s.ravel(), t.ravel()
    co = np.stack([s, np.zeros_like(s), t], axis=1)
    row = quads + 1
    faces = [(j * row + i, j * row + i + 1, (j + 1) * row + i + 1, (j + 1) * row + i)
             for j in range(quads) for i in range(quads)]
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(co.tolist(), [], faces)
    mesh.polygons.foreach_set("use_smooth", [True] * len(mesh.polygons))  # skin: smooth shading
    if with_uv:
        layer = mesh.uv_layers.new(name="UVMap")
        for polygon in mesh.polygons:
            left = (polygon.center.x < 0.5) or overlap
            for loop in polygon.loop_indices:
                vs, vt = co[mesh.loops[loop].vertex_index][[0, 2]]
                if overlap:
                    u = 0.02 + (vs % 0.5) / 0.5 * 0.45
                else:
                    u = 0.02 + vs / 0.5 * 0.45 if left else 0.53 + (vs - 0.5) / 0.5 * 0.45
                layer.data[loop].uv = (u, vt)
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    return obj, s, t


def with_keys(obj, s, t, names=tuple(EXPRESSIONS)):
    """Adds a Basis and a shape key per named expression; returns the basis positions (V, 3)."""
    obj.shape_key_add(name="Basis", from_mix=False)
    base = np.array([v.co[:] for v in obj.data.vertices])
    for name in names:
        key = obj.shape_key_add(name=name, from_mix=False)
        key.data.foreach_set("co", (base + offsets(EXPRESSIONS[name], s, t)).astype(np.float32).ravel())
    return base


def face_scene(name="Face", quads=48):
    """The mesh with all its expressions as shape keys, active and alone selected: (object, s, t, basis)."""
    obj, s, t = grid_mesh(name, quads)
    base = with_keys(obj, s, t)
    for other in bpy.context.scene.objects:
        other.select_set(False)
    obj.select_set(True)
    bpy.context.view_layer.objects.active = obj
    return obj, s, t, base
