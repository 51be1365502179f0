"""Run by scripts/test-portable in a Blender-only system before numpy is installed (Debian's Blender neither
depends on nor recommends python3-numpy): the zip installs and enables without a traceback, and its
panel and preferences say what to install."""
import pathlib
import sys

import bpy

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from blend_support import check, install_addon  # noqa: E402

try:
    import numpy  # noqa: F401
    check(False, "numpy is installed: this test needs a Blender without it")
except ImportError:
    pass
module = install_addon()
check(not module.native.has_numpy and module.native.core is None, "the add-on did not notice numpy is missing")
reason = module.native.error
print("message:", reason)
check("numpy" in reason and "python3-numpy" in reason, f"the message does not say what to install: {reason!r}")
check(hasattr(bpy.types, "VIEW3D_PT_facesynth_status"), "no panel to say so")
check("FACESYNTH_OT_setup" not in dir(bpy.types), "operators registered without numpy")
preferences = bpy.context.preferences.addons.get(module.__name__)
check(preferences is not None and preferences.preferences is not None, "no preferences to say so")
print("without numpy: registered, the panel says to install python3-numpy")
