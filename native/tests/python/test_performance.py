"""The performance commands through the module and the CLI: track, read_track, write_track."""
import json
import os
import pathlib
import shutil
import subprocess
import sys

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
    assert stages[0] == (0.0, "loading dlib's model")
    assert stages[-1] == (1.0, "tracking") and len(stages) == 766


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
    with pytest.raises(ValueError, match=r"tracking: min_cutoff must be >= 0.01, got 0"):
        facesynth.track(clip, min_cutoff=0.0)
    with pytest.raises(ValueError, match=r"no tracking option 'smooth' \(the options: smoothing, min_cutoff, "):
        facesynth.track(clip, smooth=False)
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


def test_retarget_onto_the_own_neutral_is_the_identity_and_the_cli_agrees(tracked, small_rig, tmp_path):
    track, _ = tracked
    neutral = facesynth.median_shape_frame(track)
    same = facesynth.retarget(track, track["frames"][neutral]["points"], (400, 300))
    worst = max(np.abs(a["points"] - b["points"]).max() for a, b in zip(same["frames"], track["frames"]))
    assert worst < 1e-6
    facesynth.write_track(tmp_path / "actor.json", track)
    folder, model_path = small_rig
    model = facesynth.Model.load(model_path)
    for to in (folder, model_path):  # a prototype folder or a model file: the same neutral
        result = subprocess.run([CLI, "retarget", str(tmp_path / "actor.json"), "--to", str(to), "-o",
                                 str(tmp_path / "rig.json"), "--strength", "0.5"], capture_output=True, text=True,
                                timeout=300)
        assert result.returncode == 0, result.stderr
        assert f"actor neutral: frame {neutral}" in result.stderr
        cli = facesynth.read_track(tmp_path / "rig.json")
        module = facesynth.retarget(facesynth.read_track(tmp_path / "actor.json"), model.neutral_points, (360, 288),
                                    strength=0.5)  # the CLI's input as written: to the thousandth of a pixel
        assert (cli["width"], cli["height"]) == (360, 288)
        assert max(np.abs(a["points"] - b["points"]).max() for a, b in zip(cli["frames"], module["frames"])) <= 5e-4


def test_animate_writes_the_frames_synthesize_writes_and_a_video_with_sound(tracked, small_rig, tmp_path):
    track, _ = tracked
    _, model_path = small_rig
    model = facesynth.Model.load(model_path)
    rig = facesynth.retarget(track, model.neutral_points, (360, 288))
    facesynth.write_track(tmp_path / "rig.json", rig)
    result = subprocess.run([CLI, "animate", str(model_path), str(tmp_path / "rig.json"), "-o",
                             str(tmp_path / "frames"), "--frames", "10:14"], capture_output=True, text=True,
                            timeout=300)
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in (tmp_path / "frames").iterdir()) == [f"frame_{n:05d}.png" for n in range(10, 15)]
    written = facesynth.read_track(tmp_path / "rig.json")  # the points as the CLI read them
    facesynth.write_pts(tmp_path / "12.pts", written["frames"][12]["points"])
    subprocess.run([CLI, "synthesize", str(model_path), "--points", str(tmp_path / "12.pts"), "-o",
                    str(tmp_path / "12.png")], check=True, capture_output=True, timeout=300)
    assert (tmp_path / "12.png").read_bytes() == (tmp_path / "frames" / "frame_00012.png").read_bytes()

    # A clip with sound, made here: the clip with a generated tone.
    sound = tmp_path / "with_sound.mp4"
    subprocess.run(["ffmpeg", "-nostdin", "-v", "error", "-y", "-i", str(tracked_clip()), "-f", "lavfi", "-i",
                    "sine=frequency=330", "-shortest", "-c:v", "copy", "-c:a", "aac", str(sound)], check=True)
    assert model.animate(rig, tmp_path / "out.mp4", frames=(0, 49), audio=sound) == 50
    probe = subprocess.run(["ffprobe", "-v", "error", "-show_entries", "stream=codec_type,width,height,nb_frames",
                            "-of", "csv=p=0", str(tmp_path / "out.mp4")], capture_output=True, text=True, check=True)
    streams = sorted(probe.stdout.split())
    assert streams[0].startswith("audio") and streams[1] == "video,360,288,50", probe.stdout
    assert not [p for p in tmp_path.iterdir() if "partial" in p.name]


