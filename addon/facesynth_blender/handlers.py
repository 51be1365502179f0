"""Blender's app handlers: the texture follows moved empties (depsgraph updates), every frame (playback and
renders, from the depsgraph the handler is given), file loads and undo. Handlers never raise: a problem is
logged once and shown in the panel, and the last good texture stays."""
import bpy
from bpy.app.handlers import persistent

from . import cache, native, rig, runtime

_busy = False       # re-entrancy guard: writing pixels itself triggers a depsgraph update
_rendering = False


def _guarded(scene, depsgraph, allow_async=False, force=False):
    global _busy
    if _busy or runtime.suspended or native.core is None or scene is None or not rig.has_rig(scene):
        return
    _busy = True
    try:
        runtime.update(scene, depsgraph, allow_async=allow_async, force=force)
    except Exception as exception:
        runtime.report_problem(scene, str(exception))
    finally:
        _busy = False


@persistent
def on_depsgraph_update(scene, depsgraph=None):
    if _rendering or not scene.facesynth.live_update:
        return
    _guarded(scene, depsgraph, allow_async=True)


@persistent
def on_frame_change(scene, depsgraph=None):
    # Renders always follow the animation; interactive playback only with live update on.
    if _rendering or bpy.app.background or scene.facesynth.live_update:
        _guarded(scene, depsgraph)


@persistent
def on_render_init(*args):
    global _rendering
    _rendering = True


@persistent
def on_render_end(*args):
    global _rendering
    _rendering = False


def _refresh_all():
    """After a file load or an undo step: nothing remembered is trusted; every rig's texture is made again
    from its points, so nothing stale is shown."""
    runtime.forget()
    context_scene = bpy.context.scene
    for scene in bpy.data.scenes:
        if rig.has_rig(scene):
            depsgraph = bpy.context.evaluated_depsgraph_get() if scene == context_scene else None
            _guarded(scene, depsgraph, force=True)


@persistent
def on_load_post(*args):
    _adopt_models()  # a file saved once after an unsaved Set up still names the temporary folder
    _refresh_all()


@persistent
def on_undo_redo(*args):
    _refresh_all()


@persistent
def on_save_post(*args):
    _adopt_models()


def _adopt_models():
    for scene in bpy.data.scenes:
        if rig.has_rig(scene):
            try:
                cache.adopt_into_project(scene.facesynth)
                cache.adopt_prototypes_into_project(scene.facesynth)
            except OSError as error:
                runtime.report_problem(scene, f"could not copy the model beside the .blend: {error}")


_HANDLERS = (
    (bpy.app.handlers.depsgraph_update_post, on_depsgraph_update),
    (bpy.app.handlers.frame_change_post, on_frame_change),
    (bpy.app.handlers.render_init, on_render_init),
    (bpy.app.handlers.render_complete, on_render_end),
    (bpy.app.handlers.render_cancel, on_render_end),
    (bpy.app.handlers.load_post, on_load_post),
    (bpy.app.handlers.undo_post, on_undo_redo),
    (bpy.app.handlers.save_post, on_save_post),
    (bpy.app.handlers.redo_post, on_undo_redo),
)


def register():
    for handlers, function in _HANDLERS:
        if function not in handlers:
            handlers.append(function)


def unregister():
    for handlers, function in reversed(_HANDLERS):
        if function in handlers:
            handlers.remove(function)
