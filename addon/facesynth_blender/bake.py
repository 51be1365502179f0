"""Baking: the rig's finished frames (post-warped, whichever way the live rig shows them) written as an image
sequence, and the rig's material switched to that sequence, so a machine without the add-on renders the
same frames. EXR: float RGB, scene-linear (EXR's convention and Blender's for float images), exactly the
pixels the live image holds. PNG: the synthesized values as the photos encode them (sRGB), 8 or 16-bit. A
mesh rig's frames are its maps' signed offsets (EXR only), shown through the Displace texture. Each file is
written atomically by the native module, so a cancelled bake leaves only complete files."""
import pathlib

import bpy
import numpy as np

from . import rig, rig_maths, runtime, synthesis_options

FORMATS = {".exr": 32, ".png": None}  # None: the operator's PNG bit depth


def frame_path(filepath, frame):
    """`//bake/face_####.exr` at frame 7 -> /abs/bake/face_0007.exr (rig_maths.numbered_path)."""
    return rig_maths.numbered_path(bpy.path.abspath(filepath), frame)


def check_filepath(filepath):
    suffix = pathlib.Path(bpy.path.abspath(filepath)).suffix.lower()
    if suffix not in FORMATS:
        raise RuntimeError(f"{filepath}: bake to .exr (float, scene-linear) or .png (8/16-bit sRGB), not "
                           f"'{suffix or 'no extension'}'")
    return suffix


class Writer:
    """Files written on two threads while the next frames are synthesized (the module's encoders release the
    GIL; OpenCV's EXR encoder, ZIP-compressed, takes longer than a frame's synthesis). `wait()` returns once
    every file handed over is complete, and re-raises a failed write."""

    def __init__(self):
        from concurrent.futures import ThreadPoolExecutor
        self.pool = ThreadPoolExecutor(max_workers=2, thread_name_prefix="facesynth-bake")
        self.pending = []

    def write(self, path, pixels, bits):
        self.pending.append(self.pool.submit(runtime.native.core.write_image, path, pixels, bits=bits))
        while len(self.pending) > 4:  # a few frames in flight, not the whole sequence in memory
            self.pending.pop(0).result()

    def wait(self):
        try:
            for future in self.pending:
                future.result()
        finally:
            self.pending = []
            self.pool.shutdown(wait=True)


def bake_frame(scene, filepath, frame, png_bits, writer):
    """Synthesizes `frame` (the empties' positions there, from the depsgraph) and hands its file to `writer`."""
    runtime.suspended = True  # the live handlers need not make the frame too
    try:
        scene.frame_set(frame)
    finally:
        runtime.suspended = False
    settings = scene.facesynth
    model = runtime.load_model(settings)
    points = rig.of(scene).read_points(bpy.context.evaluated_depsgraph_get())
    options = dict(synthesis_options.keywords(settings), post_warp=True)
    path = frame_path(filepath, frame)
    path.parent.mkdir(parents=True, exist_ok=True)
    if rig.of(scene).synthesizes_offsets:  # the map's raw offsets (the mesh's local frame), top row first
        writer.write(path, model.synthesize(points, **options), 32)
    elif check_filepath(filepath) == ".exr":
        rgba = model.synthesize(points, layout="blender", **options)
        writer.write(path, np.ascontiguousarray(rgba[::-1, :, :3]), 32)
    else:
        writer.write(path, model.synthesize(points, **options), png_bits)
    return path


def use_baked_sequence(scene, first_file, frame_start, frame_count):
    """Shows the baked sequence (an image sequence with auto refresh) instead of the live image — on the
    plane, kept flat, or in the mesh's Displace texture: what a render without the add-on needs."""
    settings = scene.facesynth
    runtime.flatten(scene)  # the baked frames are post-warped: the plane must be flat
    sequence = bpy.data.images.load(str(first_file), check_existing=False)
    sequence.name = "FaceSynth Baked"
    sequence.source = "SEQUENCE"
    if rig.of(scene).synthesizes_offsets:
        sequence.colorspace_settings.name = "Non-Color"  # offsets, not colours
    if bpy.data.filepath:
        sequence.filepath = bpy.path.relpath(str(first_file))  # the project folder moves as one
    owner, user = rig.of(scene).image_user()
    owner.image = sequence
    user.frame_start = frame_start
    user.frame_offset = frame_start - 1
    user.frame_duration = frame_count
    user.use_auto_refresh = True
    user.use_cyclic = False
    settings.baked_sequence = sequence


def use_live_image(scene):
    settings = scene.facesynth
    rig.of(scene).image_user()[0].image = settings.image
    settings.baked_sequence = None
    runtime.forget(scene)
    runtime.update(scene, bpy.context.evaluated_depsgraph_get() if scene == bpy.context.scene else None)
