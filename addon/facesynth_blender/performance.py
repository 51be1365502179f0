"""A recorded performance on the photo rig (Import Performance): the retargeted points keyframed on the
empties, the scene's frame range and frame rate set to the clip's, its sound in the sequencer, and the
actor's video on a plane beside the rig for judging. Tracking and retargeting are the native module's
(track, read_track, retarget; read_arkit_take, resample_arkit_take, retarget_take for an ARKit take);
this is the Blender side only."""
import pathlib

import bpy
import numpy as np

from . import rig_data
from .rig_maths import image_to_local, plane_size

REFERENCE_NAME = "FaceSynth Actor"
SOUND_NAME = "FaceSynth Sound"
LINEAR = 1  # the keyframe interpolation enum's value for LINEAR, as foreach_set takes it


def held_points(track):
    """Each frame's points, (F, N, 2): a lost frame holds the last tracked one (the first tracked one before
    any), as `facesynth animate` does. RuntimeError when no frame is tracked."""
    frames = track["frames"]
    tracked = [frame["points"] for frame in frames if frame["points"] is not None]
    if not tracked:
        raise RuntimeError(f"{track['video']}: no frame of the track has points")
    held, result = tracked[0], []
    for frame in frames:
        if frame["points"] is not None:
            held = frame["points"]
        result.append(held)
    return np.asarray(result, dtype=np.float64)


def keyframe_empties(settings, points, frame_start):
    """Replaces the empties' location animation with one key per frame from `frame_start`: points (F, N, 2)
    in image coordinates. Filled with keyframe_points.add + foreach_set (a 4800-frame clip is a million keys)."""
    local = image_to_local(points.reshape(-1, 2), settings.width, settings.height).reshape(points.shape)
    keyframe_local_positions(settings, local, frame_start)  # the empties stay on the plane: z is not animated


def keyframe_local_positions(settings, local, frame_start):
    """Replaces the empties' location animation with one linear key per frame from `frame_start`: local (F, N,
    D), positions in the empties' parent's frame, D = 2 (x, y: the photo rig's plane) or 3 (the mesh rig)."""
    frames = np.arange(frame_start, frame_start + len(local), dtype=np.float32)
    for index, empty in enumerate(rig_data.point_empties(settings)):
        empty.matrix_parent_inverse.identity()
        animation = empty.animation_data or empty.animation_data_create()
        if animation.action is None:
            animation.action = bpy.data.actions.new(f"{empty.name} Performance")
        action = animation.action
        for curve in [c for c in action.fcurves if c.data_path == "location"]:
            action.fcurves.remove(curve)
        for axis in range(local.shape[2]):
            fill_linear_keys(action.fcurves.new("location", index=axis, action_group="Performance"), frames,
                             local[:, index, axis])


def fill_linear_keys(curve, frames, values):
    """One linear key per frame on an empty F-curve: frames (F,) float32, values (F,), with
    keyframe_points.add + foreach_set (a million keys in well under a second)."""
    curve.keyframe_points.add(len(frames))
    co = np.empty(2 * len(frames), dtype=np.float32)
    co[0::2], co[1::2] = frames, values
    curve.keyframe_points.foreach_set("co", co)
    curve.keyframe_points.foreach_set("interpolation", np.full(len(frames), LINEAR, dtype=np.int32))
    curve.update()


def set_timing(scene, fps, frame_start, frame_count):
    """The scene plays the clip's frames at its rate: 25 -> 25/1, 29.97 -> 30/1.001."""
    rounded = max(1, round(fps))
    scene.render.fps = rounded
    scene.render.fps_base = rounded / fps
    scene.frame_start = frame_start
    scene.frame_end = frame_start + frame_count - 1
    scene.frame_current = frame_start


def add_sound(scene, video, frame_start):
    """The video's sound as a strip in the sequencer from `frame_start`, playback synced to it (lip sync is
    judged by ear); False when the file has no sound (Blender then loads a silent one-frame strip)."""
    editor = scene.sequence_editor or scene.sequence_editor_create()
    strips = editor.sequences
    for strip in [s for s in strips if s.name.startswith(SOUND_NAME)]:
        strips.remove(strip)
    strip = strips.new_sound(SOUND_NAME, str(video), 1, frame_start)
    if strip.sound.samplerate == 0:
        sound = strip.sound
        strips.remove(strip)
        bpy.data.sounds.remove(sound)
        return False
    scene.sync_mode = "AUDIO_SYNC"
    return True


