"""FaceSynth for Blender: feature-point empties over an image plane drive a synthesized face that keeps its
wrinkles. bpy glue only: every computation is the native module's (native/)."""

bl_info = {
    "name": "FaceSynth",
    "author": "facesynth developers",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "3D Viewport > Sidebar > FaceSynth",
    "description": "Facial expressions from a few example photos, wrinkles kept: empties drive a synthesized texture",
    "doc_url": "",
    "category": "Animation",
}

if "bpy" in locals():  # a reload (F3 > Reload Scripts) re-imports the modules in order
    import importlib
    for _module in (native, status, *_full):  # noqa: F821
        importlib.reload(_module)

import bpy  # noqa: E402

from . import native, status  # noqa: E402  (numpy-free: they explain what is missing)

native.load()
if native.has_numpy:  # the rest needs numpy; without it only the panel saying what to install registers
    from . import (arkit_keys, bake, cache, handlers, mesh_prototypes, mesh_rig, modal_progress,  # noqa: E402,F401
                   operators, option_properties, panels, performance, performance_controls, photo_rig, properties,
                   rig, rig_data, rig_maths, runtime, synthesis_options, viewport)
    # In import order, lowest layer first (a reload re-imports them so).
    _full = (rig_maths, option_properties, synthesis_options, cache, rig_data, photo_rig, mesh_prototypes, mesh_rig,
             rig, viewport, runtime, bake, performance, performance_controls, arkit_keys, properties, modal_progress,
             operators, panels, handlers)
    classes = (status.FaceSynthPreferences,) + properties.classes + operators.classes + panels.classes
else:
    _full = ()
    classes = status.classes_without_numpy


def register():
    for cls in classes:
        bpy.utils.register_class(cls)
    if _full:
        properties.register()
        handlers.register()


def unregister():
    if _full:
        handlers.unregister()
        properties.unregister()
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
