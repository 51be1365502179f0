"""The compiled core, loaded once. The add-on registers whether or not it loads; when it does not, `error`
says why (the panel and the preferences show it) and every operator's poll() is False."""
import sys

core = None  # the facesynth module, or None
error = ""   # why it did not load


def load():
    """Imports the native module bundled in the add-on (scripts/package-addon puts it in facesynth/ beside
    this file), else one on sys.path (a developer's build/python). Never raises."""
    global core, error
    if core is not None:
        return core
    try:
        try:
            from . import facesynth as module  # noqa: F401  (the bundled copy)
        except ModuleNotFoundError as missing:
            if missing.name != f"{__package__}.facesynth":
                raise
            import facesynth as module  # noqa: F401
        core, error = module, ""
    except Exception as exception:  # ImportError, OSError (a missing shared library), an ABI mismatch, ...
        core = None
        error = (f"{type(exception).__name__}: {exception}. The native module must be built for Blender's "
                 f"Python {sys.version_info.major}.{sys.version_info.minor}: install the zip that "
                 f"scripts/package-addon builds")
    return core