def add_reference_plane(settings, video, width, height, frame_start, frame_count):
    """The actor's video on a plane left of the rig's, parented to it, playing in step with the scene; outside
    the rig camera's view, so renders do not show it. Replaces an earlier one."""
    collection = settings.collection
    for obj in [o for o in collection.objects if o.name.startswith(REFERENCE_NAME)]:
        bpy.data.objects.remove(obj)
    rig_w, rig_h = plane_size(settings.width, settings.height)
    plane_h = rig_h
    plane_w = plane_h * width / height
    mesh = bpy.data.meshes.new(REFERENCE_NAME)
    half_w, half_h = plane_w / 2, plane_h / 2
    mesh.from_pydata([(-half_w, -half_h, 0), (half_w, -half_h, 0), (half_w, half_h, 0), (-half_w, half_h, 0)], [],
                     [(0, 1, 2, 3)])
    mesh.uv_layers.new().data.foreach_set("uv", [0, 0, 1, 0, 1, 1, 0, 1])
    image = bpy.data.images.load(str(video), check_existing=True)
    image.source = "MOVIE"
    material = bpy.data.materials.new(REFERENCE_NAME)
    material.use_nodes = True
    nodes, links = material.node_tree.nodes, material.node_tree.links
    nodes.clear()
    texture = nodes.new("ShaderNodeTexImage")
    texture.image = image
    texture.image_user.frame_duration = frame_count
    texture.image_user.frame_start = frame_start
    texture.image_user.use_auto_refresh = True
    emission = nodes.new("ShaderNodeEmission")
    output = nodes.new("ShaderNodeOutputMaterial")
    links.new(texture.outputs["Color"], emission.inputs["Color"])
    links.new(emission.outputs[0], output.inputs["Surface"])
    nodes.active = texture
    mesh.materials.append(material)
    plane = bpy.data.objects.new(REFERENCE_NAME, mesh)
    plane.parent = settings.plane
    plane.location = (-(rig_w / 2 + 0.05 * rig_h + half_w), 0.0, 0.0)
    collection.objects.link(plane)
    return plane


# Where Live Link Face (and Faceit's importer after it) finds a take's sound: a file of the same stem beside it.
TAKE_SOUND_SUFFIXES = (".mov", ".mp4", ".wav")


def take_sound(take_path):
    """The sound file beside an ARKit take (TAKE.csv -> TAKE.mov, TAKE.mp4 or TAKE.wav, any case), or None."""
    take_path = pathlib.Path(take_path)
    beside = {p.suffix.lower(): p for p in take_path.parent.glob(take_path.stem + ".*")
              if p.stem == take_path.stem and p.is_file()}
    return next((beside[suffix] for suffix in TAKE_SOUND_SUFFIXES if suffix in beside), None)


def scene_fps(scene):
    return scene.render.fps / scene.render.fps_base


def import_track(context, rig_track, actor_size, source, frame_start, add_sound_strip, show_video):
    """Keyframes the rig from `rig_track` (in the rig's image: facesynth.retarget), sets the scene's timing,
    and, for a video `source` (of actor_size (width, height)), adds its sound and the reference plane when
    asked; for an ARKit take (.csv), the sound of the file beside it (take_sound). Returns a summary for the
    operator's report."""
    scene = context.scene
    settings = scene.facesynth
    points = held_points(rig_track)
    keyframe_empties(settings, points, frame_start)
    set_timing(scene, rig_track["fps"], frame_start, len(points))
    words = [f"{len(points)} frames from {rig_track['video']}"]
    lost = sum(frame["points"] is None for frame in rig_track["frames"])
    if lost:
        words.append(f"{lost} lost (held)")
    source = pathlib.Path(source)
    words += sound_words(scene, source, frame_start, add_sound_strip)
    if source.suffix.lower() not in (".csv", ".json") and show_video:
        add_reference_plane(settings, source, *actor_size, frame_start, len(points))
    return ", ".join(words) + f" at {rig_track['fps']:g} fps"


def sound_words(scene, source, frame_start, add_sound_strip):
    """The sound of a performance `source` in the sequencer when asked: a video's own, an ARKit take's from the
    file beside it (take_sound), none for a TRACK.json. Returns what it did, for the operator's report."""
    source = pathlib.Path(source)
    if not add_sound_strip or source.suffix.lower() == ".json":
        return []
    sound = take_sound(source) if source.suffix.lower() == ".csv" else source
    if sound is None:
        return ["no sound beside the take"]
    if add_sound(scene, sound, frame_start):
        return [f"sound from {sound.name}"]
    return [f"no sound in {sound.name}"]


def import_mesh_positions(context, positions, fps, source, frame_start, add_sound_strip):
    """Keyframes the mesh rig's empties from `positions` (F, N, 3 in the mesh's frame: Model.take_positions),
    one frame per row at `fps`, with the sound of `source` when asked. Returns a summary for the report."""
    scene = context.scene
    keyframe_local_positions(scene.facesynth, positions, frame_start)
    set_timing(scene, fps, frame_start, len(positions))
    words = [f"{len(positions)} frames from {pathlib.Path(source).name} onto the mesh rig"]
    words += sound_words(scene, source, frame_start, add_sound_strip)
    return ", ".join(words) + f" at {fps:g} fps"