def test_animate_refuses_ranges_other_images_and_sound_for_a_folder(tracked, small_rig, tmp_path):
    track, _ = tracked
    _, model_path = small_rig
    model = facesynth.Model.load(model_path)
    with pytest.raises(ValueError, match=r"retarget the track onto the model first"):
        model.animate(track, tmp_path / "frames")
    rig = facesynth.retarget(track, model.neutral_points, (360, 288))
    with pytest.raises(ValueError, match=r"frames 700:800 are not within the track's frames 0:764"):
        model.animate(rig, tmp_path / "frames", frames=(700, 800))
    facesynth.write_track(tmp_path / "rig.json", rig)
    result = subprocess.run([CLI, "animate", str(model_path), str(tmp_path / "rig.json"), "-o",
                             str(tmp_path / "x.mp4"), "--frames", "-3:2"], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and "--frames" in result.stderr, result.stderr
    result = subprocess.run([CLI, "animate", str(model_path), str(tmp_path / "rig.json"), "-o",
                             str(tmp_path / "frames"), "--audio", str(tmp_path / "rig.json")], capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 2 and "--audio needs a video output" in result.stderr, result.stderr
    assert not (tmp_path / "x.mp4").exists() and not (tmp_path / "frames").exists()


def tracked_clip():
    return pathlib.Path(os.environ.get("FACESYNTH_SAMPLE_FACES", "")) / "cap13_edit2.mp4"


def test_prototypes_from_a_video_make_a_set_analyze_takes(clip, tracked, tmp_path):
    track, _ = tracked
    picked = facesynth.pick_prototypes(clip, tmp_path / "module", count=5, track=track)
    assert len(picked["frames"]) == 5 and picked["neutral"] == f"frame_{picked['frames'][0]:05d}"
    result = subprocess.run([CLI, "prototypes", str(clip), "-o", str(tmp_path / "cli"), "--count", "5"],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert "5 prototypes (neutral frame_" in result.stderr
    assert len(list((tmp_path / "cli").glob("frame_*.png"))) == 5
    model = facesynth.Model.analyze(tmp_path / "cli", grid=16)
    assert model.shape == (300, 400, 3) and model.neutral == json.loads((tmp_path / "cli" / "prototypes.json")
                                                                        .read_text())["neutral"]
    result = subprocess.run([CLI, "prototypes", str(clip), "-o", str(tmp_path / "x"), "--track",
                             str(tmp_path / "missing.json")], capture_output=True, text=True, timeout=60)
    assert result.returncode == 1 and "missing.json" in result.stderr and not (tmp_path / "x").exists()


def _package_without_plugins(tmp_path):
    """A copy of the module with no RUNPATH, so it finds no decoder plugin: as a Blender on a system with none
    of the FFmpeg releases the plugins are built for (FFmpeg 6, or none at all)."""
    package = pathlib.Path(facesynth.__file__).parent
    copy = tmp_path / "package" / "facesynth"
    shutil.copytree(package, copy)
    for module in copy.glob("_facesynth*.so"):
        subprocess.run(["patchelf", "--remove-rpath", str(module)], check=True)
    return copy.parent


def _run_without_plugins(tmp_path, script, path):
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300,
                            env=dict(os.environ, PYTHONPATH=str(_package_without_plugins(tmp_path)), PATH=path))
    assert result.returncode == 0, result.stderr
    return result.stdout


def test_without_a_plugin_or_the_ffmpeg_program_the_module_loads_and_names_each_way_out(clip, tmp_path):
    empty = tmp_path / "no-programs"
    empty.mkdir()
    script = ("import facesynth\n"
              "print(facesynth.__version__)\n"
              "try:\n"
              f"    facesynth.track({str(clip)!r})\n"
              "except OSError as error:\n"
              "    print('ERROR', error)\n")
    out = _run_without_plugins(tmp_path, script, str(empty))
    assert facesynth.__version__ in out
    assert ("cap13_edit2.mp4: cannot read videos: no FFmpeg decoder plugin loaded (no "
            "libfacesynth_video_avformat*.so beside the module) and no ffmpeg program on PATH") in out, out
    for way_out in ("libavformat61", "libavformat59", "libavformat58", "package ffmpeg", "TRACK.json"):
        assert way_out in out, way_out


def test_without_a_plugin_the_ffmpeg_program_decodes_and_tracks_as_the_plugin_does(clip, tracked, tmp_path):
    track, _ = tracked
    out_file = tmp_path / "program.json"
    script = ("import facesynth\n"
              f"facesynth.write_track({str(out_file)!r}, facesynth.track({str(clip)!r}))\n")
    _run_without_plugins(tmp_path, script, os.environ["PATH"])
    program = facesynth.read_track(out_file)
    assert (program["fps"], program["width"], program["height"]) == (track["fps"], track["width"], track["height"])
    assert len(program["frames"]) == len(track["frames"])
    assert np.allclose([f["time"] for f in program["frames"]], [f["time"] for f in track["frames"]], atol=1e-6)
    worst = max(np.abs(a["points"] - b["points"]).max() for a, b in zip(program["frames"], track["frames"]))
    assert worst <= 0.05, f"the ffmpeg program's frames track {worst:.3f} px away from the plugin's"


def test_evaluate_video_through_the_module_and_the_cli(clip, tracked, tmp_path):
    track, _ = tracked
    facesynth.pick_prototypes(clip, tmp_path / "set", count=4, track=track)
    result = facesynth.evaluate_video(tmp_path / "set", clip, tmp_path / "module", every=150)
    assert result["frames"] >= 1 and len(result["prototype_frames"]) == 4
    for method in ("multilayer", "blendshape"):
        assert 0.5 < result["mean"][method]["ssim"] < 1.0
    report = json.loads((tmp_path / "module" / "report.json").read_text())
    assert len(report["frames"]) == result["frames"]
    assert (tmp_path / "module" / "side_by_side.mp4").is_file() and (tmp_path / "module" / "report.html").is_file()
    cli = subprocess.run([CLI, "evaluate", str(tmp_path / "set"), "--video", str(clip), "--every", "150", "-o",
                          str(tmp_path / "cli"), "--json"], capture_output=True, text=True, timeout=300)
    assert cli.returncode == 0, cli.stderr
    assert json.loads(cli.stdout)["mean"]["multilayer"]["ssim"] == pytest.approx(result["mean"]["multilayer"]["ssim"])
    with pytest.raises(ValueError, match=r"every must be an integer in \[1, 10000\]"):
        facesynth.evaluate_video(tmp_path / "set", clip, tmp_path / "bad", every=0)
    assert not (tmp_path / "bad").exists()
