"""Measures facesynth's ARKit solver (native/include/facesynth/arkit_solver.h) on ICT-FaceKit itself: held-out
faces the basis was not made from — another identity from ICT's identity shapes, 3-6 expression shapes at random
weights per frame, the head turning — seen by a camera, solved by facesynth.arkit_take, and compared with the
weights that made them: the mean absolute weight error and each shape's correlation over the take.

The basis is ICT's generic face; a test identity is the generic neutral plus 20 of ICT's identity modes at
N(0, 1) coefficients (its 68 landmark vertices, ICT's linear model: the expression offsets are the same for every
identity). Conditions: scaled orthographic or a perspective camera 60 cm away; the head turning ±6° or ±20° yaw
(with ±4° / ±12° pitch and ±3° / ±8° roll); no point noise or 0.5 px (at 12 px per cm, a 320-pixel face width).

Usage: PYTHONPATH=build/python /usr/bin/python3 scripts/evaluate_arkit_solver.py ICT_FACEKIT_CHECKOUT
(a checkout: git -C MIRROR archive HEAD FaceXModel | tar -x -C DIR)
"""
import json
import pathlib
import sys
import time

import numpy as np

import facesynth

PIXELS_PER_CM = 12.0
FRAMES = 300
IDENTITIES = 5


def landmarks(obj, indices):
    vertices = [line.split()[1:4] for line in obj.read_text().splitlines() if line.startswith("v ")]
    return np.array([[float(value) for value in vertices[i]] for i in indices])


def rotation(yaw, pitch, roll):
    cy, sy, cp, sp, cr, sr = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch), np.cos(roll), np.sin(roll)
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rx = np.array([[1, 0, 0], [0, cp, -sp], [0, sp, cp]])
    rz = np.array([[cr, -sr, 0], [sr, cr, 0], [0, 0, 1]])
    return ry @ rx @ rz


def synthetic_track(identity, offsets, shapes, turn, perspective, noise, random):
    frames, truth, turns = [], [], []
    amplitude = np.radians([6, 4, 3]) if turn == "small" else np.radians([20, 12, 8])
    for f in range(FRAMES):
        weights = np.zeros(52)
        if f > 0:
            chosen = random.choice(shapes, size=random.integers(3, 7), replace=False)
            weights[chosen] = random.uniform(0.2, 1.0, size=len(chosen))
        phase = 0.05 * f
        angles = np.zeros(3) if f == 0 else amplitude * np.sin([phase, 0.7 * phase + 1, 1.3 * phase + 2])
        face = (identity + np.tensordot(weights, offsets, 1)) @ rotation(*angles).T
        if perspective:
            depth = 60.0 - face[:, 2]  # cm from the camera
            xy = face[:, :2] * (60.0 / depth)[:, None]
        else:
            xy = face[:, :2]
        points = np.column_stack([200 + PIXELS_PER_CM * xy[:, 0], 150 - PIXELS_PER_CM * xy[:, 1]])
        points += noise * random.standard_normal(points.shape)
        frames.append({"frame": f, "time": f / 30.0, "points": points, "confidence": 1.0})
        truth.append(weights)
        turns.append(angles)
    track = {"video": "synthetic.mp4", "fps": 30.0, "width": 400, "height": 300, "layout": "ibug68", "frames": frames}
    return track, np.array(truth), np.array(turns)


def correlations(truth, solved):
    result = np.full(truth.shape[1], np.nan)
    for k in range(truth.shape[1]):
        if truth[:, k].std() > 0:
            result[k] = 0.0 if solved[:, k].std() == 0 else np.corrcoef(truth[:, k], solved[:, k])[0, 1]
    return result


def main(checkout):
    model = pathlib.Path(checkout) / "FaceXModel"
    indices = json.loads((model / "vertex_indices.json").read_text())["idx_to_landmark_verts"]
    neutral = landmarks(model / "generic_neutral_mesh.obj", indices)
    modes = np.array([landmarks(model / f"identity{m:03d}.obj", indices) - neutral for m in range(20)])
    basis = facesynth.arkit_basis()
    offsets, names = basis["offsets"], basis["names"]
    if np.abs(basis["neutral"] - neutral).max() > 1e-4:
        raise SystemExit("the checkout's generic neutral is not the basis's: another ICT-FaceKit version?")
    moving = [k for k in range(52) if np.linalg.norm(offsets[k][:, :2], axis=1).max() >= 0.3]
    generated = [k for k in range(52) if names[k] != "tongueOut"]
    print(f"{len(moving)} of 52 shapes move a point 0.3 cm or more in the image plane; not: "
          + ", ".join(names[k] for k in range(52) if k not in moving))
    random = np.random.default_rng(35)
    print("| camera | head turn | noise | mean abs error | lowest r (moving shapes) | median r | head angle error, median | ms per frame |")
    print("|---|---|---|---|---|---|---|---|")
    for perspective in (False, True):
        for turn in ("small", "large"):
            for noise in (0.0, 0.5):
                errors, lowest, medians, angle_errors, seconds, frames = [], [], [], [], 0.0, 0
                worst = {}
                for _ in range(IDENTITIES):
                    identity = neutral + np.tensordot(random.standard_normal(20), modes, 1)
                    track, truth, turns = synthetic_track(identity, offsets, generated, turn, perspective, noise, random)
                    start = time.perf_counter()
                    take = facesynth.arkit_take(track, actor_neutral_frame=0)
                    seconds += time.perf_counter() - start
                    frames += FRAMES
                    solved = take["weights"]
                    angle_errors.append(np.degrees(np.abs(take["head"] - turns).max(axis=1)))
                    errors.append(np.abs(solved - truth).mean())
                    r = correlations(truth, solved)[moving]
                    lowest.append(np.nanmin(r))
                    medians.append(np.nanmedian(r))
                    for k, value in zip(moving, r):
                        worst[names[k]] = min(worst.get(names[k], 1.0), value)
                weakest = sorted(worst.items(), key=lambda item: item[1])[:3]
                print(f"| {'perspective 60 cm' if perspective else 'orthographic'} | ±{6 if turn == 'small' else 20}° "
                      f"| {noise} px | {np.mean(errors):.3f} | {min(lowest):.2f} "
                      f"({', '.join(f'{n} {v:.2f}' for n, v in weakest)}) | {np.median(medians):.3f} "
                      f"| {np.median(np.concatenate(angle_errors)):.2f}° | {1000 * seconds / frames:.2f} |")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        raise SystemExit(__doc__)
    main(sys.argv[1])
