"""Import Performance on the sample rig, as an animator uses it: a real clip with sound (cap13_edit2.mp4 with a
tone, made here: Python's wave module writes the tone, Blender's FFmpeg output muxes it in) is tracked,
retargeted and keyframed; the scene takes the clip's frames, fps and sound and shows the actor beside the rig;
frame N shows `Model.animate`'s frame N; a farm's `-f N` renders it; an ARKit take at 60 fps imports into a
24 fps scene with the sound beside it; a 4800-frame TRACK.json imports in seconds; a bad file reports one error
and leaves the scene as it was."""
import os
import pathlib
import sys
import time

import wave

import bpy
import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from blend_support import (SAMPLE_FACES, blender, check, check_error, install_addon, read_png,  # noqa: E402
                           render_settings)

work = pathlib.Path(os.environ["FACESYNTH_TEST_DIR"])
predictor = os.environ.get("FACESYNTH_TEST_SHAPE_PREDICTOR")  # a Blender-only system: the host's dlib model
clip = SAMPLE_FACES[0].parent / "cap13_edit2.mp4"
FRAMES = 100


def clip_with_sound():
    """The clip's first FRAMES frames with a 330 Hz tone, encoded by Blender (no ffmpeg program needed)."""
    tone = work / "tone.wav"  # Debian 13's Blender has no Python `aud` to make one
    with wave.open(str(tone), "wb") as out:
        out.setnchannels(1), out.setsampwidth(2), out.setframerate(44100)
        t = np.arange(int(44100 * FRAMES / 25)) / 44100
        out.writeframes((8000 * np.sin(2 * np.pi * 330 * t)).astype("<i2").tobytes())
    scene = bpy.data.scenes.new("FaceSynth Test Clip")
    editor = scene.sequence_editor_create()
    editor.sequences.new_movie("clip", str(clip), 1, 1)
    editor.sequences.new_sound("tone", str(tone), 2, 1)
    scene.render.fps, scene.render.fps_base = 25, 1.0
    scene.frame_start, scene.frame_end = 1, FRAMES
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 400, 300, 100
    scene.render.image_settings.file_format = "FFMPEG"
    scene.render.ffmpeg.format, scene.render.ffmpeg.codec = "MPEG4", "H264"
    scene.render.ffmpeg.audio_codec, scene.render.ffmpeg.audio_mixrate = "AAC", 44100
    scene.render.filepath = str(work / "with_sound_")
    scene.render.use_file_extension = True
    bpy.ops.render.render(animation=True, scene=scene.name)
    bpy.data.scenes.remove(scene)
    found = sorted(work.glob("with_sound_*.mp4"))
    check(len(found) == 1, f"Blender did not write the test clip: {list(work.iterdir())}")
    return found[0]


addon = install_addon()
core = addon.native.core
if predictor:  # the add-on's preference for dlib's model, as a user on a Blender-only system sets it
    bpy.context.preferences.addons[addon.__name__].preferences.shape_predictor = predictor
video = clip_with_sound()
scene = bpy.context.scene
check(bpy.ops.facesynth.setup(use_sample=True) == {"FINISHED"}, "Set up failed")
settings = scene.facesynth
model = core.Model.load(bpy.path.abspath(settings.model_path))
empties = list(addon.rig.point_empties(settings))

# A bad file: one error, the scene as it was.
before = (scene.frame_start, scene.frame_end, scene.render.fps, [e.animation_data for e in empties].count(None))
(work / "notes.mp4").write_text("not a video")
try:
    result = bpy.ops.facesynth.import_performance(filepath=str(work / "notes.mp4"))
    check(False, f"a text file imported: {result}")
except RuntimeError as error:
    check("notes.mp4: not a video FFmpeg can read" in str(error), f"unclear error: {error}")
(work / "bad.json").write_text('{"video": "a.mp4", "fps": 25, "width": 400, "height": 300, "layout": "ibug68", '
                               '"frames": [{"frame": 0, "time": 0, "confidence": 1, "points": [[1, 2]]}]}')
try:
    bpy.ops.facesynth.import_performance(filepath=str(work / "bad.json"))
    check(False, "a track of one point imported")
except RuntimeError as error:
    check("bad.json: frame 0: has 1 points; the ibug68 layout has 68" in str(error), f"unclear error: {error}")
