"""Helpers for tests that run inside Blender: find the built module, the sample photos and the add-on zip,
install the add-on into the test's own user profile (Blender 3.4: an add-on; 4.2+: an extension), render,
and read pixels. In a Blender-only system (scripts/test-portable) there is no build: only the zip."""
import os
import pathlib
import subprocess
import sys

import bpy

BUILD = pathlib.Path(os.environ["FACESYNTH_BUILD_DIR"])
SAMPLE_FACES = sorted(pathlib.Path(os.environ["FACESYNTH_SAMPLE_FACES"]).glob("franck_*.jpg"))
TEST_PHOTOS = pathlib.Path(os.environ["FACESYNTH_TEST_PHOTOS"])  # python3-skimage's, from scripts/install-deps
ADDON_ZIP = BUILD / "facesynth_blender.zip"
EXTENSION = bpy.app.version >= (4, 2, 0)  # 4.2+ installs the zip as an extension, from its manifest
ADDON = "bl_ext.user_default.facesynth" if EXTENSION else "facesynth_blender"
if (BUILD / "python").is_dir():
    sys.path.insert(0, str(BUILD / "python"))


def addon_folder():
    """Where the zip's add-on is installed in this profile."""
    if EXTENSION:
        return pathlib.Path(bpy.utils.user_resource("EXTENSIONS", path="user_default")) / "facesynth"
    return pathlib.Path(bpy.utils.user_resource("SCRIPTS", path="addons")) / "facesynth_blender"


def native_module():
    """The enabled add-on's native module (in a Blender-only system the only one), else build/python's."""
    addon = sys.modules.get(ADDON)
    if addon is not None and addon.native.core is not None:
        return addon.native.core
    import facesynth
    return facesynth


def check(condition, message):
    """Fails the test (Blender exits non-zero through --python-exit-code) with a clear message."""
    if not condition:
        raise AssertionError(message)


def check_error(call, expected, accepted):
    """Runs `call` (an operator given a bad input) and fails with `accepted` unless it raises the RuntimeError an
    operator's ERROR report becomes, its message holding `expected`."""
    try:
        call()
    except RuntimeError as error:
        check(expected in str(error), f"unclear error: {error}")
        return
    check(False, accepted)


def install_addon(enable=True):
    """Installs the zip that scripts/package-addon built into this test's profile (blend_tests/run gives each
    test a fresh one), as a user does: Install in the add-ons preferences (3.4), Install from Disk as an
    extension (4.2+); then enables it. Any error while enabling fails the test."""
    check(ADDON_ZIP.is_file(), f"{ADDON_ZIP} missing: blend_tests/run builds it with scripts/package-addon")
    profile = pathlib.Path(os.environ["BLENDER_USER_SCRIPTS"]).resolve().parent
    check(str(pathlib.Path(bpy.utils.user_resource("SCRIPTS")).resolve()).startswith(str(profile)) and
          str(addon_folder().resolve()).startswith(str(profile)), "not running in the test's own profile")
    if EXTENSION:
        result = bpy.ops.extensions.package_install_files(filepath=str(ADDON_ZIP), repo="user_default",
                                                          enable_on_install=False)
    else:
        result = bpy.ops.preferences.addon_install(filepath=str(ADDON_ZIP), overwrite=True)
    check(result == {"FINISHED"}, f"installing the zip returned {result}")
    check((addon_folder() / "__init__.py").is_file(), f"the zip did not install into {addon_folder()}")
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
    """The factory scene without its objects, for tests that are not about the start-up scene."""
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
    return native_module().read_image(path)


# --- for ui_test_*.py: Blender's real UI under Xvfb, driven from a timer -------------------------------------

def ui_view3d():
    """(window, the largest 3D viewport area, its WINDOW region)."""
    import bpy
    window = bpy.context.window_manager.windows[0]
    area = max((a for a in window.screen.areas if a.type == "VIEW_3D"), key=lambda a: a.width * a.height)
    return window, area, next(r for r in area.regions if r.type == "WINDOW")


