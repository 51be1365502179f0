"""Import Performance onto Shape Keys, as a Faceit or FaceBuilder user uses it: a mesh whose shape keys carry
ARKit's names (in camelCase, PascalCase and _L/_R spellings, with one key of another name) is keyed from an ARKit
take at 60 fps in a 24 fps scene (the values the module resamples, its sound beside it), then from a real clip
(cap13_edit2.mp4, tracked and solved: jawOpen follows the actor's lips); a 4800-frame take imports in seconds; a
bad take reports one error and changes nothing."""
import os
import pathlib
import sys
import time
import wave

import bpy
import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from blend_support import SAMPLE_FACES, check, check_error, install_addon  # noqa: E402

work = pathlib.Path(os.environ["FACESYNTH_TEST_DIR"])
predictor = os.environ.get("FACESYNTH_TEST_SHAPE_PREDICTOR")
clip = SAMPLE_FACES[0].parent / "cap13_edit2.mp4"

addon = install_addon()
core = addon.native.core
if predictor:
    bpy.context.preferences.addons[addon.__name__].preferences.shape_predictor = predictor
scene = bpy.context.scene
scene.render.fps, scene.render.fps_base = 24, 1.0

# A head with ARKit-named keys, spelled three ways, and one key of its own.
bpy.ops.mesh.primitive_uv_sphere_add()
head = bpy.context.active_object
head.shape_key_add(name="Basis")
names = core.arkit_basis()["names"]
spellings = [n if k % 3 == 0 else n[0].upper() + n[1:] if k % 3 == 1 else
             n.replace("Left", "_L").replace("Right", "_R") for k, n in enumerate(names)]
for name in spellings + ["MyCustomSmirk"]:
    head.shape_key_add(name=name)
check(bpy.ops.facesynth.import_arkit_performance.poll(), "the operator is not offered on an ARKit head")

# A bad take: one error, nothing keyed.
(work / "bad.csv").write_text("Timecode,JawOpen\n00:00:00:02.000,0.5\n00:00:00:01.000,0.5\n")
check_error(lambda: bpy.ops.facesynth.import_arkit_performance(filepath=str(work / "bad.csv")),
            "bad.csv: row 3, column 1 (Timecode): 00:00:00:01.000 is not after", "a take going backwards imported")
check(head.data.shape_keys.animation_data is None, "a failed import keyed the shape keys")

# The clip's take at 60 rows a second, written by the module, a tone beside it.
track = core.track(clip, shape_predictor=predictor)
take = core.arkit_take(track, fps=60)
core.write_arkit_take(work / "take.csv", take)
with wave.open(str(work / "take.wav"), "wb") as out:
    out.setnchannels(1), out.setsampwidth(2), out.setframerate(44100)
    out.writeframes((8000 * np.sin(np.arange(44100 * 2) * 0.05)).astype("<i2").tobytes())
check(bpy.ops.facesynth.import_arkit_performance(filepath=str(work / "take.csv"), frame_start=1) == {"FINISHED"},
      "the take did not import")
expected = core.resample_arkit_take(core.read_arkit_take(work / "take.csv"), 24)["weights"]
action = head.data.shape_keys.animation_data.action
curves = {c.data_path: c for c in action.fcurves}
check(len(curves) == 52, f"{len(curves)} shape keys keyed, not 52")
check(not any("MyCustomSmirk" in path for path in curves), "a key of another name was keyed")
for k, name in enumerate(spellings):
    curve = curves[f'key_blocks["{name}"].value']
    values = np.empty(2 * len(curve.keyframe_points), np.float32)
    curve.keyframe_points.foreach_get("co", values)
    check(len(curve.keyframe_points) == len(expected) and np.abs(values[1::2] - expected[:, k]).max() < 1e-6,
          f"{name}: keys are not the take's values at 24 fps")
check((scene.render.fps, scene.frame_start, scene.frame_end) == (24, 1, len(expected)),
      f"scene timing {scene.render.fps} fps, {scene.frame_start}..{scene.frame_end}")
strips = [s for s in scene.sequence_editor.sequences if s.type == "SOUND"]
check(len(strips) == 1 and pathlib.Path(strips[0].sound.filepath).name == "take.wav", "no sound from take.wav")
scene.frame_set(200)
check(abs(head.data.shape_keys.key_blocks[spellings[17]].value - expected[199, 17]) < 1e-6,
      "the key's value at frame 200 is not the take's")

# The controls are kept in the scene: the jaw's gain at 0 and the take imported again keys jawOpen at 0, the
# brows' at 2 doubles them (within [0, 1]).
stored = scene.facesynth.performance
check(pathlib.Path(stored.source).name == "take.csv" and stored.target == head and stored.gain_jaw == 1.0,
      "the import's controls are not kept in the scene")
stored.gain_jaw, stored.gain_brows = 0.0, 2.0
check(bpy.ops.facesynth.import_arkit_performance(filepath=stored.source) == {"FINISHED"}, "import again")
curves = {c.data_path: c for c in head.data.shape_keys.animation_data.action.fcurves}
for k, name in enumerate(spellings):
    values = np.empty(2 * len(expected), np.float32)
    curves[f'key_blocks["{name}"].value'].keyframe_points.foreach_get("co", values)
    gain = 0.0 if names[k].startswith("jaw") else 2.0 if names[k].startswith("brow") else 1.0
    check(np.abs(values[1::2] - np.minimum(expected[:, k] * gain, 1.0)).max() < 1e-6, f"{name}: gain {gain} not applied")
stored.gain_jaw, stored.gain_brows = 1.0, 1.0

# Straight from the video: tracked and solved in the operator; jawOpen follows the lips' gap.
check(bpy.ops.facesynth.import_arkit_performance(filepath=str(clip), frame_start=1) == {"FINISHED"},
      "the video did not import")
curves = {c.data_path: c for c in head.data.shape_keys.animation_data.action.fcurves}
jaw = curves[f'key_blocks["{spellings[names.index("jawOpen")]}"].value']
values = np.empty(2 * len(jaw.keyframe_points), np.float32)
jaw.keyframe_points.foreach_get("co", values)
points = np.array([f["points"] for f in track["frames"]])
gap = np.linalg.norm(points[:, 62] - points[:, 66], axis=1)
gap = np.interp(np.arange(len(values) // 2) / 24, [f["time"] for f in track["frames"]], gap)
r = np.corrcoef(values[1::2], gap)[0, 1]
print(f"from the video: {len(values) // 2} frames at 24 fps; jawOpen vs the lips' gap r = {r:.3f}")
check(r > 0.8, "jawOpen does not follow the actor's mouth")

# Minutes of performance: a 4800-row take (the clip's take repeated) imports in seconds.
long = dict(take, time=np.arange(4800) / 24.0, weights=np.resize(take["weights"], (4800, 52)),
            head=np.resize(take["head"], (4800, 3)), eyes=np.zeros((4800, 6)), timecode_rate=24)
core.write_arkit_take(work / "long.csv", long)
started = time.perf_counter()
check(bpy.ops.facesynth.import_arkit_performance(filepath=str(work / "long.csv")) == {"FINISHED"}, "long take")
seconds = time.perf_counter() - started
keys = sum(len(c.keyframe_points) for c in head.data.shape_keys.animation_data.action.fcurves)
print(f"import of a 4800-row take onto 52 shape keys: {seconds:.2f} s ({keys} keys)")
check(keys == 4800 * 52 and scene.frame_end == 4800, "the long take's keys or range")
print("Import Performance onto Shape Keys: matched, keyed at the scene's rate, with sound; from a take and a video")
