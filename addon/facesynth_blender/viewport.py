"""The 3D viewports after Set up: the new rig framed from the front in Solid shading, the sidebar on the
FaceSynth tab. UI only: in background mode there are no viewports and this does nothing."""
import bpy


def frame_in_viewports(context, target, texture=True):
    """In the UI: each 3D viewport shows the new rig's `target` (the plane, or the mesh) from the front,
    framed as View Selected does, in Solid shading — the photo plane with flat light and texture colour, a
    mesh with the studio light its relief needs — no parent lines, and the sidebar on the FaceSynth tab."""
    for obj in context.view_layer.objects:
        obj.select_set(False)
    target.select_set(True)
    context.view_layer.objects.active = target
    smooth_view = context.preferences.view.smooth_view
    context.preferences.view.smooth_view = 0  # framed at once, not animated over the next redraws
    try:
        _frame(context, texture)
    finally:
        context.preferences.view.smooth_view = smooth_view
    tries = iter(range(20))  # a second at most
    bpy.app.timers.register(lambda: 0.05 if _show_facesynth_tab() and next(tries, None) is not None else None,
                            first_interval=0.05)
    if texture:
        target.select_set(False)  # a selected plane draws an orange outline over the photo's edge


def _show_facesynth_tab():
    """Turns every 3D viewport's sidebar to the FaceSynth tab (4.x: Region.active_panel_category; 3.4 has no
    API for it). Returns whether a sidebar is not there yet: one just opened knows its tabs only once drawn."""
    pending = False
    for window in bpy.context.window_manager.windows:
        for area in window.screen.areas:
            sidebar = next((r for r in area.regions if r.type == "UI"), None) if area.type == "VIEW_3D" else None
            if sidebar is None or not hasattr(sidebar, "active_panel_category"):
                continue
            try:
                sidebar.active_panel_category = "FaceSynth"
            except (TypeError, AttributeError, ValueError):
                pass
            if sidebar.active_panel_category != "FaceSynth":
                pending = True
                area.tag_redraw()
    return pending


def _frame(context, texture):
    for window in context.window_manager.windows:
        for area in window.screen.areas:
            if area.type != "VIEW_3D":
                continue
            space = area.spaces.active
            space.shading.type = "SOLID"
            space.shading.light = "FLAT" if texture else "STUDIO"
            space.shading.color_type = "TEXTURE" if texture else "MATERIAL"
            space.overlay.show_relationship_lines = False
            space.show_region_ui = True
            region = next((r for r in area.regions if r.type == "WINDOW"), None)
            area.tag_redraw()
            if region is None:
                continue
            with context.temp_override(window=window, area=area, region=region):
                bpy.ops.view3d.view_axis(type="FRONT")
                bpy.ops.view3d.view_selected()
