"""Tests of the facesynth command line (build/bin/facesynth) on real photos."""
import os
import shutil
import subprocess

import numpy as np
import pytest

import facesynth

CLI = os.environ.get("FACESYNTH_CLI", "build/bin/facesynth")


def run(*args):
    return subprocess.run([CLI, *map(str, args)], capture_output=True, text=True, timeout=300)


def test_usage_errors_exit_2():
    assert run().returncode == 2
    result = run("frobnicate")
    assert result.returncode == 2 and "unknown command" in result.stderr
    assert run("landmarks").returncode == 2
    assert run("align", "somewhere").returncode == 2  # -o missing
    assert run("pyramid", "x.png", "-o", "/tmp/x", "--levels", "three").returncode == 2


def test_every_command_has_its_own_help_and_usage_errors_say_what_was_wrong():
    overview = run("--help")
    assert overview.returncode == 0
    for command in ("landmarks", "align", "analyze", "synthesize", "evaluate", "info", "pyramid", "version"):
        assert f"  {command} " in overview.stdout, command  # one line each
        for flag in ("--help", "-h"):
            help_text = run(command, flag)
            assert help_text.returncode == 0 and f"Usage: facesynth {command}" in help_text.stdout, (command, flag)
    synthesize = run("synthesize", "--help").stdout
    assert "--method {multilayer,blendshape}" in synthesize and "(default multilayer)" in synthesize
    assert "--threshold FLOAT in [0, 1]" in synthesize and "(default 0.65)" in synthesize
    assert "--no-post-warp" in synthesize and "--rim-fraction FLOAT in [0, 0.5]" in synthesize
    evaluate = run("evaluate", "--help").stdout  # both methods are scored, post-warped: not options there
    assert "--rim-fraction" in evaluate and "--method" not in evaluate and "--no-post-warp" not in evaluate
    unknown = run("synthesize", "m.fsm", "--points", "t.pts", "-o", "x.png", "--thresold", "0.5")
    assert unknown.returncode == 2 and "unknown option --thresold" in unknown.stderr
    assert "did you mean --threshold?" in unknown.stderr
    out_of_range = run("synthesize", "m.fsm", "--points", "t.pts", "-o", "x.png", "--threshold", "1.5")
    assert out_of_range.returncode == 2 and "--threshold: must be in [0, 1], got 1.5" in out_of_range.stderr
    missing = run("synthesize", "m.fsm", "-o", "x.png")
    assert missing.returncode == 2 and "--points is required" in missing.stderr
    assert "did you mean synthesize?" in run("synthesise", "m.fsm").stderr
    surplus = run("align", "a", "b", "-o", "x")
    assert surplus.returncode == 2 and "unexpected argument 'b' for align" in surplus.stderr


def test_other_errors_exit_1_with_one_line_naming_the_file(tmp_path):
    result = run("landmarks", tmp_path / "missing.jpg")
    assert result.returncode == 1
    assert result.stderr.count("\n") == 1 and "missing.jpg" in result.stderr
    result = run("align", tmp_path / "no-set", "-o", tmp_path / "out")
    assert result.returncode == 1 and "no-set" in result.stderr


def test_landmarks_writes_pts_into_a_folder_or_stdout(sample_faces, tmp_path):
    result = run("landmarks", sample_faces[0], sample_faces[1], "-o", tmp_path)
    assert result.returncode == 0, result.stderr
    points = facesynth.read_pts(tmp_path / (sample_faces[0].stem + ".pts"))
    assert points.shape == (68, 2)
    printed = run("landmarks", sample_faces[0])
    assert printed.returncode == 0 and printed.stdout.startswith("version: 1\nn_points: 68\n{")


def test_landmarks_in_place_and_on_photos_without_a_face(test_photos, tmp_path):
    shutil.copy(test_photos / "astronaut.png", tmp_path)
    result = run("landmarks", tmp_path / "astronaut.png", "--in-place")
    assert result.returncode == 0, result.stderr
    points = facesynth.read_pts(tmp_path / "astronaut.pts")
    assert points.shape == (68, 2) and 170 < points[0, 0] < 190
    result = run("landmarks", test_photos / "coffee.png", "-o", tmp_path)
    assert result.returncode == 1 and result.stderr.strip().endswith("coffee.png: no face found")
    assert not (tmp_path / "coffee.pts").exists()
    result = run("landmarks", test_photos / "truncated.jpg")
    assert result.returncode == 1 and "truncated.jpg: corrupt JPEG: Premature end of JPEG file" in result.stderr
    assert run("landmarks", test_photos / "coffee.png", "-o", tmp_path, "--in-place").returncode == 2


def test_align_writes_aligned_prototypes(sample_faces, tmp_path):
    folder = tmp_path / "set"
    folder.mkdir()
    for face in sample_faces[:3]:
        shutil.copy(face, folder)
    result = run("align", folder, "-o", tmp_path / "out")
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in folder.iterdir()) == sorted(f.name for f in sample_faces[:3])  # untouched
    for face in sample_faces[:3]:
        aligned = facesynth.read_image(tmp_path / "out" / "aligned" / (face.stem + ".png"))
        assert aligned.shape == (576, 720, 3)
        assert (tmp_path / "out" / "motion" / (face.stem + ".png")).exists()
    neutral = facesynth.read_image(sample_faces[0])
    aligned_neutral = facesynth.read_image(tmp_path / "out" / "aligned" / (sample_faces[0].stem + ".png"))
    assert np.abs(aligned_neutral - neutral).mean() < 0.01