(work / "bad.csv").write_text("frame,x,y\n0,1,2\n")
check_error(lambda: bpy.ops.facesynth.import_performance(filepath=str(work / "bad.csv")),
            'bad.csv: row 1, column 1 ("frame"): not a Live Link Face column', "a CSV of other columns imported")
after = (scene.frame_start, scene.frame_end, scene.render.fps, [e.animation_data for e in empties].count(None))
check(before == after, f"a failed import changed the scene: {before} -> {after}")

# The clip with sound.
started = time.perf_counter()
check(bpy.ops.facesynth.import_performance(filepath=str(video), frame_start=1) == {"FINISHED"}, "import failed")
print(f"import of {video.name} ({FRAMES} frames: tracked, retargeted, keyframed): "
      f"{time.perf_counter() - started:.2f} s")
check((scene.frame_start, scene.frame_end, scene.render.fps, scene.render.fps_base) == (1, FRAMES, 25, 1.0),
      f"scene timing {scene.frame_start}..{scene.frame_end} at {scene.render.fps}/{scene.render.fps_base}")
for empty in empties:
    curves = [c for c in empty.animation_data.action.fcurves if c.data_path == "location"]
    check(sorted(c.array_index for c in curves) == [0, 1] and all(len(c.keyframe_points) == FRAMES for c in curves),
          f"{empty.name}: location keys {[(c.array_index, len(c.keyframe_points)) for c in curves]}")
strips = [s for s in scene.sequence_editor.sequences if s.type == "SOUND"]
check(len(strips) == 1 and strips[0].sound.samplerate == 44100 and strips[0].frame_start == 1,
      f"the clip's sound is not in the sequencer: {[(s.name, s.type) for s in scene.sequence_editor.sequences]}")
check(scene.sync_mode == "AUDIO_SYNC", "playback does not sync to the sound")
actor = [o for o in settings.collection.objects if o.name.startswith("FaceSynth Actor")]
check(len(actor) == 1 and actor[0].active_material.node_tree.nodes.active.image.source == "MOVIE",
      "the actor's video is not beside the rig")

# Frame 40 shows the retargeted points and Model.animate's frame 39 (the clip's frames count from 0).
track = core.track(video, shape_predictor=predictor)
rig_track = core.retarget(track, model.neutral_points, (model.shape[1], model.shape[0]))
scene.frame_set(40)
shown = addon.rig.read_points(scene)
check(np.abs(shown - rig_track["frames"][39]["points"]).max() < 1e-3, "frame 40's empties are not the clip's frame 39")
model.animate(rig_track, work / "animated", frames=(39, 39))
animated = core.read_image(work / "animated" / "frame_00039.png")
width, height = settings.image.size
pixels = np.empty(width * height * 4, np.float32)
settings.image.pixels.foreach_get(pixels)
linear = pixels.reshape(height, width, 4)[::-1, :, :3]
srgb = np.where(linear <= 0.0031308, 12.92 * linear, 1.055 * np.power(np.maximum(linear, 0), 1 / 2.4) - 0.055)
# The rig shows synthesis at its empties' points exactly; those are float32 (Blender's locations), 1e-5 px off
# the track's, which moves a few pixels where a cell's detail source is a near tie between prototypes.
own = np.abs(srgb - model.synthesize(shown)).max() * 255
difference = np.abs(srgb - animated).max(axis=-1) * 255
print(f"frame 40's texture vs synthesis at its empties: max {own:.3f}/255; vs animate's frame 39: mean "
      f"{difference.mean():.3f}/255, {100 * (difference > 1.01).mean():.2f} % of pixels over 1/255, max "
      f"{difference.max():.2f}/255 (the points differ by {np.abs(shown - rig_track['frames'][39]['points']).max():.1e} px)")
check(own <= 1.01, "the rig's frame is not synthesis at its points")
check(difference.mean() <= 0.5 and (difference > 1.01).mean() < 0.01, "the rig's frame is not animate's")

# A farm renders frame 40 from the saved file.
render_settings(scene, samples=4)
bpy.ops.wm.save_userpref()
bpy.ops.wm.save_as_mainfile(filepath=str(work / "performance.blend"))
blender(str(work / "performance.blend"), "-o", str(work / "farm_####"), "-f", "40")
rendered = read_png(work / "farm_0040.png")[..., :3]
face = model.regions() >= 0
mean = np.abs(rendered - animated)[face].mean() * 255
print(f"-f 40 render vs animate's frame 39 over the face: mean absolute {mean:.2f}/255")
check(mean <= 4, "the farm's frame 40 is not animate's frame")

