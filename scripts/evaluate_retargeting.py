"""How faithfully a performance carries onto another face (issue 27, part 7), run by scripts/evaluate-retargeting.
For each actor clip: track it, retarget it onto the rig (a prototype folder), animate every frame, then track
the animation itself and compare, frame by frame, what the actor did with what the rig's face does:
  - the mouth opening (the inner lips' gap over the eyes' distance) and each eye's opening (its aspect ratio,
    Soukupová and Čech 2016), the actor's from its track and the rig's from dlib on the synthesised frames:
    Pearson correlation over the clip;
  - the frame-to-frame change (mean absolute pixel difference of consecutive frames inside the face) of the
    synthesised video against the actor's: a pop is a frame whose change exceeds 5 times the clip's median
    while the actor's stays under 2 times its own.
Writes report.md, a side-by-side video (actor | rig) per clip and a sheet of frames to look at."""
import argparse
import json
import pathlib
import shutil
import subprocess
import sys

import numpy as np

import facesynth


def measures(track):
    """(frames, 3): mouth opening, right and left eye openings; NaN where the face was lost."""
    result = np.full((len(track["frames"]), 3), np.nan)
    for i, frame in enumerate(track["frames"]):
        p = frame["points"]
        if p is None:
            continue
        eyes = np.linalg.norm(p[42:48].mean(0) - p[36:42].mean(0))
        gap = np.mean([np.linalg.norm(p[a] - p[b]) for a, b in ((61, 67), (62, 66), (63, 65))])

        def opening(first):
            return (np.linalg.norm(p[first + 1] - p[first + 5]) + np.linalg.norm(p[first + 2] - p[first + 4])) / (
                2 * np.linalg.norm(p[first] - p[first + 3]))

        result[i] = gap / eyes, opening(36), opening(42)
    return result


def pearson(a, b):
    keep = np.isfinite(a) & np.isfinite(b)
    return float(np.corrcoef(a[keep], b[keep])[0, 1])


def frames_of(video, width, height):
    """Every frame of `video` as (H, W, 3) uint8, through the ffmpeg program."""
    raw = subprocess.run(["ffmpeg", "-v", "error", "-i", str(video), "-f", "rawvideo", "-pix_fmt", "rgb24", "-"],
                         capture_output=True, check=True).stdout
    return np.frombuffer(raw, np.uint8).reshape(-1, height, width, 3)


def changes(frames, mask):
    return np.array([np.abs(frames[i + 1].astype(np.int16) - frames[i])[mask].mean() for i in range(len(frames) - 1)])


def face_box_mask(track, width, height):
    """Where the face was over the clip: the union of the tracked points' bounding boxes."""
    mask = np.zeros((height, width), bool)
    for frame in track["frames"]:
        if frame["points"] is not None:
            (x0, y0), (x1, y1) = frame["points"].min(0).astype(int), frame["points"].max(0).astype(int)
            mask[max(y0, 0):y1 + 1, max(x0, 0):x1 + 1] = True
    return mask


def main():
    parser = argparse.ArgumentParser(prog="evaluate-retargeting")
    parser.add_argument("rig", type=pathlib.Path, help="a prototype folder")
    parser.add_argument("clips", type=pathlib.Path, nargs="+")
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("out/evaluate-retargeting"))
    parser.add_argument("--cli", default="build/bin/facesynth")
    arguments = parser.parse_args()
    out = arguments.out
    out.mkdir(parents=True, exist_ok=True)
    model_path = out / "rig.fsm"
    model = facesynth.Model.analyze(arguments.rig)
    model.save(model_path)
    height, width, _ = model.shape
    rows = []
    for clip in arguments.clips:
        name = clip.stem
        actor = facesynth.track(clip)
        rig = facesynth.retarget(actor, model.neutral_points, (width, height))
        facesynth.write_track(out / f"{name}_rig.json", rig)
        subprocess.run([arguments.cli, "animate", str(model_path), str(out / f"{name}_rig.json"), "-o",
                        str(out / f"{name}_rig.mp4")], check=True, capture_output=True)
        synthesised = facesynth.track(out / f"{name}_rig.mp4")
        a, s = measures(actor), measures(synthesised)
        correlations = [pearson(a[:, k], s[:, k]) for k in range(3)]
        actor_frames = frames_of(clip, actor["width"], actor["height"])
        rig_frames = frames_of(out / f"{name}_rig.mp4", width, height)
        actor_change = changes(actor_frames, face_box_mask(actor, actor["width"], actor["height"]))
        rig_change = changes(rig_frames, face_box_mask(synthesised, width, height))
        pops = int(np.sum((rig_change > 5 * np.median(rig_change)) & (actor_change < 2 * np.median(actor_change))))
        rows.append((name, len(actor["frames"]), synthesised["frames"].__len__(), correlations,
                     pearson(actor_change, rig_change), pops, float(np.max(rig_change / np.median(rig_change)))))
        subprocess.run(["ffmpeg", "-v", "error", "-y", "-i", str(clip), "-i", str(out / f"{name}_rig.mp4"),
                        "-filter_complex", f"[0:v]scale=-2:{height}[a];[a][1:v]hstack", "-c:v", "libx264",
                        "-pix_fmt", "yuv420p", str(out / f"{name}_side_by_side.mp4")], check=True)
        picks = [len(actor_frames) * k // 6 for k in range(1, 6)]
        subprocess.run(["ffmpeg", "-v", "error", "-y", "-i", str(out / f"{name}_side_by_side.mp4"), "-vf",
                        "select='" + "+".join(f"eq(n,{n})" for n in picks) + "',scale=-2:240,tile=1x5",
                        "-frames:v", "1", str(out / f"{name}_frames.png")], check=True)
    lines = ["# Retargeting measured", "",
             f"Rig: `{arguments.rig}` ({width} x {height}, {len(model.prototype_names)} prototypes). Per clip: "
             "Pearson correlation between the actor's measures (its track) and the same measures of dlib's points "
             "on the synthesised frames; frame-to-frame change inside the face, actor vs rig; pops (rig change "
             "> 5x its median while the actor's < 2x its own); the largest rig change over its median.", "",
             "| clip | frames | mouth opening r | right eye r | left eye r | change r | pops | max change / median |",
             "|---|---|---|---|---|---|---|---|"]
    for name, frames, _, (mouth, right, left), change, pops, peak in rows:
        lines.append(f"| {name} | {frames} | {mouth:.3f} | {right:.3f} | {left:.3f} | {change:.3f} | {pops} | "
                     f"{peak:.1f} |")
    (out / "report.md").write_text("\n".join(lines) + "\n")
    (out / "report.json").write_text(json.dumps(
        [{"clip": r[0], "frames": r[1], "mouth_r": r[3][0], "right_eye_r": r[3][1], "left_eye_r": r[3][2],
          "change_r": r[4], "pops": r[5], "max_change_over_median": r[6]} for r in rows], indent=2) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    if shutil.which("ffmpeg") is None:
        sys.exit("evaluate-retargeting: needs the ffmpeg program (Debian package ffmpeg)")
    sys.exit(main())
