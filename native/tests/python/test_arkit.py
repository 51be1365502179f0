"""ARKit takes through the module and the CLI: a tracked clip becomes a Live Link Face CSV (facesynth arkit), a
take drives a rig (retarget TAKE.csv), and takes of other layouts and rates read right."""
import os
import pathlib
import subprocess

import numpy as np
import pytest

import facesynth

CLI = os.environ.get("FACESYNTH_CLI", "build/bin/facesynth")
HEADER_START = "Timecode,BlendShapeCount,EyeBlinkLeft,EyeLookDownLeft,"
HEADER_END = ",TongueOut,HeadYaw,HeadPitch,HeadRoll,LeftEyeYaw,LeftEyePitch,LeftEyeRoll,RightEyeYaw,RightEyePitch,RightEyeRoll"


@pytest.fixture(scope="module")
def clip_track(tmp_path_factory):
    """cap13_edit2.mp4 (765 frames at 25 fps), tracked (the CLI and the module read the same TRACK.json)."""
    clip = pathlib.Path(os.environ.get("FACESYNTH_SAMPLE_FACES", "")) / "cap13_edit2.mp4"
    assert clip.is_file(), f"{clip} missing: run scripts/install-deps"
    track = facesynth.track(clip)
    path = tmp_path_factory.mktemp("arkit") / "TRACK.json"
    facesynth.write_track(path, track)
    return path, track


@pytest.fixture(scope="module")
def rig(small_rig):
    return small_rig[1]


def test_the_basis_is_52_shapes_of_68_points():
    basis = facesynth.arkit_basis()
    assert len(basis["names"]) == 52 and basis["names"][17] == "jawOpen"
    assert basis["neutral"].shape == (68, 3) and basis["offsets"].shape == (52, 68, 3)


def test_a_synthetic_face_reads_back_its_weights_and_head_turn():
    """The basis's own face, jaw open then smiling, the head turning 10 degrees: the solver gives them back."""
    basis = facesynth.arkit_basis()
    jaw, smile = basis["names"].index("jawOpen"), basis["names"].index("mouthSmileLeft")
    frames, truth = [], []
    for f in range(30):
        weights = np.zeros(52)
        weights[jaw], weights[smile] = 0.6 * (f % 10) / 9, 0.8 if f >= 15 else 0.0
        yaw = np.radians(10) * np.sin(f / 5) if f else 0.0
        turn = np.array([[np.cos(yaw), 0, np.sin(yaw)], [0, 1, 0], [-np.sin(yaw), 0, np.cos(yaw)]])
        face = (basis["neutral"] + np.tensordot(weights, basis["offsets"], 1)) @ turn.T
        points = np.column_stack([200 + 15 * face[:, 0], 150 - 15 * face[:, 1]])
        frames.append({"frame": f, "time": f / 30, "points": points, "confidence": 1.0})
        truth.append((weights[jaw], weights[smile], yaw))
    track = {"video": "synthetic.mp4", "fps": 30.0, "width": 400, "height": 300, "frames": frames}
    take = facesynth.arkit_take(track, actor_neutral_frame=0)
    truth = np.array(truth)
    assert take["weights"].shape == (30, 52) and take["timecode_rate"] == 30
    assert np.abs(take["weights"][:, jaw] - truth[:, 0]).max() < 0.05
    assert np.abs(take["weights"][:, smile] - truth[:, 1]).max() < 0.05
    assert np.abs(take["head"][:, 0] - truth[:, 2]).max() < np.radians(0.5)
    assert np.all((take["weights"] >= 0) & (take["weights"] <= 1))