def test_pyramid_reports_exact_reconstruction(sample_faces, tmp_path):
    result = run("pyramid", sample_faces[0], "-o", tmp_path, "--levels", "4")
    assert result.returncode == 0, result.stderr
    error = float(result.stdout.split(":")[1])
    assert error < 1e-4
    assert (tmp_path / "band_l3_o3.png").exists() and (tmp_path / "highpass_o0.png").exists()


def test_analyze_and_info(sample_faces, tmp_path):
    folder = tmp_path / "set"
    folder.mkdir()
    for face in sample_faces[:3]:
        shutil.copy(face, folder)
    result = run("analyze", folder, "-o", tmp_path / "face.fsm", "--grid", "32", "--json")
    assert result.returncode == 0, result.stderr
    import json

    summary = json.loads(result.stdout)
    assert summary["prototypes"] == [f.stem for f in sample_faces[:3]] and summary["regions"] >= 2
    assert summary["memory_ratio"] <= 8
    assert "segment" in result.stderr  # plain stage lines when stderr is not a terminal
    info = run("info", tmp_path / "face.fsm", "--regions-image", tmp_path / "regions.png")
    assert info.returncode == 0 and "regions" in info.stdout
    described = json.loads(run("info", tmp_path / "face.fsm", "--json").stdout)
    assert (described["width"], described["height"], described["channels"]) == (720, 576, 3)
    assert run("version").stdout.strip() == run("--version").stdout.strip() == "facesynth " + facesynth.__version__
    assert facesynth.read_image(tmp_path / "regions.png").shape == (576, 720, 3)
    assert run("analyze", folder, "-o", tmp_path / "x.fsm", "--regions", "lots").returncode == 2
    bad = run("info", folder / (sample_faces[0].name))
    assert bad.returncode == 1 and "not a facesynth model file" in bad.stderr


def test_analyze_warns_of_a_head_turned_in_depth(sample_faces, tmp_path):
    # franck_03909 turns the head about 27° from the neutral (franck_01829); franck_02888 faces the camera.
    folder = tmp_path / "set"
    folder.mkdir()
    chosen = [f for f in sample_faces if f.stem in ("franck_01829", "franck_02888", "franck_03909")]
    for face in chosen:
        shutil.copy(face, folder)
    result = run("analyze", folder, "-o", tmp_path / "face.fsm", "--grid", "32")
    assert result.returncode == 0, result.stderr
    warnings = [line for line in result.stderr.splitlines() if "warning" in line]
    assert len(warnings) == 1 and "franck_03909's head is turned about" in warnings[0], result.stderr
    assert "a 2-D warp cannot turn it back" in warnings[0]


def test_synthesize_both_methods_and_formats(sample_faces, tmp_path):
    folder = tmp_path / "set"
    folder.mkdir()
    for face in sample_faces[:3]:
        shutil.copy(face, folder)
    assert run("analyze", folder, "-o", tmp_path / "face.fsm", "--grid", "32").returncode == 0
    assert run("landmarks", sample_faces[5], "-o", tmp_path).returncode == 0
    target = tmp_path / (sample_faces[5].stem + ".pts")
    for method, name in [("multilayer", "ml.png"), ("blendshape", "bs.tif"), ("multilayer", "ml.exr")]:
        result = run("synthesize", tmp_path / "face.fsm", "--points", target, "-o", tmp_path / name, "--method", method)
        assert result.returncode == 0, result.stderr
        image = facesynth.read_image(tmp_path / name)
        assert image.shape == (576, 720, 3)
    json_result = run("synthesize", tmp_path / "face.fsm", "--points", target, "-o", tmp_path / "j.png", "--json")
    assert json_result.returncode == 0 and "region_weights" in json_result.stdout
    assert run("synthesize", tmp_path / "face.fsm", "--points", target, "-o", tmp_path / "x.png",
               "--method", "magic").returncode == 2
    assert run("synthesize", tmp_path / "face.fsm", "-o", tmp_path / "x.png").returncode == 2
    # PNG bit depth: 8 from 8-bit prototypes, 16 on request (the IHDR's bit-depth byte).
    assert (tmp_path / "ml.png").read_bytes()[24] == 8
    result = run("synthesize", tmp_path / "face.fsm", "--points", target, "-o", tmp_path / "deep.png", "--bits", "16")
    assert result.returncode == 0 and (tmp_path / "deep.png").read_bytes()[24] == 16
    assert run("synthesize", tmp_path / "face.fsm", "--points", target, "-o", tmp_path / "x.png",
               "--bits", "12").returncode == 2
    # The face rim: --rim-fraction 0 takes the prototypes' blend up to the silhouette, so the frame differs.
    result = run("synthesize", tmp_path / "face.fsm", "--points", target, "-o", tmp_path / "rimless.exr",
                 "--rim-fraction", "0")
    assert result.returncode == 0, result.stderr
    rimless, rimmed = facesynth.read_image(tmp_path / "rimless.exr"), facesynth.read_image(tmp_path / "ml.exr")
    assert np.abs(rimless - rimmed).max() > 0.01
    # Out of range: a usage error stating the range, before any work.
    for option, value, message in [("--rim-fraction", "0.9", "--rim-fraction: must be in [0, 0.5], got 0.9"),
                                   ("--restore-limit", "0.5", "--restore-limit: must be >= 1, got 0.5")]:
        result = run("synthesize", tmp_path / "face.fsm", "--points", target, "-o", tmp_path / "x.png", option, value)
        assert result.returncode == 2 and message in result.stderr, result.stderr
        assert not (tmp_path / "x.png").exists()
    wrong = tmp_path / "wrong.pts"
    wrong.write_text("version: 1\nn_points: 3\n{\n1 2\n3 4\n5 7\n}\n")
    result = run("synthesize", tmp_path / "face.fsm", "--points", wrong, "-o", tmp_path / "x.png")
    assert result.returncode == 1 and "wrong.pts: has 3 points" in result.stderr
    assert not (tmp_path / "x.png").exists()


