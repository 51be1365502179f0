"""Helpers for tests that run inside Blender: find the built module, the sample photos and the add-on zip,
install the add-on into the test's own user profile, render, and read pixels."""
import os
import pathlib
import subprocess
import sys

BUILD = pathlib.Path(os.environ["FACESYNTH_BUILD_DIR"])
SAMPLE_FACES = sorted(pathlib.Path(os.environ["FACESYNTH_SAMPLE_FACES"]).glob("franck_*.jpg"))
TEST_PHOTOS = pathlib.Path(os.environ["FACESYNTH_TEST_PHOTOS"])  # python3-skimage's, from scripts/install-deps
ADDON_ZIP = BUILD / "facesynth_blender.zip"
ADDON = "facesynth_blender"
sys.path.insert(0, str(BUILD / "python"))


def check(condition, message):
    """Fails the test (Blender exits non-zero through --python-exit-code) with a clear message."""
    if not condition:
        raise AssertionError(message)


def install_addon(enable=True):
    """Installs the zip that scripts/package-addon built into this test's profile (blend_tests/run gives each
    test a fresh BLENDER_USER_SCRIPTS) and enables it; any error while enabling fails the test."""
    import addon_utils
    import bpy
    check(ADDON_ZIP.is_file(), f"{ADDON_ZIP} missing: blend_tests/run builds it with scripts/package-addon")
    check(str(pathlib.Path(bpy.utils.user_resource("SCRIPTS")).resolve()).startswith(
        str(pathlib.Path(os.environ["BLENDER_USER_SCRIPTS"]).resolve())), "not running in the test's own profile")
    result = bpy.ops.preferences.addon_install(filepath=str(ADDON_ZIP), overwrite=True)
    check(result == {"FINISHED"}, f"addon_install returned {result}")
    if enable:
        return enable_addon()
    return None


def enable_addon():
    import addon_utils
    errors = []
    module = addon_utils.enable(ADDON, default_set=True, handle_error=lambda e: errors.append(e))
    check(not errors and module is not None, f"enabling the add-on failed: {errors}")
    return module


def empty_scene():
    """The factory scene without its cube (which hides a plane at the origin), light and camera."""
    import bpy
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj)


def image_pixels(image):
    """A Blender image's pixels as (H, W, 4) float32, top row first."""
    import numpy as np
    width, height = image.size
    pixels = np.empty(width * height * 4, np.float32)
    image.pixels.foreach_get(pixels)
    return pixels.reshape(height, width, 4)[::-1]


def render_settings(scene, samples=8):
    """Cycles on the CPU, small sample count, no denoiser (Debian's Blender has no OpenImageDenoise)."""
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = samples
    scene.cycles.use_denoising = False
    scene.cycles.use_adaptive_sampling = False
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_depth = "8"
    scene.render.use_file_extension = True


def blender(*arguments, timeout=600):
    """Runs another Blender in background mode with this test's profile (no --factory-startup: the profile's
    preferences, with the add-on enabled, are what a farm's worker has). Returns its output; fails on error."""
    import bpy
    run = subprocess.run([bpy.app.binary_path, "-b", *arguments],
                         capture_output=True, text=True, timeout=timeout, env=os.environ.copy())
    output = run.stdout + run.stderr
    check(run.returncode == 0 and "Traceback" not in output, f"blender {' '.join(arguments)} failed:\n{output}")
    return output


def read_png(path):
    """8-bit PNG pixels (H, W, C) in [0, 1], read by the native module (no Blender colour management)."""
    import facesynth
    return facesynth.read_image(path)


# --- for ui_test_*.py: Blender's real UI under Xvfb, driven from a timer -------------------------------------

def ui_view3d():
    """(window, the largest 3D viewport area, its WINDOW region)."""
    import bpy
    window = bpy.context.window_manager.windows[0]
    area = max((a for a in window.screen.areas if a.type == "VIEW_3D"), key=lambda a: a.width * a.height)
    return window, area, next(r for r in area.regions if r.type == "WINDOW")


def ui_screenshot(folder, name):
    """A screenshot of the window saved as folder/name.png; returns the 3D viewport's part of it (H, W, C)."""
    import bpy
    window, area, region = ui_view3d()
    path = pathlib.Path(folder) / f"{name}.png"
    with bpy.context.temp_override(window=window, area=area, region=region):
        bpy.ops.screen.screenshot(filepath=str(path))
    shot = read_png(path)
    height = shot.shape[0]  # Blender's y runs bottom to top
    return shot[height - area.y - area.height:height - area.y, area.x:area.x + area.width]


def ui_show_facesynth_tab(window, area):
    """Turns the sidebar to the FaceSynth tab as a user would, Ctrl+Wheel over it (Blender 3.4 has no API for
    the sidebar's tab; 4.x: Region.active_panel_category)."""
    sidebar = next(r for r in area.regions if r.type == "UI")
    for _ in range(3):  # Item -> Tool -> View -> FaceSynth
        window.event_simulate(type="WHEELDOWNMOUSE", value="PRESS", x=sidebar.x + sidebar.width // 2,
                              y=sidebar.y + sidebar.height // 2, ctrl=True)


def ui_run(run_step, first_interval=2.0):
    """Runs `run_step` from a timer until it returns None; a failure prints its traceback and exits 1 (a
    failure raised inside a timer does not reach --python-exit-code), the end exits 0."""
    import bpy
    import traceback

    def step():
        try:
            interval = run_step()
        except Exception:
            traceback.print_exc()
            print("UI TEST FAILED")
            os._exit(1)
        if interval is None:
            os._exit(0)
        return interval

    bpy.app.timers.register(step, first_interval=first_interval)
