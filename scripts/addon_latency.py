"""Latency of the Blender add-on's live rig, run by scripts/bench-addon-latency inside background Blender:
from moving an empty until the image holds the new frame (depsgraph handler + synthesis + foreach_set +
update()), median of many moves, at 512², 1024² and 2048² RGB from 22 prototypes (the 11 sample stills cropped
to 576 by 576 and their mirror images, as native/bench/synthesis_bench.cpp builds them). Also the parts: the
synthesis alone (post-warped, and without the post-warp), and the copy into Blender's image."""
import os
import pathlib
import statistics
import sys
import time

import bpy
import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from blender_script_support import install_addon, median_ms  # noqa: E402

arguments = sys.argv[sys.argv.index("--") + 1:]
zip_path, faces_dir, work = pathlib.Path(arguments[0]), pathlib.Path(arguments[1]), pathlib.Path(arguments[2])
sizes = [int(s) for s in arguments[3].split(",")] if len(arguments) > 3 else [512, 1024, 2048]
moves = int(os.environ.get("FACESYNTH_LATENCY_MOVES", "41"))

addon = install_addon(zip_path)
core = addon.native.core


def resize(image, size):
    """Bilinear resize (pixel centres aligned), enough for a benchmark's prototypes."""
    h, w = image.shape[:2]

    def axis(n_out, n_in):
        x = (np.arange(n_out) + 0.5) * n_in / n_out - 0.5
        x0 = np.clip(np.floor(x).astype(int), 0, n_in - 1)
        return x0, np.clip(x0 + 1, 0, n_in - 1), np.clip(x - x0, 0, 1)

    y0, y1, fy = axis(size, h)
    x0, x1, fx = axis(size, w)
    rows = image[y0] * (1 - fy)[:, None, None] + image[y1] * fy[:, None, None]
    return np.ascontiguousarray(rows[:, x0] * (1 - fx)[None, :, None] + rows[:, x1] * fx[None, :, None], np.float32)


def prototype_set(size):
    folder = work / f"set{size}"
    if folder.is_dir() and len(list(folder.glob("*.pts"))) == 22:
        return folder
    folder.mkdir(parents=True, exist_ok=True)
    for path in sorted(faces_dir.glob("franck_*.jpg")):
        crop = core.read_image(path)[:, 72:648]
        points = core.detect_landmarks(crop)
        for mirror in (False, True):
            image, p = (crop[:, ::-1].copy(), points.copy()) if mirror else (crop, points.copy())
            if mirror:
                p[:, 0] = 575 - p[:, 0]
            stem = ("mirror_" if mirror else "") + path.stem
            core.write_image(folder / f"{stem}.png", resize(image, size))
            core.write_pts(folder / f"{stem}.pts", (p + 0.5) * size / 576 - 0.5)
    return folder


results = []
for size in sizes:
    bpy.ops.wm.read_homefile(use_empty=True)
    start = time.perf_counter()
    bpy.ops.facesynth.setup(directory=str(prototype_set(size)))
    setup_seconds = time.perf_counter() - start
    scene = bpy.context.scene
    settings = scene.facesynth
    model = addon.runtime.load_model(settings)
    empties = addon.rig.point_empties(settings)
    base = [tuple(e.location) for e in empties]
    rng = np.random.default_rng(1)
    step = settings.plane.dimensions.y / size

    move_medians = {}
    for mode in ("PIXELS", "PLANE"):
        settings.warp = mode
        move_times = []
        for i in range(moves):  # a drag: the mouth corners move a few pixels each event
            empties[48].location.x = base[48][0] - step * (3 + 2 * (i % 10))
            empties[54].location.x = base[54][0] + step * (3 + 2 * (i % 7))
            begin = time.perf_counter()
            bpy.context.view_layer.update()
            move_times.append(time.perf_counter() - begin)
        move_medians[mode] = 1e3 * statistics.median(move_times)
    settings.warp = "PIXELS"
    points = addon.rig.read_points(scene)
    out = np.empty((size, size, 4), np.float32)
    hwc = np.empty((size, size, 3), np.float32)

    synth = median_ms(lambda: model.synthesize(points, out=out, layout="blender"))
    synth_hwc = median_ms(lambda: model.synthesize(points, out=hwc))
    no_warp = median_ms(lambda: model.synthesize(points, out=out, layout="blender", post_warp=False))
    copy = median_ms(lambda: (settings.image.pixels.foreach_set(out.ravel()), settings.image.update()))
    rest = addon.rig.of(bpy.context.scene).rest_positions()
    vertices = median_ms(lambda: model.warp_positions(points, rest))
    bent = model.warp_positions(points, rest)

    def bend():
        addon.rig.of(bpy.context.scene).deform(bent)
        bpy.context.view_layer.update()

    settings.live_update = False
    bend_ms = median_ms(bend)
    settings.live_update = True
    results.append((size, move_medians["PIXELS"], move_medians["PLANE"], synth, synth_hwc, no_warp, vertices, bend_ms,
                    copy, setup_seconds, len(rest)))
    print(f"{size}²: move -> image median {move_medians['PIXELS']:.1f} ms (pixels), "
          f"{move_medians['PLANE']:.1f} ms (plane)", flush=True)

print("\n| size | move -> image, post-warp of pixels (median) | move -> image and mesh, mesh post-warp | "
      "synthesis into Blender's layout | synthesis (H, W, 3) | without post-warp | forward map at the vertices | "
      "bending the plane (foreach_set + depsgraph) | foreach_set + update | Set up (analysis) |")
print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
for size, move, move_mesh, synth, synth_hwc, no_warp, vertices, bend_ms, copy, setup, count in results:
    print(f"| {size}² | {move:.1f} ms | {move_mesh:.1f} ms | {synth:.1f} ms | {synth_hwc:.1f} ms | {no_warp:.1f} ms "
          f"| {vertices:.1f} ms ({count} vertices) | {bend_ms:.1f} ms | {copy:.1f} ms | {setup:.0f} s |")
