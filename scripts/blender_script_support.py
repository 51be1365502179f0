"""Shared by the scripts that run inside background Blender (demo_blender.py, compare_warp_modes.py,
addon_latency.py, mesh_latency.py): the add-on installed from its zip into the running profile and enabled."""
import pathlib
import sys

import addon_utils
import bpy


def install_addon(zip_path):
    """Installs and enables the add-on; returns its module (module.native.core is the native module)."""
    bpy.ops.preferences.addon_install(filepath=str(zip_path), overwrite=True)
    addon = addon_utils.enable("facesynth_blender", default_set=True)
    if addon is None or addon.native.core is None:
        raise RuntimeError(f"the add-on from {zip_path} did not load: {addon and addon.native.error}")
    return addon


def empty_scene():
    """The factory scene without its objects (its cube would hide the plane)."""
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj)


def start():
    """For a script run as `blender -b --python SCRIPT -- ADDON.zip OUT_DIR`: installs the add-on, empties the
    scene and makes OUT_DIR; returns (the add-on module, OUT_DIR)."""
    zip_path, out = pathlib.Path(sys.argv[-2]), pathlib.Path(sys.argv[-1])
    out.mkdir(parents=True, exist_ok=True)
    addon = install_addon(zip_path)
    empty_scene()
    return addon, out
