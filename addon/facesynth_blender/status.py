"""What the add-on shows when it cannot work (no numpy, or the native module did not load), and its
preferences. Numpy-free: registered even when the rest of the add-on cannot be imported."""
import bpy

from . import native


def draw_native_error(layout):
    box = layout.box()
    box.alert = True
    box.label(text="FaceSynth cannot run" if not native.has_numpy else "Native module not loaded", icon="ERROR")
    column = box.column(align=True)
    words, line = native.error.split(), ""
    for word in words:  # wrap: a label is one line
        if len(line) + len(word) > 48:
            column.label(text=line)
            line = ""
        line = f"{line} {word}".strip()
    if line:
        column.label(text=line)


class VIEW3D_PT_facesynth_status(bpy.types.Panel):
    """The FaceSynth tab when numpy is missing: only the reason."""
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "FaceSynth"
    bl_label = "FaceSynth"

    def draw(self, context):
        draw_native_error(self.layout)


class FaceSynthPreferences(bpy.types.AddonPreferences):
    bl_idname = __package__

    shape_predictor: bpy.props.StringProperty(
        name="dlib 68-point model", subtype="FILE_PATH",
        description="shape_predictor_68_face_landmarks.dat, for finding feature points in photos and videos "
                    "(empty: Debian's libdlib-data, /usr/share/dlib); 100 MB, so not in the add-on")

    def draw(self, context):
        if native.core is None:
            draw_native_error(self.layout)
        else:
            self.layout.label(text=f"Native module {native.core.__version__} loaded", icon="CHECKMARK")
            self.layout.prop(self, "shape_predictor")


classes_without_numpy = (VIEW3D_PT_facesynth_status, FaceSynthPreferences)
