"""A library the zip carries goes missing (a half-copied install, a cleaner that deleted it): the add-on
still registers, and its message names the library, says it comes with the add-on and what to do."""
import pathlib
import sys

import bpy

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from blend_support import addon_folder, check, enable_addon, install_addon  # noqa: E402

install_addon(enable=False)
bundled = addon_folder() / "facesynth" / "libs" / f"cp{sys.version_info[0]}{sys.version_info[1]}"
# FFTW: a shared library of both the developer's zip and the one users get (whose dlib, OpenCV and libtiff
# are linked into the module).
fftw = list(bundled.glob("libfftw3f-*.so*"))
check(len(fftw) == 1, f"expected the zip's own FFTW in {bundled}, found {fftw}")
fftw[0].unlink()

module = enable_addon()
check(module.native.core is None, "the native module loaded without its FFTW")
reason = module.native.error
print("message:", reason)
check(fftw[0].name in reason and "comes with the add-on" in reason and "install the FaceSynth zip again" in reason,
      f"unhelpful reason: {reason!r}")
check(hasattr(bpy.types, "VIEW3D_PT_facesynth") and not bpy.ops.facesynth.setup.poll(),
      "the add-on did not register, or offers Set up without its module")
