"""Where analysed models are kept: beside the .blend (`//facesynth_cache/`, a relative path, so the project
folder moves as one), or in the system's temporary folder for an unsaved file. A model's file name carries a
key of the folder's contents and the analysis options, so a changed photo, .pts or option analyses again and
an unchanged set is reused."""
import pathlib
import tempfile

import bpy

from .rig_maths import folder_key

CACHE_FOLDER = "facesynth_cache"
PROTOTYPES_FOLDER = "facesynth_prototypes"  # stills picked from a clip by Set up from Video


def _project_path(folder, name):
    """(absolute path, the path to store in the scene) of `name` in `folder`: `//folder/name` beside the
    .blend, or in the system's temporary folder while the file is unsaved."""
    if bpy.data.filepath:
        relative = f"//{folder}/{name}"
        return pathlib.Path(bpy.path.abspath(relative)), relative
    absolute = pathlib.Path(tempfile.gettempdir()) / folder / name
    return absolute, str(absolute)


def model_path(directory, options, version):
    """(absolute path of the cached model, the path to store in the scene: `//…` when the .blend is saved)."""
    name = f"{pathlib.Path(directory).resolve().name or 'faces'}-{folder_key(directory, options, version)}.fsm"
    return _project_path(CACHE_FOLDER, name)


def video_prototypes_path(video, count, neutral_frame):
    """(absolute folder, the path to store) for the stills Set up from Video picks out of `video`: beside the
    .blend (`//facesynth_prototypes/<clip>-<key>`), or in the temporary folder while the file is unsaved. The key
    covers the clip's size and time and the options, so a changed clip or count picks again."""
    import hashlib
    video = pathlib.Path(video)
    status = video.stat()
    key = hashlib.sha256(f"{video.resolve()} {status.st_size} {status.st_mtime_ns} {count} {neutral_frame}"
                         .encode()).hexdigest()[:16]
    return _project_path(PROTOTYPES_FOLDER, f"{video.stem}-{key}")


def _copy_into_place(source, target):
    """Copies a file or a folder to `target` by way of a `.partial` beside it, renamed when complete: a farm
    never sees half a model or half a prototype folder."""
    import shutil
    target.parent.mkdir(parents=True, exist_ok=True)
    partial = target.with_name(target.name + ".partial")
    if source.is_dir():
        shutil.rmtree(partial, ignore_errors=True)
        shutil.copytree(source, partial)
    else:
        shutil.copyfile(source, partial)
    partial.replace(target)


def adopt_prototypes_into_project(settings):
    """After the first save of a file set up from a video while unsaved: the picked stills' folder copied beside
    the .blend and stored as a relative path, as the model is."""
    if not settings.directory or settings.directory.startswith("//"):
        return
    source = pathlib.Path(bpy.path.abspath(settings.directory))
    if source.parent != pathlib.Path(tempfile.gettempdir()) / PROTOTYPES_FOLDER or not bpy.data.filepath:
        return
    target = pathlib.Path(bpy.path.abspath(f"//{PROTOTYPES_FOLDER}")) / source.name
    if not target.is_dir() and source.is_dir():
        _copy_into_place(source, target)
    if target.is_dir():
        settings.directory = f"//{PROTOTYPES_FOLDER}/{target.name}"


def beside_blend(path):
    """Where a model set up in an unsaved file lives once the file is saved: //facesynth_cache/<its name>
    (None while the file is unsaved)."""
    if not bpy.data.filepath:
        return None
    return pathlib.Path(bpy.path.abspath(f"//{CACHE_FOLDER}")) / pathlib.Path(path).name


def adopt_into_project(settings):
    """After the first save of a file set up unsaved: copies the model from the temporary folder beside the
    .blend and stores the relative path, so the project folder (and a farm's copy of it) holds its model."""
    if not settings.model_path or settings.model_path.startswith("//"):
        return
    source = pathlib.Path(bpy.path.abspath(settings.model_path))
    target = beside_blend(source)
    if target is None or not source.is_file():
        return
    if not target.is_file():
        _copy_into_place(source, target)
    settings.model_path = f"//{CACHE_FOLDER}/{target.name}"