def screen_pixels():
    """What the X server shows, as (H, W, 3) float32 in [0, 1], top row first: blend_tests/run starts Xvfb with
    -fbdir, which keeps its screen in an XWD file (Blender 4.3's own screenshot reads black under Xvfb's
    llvmpipe, while the screen shows the window drawn)."""
    import numpy as np
    data = pathlib.Path(os.environ["FACESYNTH_XVFB_FRAMEBUFFER"]).read_bytes()
    header = np.frombuffer(data, ">u4", count=25, offset=0)
    header_size, width, height, byte_order, bits, row_bytes, colours = (int(header[i]) for i in (0, 4, 5, 7, 11, 12, 19))
    check(bits == 32, f"Xvfb's screen has {bits} bits per pixel; blend_tests/run asks for 24-bit colour")
    rows = np.frombuffer(data, np.uint8, count=row_bytes * height, offset=header_size + 12 * colours)
    pixels = rows.reshape(height, row_bytes)[:, :4 * width].reshape(height, width, 4)
    rgb = pixels[..., [2, 1, 0]] if byte_order == 0 else pixels[..., [1, 2, 3]]  # 0: least significant first
    return rgb.astype(np.float32) / 255


def ui_screenshot(folder, name):
    """A screenshot of the window saved as folder/name.png; returns the 3D viewport's part of it (H, W, C)."""
    import bpy
    window, area, region = ui_view3d()
    path = pathlib.Path(folder) / f"{name}.png"
    if os.environ.get("FACESYNTH_XVFB_FRAMEBUFFER"):
        screen = screen_pixels()
        top = screen.shape[0] - window.y - window.height  # Blender's y runs bottom to top
        shot = screen[top:top + window.height, window.x:window.x + window.width]
        native_module().write_image(str(path), shot)
    else:  # a real display
        with bpy.context.temp_override(window=window, area=area, region=region):
            bpy.ops.screen.screenshot(filepath=str(path))
        shot = read_png(path)
    height = shot.shape[0]
    return shot[height - area.y - area.height:height - area.y, area.x:area.x + area.width]


def ui_show_facesynth_tab(window, area):
    """Turns the sidebar to the FaceSynth tab: on 4.x, Set up already did (Region.active_panel_category), which
    the test checks; 3.4 has no API for it, so as a user would, Ctrl+Wheel over it."""
    sidebar = next(r for r in area.regions if r.type == "UI")
    if hasattr(sidebar, "active_panel_category"):
        check(sidebar.active_panel_category == "FaceSynth", f"Set up left the sidebar on "
                                                            f"{sidebar.active_panel_category!r}, not FaceSynth")
        area.tag_redraw()  # drawn once more, as the wheel's tab change redraws it on 3.4
        return
    for _ in range(3):  # Item -> Tool -> View -> FaceSynth
        window.event_simulate(type="WHEELDOWNMOUSE", value="PRESS", x=sidebar.x + sidebar.width // 2,
                              y=sidebar.y + sidebar.height // 2, ctrl=True)


def ui_run(run_step, first_interval=2.0):
    """Runs `run_step` from a timer until it returns None; a failure prints its traceback and exits 1 (a
    failure raised inside a timer does not reach --python-exit-code), the end exits 0."""
    import bpy
    import traceback
    started = []

    def step():
        try:
            if not started:  # Blender 4.x shows its first-run Quick Setup over the viewport: Esc closes it
                window = bpy.context.window_manager.windows[0]
                for value in ("PRESS", "RELEASE"):
                    window.event_simulate(type="ESC", value=value, x=window.width // 2, y=window.height // 2)
                started.append(True)
                return 1.0
            interval = run_step()
        except Exception:
            traceback.print_exc()
            print("UI TEST FAILED", flush=True)
            os._exit(1)
        if interval is None:
            sys.stdout.flush()  # os._exit does not flush: the test's figures would not reach its log
            os._exit(0)
        return interval

    bpy.app.timers.register(step, first_interval=first_interval)
