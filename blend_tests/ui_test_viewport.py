"""In Blender's real UI (under Xvfb), from the start-up scene as it is (cube, camera, light): Set up the sample
face through the panel's path (invoke: a worker thread
with progress, the UI running meanwhile), then look at the window: the viewport shows the textured plane
with its empties and the FaceSynth panel — the photo, not the cube it stands in front of — and moving an empty changes what the viewport shows (3.4 needs
image.update_tag() for that), not only the image's pixels. Screenshots go to FACESYNTH_SCREENSHOTS (or the
test's folder)."""
import os
import pathlib
import sys

import bpy
import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from blend_support import (check, install_addon, native_module, ui_run, ui_screenshot,  # noqa: E402
                           ui_show_facesynth_tab, ui_view3d)

shots = pathlib.Path(os.environ.get("FACESYNTH_SCREENSHOTS") or os.environ["FACESYNTH_TEST_DIR"])
shots.mkdir(parents=True, exist_ok=True)
addon = install_addon()
check(bpy.data.objects.get("Cube") is not None, "not the start-up scene")
state = {"step": "setup", "waited": 0.0, "drawn": 0}

# Count the panel's draws (and let any error in them fail the test): proof the panel is on screen.
panel_draw = bpy.types.VIEW3D_PT_facesynth.draw


def counted_draw(self, context):
    state["drawn"] += 1
    panel_draw(self, context)


bpy.types.VIEW3D_PT_facesynth.draw = counted_draw


def step_setup(settings, window, area, region):
    with bpy.context.temp_override(window=window, area=area, region=region):
        result = bpy.ops.facesynth.setup("INVOKE_DEFAULT", use_sample=True)
    check(result == {"RUNNING_MODAL"}, f"Set up did not run as a modal operator: {result}")
    state["step"] = "analysing"
    return 0.2


def step_analysing(settings, window, area, region):
    if addon.operators.progress_of_setup is not None:
        state["saw_progress"] = True
    if settings.point_count == 0 or addon.operators.progress_of_setup is not None:
        state["waited"] += 0.2
        check(state["waited"] < 300, "Set up did not finish in 5 minutes")
        return 0.2
    check(state.get("saw_progress"), "no progress was shown while analysing")
    state["step"] = "tab"
    return 1.5


def step_tab(settings, window, area, region):
    state["drawn"] = 0
    ui_show_facesynth_tab(window, area)
    state["step"] = "look"
    return 1.5


