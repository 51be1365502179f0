"""A mesh's expressions (shape keys, or other meshes of the same topology) as a UV prototype set: vector
displacement maps in its UV space, the feature vertices' positions and its seams, written by the native
module for Set Up from Mesh to analyse.

Feature vertices: the vertex group `FaceSynth points` when the mesh has one; otherwise up to FEATURE_COUNT
vertices chosen among those the expressions move most (at least MOVING_FRACTION of the largest motion),
spread by farthest-point sampling on the neutral, starting from the vertex that moves most."""
import pathlib
import shutil
import tempfile

import bpy
import numpy as np

from . import cache, native, rig_maths

VERTEX_GROUP = "FaceSynth points"
FEATURE_COUNT = 24
MOVING_FRACTION = 0.25
MIN_FEATURE_VERTICES = 4
MIN_PROTOTYPES = 3


def _coordinates(mesh):
    co = np.empty(len(mesh.vertices) * 3, np.float64)
    mesh.vertices.foreach_get("co", co)
    return co.reshape(-1, 3)


def expressions(context, obj):
    """[(name, (V, 3) vertex positions)] with the neutral first: other selected meshes when there are any,
    else the mesh's shape keys (the basis is the neutral)."""
    mesh = obj.data
    others = [o for o in context.selected_objects if o is not obj and o.type == "MESH"]
    if others:
        found = [(obj.name, _coordinates(mesh))]
        for other in sorted(others, key=lambda o: o.name):
            if len(other.data.vertices) != len(mesh.vertices):
                raise RuntimeError(f"'{other.name}' has {len(other.data.vertices)} vertices and '{obj.name}' "
                                   f"{len(mesh.vertices)}: expressions must share the neutral's topology "
                                   "(same vertex count and order)")
            found.append((other.name, _coordinates(other.data)))
    elif mesh.shape_keys is not None:
        found = []
        for key in mesh.shape_keys.key_blocks:
            co = np.empty(len(key.data) * 3, np.float64)
            key.data.foreach_get("co", co)
            found.append((key.name, co.reshape(-1, 3)))
    else:
        found = [(obj.name, _coordinates(mesh))]
    if len(found) < MIN_PROTOTYPES:
        raise RuntimeError(f"'{obj.name}': needs at least {MIN_PROTOTYPES} expressions (the neutral and 2 more: shape "
                           f"keys, or other selected meshes of the same topology), got {len(found)}")
    return found


def project_front_uv(obj):
    """A front-projection UV layout (the mesh's local X right, Z up, seen from -Y), fitted to [0.02, 0.98]²
    keeping the aspect: for scans that come without UVs."""
    mesh = obj.data
    co = _coordinates(mesh)
    low, high = co.min(axis=0), co.max(axis=0)
    extent = max(high[0] - low[0], high[2] - low[2]) or 1.0
    uv_vertex = np.stack([(co[:, 0] - low[0]) / extent, (co[:, 2] - low[2]) / extent], axis=1) * 0.96 + 0.02
    loops = np.empty(len(mesh.loops), np.int32)
    mesh.loops.foreach_get("vertex_index", loops)
    layer = mesh.uv_layers.get("FaceSynth Front") or mesh.uv_layers.new(name="FaceSynth Front")
    layer.data.foreach_set("uv", uv_vertex[loops].astype(np.float32).ravel())
    mesh.uv_layers.active = layer
    return layer


def unwrap_uv(context, obj):
    """An angle-based unwrap (Blender's UV > Unwrap, no seams needed) of the whole mesh: a face scan is a
    disc with holes, which this flattens without folds, where a front projection folds wherever the
    surface turns away (under the nose and chin, the cheeks' sides). Other selected objects are left alone."""
    mesh = obj.data
    layer = mesh.uv_layers.get("FaceSynth Unwrap") or mesh.uv_layers.new(name="FaceSynth Unwrap")
    mesh.uv_layers.active = layer
    selected = [o for o in context.view_layer.objects if o.select_get()]
    active = context.view_layer.objects.active
    try:
        for other in selected:
            other.select_set(False)
        obj.select_set(True)
        context.view_layer.objects.active = obj
        bpy.ops.object.mode_set(mode="EDIT")
        bpy.ops.mesh.select_all(action="SELECT")
        bpy.ops.uv.unwrap(method="ANGLE_BASED", margin=0.01)
        bpy.ops.object.mode_set(mode="OBJECT")
    finally:
        obj.select_set(False)
        for other in selected:
            other.select_set(True)
        context.view_layer.objects.active = active
    return layer


UV_LAYOUTS = [("UV_MAP", "Mesh's UVs", "The mesh's active UV map"),
              ("FRONT", "Front projection", "Seen from -Y (X right, Z up), fitted to the UV square: flat surfaces"),
              ("UNWRAP", "Unwrap", "Angle-based unwrap of the whole mesh: scans without UVs")]


def _triangles(mesh):
    """(corner loops (T, 3), their vertices (T, 3), polygon of each triangle (T,))."""
    mesh.calc_loop_triangles()
    count = len(mesh.loop_triangles)
    loops = np.empty(count * 3, np.int32)
    vertices = np.empty(count * 3, np.int32)
    polygons = np.empty(count, np.int32)
    mesh.loop_triangles.foreach_get("loops", loops)
    mesh.loop_triangles.foreach_get("vertices", vertices)
    mesh.loop_triangles.foreach_get("polygon_index", polygons)
    return loops.reshape(-1, 3), vertices.reshape(-1, 3), polygons


