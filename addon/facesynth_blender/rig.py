"""The rig, whichever its kind: the photo rig (photo_rig: an image plane and empties over it) or the mesh rig
(mesh_rig: a displaced mesh and empties on it). `of(scene)` is the scene's rig as one object with the same
methods for both kinds (problem, read_points, set_points, rest_positions, bent_positions, deform, flatten,
refresh, image_user, remove); the functions below are the front the operators, the panel and scripts use."""
from . import mesh_rig, photo_rig
from .photo_rig import SAMPLE_FACES  # noqa: F401  (the bundled sample face set)
from .rig_data import has_rig, point_empties  # noqa: F401

KINDS = {"PHOTO": photo_rig.PhotoRig, "MESH": mesh_rig.MeshRig}


def of(scene):
    """The scene's rig as its kind's object (a scene without a rig gives a photo rig with nothing in it)."""
    settings = scene.facesynth if hasattr(scene, "facesynth") else scene
    return KINDS[settings.rig_kind](settings)


def problem(scene):
    """Why the scene's rig cannot synthesize (a message for the panel), or None."""
    return of(scene).problem(scene)


def read_points(scene, depsgraph=None):
    """The empties' positions as (N, 2) image coordinates (mesh rigs: (N, 3) in the mesh's frame). With a
    depsgraph, its evaluated objects (during a render the animated positions live there)."""
    return of(scene).read_points(depsgraph)


def set_points(settings, points, keyframe_frame=None):
    """Moves the empties to the points (as read_points gives them); keyframes them when asked."""
    return of(settings).set_points(points, keyframe_frame)


def remove(scene):
    """Deletes the scene's rig (before a new Set up replaces it); a mesh rig's mesh stays, without the rig's
    modifiers."""
    of(scene).remove()


def build_photo(context, model, stored_model_path, directory):
    """A photo rig for `model` in place of the scene's rig: photo_rig.build."""
    if has_rig(context.scene):
        remove(context.scene)
    return photo_rig.build(context, model, stored_model_path, directory)


def build_mesh(context, obj, model, stored_model_path, chosen, levels=0):
    """A mesh rig on `obj` in place of the scene's rig: mesh_rig.build."""
    if has_rig(context.scene):
        remove(context.scene)
    return mesh_rig.build(context, obj, model, stored_model_path, chosen, levels)
