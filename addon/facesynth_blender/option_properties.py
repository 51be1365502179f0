"""Blender properties made from the native module's option tables (facesynth.synthesis_options(),
tracking_options(), retarget_options(), analysis_options(), prototype_pick_options(), ...; one definition each,
native/include/facesynth/option_table.h): no name, default, range or description is restated in the add-on."""
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty

from . import native


def rows(table):
    """The rows of a table ("synthesis", "tracking", "retarget", "analysis", ...: facesynth.<table>_options());
    none without the module."""
    return getattr(native.core, f"{table}_options")() if native.core else []


def row(table, name):
    """One row of a table, by name; None without the module."""
    return next((row for row in rows(table) if row["name"] == name), None)


def with_rows(*rows):
    """A class decorator adding a property per (table, name) row before registration; none without the module
    (its operators are unavailable then: poll() is False)."""
    def add(cls):
        for table, name in rows:
            made = property_for(row(table, name))
            if made is not None:
                cls.__annotations__[name] = made
        return cls
    return add


def property_for(row, note="", **extra):
    """A property for one row: an EnumProperty for a choice (identifiers: the names in capitals), a
    BoolProperty for a bool (the CLI's words for it, if any, are not the add-on's), else an Int- or
    FloatProperty with the row's range. note: appended to the description; extra: e.g. update=. None for
    no row."""
    if row is None:
        return None
    common = dict(name=row["label"], description=row["help"] + note, **extra)
    if row["type"] == "choice":
        items = [(choice["name"].upper(), choice["label"], choice["help"]) for choice in row["choices"]]
        return EnumProperty(items=items, default=row["default"].upper(), **common)
    if row["type"] == "bool":
        return BoolProperty(default=row["default"], **common)
    limits = {key: row[key] for key in ("min", "max") if row[key] is not None}
    if row["type"] == "int" and row["choices"]:  # a word for the lowest value (regions: "auto" is 0)
        word = row["choices"][0]
        common["description"] += f" ({row['min']}: {word['help']})"
        return IntProperty(default=row["min"] if row["default"] == word["name"] else row["default"], **limits, **common)
    kind = IntProperty if row["type"] == "int" else FloatProperty
    return kind(default=row["default"], **limits, **common)
