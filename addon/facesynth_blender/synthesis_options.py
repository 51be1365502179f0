"""The native module's synthesis options (facesynth.synthesis_options(): one table, defined in
native/include/facesynth/synthesis_options.h). The rig's properties, the panel's rows and each frame's
keywords are made from it; no name, default, range or description is restated in the add-on."""
from . import option_properties

# The add-on's own `warp` setting (the module's pixels, or the plane's mesh) stands in for post_warp.
ROWS = [row for row in option_properties.rows("synthesis") if row["name"] != "post_warp"]
MAIN_PANEL = ("method", "threshold")  # the rest are under Advanced


def keywords(settings):
    """Model.synthesize's keywords from the rig's settings (enum identifiers are the choices' names in capitals)."""
    values = {}
    for row in ROWS:
        value = getattr(settings, row["name"])
        values[row["name"]] = value.lower() if row["type"] == "choice" else value
    values["post_warp"] = settings.warp == "PIXELS"
    return values