# An ARKit take (Live Link Face's CSV) of the clip at 60 rows a second into a 24 fps scene, its sound beside it
# (take.wav, as Live Link Face leaves take.mov): sampled at 24 fps from the timecodes, the mouth moving as the
# video's own retargeting moves it.
take = core.arkit_take(track, fps=60)
core.write_arkit_take(work / "take.csv", take)
(work / "take.wav").write_bytes((work / "tone.wav").read_bytes())
scene.render.fps, scene.render.fps_base = 24, 1.0
started = time.perf_counter()
check(bpy.ops.facesynth.import_performance(filepath=str(work / "take.csv"), frame_start=1) == {"FINISHED"},
      "the take did not import")
print(f"import of take.csv ({len(take['time'])} rows at 60 fps): {time.perf_counter() - started:.2f} s")
rows = int(np.floor((take["time"][-1] - take["time"][0]) * 24 + 1e-9)) + 1
check((scene.render.fps, scene.frame_end) == (24, rows), f"take timing {scene.render.fps} fps, end {scene.frame_end}")
strips = [s for s in scene.sequence_editor.sequences if s.type == "SOUND"]
check(len(strips) == 1 and pathlib.Path(bpy.path.abspath(strips[0].sound.filepath)).name == "take.wav",
      "the take's sound is not in the sequencer")


def keyed_gap(frames):
    """The inner lips' gap (points 62 and 66) on the keyed empties, in the plane's units."""
    upper, lower = empties[62].animation_data.action.fcurves, empties[66].animation_data.action.fcurves
    at = lambda curves, axis, f: next(c for c in curves if c.array_index == axis).evaluate(f)  # noqa: E731
    return np.array([np.hypot(at(upper, 0, f) - at(lower, 0, f), at(upper, 1, f) - at(lower, 1, f)) for f in frames])


scene_frames = np.arange(1, rows + 1)
video_gap = np.array([np.linalg.norm(f["points"][62] - f["points"][66]) for f in rig_track["frames"]])
video_gap = np.interp((scene_frames - 1) / 24, [f["time"] for f in rig_track["frames"]], video_gap)
r = np.corrcoef(keyed_gap(scene_frames), video_gap)[0, 1]
print(f"the take's mouth opening on the rig vs the video's retargeting: r = {r:.3f} over {rows} frames at 24 fps")
check(r > 0.95, "the take does not move the rig's mouth as the video does")
# Kept in the scene: the mouth's gain at 0, the head still, and the take imported again holds the rig's mouth at
# its neutral.
stored = scene.facesynth.performance
check(pathlib.Path(stored.source).name == "take.csv" and stored.target is None, "the import is not kept in the scene")
stored.gain_mouth, stored.head_motion = 0.0, False
check(bpy.ops.facesynth.import_performance(filepath=stored.source) == {"FINISHED"}, "import again")
gaps = keyed_gap(scene_frames[::10])
check(np.ptp(gaps) < 1e-5 * gaps.mean(), f"the mouth moved with its gain at 0: {gaps.min()}..{gaps.max()}")
stored.gain_mouth, stored.head_motion = 1.0, True

# 4800 frames from a TRACK.json: the clip's track repeated, written by the module.
long = dict(track, frames=[dict(f, frame=i, time=i / 25) for i, f in
                           enumerate((track["frames"] * (4800 // len(track["frames"]) + 1))[:4800])])
core.write_track(work / "long.json", long)
started = time.perf_counter()
check(bpy.ops.facesynth.import_performance(filepath=str(work / "long.json")) == {"FINISHED"}, "long import")
seconds = time.perf_counter() - started
keys = sum(len(c.keyframe_points) for e in empties for c in e.animation_data.action.fcurves)
print(f"import of a 4800-frame TRACK.json: {seconds:.2f} s ({keys} keys)")
check(keys == 4800 * 2 * len(empties) and scene.frame_end == 4800, "the long track's keys or range")
print("Import Performance: tracked, keyed, timed, with sound and the actor beside; frames are animate's")
