"""The compiled core, loaded once. The add-on registers whether or not it loads; when it does not, `error`
says why and what to do (the panel and the preferences show it) and every operator's poll() is False.
Numpy-free: it decides whether the rest of the add-on (which needs numpy) can be imported at all."""
import pathlib
import re
import sys

core = None           # the facesynth module, or None
error = ""            # why it did not load, and what to do
has_numpy = False     # the rest of the add-on needs numpy (Debian's Blender does not pull it in)

BUNDLED = pathlib.Path(__file__).parent / "facesynth"  # scripts/package-addon puts the module(s) here
PYTHON = f"{sys.version_info.major}.{sys.version_info.minor}"


def _bundled_pythons():
    """The Pythons the zip has a module for, e.g. ['3.11', '3.13']."""
    tags = (re.search(r"cpython-(\d)(\d+)", path.name) for path in BUNDLED.glob("_facesynth*.so"))
    return sorted({f"{tag.group(1)}.{tag.group(2)}" for tag in tags if tag}, key=lambda v: tuple(map(int, v.split("."))))


def _explain(exception):
    """What the user can do about an import failure."""
    text = f"{type(exception).__name__}: {exception}"
    missing_library = re.search(r"(\S+\.so[.\d]*): cannot open shared object file", str(exception))
    if missing_library:
        name = missing_library.group(1)
        if (BUNDLED / "libs").is_dir():
            return (f"{text}. {name} comes with the add-on (in {BUNDLED / 'libs'}) and is missing or unreadable: "
                    f"the add-on's files are incomplete. Remove FaceSynth and install the FaceSynth zip again")
        return (f"{text}. This native module was built on this machine and needs {name} installed: install the "
                f"zip that scripts/package-addon builds, which carries its libraries, or the library's package")
    pythons = _bundled_pythons()
    if isinstance(exception, ModuleNotFoundError) and pythons and PYTHON not in pythons:
        return (f"This Blender embeds Python {PYTHON}; this FaceSynth zip has native modules for Python "
                f"{' and '.join(pythons)} only. Install a FaceSynth zip built for Python {PYTHON}")
    if "GLIBC_" in str(exception) or "GLIBCXX_" in str(exception):
        return (f"{text}. This system's C or C++ library is older than the ones this module was built against "
                f"(the FaceSynth zip's modules need glibc 2.31 and gcc 9's libstdc++ or newer: Debian 11, Ubuntu "
                f"20.04, RHEL 9 and later; a module built on this machine needs this machine's)")
    return f"{text}. Remove FaceSynth and install the FaceSynth zip again; if this persists, report this message"


def load():
    """Checks numpy, then imports the native module bundled in the add-on (else one on sys.path: a developer's
    build/python). Never raises."""
    global core, error, has_numpy
    if core is not None:
        return core
    try:
        import numpy  # noqa: F401
        has_numpy = True
    except Exception as exception:  # ImportError, or a broken install
        has_numpy = False
        error = (f"numpy is missing from Blender's Python {PYTHON} ({type(exception).__name__}: {exception}). "
                 f"FaceSynth needs it: on Debian or Ubuntu install the package python3-numpy "
                 f"(sudo apt install python3-numpy), then restart Blender. Blender from blender.org includes it")
        return None
    try:
        if BUNDLED.is_dir():
            from . import facesynth as module  # noqa: F401  (the zip's copy)
        else:
            import facesynth as module  # noqa: F401  (a developer's build/python on sys.path)
        core, error = module, ""
    except Exception as exception:  # ImportError, OSError (a missing shared library), an ABI mismatch, ...
        core, error = None, _explain(exception)
    return core
