"""Tests of facesynth.Model (offline analysis, model files) on real photos."""
import os

import numpy as np
import pytest

import facesynth


@pytest.fixture(scope="module")
def prototype_folder(sample_faces, tmp_path_factory):
    """Four sample stills at half size (360 x 288), points found by dlib at analysis time."""
    folder = tmp_path_factory.mktemp("set")
    for face in sample_faces[::3]:
        image = facesynth.read_image(face)
        half = image.reshape(288, 2, 360, 2, 3).mean(axis=(1, 3))
        facesynth.write_image(folder / (face.stem + ".png"), half)
    return folder


@pytest.fixture(scope="module")
def model(prototype_folder):
    return facesynth.Model.analyze(prototype_folder, grid=32)


def test_analyze_describes_the_set(model, sample_faces):
    assert model.shape == (288, 360, 3)
    assert model.n_points == 68
    assert model.prototype_names == [f.stem for f in sample_faces[::3]]
    assert model.neutral == sample_faces[0].stem
    assert len(model.prototype_points) == 4 and model.prototype_points[1].shape == (68, 2)
    assert model.neutral_points.shape == (68, 2)
    regions = model.regions()
    assert regions.shape == (288, 360) and regions.dtype == np.int32
    assert regions.max() + 1 == len(model.region_points) >= 2
    assert (regions[0, 0] == -1) and (regions[150, 180] >= 0)
    assert model.resident_bytes <= 8 * 4 * 288 * 360 * 3


def test_the_neutral_is_reported_and_a_first_file_with_eyes_half_shut_is_passed_over(model, sample_faces, tmp_path):
    assert model.neutral_reason == "franck_01829: the first in sorted order, its mouth closed and both eyes open"
    # franck_03979 (eyes half shut, mouth open) renamed to sort first, as a stock set's scrunched face does.
    for face in sample_faces[::3] + [sample_faces[7]]:
        image = facesynth.read_image(face).reshape(288, 2, 360, 2, 3).mean(axis=(1, 3))
        name = "a_first" if face.stem == "franck_03979" else face.stem
        facesynth.write_image(tmp_path / (name + ".png"), image)
    stages = []
    chosen = facesynth.Model.analyze(tmp_path, grid=16, progress=lambda fraction, stage: stages.append(stage))
    assert chosen.prototype_names[0] == "a_first" and chosen.neutral != "a_first"
    assert chosen.neutral_reason.startswith(chosen.neutral + ": nearest the set's median shape among the faces with "
                                            "the mouth closed and both eyes open (the first in sorted order, a_first, "
                                            "has its eyes half shut and its mouth open)"), chosen.neutral_reason
    assert "neutral " + chosen.neutral_reason in stages
    named = facesynth.Model.analyze(tmp_path, grid=16, neutral="a_first")
    assert named.neutral_reason == "a_first: named in prototypes.json or by --neutral"


def test_save_load_round_trip(model, tmp_path):
    model.save(tmp_path / "face.fsm")
    loaded = facesynth.Model.load(tmp_path / "face.fsm")
    assert loaded.shape == model.shape
    assert loaded.prototype_names == model.prototype_names
    assert np.array_equal(loaded.regions(), model.regions())
    assert loaded.region_points == model.region_points


def test_progress_reaches_one_and_can_cancel(prototype_folder):
    seen = []
    facesynth.Model.analyze(prototype_folder, grid=16, regions=2, progress=lambda f, s: seen.append((f, s)))
    assert seen[-1] == (1.0, "done") and any(s == "segment" for _, s in seen)

    def cancel(fraction, stage):
        raise RuntimeError("cancelled by the user")

    with pytest.raises(RuntimeError, match="cancelled by the user"):
        facesynth.Model.analyze(prototype_folder, grid=16, progress=cancel)


