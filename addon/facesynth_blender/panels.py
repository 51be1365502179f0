"""The FaceSynth tab of the 3D viewport's sidebar. When the native module did not load, it says why with an
ERROR icon (status.py)."""
import pathlib
import textwrap

import bpy

from . import arkit_keys, native, operators, performance_controls, rig, runtime, status, synthesis_options


def _option_rows(column, settings, shown):
    """The synthesis options whose names `shown` accepts, in the module's order (choices as a row of buttons)."""
    for row in synthesis_options.ROWS:
        if shown(row["name"]):
            if row["type"] == "choice":
                column.row().prop(settings, row["name"], expand=True)
            else:
                column.prop(settings, row["name"])


class _FaceSynthPanel:
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "FaceSynth"


class _FaceSynthSubpanel(_FaceSynthPanel):
    """A subpanel of the FaceSynth panel, shown once the scene has a rig."""
    bl_parent_id = "VIEW3D_PT_facesynth"

    @classmethod
    def poll(cls, context):
        return native.core is not None and rig.has_rig(context.scene)


class VIEW3D_PT_facesynth(_FaceSynthPanel, bpy.types.Panel):
    bl_label = "FaceSynth"

    def draw(self, context):
        layout = self.layout
        if native.core is None:
            status.draw_native_error(layout)
            return
        settings = context.scene.facesynth
        column = layout.column()
        column.prop(settings, "use_sample")
        row = column.row()
        row.enabled = not settings.use_sample
        row.prop(settings, "directory", text="")
        state = operators.progress_of_setup
        if state is not None:
            column.label(text=f"{state.doing.capitalize()}: {100 * state.fraction:.0f}% {state.stage}", icon="TIME")
            column.label(text="Esc cancels")
        else:
            column.operator("facesynth.setup", icon="IMPORT")
            column.operator("facesynth.setup_from_video", icon="FILE_MOVIE")
            column.operator("facesynth.setup_mesh", icon="MESH_DATA")
            matched, _ = arkit_keys.matched_keys(context.active_object)
            if matched:  # a Faceit or FaceBuilder head: its ARKit shape keys, keyed from a performance
                box = column.box()
                box.label(text=f"{len(matched)} ARKit shape keys", icon="SHAPEKEY_DATA")
                box.operator("facesynth.import_arkit_performance", text="Import onto Shape Keys", icon="FILE_MOVIE")
        if not rig.has_rig(context.scene):
            return
        problem = rig.problem(context.scene) or runtime.message(context.scene)
        if problem:
            box = layout.box()
            box.alert = True
            box.label(text=problem, icon="ERROR")
        column = layout.column()
        _option_rows(column, settings, lambda name: name in synthesis_options.MAIN_PANEL)
        the_rig = rig.of(context.scene)
        if the_rig.synthesizes_offsets:
            column.label(text=f"Mesh: {settings.mesh.name if settings.mesh else '?'}", icon="MESH_DATA")
        else:
            column.row().prop(settings, "warp", expand=True)
        row = column.row(align=True)
        row.prop(settings, "live_update")
        row.operator("facesynth.update", icon="FILE_REFRESH")
        if the_rig.shows_regions:
            column.prop(settings, "show_regions")
        else:
            column.operator("facesynth.bake_shape_key", icon="SHAPEKEY_DATA")
        row = column.row(align=True)
        row.operator("facesynth.reset", icon="LOOP_BACK")
        row.operator("facesynth.keyframe_points", text="", icon="KEY_HLT")
        if the_rig.performance_problem() is None and state is None:
            column.operator("facesynth.import_performance", icon="FILE_MOVIE")


class VIEW3D_PT_facesynth_poses(_FaceSynthSubpanel, bpy.types.Panel):
    bl_label = "Poses"

    def draw(self, context):
        settings = context.scene.facesynth
        if settings.neutral_reason:  # which photo is the neutral and why, wrapped: a label does not wrap
            reason = self.layout.column(align=True)
            pixels_per_character = 7 * context.preferences.system.ui_scale  # Blender's UI font, roughly
            width = max(16, int((context.region.width - 50) / pixels_per_character))
            for number, line in enumerate(textwrap.wrap("Neutral " + settings.neutral_reason, width)):
                reason.label(text=line, icon="INFO" if number == 0 else "BLANK1")
        column = self.layout.column(align=True)
        for pose in settings.poses:
            row = column.row(align=True)
            label = f"{pose.name} (neutral)" if pose.name == settings.neutral else pose.name
            row.operator("facesynth.apply_pose", text=label).prototype = pose.name
            keyed = row.operator("facesynth.apply_pose", text="", icon="KEY_HLT")
            keyed.prototype, keyed.keyframe = pose.name, True


class VIEW3D_PT_facesynth_performance(_FaceSynthPanel, bpy.types.Panel):
    """The last performance import's controls, kept in the scene: change them and import it again."""
    bl_label = "Performance"
    bl_parent_id = "VIEW3D_PT_facesynth"

    @classmethod
    def poll(cls, context):
        return native.core is not None and bool(context.scene.facesynth.performance.source)

    def draw(self, context):
        stored = context.scene.facesynth.performance
        column = self.layout.column()
        target = stored.target
        column.label(text=pathlib.Path(bpy.path.abspath(stored.source)).name, icon="FILE_MOVIE")
        column.label(text=f"onto {target.name}'s shape keys" if target else "onto the rig")
        column.prop(stored, "actor_neutral_frame", text="Neutral Frame")
        column.prop(stored, "frame_start")
        row = column.row(align=True)
        if target is None and not rig.of(context.scene).synthesizes_offsets:  # a mesh rig has no head to move
            row.prop(stored, "head_motion", toggle=True)
        row.prop(stored, "smoothing", toggle=True)
        column.prop(stored, "strength")
        gains = column.column(align=True)
        gains.label(text="Gains")
        for group in performance_controls.GROUPS:
            gains.prop(stored, f"gain_{group}")
        operator = "facesynth.import_arkit_performance" if target else "facesynth.import_performance"
        imported = target is not None or any(e is not None and e.animation_data
                                             for e in rig.point_empties(context.scene.facesynth))
        column.operator(operator, text="Import Again" if imported else "Import Performance",
                        icon="FILE_REFRESH").filepath = stored.source


class VIEW3D_PT_facesynth_advanced(_FaceSynthSubpanel, bpy.types.Panel):
    bl_label = "Advanced"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        settings = context.scene.facesynth
        column = self.layout.column()
        _option_rows(column, settings, lambda name: name not in synthesis_options.MAIN_PANEL)
        column.prop(settings, "model_path", text="Model")


class VIEW3D_PT_facesynth_bake(_FaceSynthSubpanel, bpy.types.Panel):
    bl_label = "Bake"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        settings = context.scene.facesynth
        column = self.layout.column()
        column.prop(settings, "bake_filepath", text="")
        row = column.row(align=True)
        row.operator("facesynth.bake", text="Bake", icon="RENDER_ANIMATION")
        row.operator("facesynth.bake", text="Bake and Use").use_result = True
        if settings.baked_sequence is not None:
            column.label(text=f"Showing baked: {settings.baked_sequence.name}", icon="SEQUENCE")
            column.operator("facesynth.use_live", icon="FILE_REFRESH")


classes = (VIEW3D_PT_facesynth, VIEW3D_PT_facesynth_poses, VIEW3D_PT_facesynth_performance, VIEW3D_PT_facesynth_advanced,
           VIEW3D_PT_facesynth_bake)
