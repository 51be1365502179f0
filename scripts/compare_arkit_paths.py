"""Compares the two ways a video reaches a rig (issue 35): video -> track -> retarget (2-D), and video -> track ->
ARKit take (facesynth arkit) -> retarget_take, on the rig's mouth and eye openings (inner-lip and eyelid gaps over
the rig's neutral eye distance, so the head's scale does not count), as a correlation over the clip, with the head
motion kept and removed.

Usage: PYTHONPATH=build/python /usr/bin/python3 scripts/compare_arkit_paths.py MODEL TRACK.json...
"""
import sys

import numpy as np

import facesynth

OPENINGS = {"mouth": [(61, 67), (62, 66), (63, 65)], "right eye": [(37, 41), (38, 40)],
            "left eye": [(43, 47), (44, 46)]}


def openings(track, eye_distance):
    points = np.array([frame["points"] for frame in track["frames"]])
    return {name: np.mean([np.linalg.norm(points[:, a] - points[:, b], axis=1) for a, b in pairs], axis=0) /
            eye_distance for name, pairs in OPENINGS.items()}


def main(model_path, tracks):
    model = facesynth.Model.load(model_path)
    neutral, size = model.neutral_points, (model.shape[1], model.shape[0])
    eye_distance = np.linalg.norm(neutral[36:42].mean(0) - neutral[42:48].mean(0))
    print("| clip | head motion | " + " | ".join(f"{name} r" for name in OPENINGS) + " |")
    print("|---|---|" + "---|" * len(OPENINGS))
    for path in tracks:
        track = facesynth.read_track(path)
        if any(frame["points"] is None for frame in track["frames"]):
            track = dict(track, frames=[f for f in track["frames"] if f["points"] is not None])
            track["frames"] = [dict(f, frame=i) for i, f in enumerate(track["frames"])]
        take = facesynth.arkit_take(track)
        for head_motion in (True, False):
            direct = openings(facesynth.retarget(track, neutral, size, head_motion=head_motion), eye_distance)
            through = openings(facesynth.retarget_take(take, neutral, size, head_motion=head_motion), eye_distance)
            r = [np.corrcoef(direct[name], through[name])[0, 1] for name in OPENINGS]
            print(f"| {track['video']} | {'keep' if head_motion else 'remove'} | " +
                  " | ".join(f"{value:.3f}" for value in r) + " |")


if __name__ == "__main__":
    if len(sys.argv) < 3:
        raise SystemExit(__doc__)
    main(sys.argv[1], sys.argv[2:])
