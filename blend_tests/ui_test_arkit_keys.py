"""Import Performance onto Shape Keys in Blender's real UI (under Xvfb): with a mesh of ARKit-named shape keys
active, the FaceSynth tab offers the import (a screenshot), the modal operator tracks and solves a clip while
the UI runs (progress in the panel), and the keys play (a screenshot at frame 300 with the Shape Keys panel's
values). Screenshots go to FACESYNTH_SCREENSHOTS (or the test's folder)."""
import os
import pathlib
import sys

import bpy

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from blend_support import (SAMPLE_FACES, check, install_addon, ui_run, ui_screenshot,  # noqa: E402
                           ui_show_facesynth_tab, ui_view3d)

shots = pathlib.Path(os.environ.get("FACESYNTH_SCREENSHOTS") or os.environ["FACESYNTH_TEST_DIR"])
shots.mkdir(parents=True, exist_ok=True)
addon = install_addon()
predictor = os.environ.get("FACESYNTH_TEST_SHAPE_PREDICTOR")
if predictor:
    bpy.context.preferences.addons[addon.__name__].preferences.shape_predictor = predictor
clip = SAMPLE_FACES[0].parent / "cap13_edit2.mp4"
state = {"step": "head", "waited": 0.0}


def step_head(window, area, region):
    """A head in place of the start-up cube, framed, and the sidebar open (N), as a user has it."""
    bpy.data.objects.remove(bpy.data.objects["Cube"])
    with bpy.context.temp_override(window=window, area=area, region=region):
        bpy.ops.mesh.primitive_monkey_add()
        bpy.ops.view3d.view_selected()
    area.spaces.active.show_region_ui = True
    head = bpy.context.active_object
    head.shape_key_add(name="Basis")
    for name in addon.native.core.arkit_basis()["names"]:
        head.shape_key_add(name=name)
    state["head"] = head
    state["step"] = "tab"
    return 1.0


def step_tab(window, area, region):
    sidebar = next(r for r in area.regions if r.type == "UI")
    if hasattr(sidebar, "active_panel_category"):  # 4.x: the tab a user clicks; 3.4: Ctrl+Wheel below
        sidebar.active_panel_category = "FaceSynth"
    ui_show_facesynth_tab(window, area)
    state["step"] = "offered"
    return 1.5


def step_offered(window, area, region):
    ui_screenshot(shots, "arkit_keys_offered")
    with bpy.context.temp_override(window=window, area=area, region=region):
        result = bpy.ops.facesynth.import_arkit_performance("INVOKE_DEFAULT", filepath=str(clip))
    check(result == {"RUNNING_MODAL"}, f"the import did not run as a modal operator: {result}")
    state["step"] = "solving"
    return 0.5


def step_solving(window, area, region):
    if addon.operators.progress_of_setup is not None:
        if state["waited"] == 1.0:  # a few redraws in: the panel shows the progress
            ui_screenshot(shots, "arkit_keys_solving")
        state["waited"] += 0.25
        check(state["waited"] < 300, "the import did not finish in 300 s")
        return 0.25
    keys = state["head"].data.shape_keys
    check(keys.animation_data is not None and len(keys.animation_data.action.fcurves) == 52,
          "the import did not key the 52 shape keys")
    bpy.context.scene.frame_set(300)
    state["step"] = "look"
    return 1.5


def step_look(window, area, region):
    ui_screenshot(shots, "arkit_keys_frame_300")
    jaw = state["head"].data.shape_keys.key_blocks["jawOpen"].value
    print(f"imported in the UI; frame 300's jawOpen {jaw:.3f}")
    return None


STEPS = {"head": step_head, "tab": step_tab, "offered": step_offered, "solving": step_solving, "look": step_look}


def run_step():
    window, area, region = ui_view3d()
    return STEPS[state["step"]](window, area, region)


ui_run(run_step)
