"""The 3D rig: a UV-mapped mesh (its expressions made a UV prototype set by mesh_prototypes), a Displace
modifier reading the synthesized vector map, and one empty per feature vertex on the neutral surface,
parented to the mesh. Moving the empties (the feature vertices' positions in the mesh's local frame)
re-synthesizes the map and the mesh follows."""
import bpy
import numpy as np
from mathutils import Matrix

from . import native, rig_data

VERTEX_PROPERTY = "facesynth_vertex"   # an empty's vertex index
MODIFIER_DISPLACE = "FaceSynth Displace"
MODIFIER_SUBDIVISION = "FaceSynth Subdivision"


class MeshRig(rig_data.Rig):
    """The scene's mesh rig, read from and written to its settings (scene.facesynth)."""
    kind = "MESH"
    synthesizes_offsets = True

    def performance_problem(self):
        """A take drives the rig when some of its expressions are ARKit shapes (Model.take_positions)."""
        if any(pose.name != self.settings.neutral and native.core.arkit_shape_index(pose.name) >= 0
               for pose in self.settings.poses):
            return None
        return super().performance_problem()

    def own_problem(self, scene):
        """Why the rig's own objects cannot show a frame, or None."""
        mesh = self.settings.mesh
        if mesh is None or scene.objects.get(mesh.name) != mesh:
            return "The rigged mesh was deleted: undo, or press Set up again"
        if mesh.modifiers.get(MODIFIER_DISPLACE) is None:
            return f"The mesh's '{MODIFIER_DISPLACE}' modifier was removed: press Set up again"
        return None

    def read_points(self, depsgraph=None):
        """The empties' positions in the mesh's local frame, (N, 3)."""
        return rig_data.empty_positions(self.settings, self.settings.mesh, depsgraph)

    def set_points(self, points, keyframe_frame=None):
        rig_data.place_empties(self.settings, np.asarray(points, dtype=np.float64), keyframe_frame)

    def rest_positions(self):
        return None  # the Displace modifier moves the mesh: there is no plane to bend

    def bent_positions(self):
        return None

    def deform(self, positions):
        raise RuntimeError("a mesh rig has no plane to bend")

    def flatten(self):
        """Nothing to flatten: the Displace modifier moves the mesh."""

    def refresh(self):
        """After the map's pixels changed: the mesh evaluated again, since its Displace modifier does not
        watch its texture's pixels."""
        if self.settings.mesh is not None:
            self.settings.mesh.update_tag()

    def image_user(self):
        """Where the rig shows its map: (owner with an `image`, its ImageUser), the Displace texture."""
        texture = self.settings.mesh.modifiers[MODIFIER_DISPLACE].texture
        return texture, texture.image_user

    def remove(self):
        """Deletes the rig; the mesh stays, without the rig's modifiers."""
        if self.settings.mesh is not None:
            remove_modifiers(self.settings.mesh)
        super().remove()


def remove_modifiers(obj):
    for name in (MODIFIER_DISPLACE, MODIFIER_SUBDIVISION):
        if obj.modifiers.get(name) is not None:
            obj.modifiers.remove(obj.modifiers[name])


def build(context, obj, model, stored_model_path, chosen, levels=0):
    """The 3D rig on `obj`: the synthesized map's image and texture, a Subdivision modifier (`levels` simple
    subdivisions, when > 0), the Displace modifier, and the empties at the feature vertices. No subdivision by
    default: maps baked from the mesh's own shape keys hold each face's offsets interpolated linearly, so
    subdividing adds no detail — simple subdivision shows the original faces as flat facets under smooth
    shading (seen on a 7 k-vertex scan), Catmull-Clark shrinks the neutral — and costs the Displace modifier
    its time on every frame. Levels are for maps that carry finer detail than the mesh. The scene has no rig
    (rig.build_mesh removes one first)."""
    scene = context.scene
    settings = scene.facesynth
    height, width, _ = model.shape
    collection, points_collection = rig_data.new_collections(scene)
    image = bpy.data.images.new("FaceSynth Map", width, height, alpha=True, float_buffer=True)
    image.colorspace_settings.name = "Non-Color"
    texture = bpy.data.textures.get("FaceSynth Map") or bpy.data.textures.new("FaceSynth Map", "IMAGE")
    texture.image = image
    texture.extension = "EXTEND"
    texture.use_mipmap = False
    texture.filter_type = "BOX"
    texture.filter_size = 0.1
    texture.use_clamp = False  # the map holds signed offsets: a clamped texture drops the inward half
    remove_modifiers(obj)
    if levels:
        subdivision = obj.modifiers.new(MODIFIER_SUBDIVISION, "SUBSURF")
        subdivision.subdivision_type = "SIMPLE"  # keeps the neutral's shape: the map carries every offset
        subdivision.levels = subdivision.render_levels = levels
    displace = obj.modifiers.new(MODIFIER_DISPLACE, "DISPLACE")
    displace.texture = texture
    displace.texture_coords = "UV"
    displace.uv_layer = obj.data.uv_layers.active.name
    displace.direction = "RGB_TO_XYZ"
    displace.space = "LOCAL"
    displace.mid_level = 0.0
    displace.strength = 1.0

    neutral = model.prototype_positions[model.prototype_names.index(model.neutral)]
    size = 0.01 * max(obj.dimensions) / max(max(obj.scale), 1e-9)
    for index, vertex in enumerate(chosen):
        empty = rig_data.new_empty(f"FP.{index:02d}.v{vertex}", index, obj, size, points_collection)
        empty[VERTEX_PROPERTY] = int(vertex)
        empty.matrix_parent_inverse = Matrix.Identity(4)
        empty.location = neutral[index]

    rig_data.record(settings, model, MeshRig.kind, stored_model_path, len(chosen), collection=collection, points=points_collection,
               plane=None, mesh=obj, image=image, regions_image=None, camera=None)


def bake_shape_key(context, name):
    """The displaced mesh at the current frame as a new shape key (the Subdivision modifier off while it is
    read, so the key has the mesh's own vertices), for users who go on sculpting."""
    settings = context.scene.facesynth
    obj = settings.mesh
    subdivision = obj.modifiers.get(MODIFIER_SUBDIVISION)
    shown = subdivision.show_viewport if subdivision else None
    if subdivision:
        subdivision.show_viewport = False
    try:
        depsgraph = context.evaluated_depsgraph_get()
        depsgraph.update()
        evaluated = obj.evaluated_get(depsgraph).to_mesh()
        co = np.empty(len(evaluated.vertices) * 3, np.float32)
        evaluated.vertices.foreach_get("co", co)
        obj.evaluated_get(depsgraph).to_mesh_clear()
    finally:
        if subdivision:
            subdivision.show_viewport = shown
    if len(co) != 3 * len(obj.data.vertices):
        raise RuntimeError(f"'{obj.name}': its modifiers change the vertex count; cannot bake a shape key")
    if obj.data.shape_keys is None:
        obj.shape_key_add(name="Basis", from_mix=False)
    key = obj.shape_key_add(name=name, from_mix=False)
    key.data.foreach_set("co", co)
    return key