def test_bad_inputs_raise_clear_python_errors(tmp_path, prototype_folder, model):
    with pytest.raises(OSError, match="no such folder"):
        facesynth.Model.analyze(tmp_path / "missing")
    with pytest.raises(ValueError, match="at least 2"):
        facesynth.Model.analyze(tmp_path)
    with pytest.raises(ValueError, match="levels"):
        facesynth.Model.analyze(prototype_folder, levels=9)
    with pytest.raises(ValueError, match="regions takes an int or 'auto', got 'many'"):
        facesynth.Model.analyze(prototype_folder, regions="many")
    (tmp_path / "junk.fsm").write_bytes(b"not a model at all")
    with pytest.raises(OSError, match="not a facesynth model file"):
        facesynth.Model.load(tmp_path / "junk.fsm")
    model.save(tmp_path / "good.fsm")
    data = bytearray((tmp_path / "good.fsm").read_bytes())
    data[len(data) // 2] ^= 0xFF
    (tmp_path / "bad.fsm").write_bytes(bytes(data))
    with pytest.raises(OSError, match="checksum"):
        facesynth.Model.load(tmp_path / "bad.fsm")


def test_synthesize_into_a_preallocated_buffer(model):
    points = 0.5 * (model.prototype_points[1] + model.prototype_points[2])
    image = model.synthesize(points)
    assert image.shape == model.shape and image.dtype == np.float32
    out = np.zeros(model.shape, np.float32)
    returned = model.synthesize(points, out=out)
    assert returned is out or np.shares_memory(returned, out)
    assert np.array_equal(out, image)
    blend = model.synthesize(points, method="blendshape")
    assert not np.array_equal(blend, image)
    texture = model.synthesize(points, post_warp=False)  # in the neutral's geometry
    assert texture.shape == image.shape and not np.array_equal(texture, image)
    at_neutral = model.synthesize(model.neutral_points, post_warp=False)
    assert np.abs(at_neutral - model.synthesize(model.neutral_points)).max() < 0.02  # the identity warp
    # The detail options: the defaults spelled out give the same frame; the paper's setting another one.
    spelled = model.synthesize(points, candidate_weight=0.0, selection_smoothing=2, blended_levels=3,
                               restored_levels=2, restore_limit=2.0)
    assert np.array_equal(spelled, image)
    paper = model.synthesize(points, blended_levels=0, restored_levels=0, selection_smoothing=0)
    assert np.abs(paper - image).max() > 0.01
    # Who gives the outside of the face: between prototypes nobody dominates, so the neutral either way; at a
    # prototype's own points 'dominant' hands it to that prototype.
    assert np.array_equal(model.synthesize(points, outside="dominant"), image)
    own = model.prototype_points[2]
    assert np.abs(model.synthesize(own, outside="dominant") - model.synthesize(own)).max() > 0.05
    weights = model.weights(points)
    assert weights.shape == (len(model.region_points), 4)
    assert np.allclose(weights.sum(axis=1), 1) and weights.min() >= 0


def test_blender_layout_is_the_frame_flipped_linear_rgba(model):
    points = 0.5 * (model.prototype_points[1] + model.prototype_points[2])
    frame = model.synthesize(points)
    height, width, _ = model.shape
    rgba = np.full((height, width, 4), -1, np.float32)
    assert model.synthesize(points, layout="blender", out=rgba) is not None
    assert model.encoding == "srgb"  # JPEG stills
    srgb = np.where(frame <= 0.04045, frame / 12.92, ((frame.astype(np.float64) + 0.055) / 1.055) ** 2.4)
    assert np.abs(rgba[::-1, :, :3] - srgb).max() < 1e-6
    assert (rgba[:, :, 3] == 1).all()
    with pytest.raises(ValueError, match=r"\(288, 360, 4\) for layout='blender'"):
        model.synthesize(points, layout="blender", out=np.zeros(model.shape, np.float32))
    with pytest.raises(ValueError, match="layout must be 'hwc' or 'blender'"):
        model.synthesize(points, layout="bgr")


def test_warp_positions_move_the_neutral_points_onto_the_targets(model):
    target = model.prototype_points[2]
    moved = model.warp_positions(target, model.neutral_points)
    assert moved.shape == (68, 2)
    error = np.linalg.norm(moved - target, axis=1)
    # Close pairs that open (inner lips) are merged, as the post-warp merges them: they land at their mean.
    assert np.median(error) < 1e-6 and error.max() < 6
    assert np.allclose(model.warp_positions(model.neutral_points, model.neutral_points), model.neutral_points,
                       atol=1e-6)
    with pytest.raises(ValueError, match="68 by 2"):
        model.warp_positions(target[:5], model.neutral_points)


def test_point_names_follow_the_68_layout(model):
    names = model.point_names
    assert len(names) == 68 and names[48] == "mouth_corner_l" and names[8] == "chin"


def test_synthesize_rejects_bad_arguments(model):
    points = model.neutral_points
    with pytest.raises(ValueError, match="points"):
        model.synthesize(points[:10])
    with pytest.raises(ValueError, match="method"):
        model.synthesize(points, method="magic")
    with pytest.raises(ValueError, match="shape"):
        model.synthesize(points, out=np.zeros((10, 10, 3), np.float32))
    with pytest.raises(ValueError, match="float32"):
        model.synthesize(points, out=np.zeros(model.shape, np.float64))
    with pytest.raises(ValueError, match="C-contiguous"):
        model.synthesize(points, out=np.zeros(model.shape[::-1], np.float32).transpose(2, 1, 0))
    with pytest.raises(ValueError, match="restore_limit must be >= 1, got 0.5"):
        model.synthesize(points, restore_limit=0.5)
    with pytest.raises(ValueError, match="outside must be 'neutral' or 'dominant', got 'mirror'"):
        model.synthesize(points, outside="mirror")
    with pytest.raises(ValueError, match="blended_levels must be an integer in \\[0, 16\\], got -1"):
        model.synthesize(points, blended_levels=-1)
    nan_points = points.copy()
    nan_points[0, 0] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        model.synthesize(nan_points)


def test_concurrent_synthesis_matches_serial(model):
    import threading

    paths = [t * model.prototype_points[0] + (1 - t) * model.prototype_points[3] for t in np.linspace(0, 1, 8)]
    serial = [model.synthesize(points) for points in paths]
    results = [None] * 8

    def work(i):
        results[i] = model.synthesize(paths[i])

    threads = [threading.Thread(target=work, args=(i,)) for i in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert all(np.array_equal(r, s) for r, s in zip(results, serial))


def test_output_is_identical_across_processes(model, tmp_path):
    """Render farms split frames across processes: frame N must not depend on what ran before it."""
    import subprocess
    import sys

    model.save(tmp_path / "face.fsm")
    np.save(tmp_path / "a.npy", 0.4 * model.prototype_points[1] + 0.6 * model.prototype_points[2])
    np.save(tmp_path / "b.npy", model.prototype_points[3])
    script = """
import sys, numpy as np, facesynth
model = facesynth.Model.load(sys.argv[1])
for name in [n for n in sys.argv[3:] if n not in ("portable", "avx2")]:
    image = model.synthesize(np.load(sys.argv[2] + "/" + name + ".npy"))
    np.save(sys.argv[2] + "/" + name + "-" + "-".join(sys.argv[3:]) + ".out.npy", image)
"""
    for order in (["a", "b"], ["b", "a"]):
        subprocess.run([sys.executable, "-c", script, tmp_path / "face.fsm", tmp_path, *order], check=True, timeout=300)
    # A CPU without AVX2 runs the portable builds of the SIMD loops, one without AVX-512 the AVX2 builds: the
    # same frame, to the bit.
    for build, switch in (("portable", "FACESYNTH_DISABLE_AVX2"), ("avx2", "FACESYNTH_DISABLE_AVX512")):
        subprocess.run([sys.executable, "-c", script, tmp_path / "face.fsm", tmp_path, "a", build], check=True,
                       timeout=300, env=dict(os.environ, **{switch: "1"}))
    here = model.synthesize(np.load(tmp_path / "a.npy"))
    first, second = np.load(tmp_path / "a-a-b.out.npy"), np.load(tmp_path / "a-b-a.out.npy")
    assert first.tobytes() == second.tobytes() == here.tobytes()
    assert np.load(tmp_path / "a-a-portable.out.npy").tobytes() == here.tobytes()
    assert np.load(tmp_path / "a-a-avx2.out.npy").tobytes() == here.tobytes()
    assert np.load(tmp_path / "b-a-b.out.npy").tobytes() == np.load(tmp_path / "b-b-a.out.npy").tobytes()


def test_the_options_table_drives_the_keywords_their_checks_and_the_stub(model):
    import pathlib
    import subprocess
    import sys
    rows = {row["name"]: row for row in facesynth.synthesis_options()}
    assert {"method", "threshold", "rim_fraction", "outside", "post_warp"} <= set(rows)
    assert rows["threshold"]["min"] == 0 and rows["threshold"]["max"] == 1 and rows["threshold"]["default"] == 0.65
    assert rows["restore_limit"]["max"] is None and rows["method"]["choices"][1]["name"] == "blendshape"
    assert model.recommended_options == {"blended_levels": 3, "restored_levels": 2, "rim_fraction": 0.07}
    points = model.neutral_points
    for name, row in rows.items():  # every row is a keyword, checked against its own range
        assert f"  {name} = " in model.synthesize.__doc__
        if row["max"] is not None:
            with pytest.raises(ValueError, match=f"{name} must be .*in \\[{row['min']:g}, {row['max']:g}\\]"):
                model.synthesize(points, **{name: row["max"] + 1})
    with pytest.raises(ValueError, match="no synthesis option 'treshold'.*threshold"):
        model.synthesize(points, treshold=0.5)
    with pytest.raises(TypeError):
        model.synthesize(points, "blendshape")  # options are keywords only
    # rim_fraction, once only a constructor argument, now a keyword: 0 keeps a different rim than the default.
    between = 0.5 * (model.prototype_points[1] + model.prototype_points[2])
    assert np.abs(model.synthesize(between, rim_fraction=0.0) - model.synthesize(between)).max() > 0.01
    assert np.array_equal(model.synthesize(between, rim_fraction=0.07), model.synthesize(between))
    repo = pathlib.Path(__file__).resolve().parents[3]
    check = subprocess.run([sys.executable, str(repo / "scripts" / "generate_stub.py"), "--check"],
                           capture_output=True, text=True)
    assert check.returncode == 0, check.stderr
