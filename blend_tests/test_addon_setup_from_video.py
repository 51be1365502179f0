"""Set up from Video, as an animator with a selfie clip uses it (the zip alone, no CLI): prototype stills are
picked out of cap13_edit2.mp4 into the temporary folder while the file is unsaved and set up as the rig; saving
the .blend moves them beside it; the clip's own performance then imports in one more click (the Performance
panel's source); a second Set up from the same clip reuses the stills; a text file named .mp4 reports one
error and changes nothing."""
import os
import pathlib
import sys
import tempfile

import bpy

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from blend_support import SAMPLE_FACES, check, check_error, install_addon  # noqa: E402

work = pathlib.Path(os.environ["FACESYNTH_TEST_DIR"])
predictor = os.environ.get("FACESYNTH_TEST_SHAPE_PREDICTOR")
clip = SAMPLE_FACES[0].parent / "cap13_edit2.mp4"
addon = install_addon()
if predictor:
    bpy.context.preferences.addons[addon.__name__].preferences.shape_predictor = predictor
scene = bpy.context.scene
settings = scene.facesynth

(work / "notes.mp4").write_text("not a video")
check_error(lambda: bpy.ops.facesynth.setup_from_video(filepath=str(work / "notes.mp4"), count=5),
            "notes.mp4: not a video FFmpeg can read", "a text file set up")
check(not addon.rig.has_rig(scene), "a failed Set up from Video left a rig")

check(bpy.ops.facesynth.setup_from_video(filepath=str(clip), count=5, grid=32) == {"FINISHED"}, "Set up failed")
folder = pathlib.Path(settings.directory)
check(folder.parent == pathlib.Path(tempfile.gettempdir()) / "facesynth_prototypes" and
      (folder / "prototypes.json").is_file(), f"the stills are not in the temporary folder: {folder}")
stills = sorted(folder.glob("frame_*.png"))
check(len(stills) == 5 and len(list(folder.glob("frame_*.pts"))) == 5, f"{len(stills)} stills picked, not 5")
model = addon.native.core.Model.load(bpy.path.abspath(settings.model_path))
check(len(model.prototype_names) == 5 and settings.neutral == model.neutral, "the rig is not the picked stills'")
check(settings.neutral_reason == model.neutral_reason and settings.neutral_reason.startswith(model.neutral + ": "),
      f"the neutral's reason: {settings.neutral_reason!r}")
print(f"picked {[p.stem for p in stills]}, neutral {model.neutral}")

bpy.ops.wm.save_as_mainfile(filepath=str(work / "from_video.blend"))
check(settings.directory.startswith("//facesynth_prototypes/") and
      (pathlib.Path(bpy.path.abspath(settings.directory)) / "prototypes.json").is_file(),
      f"saving did not move the stills beside the .blend: {settings.directory}")
check(settings.model_path.startswith("//facesynth_cache/"), f"the model is not beside the .blend: {settings.model_path}")

stored = settings.performance
check(pathlib.Path(stored.source) == clip, f"the clip is not ready to import: {stored.source!r}")
check(bpy.ops.facesynth.import_performance(filepath=stored.source, add_sound=False, show_video=False) == {"FINISHED"},
      "the clip's performance did not import")
empties = addon.rig.point_empties(settings)
check(all(len(e.animation_data.action.fcurves[0].keyframe_points) == 765 for e in empties),
      "the clip's 765 frames are not keyed")

# Set up again from the same clip: the stills (now beside the .blend) are reused.
before = {p.name: p.stat().st_mtime_ns for p in pathlib.Path(bpy.path.abspath(settings.directory)).iterdir()}
check(bpy.ops.facesynth.setup_from_video(filepath=str(clip), count=5, grid=32) == {"FINISHED"}, "Set up again")
after = {p.name: p.stat().st_mtime_ns for p in pathlib.Path(bpy.path.abspath(settings.directory)).iterdir()}
check(before == after, "the stills were picked again")
print("Set up from Video: picked, set up, moved beside the .blend on save, its performance imported")
