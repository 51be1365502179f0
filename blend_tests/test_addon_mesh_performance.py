"""An ARKit take drives the mesh rig (issue 35): the procedural mesh of scripts/procedural_mesh.py with its
expressions as ARKit-named shape keys (as Faceit or FaceBuilder name them), Set Up from Mesh, then Import
Performance from a Live Link Face CSV. Every frame's feature vertices must be the neutral's plus each shape's
weight times its key's offset at them, the map each frame shows the module's synthesis there, the sound beside
the take in the sequencer; a rig of no ARKit shape says why it takes no performance."""
import os
import pathlib
import sys
import wave

import bpy
import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
sys.path.insert(0, str(pathlib.Path(__file__).parent.parent / "scripts"))
from blend_support import check, empty_scene, install_addon, native_module  # noqa: E402
from procedural_mesh import EXPRESSIONS, grid_mesh, offsets  # noqa: E402

work = pathlib.Path(os.environ["FACESYNTH_TEST_DIR"])
addon = install_addon()
empty_scene()
core = native_module()
scene = bpy.context.scene
settings = scene.facesynth
scene.render.fps, scene.render.fps_base = 24, 1.0


def rigged_mesh(name, keys):
    """The procedural mesh with shape keys `keys` (key name -> procedural expression), rigged at 128²."""
    obj, s, t = grid_mesh(name, quads=32)
    obj.shape_key_add(name="Basis", from_mix=False)
    base = np.array([v.co[:] for v in obj.data.vertices])
    for key_name, expression in keys.items():
        key = obj.shape_key_add(name=key_name, from_mix=False)
        key.data.foreach_set("co", (base + offsets(EXPRESSIONS[expression], s, t)).astype(np.float32).ravel())
    for other in scene.objects:
        other.select_set(False)
    obj.select_set(True)
    bpy.context.view_layer.objects.active = obj
    check(bpy.ops.facesynth.setup_mesh(resolution=128) == {"FINISHED"}, f"setup_mesh of {name} failed")
    return obj


# A rig whose expressions are not ARKit shapes: no performance, and the reason.
rigged_mesh("Plain", {name: name for name in EXPRESSIONS})
check(not bpy.ops.facesynth.import_performance.poll(), "a mesh rig of no ARKit shape offers Import Performance")
problem = addon.rig.of(scene).performance_problem()
check(problem is not None and "ARKit shapes" in problem, f"no reason given for the plain rig: {problem}")

# The ARKit rig: jawOpen and eyeBlinkLeft (in _L spelling) are shapes; smirk is not and takes no part.
face = rigged_mesh("Face", {"jawOpen": "left_strong", "eyeBlink_L": "right_strong", "smirk": "right_weak"})
check(bpy.ops.facesynth.import_performance.poll(), "the ARKit mesh rig does not offer Import Performance")

# A 60 fps take of 2 s: the jaw opens and closes, the eye blinks twice, smirk-like shapes the rig lacks move too.
rows = 121
time = np.arange(rows) / 60.0
weights = np.zeros((rows, 52))
weights[:, core.arkit_shape_index("jawOpen")] = np.sin(np.pi * time / 2.0) ** 2
weights[:, core.arkit_shape_index("eyeBlinkLeft")] = np.sin(2 * np.pi * time) ** 2
weights[:, core.arkit_shape_index("mouthSmileLeft")] = 0.7  # no such key: nothing moves for it
head = np.zeros((rows, 3))
head[:, 0] = 0.3 * np.sin(np.pi * time)  # a mesh rig has no head to turn
take_path = work / "take.csv"
core.write_arkit_take(take_path, dict(timecode_rate=60, has_head=True, time=time, weights=weights, head=head,
                                      eyes=np.zeros((rows, 6))))
with wave.open(str(work / "take.wav"), "wb") as sound:  # Live Link Face's sound beside the take
    sound.setnchannels(1), sound.setsampwidth(2), sound.setframerate(8000)
    sound.writeframes((3000 * np.sin(2 * np.pi * 440 * np.arange(16000) / 8000)).astype(np.int16).tobytes())

check(bpy.ops.facesynth.import_performance(filepath=str(take_path), frame_start=1) == {"FINISHED"},
      "Import Performance of a take onto the mesh rig failed")
check((scene.frame_start, scene.frame_end) == (1, 49), f"frames {scene.frame_start}-{scene.frame_end}, not 1-49")
strips = [s for s in scene.sequence_editor.sequences if s.name.startswith("FaceSynth Sound")]
check(len(strips) == 1 and pathlib.Path(strips[0].sound.filepath).name == "take.wav", "no sound from take.wav")

# Independently of the module's take_positions: the model's prototypes' feature vertices, blended by the take
# sampled at 24 fps (linear interpolation of the 60 fps rows).
model = core.Model.load(bpy.path.abspath(settings.model_path))
names, prototype = model.prototype_names, model.prototype_positions
neutral = prototype[names.index(model.neutral)]
empties = sorted(settings.points.objects, key=lambda o: o["facesynth_point"])
worst = 0.0
for frame in (1, 13, 25, 37, 49):
    seconds = (frame - 1) / 24.0
    jaw = np.interp(seconds, time, weights[:, core.arkit_shape_index("jawOpen")])
    blink = np.interp(seconds, time, weights[:, core.arkit_shape_index("eyeBlinkLeft")])
    expected = (neutral + jaw * (prototype[names.index("jawOpen")] - neutral)
                + blink * (prototype[names.index("eyeBlink_L")] - neutral))
    scene.frame_set(frame)
    placed = np.array([tuple(e.matrix_local.translation) for e in empties])
    worst = max(worst, np.abs(placed - expected).max())
print(f"feature vertices: largest error {worst:.2e} over 5 frames")
check(worst < 1e-5, f"the empties are {worst} from the take's blend of the ARKit keys")

# What the rig shows: the module's synthesis at the empties, frame by frame (a bake reads the rig's own frames).
check(bpy.ops.facesynth.bake(filepath=str(work / "map_####.exr"), frame_start=25, frame_end=25) == {"FINISHED"},
      "bake failed")
scene.frame_set(25)
expected_map = model.synthesize(np.array([tuple(e.matrix_local.translation) for e in empties]))
baked = core.read_image(str(work / "map_0025.exr"))
check(np.abs(baked - expected_map).max() < 1e-6, f"frame 25's map differs by {np.abs(baked - expected_map).max()}")
check(np.abs(expected_map).max() > 1e-3, "frame 25 shows no expression")

# Strength 0 holds the neutral on every frame.
check(bpy.ops.facesynth.import_performance(filepath=str(take_path), frame_start=1, strength=0.0) == {"FINISHED"},
      "Import Performance at strength 0 failed")
scene.frame_set(25)
held = np.array([tuple(e.matrix_local.translation) for e in empties])
check(np.abs(held - neutral).max() < 1e-6, "strength 0 moved the feature vertices")
print("mesh rig performance: OK")
