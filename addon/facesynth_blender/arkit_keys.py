"""A performance on a mesh's ARKit shape keys (a Faceit or FaceBuilder head, any mesh whose keys carry ARKit's
names): one key per frame per matched shape key, filled with keyframe_points.add + foreach_set. The weights are
the native module's (arkit_take, read_arkit_take, resample_arkit_take) and the name matching too
(arkit_shape_index); this is the Blender side only."""
import bpy
import numpy as np

from . import native
from .performance import fill_linear_keys

ACTION_GROUP = "FaceSynth ARKit"


def matched_keys(obj):
    """(matched, unmatched): [(shape key name, ARKit index)] and the names of the other shape keys (the
    reference key left out), for a mesh object; ([], []) for anything else."""
    if obj is None or obj.type != "MESH" or obj.data.shape_keys is None:
        return [], []
    keys = obj.data.shape_keys
    matched, unmatched = [], []
    for block in keys.key_blocks:
        if block == keys.reference_key:
            continue
        index = native.core.arkit_shape_index(block.name)
        (matched if index >= 0 else unmatched).append((block.name, index) if index >= 0 else block.name)
    return matched, unmatched


def keyframe_shape_keys(obj, weights, frame_start):
    """Replaces the matched shape keys' value animation with one key per row of weights (F, 52) from
    frame_start. Returns matched_keys(obj): the keyed (name, index) pairs and the other keys' names."""
    matched, unmatched = matched_keys(obj)
    keys = obj.data.shape_keys
    animation = keys.animation_data or keys.animation_data_create()
    if animation.action is None:
        animation.action = bpy.data.actions.new(f"{obj.name} ARKit")
    action = animation.action
    frames = np.arange(frame_start, frame_start + len(weights), dtype=np.float32)
    for name, index in matched:
        path = keys.key_blocks[name].path_from_id("value")
        for curve in [c for c in action.fcurves if c.data_path == path]:
            action.fcurves.remove(curve)
        fill_linear_keys(action.fcurves.new(path, action_group=ACTION_GROUP), frames, weights[:, index])
    return matched, unmatched
