"""When the native module cannot load (here: the installed shared library overwritten with garbage, as a
wrong-Python or broken build would leave it), the add-on still registers, says why, and offers no operator."""
import pathlib
import sys

import bpy

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from blend_support import addon_folder, check, enable_addon, install_addon  # noqa: E402

install_addon(enable=False)
installed = addon_folder()
libraries = list((installed / "facesynth").glob(f"_facesynth.cpython-{sys.version_info[0]}{sys.version_info[1]}-*.so"))
check(len(libraries) == 1, f"expected one native library for this Python in {installed}, found {libraries}")
libraries[0].write_bytes(b"this is not a shared library\n")

module = enable_addon()  # no traceback on enable
check(module.native.core is None, "a broken native module loaded")
reason = module.native.error
check("ImportError" in reason and "_facesynth" in reason and "install the FaceSynth zip again" in reason,
      f"unhelpful reason: {reason!r}")
check(hasattr(bpy.types, "VIEW3D_PT_facesynth") and hasattr(bpy.types.Scene, "facesynth"), "add-on not registered")
for name in ("setup", "update", "apply_pose", "reset", "keyframe_points"):
    check(not getattr(bpy.ops.facesynth, name).poll(), f"facesynth.{name} available without the native module")
try:
    bpy.ops.facesynth.setup(use_sample=True)
    check(False, "Set up ran without the native module")
except RuntimeError as error:  # bpy's poll failure, carrying the poll message
    check("native module did not load" in str(error), f"poll message missing: {error}")
bpy.context.view_layer.update()  # handlers stay quiet
bpy.context.scene.frame_set(3)
print("without the native module: registered, reason shown, operators unavailable:", reason)