def step_look(settings, window, area, region):
    check(state["drawn"] > 0, "the FaceSynth panel was not drawn")
    space = area.spaces.active
    check(space.shading.type == "SOLID" and space.shading.color_type == "TEXTURE", "texture not shown")
    check(space.show_region_ui and not space.overlay.show_relationship_lines, "sidebar closed / parent lines")
    state["first"] = ui_screenshot(shots, "viewport")
    check(state["first"].std() > 0.05, "the viewport screenshot is blank")
    # The middle of the viewport is the photo's middle (the face), not the start-up cube's grey: the neutral
    # photo's centre, scaled to the plane's size on screen, against the screenshot's centre.
    shot = state["first"][..., :3]
    rows, columns = shot.shape[:2]
    centre = shot[rows * 2 // 5:rows * 3 // 5, columns * 2 // 5:columns * 3 // 5]
    photo = native_module().read_image(addon.rig.SAMPLE_FACES / f"{settings.neutral}.jpg")
    middle = photo[settings.height * 2 // 5:settings.height * 3 // 5, settings.width * 2 // 5:settings.width * 3 // 5]
    warmth = (centre[..., 0] - centre[..., 2]).mean()
    print(f"viewport centre: mean red - blue {warmth:.3f} (the photo's centre {(middle[..., 0] - middle[..., 2]).mean():.3f}; "
          f"a grey cube 0)")
    check(warmth > 0.5 * (middle[..., 0] - middle[..., 2]).mean(), "the viewport's centre is not the face")
    empties = addon.rig.point_empties(settings)
    step_size = settings.plane.dimensions.y / settings.height
    empties[48].location.x -= 40 * step_size  # a wide smile
    empties[54].location.x += 40 * step_size
    bpy.context.view_layer.update()
    state["step"], state["waited"] = "moved", 0.0
    return 1.5


def step_moved(settings, window, area, region):
    if addon.runtime._worker.busy():  # the first frames after Set up may go to the worker
        state["waited"] += 0.2
        check(state["waited"] < 60, "the moved frame was not applied within a minute")
        state["was_busy"] = True
        return 0.2
    if state.pop("was_busy", False):
        return 1.0  # a redraw after the timer applied the frame
    second = ui_screenshot(shots, "viewport_moved")
    change = np.abs(second - state["first"]).mean(axis=2)
    changed = (change > 0.02).mean()
    print(f"moving two empties changed {100 * changed:.2f} % of the viewport's pixels")
    check(changed > 0.002, "the viewport did not change when empties moved")
    # The path big textures take: the frame made by the worker thread, applied by a timer. 3.4's viewport
    # shows pixels set from a timer only after image.update_tag(): the screenshot must change.
    addon.runtime.ASYNC_AFTER = 0.0
    state["before_async"], state["waited"] = second, 0.0
    empties = addon.rig.point_empties(settings)
    empties[48].location.y += 30 * settings.plane.dimensions.y / settings.height  # the corners up
    empties[54].location.y += 30 * settings.plane.dimensions.y / settings.height
    bpy.context.view_layer.update()
    state["step"] = "async"
    return 1.5


def step_async(settings, window, area, region):
    if addon.runtime._worker.busy():  # a loaded machine (CI compiling beside) can take its time
        state["waited"] += 0.2
        check(state["waited"] < 60, "the worker's frame was not applied within a minute")
        return 0.2
    state["step"] = "async_applied"
    return 1.0


def step_async_applied(settings, window, area, region):
    model = addon.runtime.load_model(settings)
    points = addon.rig.read_points(bpy.context.scene)
    expected = model.synthesize(points, layout="blender").ravel()
    pixels = np.empty(expected.size, np.float32)
    settings.image.pixels.foreach_get(pixels)
    check(np.abs(pixels - expected).max() < 1e-6, "the worker's frame was not applied to the image")
    shot = ui_screenshot(shots, "viewport_async")
    changed = (np.abs(shot - state["before_async"]).mean(axis=2) > 0.02).mean()
    print(f"a frame made by the worker changed {100 * changed:.2f} % of the viewport's pixels")
    check(changed > 0.002, "the viewport did not show the worker's frame")
    addon.runtime.ASYNC_AFTER = 0.025
    with bpy.context.temp_override(window=window, area=area, region=region):
        check(bpy.ops.facesynth.apply_pose(prototype="franck_03979") == {"FINISHED"}, "pose from the panel")
    state["step"] = "posed"
    return 1.5


def step_posed(settings, window, area, region):
    ui_screenshot(shots, "viewport_pose")  # the README's first picture
    # Esc cancels a running Set up (another grid: the cache does not have it) and leaves the rig alone.
    state["model_path"] = settings.model_path
    with bpy.context.temp_override(window=window, area=area, region=region):
        result = bpy.ops.facesynth.setup("INVOKE_DEFAULT", use_sample=True, grid=48)
    check(result == {"RUNNING_MODAL"}, f"second Set up did not start: {result}")
    state["step"] = "cancel"
    return 0.5


def step_cancel(settings, window, area, region):
    check(addon.operators.progress_of_setup is not None, "the second Set up finished before Esc")
    window.event_simulate(type="ESC", value="PRESS", x=region.x + 50, y=region.y + 50)
    state["step"] = "cancelled"
    state["waited"] = 0.0
    return 0.5


def step_cancelled(settings, window, area, region):
    if addon.operators.progress_of_setup is not None:
        state["waited"] += 0.5
        check(state["waited"] < 60, "Esc did not stop the analysis within a minute")
        return 0.5
    check(settings.model_path == state["model_path"] and addon.rig.problem(bpy.context.scene) is None,
          "a cancelled Set up changed the rig")
    cached = list(pathlib.Path(bpy.path.abspath(settings.model_path)).parent.iterdir())
    check(len(cached) == 1, f"a cancelled analysis left files in the cache: {cached}")
    print(f"Esc cancelled the analysis after {state['waited']:.1f} s")
    # Esc cancels a bake too: the frames written before it are complete files, nothing else is left.
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, 400
    state["bake_dir"] = shots / "bake"
    with bpy.context.temp_override(window=window, area=area, region=region):
        result = bpy.ops.facesynth.bake("INVOKE_DEFAULT", filepath=str(state["bake_dir"] / "face_####.exr"))
    check(result == {"RUNNING_MODAL"}, f"the bake did not run as a modal operator: {result}")
    state["step"] = "baking"
    return 0.5


def step_baking(settings, window, area, region):
    window.event_simulate(type="ESC", value="PRESS", x=region.x + 50, y=region.y + 50)
    state["step"] = "bake_cancelled"
    return 1.0


def step_bake_cancelled(settings, window, area, region):
    files = sorted(state["bake_dir"].iterdir())
    check(0 < len(files) < 400, f"Esc did not stop the bake part way: {len(files)} files")
    check(all(f.name.startswith("face_") and f.suffix == ".exr" for f in files), f"stray files: {files}")
    for f in files:
        check(addon.native.core.read_image(f).shape == (settings.height, settings.width, 3), f"{f} incomplete")
    print(f"Esc cancelled the bake after {len(files)} complete frames")
    return None  # done


STEPS = {
    "setup": step_setup,
    "analysing": step_analysing,
    "tab": step_tab,
    "look": step_look,
    "moved": step_moved,
    "async": step_async,
    "async_applied": step_async_applied,
    "posed": step_posed,
    "cancel": step_cancel,
    "cancelled": step_cancelled,
    "baking": step_baking,
    "bake_cancelled": step_bake_cancelled,
}


def run_step():
    """One step of the UI session, by name in state["step"]; the delay to the next, or None when done."""
    settings = bpy.context.scene.facesynth
    window, area, region = ui_view3d()
    return STEPS[state["step"]](settings, window, area, region)

ui_run(run_step)