def check_html_report(folder, names):
    """report.html opens with no network: every picture is a local file beside it; it holds each held-out
    prototype's rows and montage. Headless Chromium (scripts/install-deps) renders it, as a user's browser
    would: the screenshot (report-screenshot.png beside it) shows the table, the charts and the faces."""
    import re
    import subprocess

    html = (folder / "report.html").read_text()
    assert "http://" not in html and "https://" not in html and "<script" not in html
    sources = re.findall(r'<img src="([^"]+)"', html)
    assert sources == ["figures.png"] + [f"{name}.png" for name in names]
    assert all((folder / source).is_file() for source in sources)
    for name in names:
        assert html.count(f'<td class="name">{name}</td>') == 2  # a row per method
    shot = folder / "report-screenshot.png"
    # Chromium without the sanitizer build's preloaded runtimes (scripts/test-sanitizers sets LD_PRELOAD).
    browser_env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "ASAN_OPTIONS", "UBSAN_OPTIONS")}
    result = subprocess.run(["chromium", "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                             "--no-first-run", "--hide-scrollbars",
                             "--window-size=1300,1800", f"--screenshot={shot}", (folder / "report.html").as_uri()],
                            capture_output=True, text=True, timeout=120, env=browser_env)
    assert result.returncode == 0 and shot.is_file(), result.stderr
    page = facesynth.read_image(shot)
    assert page.shape[:2] == (1800, 1300)
    ink = page.mean(axis=2) < 0.5
    assert ink[:400].mean() > 0.01   # the heading and the table
    assert ink[400:1800].mean() > 0.05  # the charts and the first montage


def test_evaluate_writes_a_leave_one_out_report(sample_faces, tmp_path):
    import json

    folder = tmp_path / "set"
    folder.mkdir()
    for face in sample_faces[:3]:
        shutil.copy(face, folder)
    result = run("evaluate", folder, "-o", tmp_path / "report", "--json")
    assert result.returncode == 0, result.stderr
    report = json.loads((tmp_path / "report" / "report.json").read_text())
    assert [p["name"] for p in report["prototypes"]] == [f.stem for f in sample_faces[1:3]]
    for method in ("multilayer", "blendshape"):
        mean = report["mean"][method]
        assert 0 < mean["ssim"] <= 1 and 0 < mean["blurred_ssim"] <= 1 and mean["psnr"] > 10
        assert mean["detail_ratio"] > 0 and mean["equivalent_blur"] >= 0
    assert json.loads(result.stdout) == report
    for name in ["report.md", "report.html", "figures.png"] + [f.stem + ".png" for f in sample_faces[1:3]]:
        assert (tmp_path / "report" / name).exists(), name
    check_html_report(tmp_path / "report", [f.stem for f in sample_faces[1:3]])
    two = tmp_path / "two"
    two.mkdir()
    for face in sample_faces[:2]:
        shutil.copy(face, two)
    too_few = run("evaluate", two, "-o", tmp_path / "r2")
    assert too_few.returncode == 1 and "at least 3" in too_few.stderr
    # In sample: one model of all three, each prototype at its own points — what the model reproduces, so
    # closer to the truth than leave-one-out (where the prototype was never seen), by both methods.
    in_sample = run("evaluate", folder, "-o", tmp_path / "in-sample", "--in-sample", "--json")
    assert in_sample.returncode == 0, in_sample.stderr
    reproduced = json.loads(in_sample.stdout)
    assert [p["name"] for p in reproduced["prototypes"]] == [f.stem for f in sample_faces[1:3]]
    for method in ("multilayer", "blendshape"):
        assert reproduced["mean"][method]["ssim"] > report["mean"][method]["ssim"], method
    assert (tmp_path / "in-sample" / "report.md").read_text().startswith("# facesynth in-sample evaluation")
