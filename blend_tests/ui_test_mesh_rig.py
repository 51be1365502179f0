"""In Blender's real UI (under Xvfb): Set Up from Mesh on the procedural mesh (invoke: the expressions baked to
maps on the main thread, the analysis in a worker thread with progress in the panel, the UI running), then
look: the viewport shows the mesh with its empties and the FaceSynth panel, and a pose from the panel changes
what the viewport shows. Esc cancels a second, larger set-up: the rig is untouched and no
temporary prototype set is left. Screenshots go to FACESYNTH_SCREENSHOTS (or the test's folder)."""
import os
import pathlib
import sys
import tempfile

import bpy
import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
sys.path.insert(0, str(pathlib.Path(__file__).parent.parent / "scripts"))
from blend_support import (check, empty_scene, install_addon, ui_run, ui_screenshot,  # noqa: E402
                           ui_show_facesynth_tab, ui_view3d)
from procedural_mesh import face_scene  # noqa: E402

shots = pathlib.Path(os.environ.get("FACESYNTH_SCREENSHOTS") or os.environ["FACESYNTH_TEST_DIR"])
shots.mkdir(parents=True, exist_ok=True)
addon = install_addon()
empty_scene()
face, _, _, _ = face_scene()
state = {"step": "setup", "waited": 0.0}


def leftover_sets():
    return sorted(pathlib.Path(tempfile.gettempdir()).glob("facesynth-uv-*"))


def run_step():
    settings = bpy.context.scene.facesynth
    window, area, region = ui_view3d()
    if state["step"] == "setup":
        with bpy.context.temp_override(window=window, area=area, region=region):
            result = bpy.ops.facesynth.setup_mesh("INVOKE_DEFAULT", resolution=512)
        check(result == {"RUNNING_MODAL"}, f"Set Up from Mesh did not run as a modal operator: {result}")
        state["step"] = "analysing"
        return 0.1
    if state["step"] == "analysing":
        if addon.operators.progress_of_setup is not None:
            state["saw_progress"] = True
            state["waited"] += 0.1
            check(state["waited"] < 300, "Set Up from Mesh did not finish in 5 minutes")
            return 0.1
        check(state.get("saw_progress"), "no progress was shown while analysing")
        check(settings.rig_kind == "MESH" and settings.mesh == face, "no mesh rig after Set Up from Mesh")
        check(not leftover_sets(), f"the temporary prototype set was left: {leftover_sets()}")
        space = area.spaces.active
        check(space.show_region_ui and not space.overlay.show_relationship_lines, "sidebar closed / parent lines")
        state["step"] = "tab"
        return 1.0
    if state["step"] == "tab":
        ui_show_facesynth_tab(window, area)
        state["step"] = "look"
        return 1.5
    if state["step"] == "look":
        state["first"] = ui_screenshot(shots, "mesh_viewport")
        check(state["first"].std() > 0.02, "the viewport screenshot is blank")
        with bpy.context.temp_override(window=window, area=area, region=region):
            check(bpy.ops.facesynth.apply_pose(prototype="right_strong") == {"FINISHED"}, "pose from the panel")
        state["step"], state["waited"] = "moved", 0.0
        return 1.5
    if state["step"] == "moved":
        if addon.runtime._worker.busy():
            state["waited"] += 0.2
            check(state["waited"] < 60, "the moved frame was not applied within a minute")
            return 0.2
        second = ui_screenshot(shots, "mesh_viewport_pose")
        changed = (np.abs(second - state["first"]).mean(axis=2) > 0.02).mean()
        print(f"the right_strong pose changed {100 * changed:.2f} % of the viewport's pixels")
        check(changed > 0.002, "the viewport did not change with the pose")
        # Esc cancels a running Set Up from Mesh (a bigger map: not cached) and leaves the rig alone.
        state["model_path"] = settings.model_path
        with bpy.context.temp_override(window=window, area=area, region=region, active_object=face):
            result = bpy.ops.facesynth.setup_mesh("INVOKE_DEFAULT", resolution=2048)
        check(result == {"RUNNING_MODAL"}, f"the second Set Up from Mesh did not start: {result}")
        state["step"] = "cancel"
        return 0.3
    if state["step"] == "cancel":
        check(addon.operators.progress_of_setup is not None, "the second set-up finished before Esc")
        window.event_simulate(type="ESC", value="PRESS", x=region.x + 50, y=region.y + 50)
        state["step"], state["waited"] = "cancelled", 0.0
        return 0.5
    if state["step"] == "cancelled":
        if addon.operators.progress_of_setup is not None:
            state["waited"] += 0.5
            check(state["waited"] < 120, "Esc did not stop the analysis within two minutes")
            return 0.5
        check(settings.model_path == state["model_path"] and addon.rig.problem(bpy.context.scene) is None,
              "a cancelled Set Up from Mesh changed the rig")
        check(not leftover_sets(), f"a cancelled set-up left its prototype set: {leftover_sets()}")
        print(f"Esc cancelled the mesh analysis after {state['waited']:.1f} s")
        return None  # done
    raise AssertionError(f"unknown step {state['step']}")


ui_run(run_step)