def feature_vertices(obj, offsets, neutral):
    """The feature vertices' indices (see the module's docstring for the rule)."""
    group = obj.vertex_groups.get(VERTEX_GROUP)
    if group is not None:
        chosen = [v.index for v in obj.data.vertices if any(g.group == group.index and g.weight > 0 for g in v.groups)]
        if len(chosen) < MIN_FEATURE_VERTICES:
            raise RuntimeError(f"'{obj.name}': the vertex group '{VERTEX_GROUP}' has {len(chosen)} vertices; "
                               f"feature points need at least {MIN_FEATURE_VERTICES}")
        return chosen
    chosen = rig_maths.spread_moving_vertices(offsets, neutral, FEATURE_COUNT, MOVING_FRACTION)
    if not chosen:
        raise RuntimeError(f"'{obj.name}': no expression moves any vertex")
    if len(chosen) < MIN_FEATURE_VERTICES:
        raise RuntimeError(f"'{obj.name}': only {len(chosen)} vertices move; paint a vertex group '{VERTEX_GROUP}' "
                           f"of at least {MIN_FEATURE_VERTICES} vertices")
    return chosen


def prototype_set(context, obj, resolution, folder, uv_layout="UV_MAP"):
    """Writes the mesh's expressions as a UV prototype set into `folder` (UVs: UV_LAYOUTS); returns the
    feature vertices."""
    mesh = obj.data
    if uv_layout == "FRONT":
        project_front_uv(obj)
    elif uv_layout == "UNWRAP":
        unwrap_uv(context, obj)
    if mesh.uv_layers.active is None:
        raise RuntimeError(f"'{obj.name}' has no UV map: unwrap it, or set up with uv_layout='UNWRAP' (or "
                           "'FRONT' for a front projection)")
    found = expressions(context, obj)
    names = [name for name, _ in found]
    neutral = found[0][1]
    offsets = [co - neutral for _, co in found]
    loops, vertices, polygons = _triangles(mesh)
    uv = np.empty(len(mesh.loops) * 2, np.float64)
    mesh.uv_layers.active.data.foreach_get("uv", uv)
    uv = uv.reshape(-1, 2)
    corner_uvs = uv[loops.ravel()]
    maps = []
    for offset in offsets:
        offset_map, coverage, overlaps = native.core.rasterize_uv(corner_uvs, offset[vertices.ravel()], resolution,
                                                                  resolution)
        if overlaps:
            faces = sorted({int(polygons[t]) for pair in overlaps[:20] for t in pair})
            raise RuntimeError(f"'{obj.name}': the UV map '{mesh.uv_layers.active.name}' overlaps itself (faces "
                               f"{', '.join(map(str, faces[:12]))}{' ...' if len(faces) > 12 else ''}); one texel "
                               "cannot hold two offsets: " + ("the front projection folds where the surface turns "
                               "away; set up with uv_layout='UNWRAP'" if uv_layout == "FRONT" else
                               "unwrap without overlaps, or set up with uv_layout='UNWRAP'"))
        maps.append(np.ascontiguousarray(offset_map))
    chosen = feature_vertices(obj, offsets, neutral)
    loop_vertex = np.empty(len(mesh.loops), np.int32)
    mesh.loops.foreach_get("vertex_index", loop_vertex)
    with_loops, first_loop = np.unique(loop_vertex, return_index=True)  # each vertex's first corner
    on_no_face = np.setdiff1d(chosen, with_loops)
    if len(on_no_face):
        raise RuntimeError(f"'{obj.name}': feature vertices {', '.join(map(str, on_no_face[:12]))} lie on no face "
                           "(no UV); take them out of the vertex group")
    feature_uv = np.clip(uv[first_loop[np.searchsorted(with_loops, chosen)]], 0.0, 1.0)
    positions = [co[chosen] for _, co in found]
    seams = native.core.uv_seams(corner_uvs, vertices.ravel())
    native.core.write_uv_prototype_set(folder, names, maps, coverage, feature_uv, positions, names[0],
                                       feature_vertices=chosen, seams=seams)
    return chosen


class PrototypeSet:
    """The mesh's expressions written as a UV prototype set into a temporary folder (main thread: it reads
    Blender's data), keyed like photo sets (cache.py) so an unchanged mesh is not analysed again; `remove()`
    deletes the folder once the model is made."""

    def __init__(self, context, obj, resolution, uv_layout="UV_MAP"):
        self.temporary = pathlib.Path(tempfile.mkdtemp(prefix="facesynth-uv-"))
        try:
            self.folder = self.temporary / (bpy.path.clean_name(obj.name) or "mesh")
            self.chosen = prototype_set(context, obj, resolution, self.folder, uv_layout)
            self.model_path, self.stored_path = cache.model_path(
                self.folder, dict(kind="uv_map", resolution=resolution), native.core.__version__)
        except BaseException:
            self.remove()
            raise

    def remove(self):
        shutil.rmtree(self.temporary, ignore_errors=True)