def test_the_cli_writes_live_link_faces_layout_and_the_module_reads_it_back(clip_track, tmp_path):
    path, track = clip_track
    result = subprocess.run([CLI, "arkit", str(path), "-o", str(tmp_path / "take.csv")], capture_output=True,
                            text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert "765 of 765 frames solved" in result.stderr
    lines = (tmp_path / "take.csv").read_text().splitlines()
    assert lines[0].startswith(HEADER_START) and lines[0].endswith(HEADER_END)
    assert len(lines[0].split(",")) == 63 and len(lines) == 766
    assert lines[1].startswith("00:00:00:00.000,61,") and lines[26].startswith("00:00:01:00.000,61,")
    take = facesynth.read_arkit_take(tmp_path / "take.csv")
    module = facesynth.arkit_take(facesynth.read_track(path))  # the file's points, to 1/1000 px as the CLI read them
    assert np.array_equal(take["weights"], module["weights"]) and np.array_equal(take["head"], module["head"])
    assert np.allclose(take["time"], np.arange(765) / 25, atol=1e-9)
    facesynth.write_arkit_take(tmp_path / "again.csv", take)
    assert (tmp_path / "again.csv").read_text() == (tmp_path / "take.csv").read_text()
    # The mouth moves in this clip: jawOpen follows the lips' gap.
    points = np.array([f["points"] for f in track["frames"]])
    gap = np.linalg.norm(points[:, 62] - points[:, 66], axis=1)
    assert np.corrcoef(gap, take["weights"][:, take["shapes"].index("jawOpen")])[0, 1] > 0.8


def test_sixty_rows_a_second_and_another_column_order_read_right(clip_track, tmp_path):
    _, track = clip_track
    take = facesynth.arkit_take(track, fps=60)
    assert take["timecode_rate"] == 60 and len(take["time"]) == 764 * 60 // 25 + 1
    facesynth.write_arkit_take(tmp_path / "sixty.csv", take)
    back = facesynth.read_arkit_take(tmp_path / "sixty.csv")
    assert back["timecode_rate"] == 60 and np.allclose(back["time"], take["time"], atol=1e-9)
    # The same rows, columns reversed and without the rotations, names in camelCase.
    lines = [line.split(",") for line in (tmp_path / "sixty.csv").read_text().splitlines()]
    keep = [0] + list(range(2, 54))
    rows = [[row[i] for i in reversed(keep)] for row in lines]
    rows[0] = [name[0].lower() + name[1:] for name in rows[0]]
    (tmp_path / "other.csv").write_text("\n".join(",".join(row) for row in rows) + "\n")
    other = facesynth.read_arkit_take(tmp_path / "other.csv")
    assert not other["has_head"] and np.array_equal(other["weights"], back["weights"])
    assert not other["head"].any()


def test_a_take_drives_the_rig_as_the_video_does(clip_track, rig, tmp_path):
    path, track = clip_track
    subprocess.run([CLI, "arkit", str(path), "-o", str(tmp_path / "take.csv")], check=True, capture_output=True)
    result = subprocess.run([CLI, "retarget", str(tmp_path / "take.csv"), "--to", str(rig), "-o",
                             str(tmp_path / "rig.json")], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert "765 frames retargeted" in result.stderr and "actor neutral: the ARKit basis's" in result.stderr
    from_take = facesynth.read_track(tmp_path / "rig.json")
    model = facesynth.Model.load(rig)
    size = (model.shape[1], model.shape[0])
    assert (from_take["width"], from_take["height"]) == size and from_take["fps"] == pytest.approx(25)
    from_video = facesynth.retarget(track, model.neutral_points, size)
    gap = lambda t: np.array([np.linalg.norm(f["points"][62] - f["points"][66]) for f in t["frames"]])  # noqa: E731
    assert np.corrcoef(gap(from_take), gap(from_video))[0, 1] > 0.95
    take = facesynth.read_arkit_take(tmp_path / "take.csv")
    module = facesynth.retarget_take(take, model.neutral_points, size, name="take.csv")
    assert np.abs(module["frames"][50]["points"] - from_take["frames"][50]["points"]).max() < 1e-3
    still = facesynth.retarget_take(take, model.neutral_points, size, strength=0.0, head_motion=False)
    assert np.abs(still["frames"][120]["points"] - model.neutral_points).max() < 1e-6


def test_bad_take_arguments_are_refused():
    take = {"time": np.arange(3) / 30.0, "weights": np.zeros((3, 52))}
    with pytest.raises(ValueError, match=r"fps must be in \[1, 240\]"):
        facesynth.resample_arkit_take(take, 0.5)
    with pytest.raises(ValueError, match=r"take\[\"weights\"\] must have shape \(N, 52\)"):
        facesynth.retarget_take(dict(take, weights=np.zeros((3, 51))), np.zeros((68, 2)), (100, 100))
    with pytest.raises(ValueError, match=r"neutral row 7 is not in the take \(rows 0 to 2\)"):
        facesynth.retarget_take(take, facesynth.arkit_basis()["neutral"][:, :2] * 10 + 50, (100, 100),
                                actor_neutral_frame=7)
