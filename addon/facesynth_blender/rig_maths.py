"""The add-on's Blender-free maths (numpy and the standard library only), so plain pytest outside Blender
tests it (addon/tests/): image <-> plane coordinates, the plane's grid, the region overlay's colours, the
mesh rig's choice of feature vertices, the model cache's key and a baked frame's file name. Image
coordinates: x right, y down, pixel centres at integers (as the native module takes them); the plane's
local XY: y up, the plane `plane_height` tall and centred."""
import hashlib
import pathlib
import re

import numpy as np

PLANE_HEIGHT = 2.0


def plane_size(width, height):
    """The plane's (width, height) in its local units for a width by height image."""
    return PLANE_HEIGHT * width / height, PLANE_HEIGHT


def image_to_local(points, width, height):
    """(N, 2) image coordinates -> (N, 2) plane-local XY."""
    plane_w, plane_h = plane_size(width, height)
    local = np.empty((len(points), 2))
    local[:, 0] = ((points[:, 0] + 0.5) / width - 0.5) * plane_w
    local[:, 1] = (0.5 - (points[:, 1] + 0.5) / height) * plane_h
    return local


def local_to_image(local, width, height):
    """(N, 2) plane-local XY -> (N, 2) image coordinates (image_to_local's inverse)."""
    plane_w, plane_h = plane_size(width, height)
    points = np.empty((len(local), 2))
    points[:, 0] = (local[:, 0] / plane_w + 0.5) * width - 0.5
    points[:, 1] = (0.5 - local[:, 1] / plane_h) * height - 0.5
    return points


def grid_rest_positions(columns, rows, width, height):
    """The (columns + 1) * (rows + 1) vertices of the plane's grid, rows bottom to top, as (V, 2) image
    coordinates: its corners are the image's corners (-0.5, height - 0.5), (width - 0.5, -0.5)."""
    u, v = np.meshgrid(np.linspace(0, 1, columns + 1), np.linspace(0, 1, rows + 1))
    return np.stack([u.ravel() * width - 0.5, (1 - v.ravel()) * height - 0.5], axis=1)


def region_pixels(labels):
    """(H, W) region labels (-1 off the face) -> (H, W, 4) float32 RGBA in Blender's layout (rows bottom to
    top): one well-spread hue per region, alpha 0.5 on the face, 0 off it."""
    count = int(labels.max()) + 1
    golden = (np.arange(max(count, 1)) * 0.618034) % 1.0
    hue = golden[:, None] * 6.0
    palette = np.clip(np.abs(((hue + np.array([0.0, 4.0, 2.0])) % 6.0) - 3.0) - 1.0, 0, 1) ** 2.2
    flipped = labels[::-1]
    rgba = np.zeros(flipped.shape + (4,), np.float32)
    inside = flipped >= 0
    rgba[inside, :3] = palette[flipped[inside]]
    rgba[inside, 3] = 0.5
    return rgba


def spread_moving_vertices(offsets, neutral, count, moving_fraction):
    """Up to `count` vertex indices, sorted, among those the expressions move at least `moving_fraction` of the
    largest motion: the most moved first, then each the farthest from those chosen (farthest-point sampling
    of the neutral's positions). offsets: each expression's (V, 3) offsets from the neutral; neutral: (V, 3).
    [] when nothing moves."""
    motion = np.max([np.linalg.norm(o, axis=1) for o in offsets], axis=0)
    if motion.max() <= 0:
        return []
    candidates = np.flatnonzero(motion >= moving_fraction * motion.max())
    chosen = [int(candidates[np.argmax(motion[candidates])])]
    distance = np.linalg.norm(neutral[candidates] - neutral[chosen[0]], axis=1)
    while len(chosen) < min(count, len(candidates)):
        pick = int(np.argmax(distance))
        chosen.append(int(candidates[pick]))
        distance = np.minimum(distance, np.linalg.norm(neutral[candidates] - neutral[candidates[pick]], axis=1))
    return sorted(chosen)


def folder_key(directory, options, version):
    """SHA-256 (16 hex digits) of every file's name and bytes in `directory`, the options and the core's version."""
    digest = hashlib.sha256(f"facesynth {version} {sorted(options.items())}".encode())
    for path in sorted(pathlib.Path(directory).iterdir()):
        if path.is_file():
            digest.update(path.name.encode() + b"\0")
            with open(path, "rb") as file:
                for block in iter(lambda: file.read(1 << 20), b""):
                    digest.update(block)
    return digest.hexdigest()[:16]


def numbered_path(path, frame):
    """`/abs/bake/face_####.exr` at frame 7 -> /abs/bake/face_0007.exr: the last run of '#' is the frame
    number, zero-padded to its length; a path without one gets `_####` before the extension."""
    path = str(path)
    if "#" not in pathlib.Path(path).name:
        suffix = pathlib.Path(path).suffix
        path = f"{path[:len(path) - len(suffix)]}_####{suffix}"
    last = list(re.finditer(r"#+", path))[-1]
    return pathlib.Path(path[:last.start()] + str(frame).zfill(last.end() - last.start()) + path[last.end():])
