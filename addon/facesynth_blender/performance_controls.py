"""The controls every performance import takes (a video, a TRACK.json or an ARKit take; onto the photo rig or
onto ARKit shape keys): defined once here, as properties of both import operators and of the scene
(`scene.facesynth.performance`), which keeps the last import's and shows them in the panel to import again with."""
import bpy
from bpy.props import FloatProperty, IntProperty, PointerProperty, StringProperty

from . import option_properties

GROUPS = ("jaw", "brows", "eyes", "mouth")  # the module's face groups (face_layout.h)


def _gain(group):
    return FloatProperty(name=group.capitalize(), default=1.0, min=0.0, max=10.0,
                         description=f"Strength of the {group}'s motion on top of Strength "
                                     f"(0 holds them at the neutral, 2 doubles their motion)")


def _from_table(table, name, note=""):
    """A control made from a row of the module's tables (option_properties); None without the module."""
    return lambda: option_properties.property_for(option_properties.row(table, name), note=note)


CONTROLS = {
    "frame_start": lambda: IntProperty(name="Start Frame", default=1, min=-1048574, max=1048574,
                                       description="The scene frame the performance's first frame lands on"),
    "actor_neutral_frame": lambda: IntProperty(
        name="Actor Neutral Frame", default=-1, min=-1,
        description="The clip's frame (from 0) with the actor's neutral face (-1: the frame nearest the clip's median "
                    "shape); for an ARKit take onto the photo rig, the row of the actor's rest (-1: all weights 0)"),
    "head_motion": _from_table("retarget", "head_motion", "; the photo rig only"),
    "smoothing": _from_table("tracking", "smoothing", "; videos only"),
    "strength": _from_table("retarget", "strength"),
    **{f"gain_{group}": (lambda group=group: _gain(group)) for group in GROUPS},
}


def add_controls(cls):
    """Adds every control as a property of `cls` (an operator or a property group), before registration."""
    for name, make in CONTROLS.items():
        made = make()
        if made is not None:  # the module's rows are missing when it did not load: nothing is usable then
            cls.__annotations__[name] = made
    return cls


@add_controls
class FaceSynthPerformance(bpy.types.PropertyGroup):
    source: StringProperty(name="Performance", subtype="FILE_PATH",
                           description="The last performance imported (a video, a TRACK.json or an ARKit take)")
    target: PointerProperty(type=bpy.types.Object,
                            description="The mesh whose ARKit shape keys it keyed (none: the photo rig)")


def resolved(operator, scene):
    """The operator's controls: each one given to it, else the scene's (the last import's)."""
    stored = scene.facesynth.performance
    return {name: getattr(operator, name) if operator.properties.is_property_set(name) else getattr(stored, name)
            for name in CONTROLS}


def fill_from_scene(operator, scene):
    """Sets the controls not given to the operator to the scene's, before its file browser shows them."""
    for name, value in resolved(operator, scene).items():
        setattr(operator, name, value)


def remember(scene, controls, source, target=None):
    """Keeps an import's controls and source in the scene (saved with the .blend)."""
    stored = scene.facesynth.performance
    for name, value in controls.items():
        setattr(stored, name, value)
    stored.source = str(source)
    stored.target = target


def gains(controls):
    """The face group gains as the module's keyword takes them."""
    return {group: controls[f"gain_{group}"] for group in GROUPS}


classes = (FaceSynthPerformance,)
