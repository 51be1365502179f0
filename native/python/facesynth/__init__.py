"""facesynth: detail-preserving facial expression synthesis from a few example photos.

A thin package over the compiled core (facesynth._facesynth), importable from Debian's Python and from
Blender's embedded Python. Long calls release the GIL; bad arguments raise ValueError, file problems OSError.
"""
from ._facesynth import (  # noqa: F401
    FileError,
    Model,
    SteerablePyramid,
    __version__,
    align,
    detect_landmarks,
    evaluate_video,
    median_shape_frame,
    pick_prototypes,
    push_pull_fill,
    rasterize_uv,
    read_image,
    read_pts,
    read_track,
    retarget,
    synthesis_options,
    track,
    uv_seams,
    write_image,
    write_pts,
    write_track,
    write_uv_prototype_set,
)

__all__ = [
    "FileError",
    "Model",
    "SteerablePyramid",
    "__version__",
    "align",
    "detect_landmarks",
    "evaluate_video",
    "median_shape_frame",
    "pick_prototypes",
    "push_pull_fill",
    "rasterize_uv",
    "read_image",
    "read_pts",
    "read_track",
    "retarget",
    "synthesis_options",
    "track",
    "uv_seams",
    "write_image",
    "write_pts",
    "write_track",
    "write_uv_prototype_set",
]
