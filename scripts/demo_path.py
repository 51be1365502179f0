#!/usr/bin/python3
"""The demo's animation and edited expression, through the Python module (as a pipeline would drive it).

Usage: demo_path.py MODEL OUT_DIR [--steps N]

- OUT_DIR/path/frame_NNNN.png: a smooth closed path of feature points through every prototype's points in
  name order (a centripetal-free uniform Catmull-Rom spline, so it passes through each expression exactly,
  head motion included), synthesised by the multi-layer method; several frames at once on a thread pool,
  since synthesize() releases the GIL and is safe on one model from many threads.
- OUT_DIR/edited_blendshape_vs_multilayer.png: an expression no prototype shows — the neutral with one
  prototype's mouth and chin and another's brows — by blend shape (left) and multi-layer (right),
  with 2x crops of a brow and eye and of the mouth below each.
"""
import argparse
import concurrent.futures
import os
import pathlib

import numpy as np

import facesynth

MOUTH_AND_CHIN = list(range(5, 12)) + list(range(48, 68))  # dlib's 68-point layout: the chin moves with the mouth
BROWS = list(range(17, 27))
LEFT_BROW_AND_EYE = list(range(17, 22)) + list(range(36, 42))
MOUTH = list(range(48, 68))


def similarity_to(source, target):
    """The least-squares similarity (Umeyama) taking the rows of `source` onto `target`, as a function."""
    mu_s, mu_t = source.mean(axis=0), target.mean(axis=0)
    a, b = source - mu_s, target - mu_t
    u, d, vt = np.linalg.svd(b.T @ a)
    sign = np.diag([1, np.sign(np.linalg.det(u @ vt))])
    rotation = u @ sign @ vt
    scale = np.trace(np.diag(d) @ sign) / (a ** 2).sum()
    return lambda p: (p - mu_s) @ (scale * rotation).T + mu_t


def catmull_rom_loop(keys, steps):
    """`steps` points per segment of the closed uniform Catmull-Rom spline through `keys` (K by N by 2)."""
    k = len(keys)
    frames = []
    for i in range(k):
        p0, p1, p2, p3 = keys[(i - 1) % k], keys[i], keys[(i + 1) % k], keys[(i + 2) % k]
        for t in np.arange(steps) / steps:
            frames.append(0.5 * (2 * p1 + (p2 - p0) * t + (2 * p0 - 5 * p1 + 4 * p2 - p3) * t ** 2 +
                                 (3 * p1 - p0 - 3 * p2 + p3) * t ** 3))
    return frames


def crop_zoom(image, centre, half, zoom):
    y, x = (int(round(c)) for c in centre)
    y = min(max(y, half), image.shape[0] - half)
    x = min(max(x, half), image.shape[1] - half)
    crop = image[y - half: y + half, x - half: x + half]
    return np.repeat(np.repeat(crop, zoom, axis=0), zoom, axis=1)


def panel(image, points):
    """The image above 2x crops of one brow and eye, and of the mouth."""
    half = image.shape[1] // 12
    crops = [crop_zoom(image, points[r].mean(axis=0)[::-1], half, 2) for r in (LEFT_BROW_AND_EYE, MOUTH)]
    row = np.concatenate([crops[0], np.ones((crops[0].shape[0], 4, image.shape[2]), np.float32), crops[1]], axis=1)
    pad = image.shape[1] - row.shape[1]
    row = np.pad(row, ((0, 0), (pad // 2, pad - pad // 2), (0, 0)), constant_values=1)
    return np.concatenate([image, np.ones((4, image.shape[1], image.shape[2]), np.float32), row], axis=0)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("model")
    parser.add_argument("out", type=pathlib.Path)
    parser.add_argument("--steps", type=int, default=8, help="frames between two prototypes (default 8)")
    args = parser.parse_args()
    model = facesynth.Model.load(args.model)
    (args.out / "path").mkdir(parents=True, exist_ok=True)

    frames = catmull_rom_loop(np.array(model.prototype_points), args.steps)

    def render(index):
        image = model.synthesize(frames[index])
        facesynth.write_image(args.out / "path" / f"frame_{index:04d}.png", image)

    with concurrent.futures.ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        list(pool.map(render, range(len(frames))))
    print(f"{len(frames)} frames -> {args.out / 'path'}")

    # The edited expression: the mouth and chin of the prototype whose mouth moves most, the brows of another
    # whose brows move most, each carried into the neutral's head pose by the similarity fit of all its points
    # (as the analysis removes head motion); the rest of the face stays neutral.
    neutral = model.neutral_points
    posed = [similarity_to(p, neutral)(p) for p in model.prototype_points]
    moves = [np.linalg.norm(p - neutral, axis=1) for p in posed]
    mouth_from = int(np.argmax([m[MOUTH_AND_CHIN].sum() for m in moves]))
    brows_from = int(np.argmax([m[BROWS].sum() if i != mouth_from else 0 for i, m in enumerate(moves)]))
    edited = neutral.copy()
    edited[MOUTH_AND_CHIN] = posed[mouth_from][MOUTH_AND_CHIN]
    edited[BROWS] = posed[brows_from][BROWS]
    facesynth.write_pts(args.out / "edited.pts", edited)
    sides = [panel(model.synthesize(edited, method=m), edited) for m in ("blendshape", "multilayer")]
    gap = np.ones((sides[0].shape[0], 8, sides[0].shape[2]), np.float32)
    facesynth.write_image(args.out / "edited_blendshape_vs_multilayer.png", np.concatenate([sides[0], gap, sides[1]], axis=1))
    print(f"edited expression (mouth of {model.prototype_names[mouth_from]}, brows of "
          f"{model.prototype_names[brows_from]}) -> {args.out / 'edited_blendshape_vs_multilayer.png'}")


if __name__ == "__main__":
    main()
