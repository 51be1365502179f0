"""The add-on zip installs into a clean profile, enables, disables and enables again without an error; its
operators, panels, settings and handlers come and go with it."""
import pathlib
import sys

import addon_utils
import bpy

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from blend_support import ADDON, check, enable_addon, install_addon  # noqa: E402

module = install_addon()
check(module.native.core is not None, f"native module did not load: {module.native.error}")
check(module.native.error == "", "a loaded module reports an error")
installed = pathlib.Path(module.__file__).parent
check((installed / "sample_faces" / "LICENSE.txt").is_file(), "sample face licence not in the zip")
check(len(list((installed / "sample_faces").glob("franck_*.pts"))) == 11, "sample faces' .pts not in the zip")
check((installed / "blender_manifest.toml").is_file(), "blender_manifest.toml not in the zip (Blender 4.2+)")

# The manifest keeps the rules Blender 4.2's extension installer checks (its blender_ext.py): the required
# keys, semantic versions, short texts without closing punctuation, an id that is a Python identifier.
import tomllib  # noqa: E402
manifest = tomllib.loads((installed / "blender_manifest.toml").read_text())
for key in ("schema_version", "id", "name", "tagline", "version", "type", "maintainer", "license",
            "blender_version_min"):
    check(key in manifest, f"blender_manifest.toml lacks {key}")
check(manifest["type"] == "add-on" and manifest["id"].isidentifier(), "manifest type or id")
# bl_info read from the file: Blender 4.2+ takes an extension's from its manifest and drops the module's.
import ast  # noqa: E402
bl_info = next(ast.literal_eval(node.value) for node in ast.parse((installed / "__init__.py").read_text()).body
               if isinstance(node, ast.Assign) and getattr(node.targets[0], "id", "") == "bl_info")
check(tuple(int(n) for n in manifest["version"].split(".")) == bl_info["version"],
      "manifest and bl_info versions differ")
check(manifest["blender_version_min"].count(".") == 2, "blender_version_min needs three numbers")
for text in [manifest["tagline"], *manifest.get("permissions", {}).values()]:
    check(len(text) <= 64 and text[-1].isalnum(), f"manifest text too long or ending in punctuation: {text!r}")

# The zip's video decoder plugin loads in this Blender (whose FFmpeg libraries it shares on Debian) and tracks.
# dlib's 100 MB model is not in the zip: a Blender-only system (scripts/test-portable) lacks it, and says so;
# there the test hands it the host's copy as a user would a downloaded one.
import os  # noqa: E402
from blend_support import SAMPLE_FACES  # noqa: E402
clip = SAMPLE_FACES[0].parent / "cap13_edit2.mp4"
predictor = os.environ.get("FACESYNTH_TEST_SHAPE_PREDICTOR")
if predictor:
    try:
        module.native.core.track(clip)
        check(False, "tracked without dlib's model installed")
    except OSError as error:
        check("libdlib-data" in str(error), f"the missing model's message does not say what to install: {error}")
track = module.native.core.track(clip, shape_predictor=predictor)
tracked = sum(frame["points"] is not None for frame in track["frames"])
check((track["width"], track["height"], len(track["frames"]), tracked) == (400, 300, 765, 765),
      f"tracking {clip.name} with the zip's module gave {track['width']} by {track['height']}, {tracked} of "
      f"{len(track['frames'])} frames")


def registered():
    return (hasattr(bpy.types.Scene, "facesynth"), hasattr(bpy.ops.facesynth, "setup") and
            "FACESYNTH_OT_setup" in dir(bpy.types), hasattr(bpy.types, "VIEW3D_PT_facesynth"),
            sum(f.__name__ == "on_depsgraph_update" for f in bpy.app.handlers.depsgraph_update_post))


check(registered() == (True, True, True, 1), f"after enable: {registered()}")
check(bpy.ops.facesynth.setup.poll(), "Set up unavailable with the native module loaded")
check(not bpy.ops.facesynth.update.poll(), "Update available without a rig")

addon_utils.disable(ADDON, default_set=True)
check(registered() == (False, False, False, 0), f"after disable: {registered()}")
module = enable_addon()
check(registered() == (True, True, True, 1), f"after enabling again: {registered()}")
check(module.native.core is not None, "native module lost after enabling again")
print("add-on installs, enables, disables and enables again")
