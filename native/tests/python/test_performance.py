"""The performance commands through the module and the CLI: track, read_track, write_track."""
import json
import os
import pathlib
import subprocess

import numpy as np
import pytest

import facesynth

CLI = os.environ.get("FACESYNTH_CLI", "build/bin/facesynth")


@pytest.fixture(scope="session")
def clip():
    """cap13_edit2.mp4 (400 by 300, 25 fps, 765 frames) beside the sample stills (scripts/install-deps)."""
    path = pathlib.Path(os.environ.get("FACESYNTH_SAMPLE_FACES", "")) / "cap13_edit2.mp4"
    assert path.is_file(), f"{path} missing: run scripts/install-deps"
    return path


@pytest.fixture(scope="session")
def tracked(clip):
    stages = []
    track = facesynth.track(clip, progress=lambda fraction, stage: stages.append((fraction, stage)))
    return track, stages


def test_track_gives_every_frame_its_points_time_and_confidence(tracked):
    track, stages = tracked
    assert (track["video"], track["fps"], track["width"], track["height"], track["layout"]) == \
        ("cap13_edit2.mp4", 25.0, 400, 300, "ibug68")
    frames = track["frames"]
    assert [f["frame"] for f in frames] == list(range(765))
    assert np.allclose([f["time"] for f in frames], np.arange(765) / 25.0)
    assert all(f["points"] is not None and f["points"].shape == (68, 2) for f in frames)
    assert min(f["confidence"] for f in frames) > 0.3
    assert stages[-1] == (1.0, "tracking") and len(stages) == 765


def test_the_module_and_the_cli_write_the_same_track(tracked, clip, tmp_path):
    track, _ = tracked
    facesynth.write_track(tmp_path / "module.json", track)
    result = subprocess.run([CLI, "track", str(clip), "-o", str(tmp_path / "cli.json")], capture_output=True,
                            text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert "765 of 765 frames tracked" in result.stderr
    assert (tmp_path / "module.json").read_text() == (tmp_path / "cli.json").read_text()
    back = facesynth.read_track(tmp_path / "cli.json")
    assert np.abs(back["frames"][100]["points"] - track["frames"][100]["points"]).max() <= 5e-4
    # The documented JSON: plain lists a pipeline can read without facesynth.
    text = json.loads((tmp_path / "cli.json").read_text())
    assert len(text["frames"][0]["points"]) == 68 and len(text["frames"][0]["points"][0]) == 2


def test_smoothing_off_keeps_the_raw_fits(clip, tracked):
    smooth, _ = tracked
    raw = facesynth.track(clip, smoothing=False)
    points = lambda track: np.array([f["points"] for f in track["frames"]])  # noqa: E731
    second_difference = lambda p: np.sqrt((np.diff(p, 2, axis=0) ** 2).mean())  # noqa: E731
    assert second_difference(points(smooth)) < 0.6 * second_difference(points(raw))
    assert np.array_equal(points(smooth)[0], points(raw)[0])


def test_bad_videos_tracks_and_options_are_refused_naming_them(tmp_path, clip):
    text = tmp_path / "notes.mp4"
    text.write_text("not a video")
    with pytest.raises(OSError, match=r"notes\.mp4: not a video FFmpeg can read"):
        facesynth.track(text)
    with pytest.raises(ValueError, match=r"min_cutoff must be a finite number > 0"):
        facesynth.track(clip, min_cutoff=0.0)
    truncated = tmp_path / "TRACK.json"
    truncated.write_text('{"video": "a.mp4", "fps": 25, "width": 400, "height": 300, "layout": "ibug68", "frames": [')
    with pytest.raises(OSError, match=r"TRACK\.json: not a TRACK\.json"):
        facesynth.read_track(truncated)
    result = subprocess.run([CLI, "track", str(text), "-o", str(tmp_path / "out.json")], capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 1 and result.stderr.count("\n") == 1, result.stderr
    assert "notes.mp4: not a video FFmpeg can read" in result.stderr
    assert not (tmp_path / "out.json").exists()
    result = subprocess.run([CLI, "track", str(clip), "-o", str(tmp_path / "out.json"), "--beta", "-1"],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and "--beta" in result.stderr, result.stderr


def test_cancelling_from_progress_stops_the_tracking(clip):
    class Cancelled(Exception):
        pass

    def progress(fraction, stage):
        if fraction > 0.05:
            raise Cancelled()

    with pytest.raises(Cancelled):
        facesynth.track(clip, progress=progress)
