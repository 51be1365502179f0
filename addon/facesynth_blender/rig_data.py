"""The rig's records in Blender's data that both kinds (photo_rig, mesh_rig) share: its collections, one
empty per feature point carrying its point index, and the scene settings that point at them. No kind logic."""
import bpy
import numpy as np
from mathutils import Matrix

COLLECTION = "FaceSynth"
POINT_PROPERTY = "facesynth_point"  # an empty's point index


def has_rig(scene):
    return scene.facesynth.point_count > 0


def point_empties(settings):
    """The rig's empties in point order (None where one is missing)."""
    found = [None] * settings.point_count
    if settings.points is not None:
        for obj in settings.points.objects:
            index = obj.get(POINT_PROPERTY)
            if isinstance(index, int) and 0 <= index < settings.point_count:
                found[index] = obj
    return found


def missing_empties(scene):
    """A message naming the feature point empties that were deleted, or None."""
    settings = scene.facesynth
    missing = [i for i, obj in enumerate(point_empties(settings))
               if obj is None or scene.objects.get(obj.name) != obj]
    if not missing:
        return None
    shown = ", ".join(str(i) for i in missing[:6]) + (" ..." if len(missing) > 6 else "")
    return f"{len(missing)} feature point empties are missing (points {shown}): undo, or press Set up again"


def new_collections(scene):
    """The rig's collection in the scene, and the points' collection inside it."""
    collection = bpy.data.collections.new(COLLECTION)
    scene.collection.children.link(collection)
    points = bpy.data.collections.new("FaceSynth Points")
    collection.children.link(points)
    return collection, points


def new_empty(name, index, parent, size, collection):
    """A feature point's empty: a sphere drawn in front, carrying its point index, parented."""
    empty = bpy.data.objects.new(name, None)
    empty.empty_display_type = "SPHERE"
    empty.empty_display_size = size
    empty.show_in_front = True
    empty[POINT_PROPERTY] = index
    empty.parent = parent
    collection.objects.link(empty)
    return empty


def empty_positions(settings, frame_object, depsgraph=None):
    """The empties' positions in `frame_object`'s local frame, (N, 3). With a depsgraph, its evaluated
    objects (during a render the animated positions live there, not on the original objects)."""
    def evaluated(obj):
        return obj.evaluated_get(depsgraph) if depsgraph is not None else obj

    to_local = evaluated(frame_object).matrix_world.inverted()
    return np.array([tuple(to_local @ evaluated(obj).matrix_world.translation) for obj in point_empties(settings)],
                    dtype=np.float64).reshape(-1, 3)


def place_empties(settings, local_positions, keyframe_frame=None):
    """Moves the empties to (N, 3) positions in their parent's frame; keyframes them when asked."""
    for obj, position in zip(point_empties(settings), local_positions):
        obj.matrix_parent_inverse = Matrix.Identity(4)
        obj.location = tuple(position)
        if keyframe_frame is not None:
            obj.keyframe_insert("location", frame=keyframe_frame)


def record(settings, model, kind, stored_model_path, point_count, **objects):
    """Points the scene's settings at a new rig (`objects`: collection, points, plane, mesh, image, ...) and
    its model: size, poses, neutral and the detail defaults of the model's kind."""
    settings.rig_kind = kind
    for name, value in objects.items():
        setattr(settings, name, value)
    settings.model_path = stored_model_path
    height, width, _ = model.shape
    settings.width, settings.height = width, height
    settings.poses.clear()
    for name in model.prototype_names:
        settings.poses.add().name = name
    settings.neutral = model.neutral
    settings.neutral_reason = model.neutral_reason
    for name, value in model.recommended_options.items():
        setattr(settings, name, value)
    settings.point_count = point_count


class Rig:
    """What both kinds' rigs (photo_rig.PhotoRig, mesh_rig.MeshRig) share: their settings, the checks of the
    image and the empties, and removal. A kind adds its own objects' check (own_problem) and the rest, and says
    what it is for the code that differs by kind (the panel, the bake, the imports): ask the rig, not its kind."""
    kind = None
    synthesizes_offsets = False  # a vector map of mesh offsets (baked as float .exr, non-colour) or a photo
    shows_regions = False        # the regions overlay over the plane

    def performance_problem(self):
        """Why Import Performance cannot drive this rig (a poll message), or None."""
        return ("A performance drives a photo rig of dlib's 68 points, or a mesh rig whose expressions (shape keys) "
                "are ARKit shapes: jawOpen, eyeBlinkLeft, ...")

    def __init__(self, settings):
        self.settings = settings

    def own_problem(self, scene):
        return None

    def problem(self, scene):
        """Why the rig cannot synthesize (a message for the panel), or None."""
        if not has_rig(scene):
            return None
        text = self.own_problem(scene)
        if text:
            return text
        if self.settings.image is None:
            return "The synthesized image was deleted: press Set up again"
        return missing_empties(scene)

    def remove(self):
        remove_objects(self.settings)


def remove_objects(settings):
    """Deletes the rig's own objects (camera, plane, empties) and collections; a rigged mesh is not its own."""
    for obj in [settings.camera, settings.plane] + list(settings.points.objects if settings.points else []):
        if obj is not None:
            bpy.data.objects.remove(obj)
    for collection in (settings.points, settings.collection):
        if collection is not None:
            bpy.data.collections.remove(collection)
    settings.point_count = 0
