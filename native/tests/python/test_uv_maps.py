"""The UV path through the module and the CLI: a procedural vector-map set written, analysed, synthesized."""
import json
import os
import subprocess

import numpy as np
import pytest

import facesynth

CLI = os.environ.get("FACESYNTH_CLI", "build/bin/facesynth")
SIZE = 128


def bulge_map(centre, height, phase):
    """An XYZ offset map over the UV square: a bulge with ripples that follow it (rows top first)."""
    v, u = np.mgrid[0:SIZE, 0:SIZE]
    u = (u + 0.5) / SIZE
    v = 1 - (v + 0.5) / SIZE
    bump = height * np.exp(-((u - centre[0]) ** 2 + (v - centre[1]) ** 2) / (2 * 0.12**2))
    ripple = 0.1 * bump * np.sin(2 * np.pi * 20 * u + phase)
    return (0.05 * np.stack([0.3 * bump * (u - centre[0]), 0.3 * bump * (v - centre[1]), bump + ripple], -1)).astype(np.float32)


def feature_positions(offset_map, uv):
    rows = np.clip(((1 - uv[:, 1]) * SIZE - 0.5).round().astype(int), 0, SIZE - 1)
    columns = np.clip((uv[:, 0] * SIZE - 0.5).round().astype(int), 0, SIZE - 1)
    base = np.column_stack([uv, np.zeros(len(uv))])
    return base + offset_map[rows, columns]


EXPRESSIONS = {
    "neutral": [],
    "left_weak": [((0.3, 0.5), 0.6, 0.0)],
    "left_strong": [((0.3, 0.5), 1.0, 2.5)],
    "right_weak": [((0.7, 0.5), 0.6, 1.0)],
    "right_strong": [((0.7, 0.5), 1.0, 4.0)],
}
FEATURE_UV = np.array([(0.1 + 0.16 * a, 0.1 + 0.2 * b) for a in range(6) for b in range(5)])


def expression(bulges):
    total = np.zeros((SIZE, SIZE, 3), np.float32)
    for centre, height, phase in bulges:
        total += bulge_map(centre, height, phase)
    return total


@pytest.fixture(scope="module")
def uv_set(tmp_path_factory):
    folder = tmp_path_factory.mktemp("uv") / "set"
    names = list(EXPRESSIONS)
    maps = [expression(EXPRESSIONS[n]) for n in names]
    coverage = np.full((SIZE, SIZE), 255, np.uint8)
    coverage[:, 60:68] = 0  # a gutter between two islands
    positions = [feature_positions(m, FEATURE_UV) for m in maps]
    facesynth.write_uv_prototype_set(folder, names, maps, coverage, FEATURE_UV, positions, "neutral",
                                     feature_vertices=list(range(100, 130)))
    return folder, dict(zip(names, maps)), dict(zip(names, positions))


def test_a_uv_set_analyses_to_a_vector_map_model_driven_by_3d_points(uv_set):
    folder, maps, positions = uv_set
    model = facesynth.Model.analyze(folder, grid=16)
    assert model.kind == "uv_map" and model.description == "vector map" and model.point_dimensions == 3
    assert model.shape == (SIZE, SIZE, 3)
    assert sorted(model.prototype_names) == sorted(EXPRESSIONS) and model.neutral == "neutral"
    index = model.prototype_names.index("left_strong")
    np.testing.assert_allclose(model.prototype_positions[index], positions["left_strong"])
    assert model.coverage[:, 60:68].max() == 0 and model.coverage[:, :60].min() == 255
    # A prototype at its own positions comes back as itself on the covered texels.
    out = model.synthesize(positions["left_strong"])
    covered = model.coverage > 0
    assert np.abs(out - maps["left_strong"])[covered].mean() < 5e-4
    # Image points are refused, naming the shape the model takes.
    with pytest.raises(ValueError, match=r"points must have shape \(N, 3\)"):
        model.synthesize(np.zeros((30, 2)))
    # Blender's layout: the signed offsets unchanged (a float image holds them), rows bottom-up, alpha 1.
    rgba = model.synthesize(positions["left_strong"], layout="blender")
    np.testing.assert_array_equal(rgba[::-1, :, :3], out)
    assert (rgba[..., 3] == 1).all() and (out < 0).any()


def test_the_cli_analyses_a_uv_set_and_synthesizes_from_a_json_of_positions(uv_set, tmp_path):
    folder, maps, positions = uv_set
    model_path = tmp_path / "uv.fsm"
    analysed = subprocess.run([CLI, "analyze", str(folder), "-o", str(model_path), "--grid", "16", "--json"],
                              capture_output=True, text=True)
    assert analysed.returncode == 0, analysed.stderr
    summary = json.loads(analysed.stdout)
    assert summary["kind"] == "uv_map" and summary["description"] == "vector map"
    info = subprocess.run([CLI, "info", str(model_path)], capture_output=True, text=True)
    assert info.returncode == 0 and info.stdout.startswith("vector map (uv_map)"), info.stdout
    target = tmp_path / "target.json"
    target.write_text(json.dumps(positions["right_weak"].tolist()))
    out = tmp_path / "map.exr"
    made = subprocess.run([CLI, "synthesize", str(model_path), "--points", str(target), "-o", str(out)],
                          capture_output=True, text=True)
    assert made.returncode == 0, made.stderr
    written = facesynth.read_image(out)
    covered = facesynth.Model.load(model_path).coverage > 0
    assert np.abs(written - maps["right_weak"])[covered].mean() < 5e-4
    target.write_text("[[1, 2]]")
    bad = subprocess.run([CLI, "synthesize", str(model_path), "--points", str(target), "-o", str(out)],
                         capture_output=True, text=True)
    assert bad.returncode == 1 and "target.json" in bad.stderr and "[x, y, z]" in bad.stderr, bad.stderr


def test_an_inconsistent_uv_set_is_refused_before_anything_is_written(tmp_path):
    maps = [expression(EXPRESSIONS[n]) for n in ("neutral", "left_weak")]
    coverage = np.full((SIZE, SIZE), 255, np.uint8)
    positions = [feature_positions(m, FEATURE_UV) for m in maps]
    with pytest.raises(ValueError, match="at least 3 prototypes"):
        facesynth.write_uv_prototype_set(tmp_path / "two", ["neutral", "left_weak"], maps, coverage, FEATURE_UV,
                                         positions, "neutral")
    assert not (tmp_path / "two").exists()


@pytest.fixture(scope="module")
def arkit_uv_model(uv_set, tmp_path_factory):
    """The same set with its expressions named as a Faceit head's shape keys: two ARKit shapes, one not."""
    _, maps, positions = uv_set
    renamed = {"neutral": "neutral", "jawOpen": "left_strong", "EyeBlinkRight": "right_strong", "smirk": "left_weak"}
    folder = tmp_path_factory.mktemp("arkit_uv") / "set"
    coverage = np.full((SIZE, SIZE), 255, np.uint8)
    facesynth.write_uv_prototype_set(folder, list(renamed), [maps[v] for v in renamed.values()], coverage, FEATURE_UV,
                                     [positions[v] for v in renamed.values()], "neutral",
                                     feature_vertices=list(range(100, 130)))
    path = tmp_path_factory.mktemp("arkit_uv_model") / "rig.fsm"
    facesynth.Model.analyze(folder, grid=16).save(path)
    return path, {name: positions[v] for name, v in renamed.items()}


def test_a_take_drives_a_uv_model_through_its_arkit_named_expressions(arkit_uv_model, tmp_path):
    model_path, positions = arkit_uv_model
    model = facesynth.Model.load(model_path)
    rows = 7
    weights = np.zeros((rows, 52))
    jaw, blink = facesynth.arkit_shape_index("jawOpen"), facesynth.arkit_shape_index("eyeBlinkRight")
    weights[:, jaw] = np.linspace(0, 1, rows)
    weights[:, blink] = 0.5
    weights[:, facesynth.arkit_shape_index("mouthSmileLeft")] = 1.0  # the rig has no such expression
    take = dict(timecode_rate=30, time=np.arange(rows) / 30.0, weights=weights)
    moved = model.take_positions(take)
    assert moved.shape == (rows, len(FEATURE_UV), 3)
    neutral = positions["neutral"]
    for r in range(rows):
        expected = (neutral + weights[r, jaw] * (positions["jawOpen"] - neutral)
                    + 0.5 * (positions["EyeBlinkRight"] - neutral))
        np.testing.assert_allclose(moved[r], expected, atol=1e-12)
    # The CLI: every row's map, as the module synthesises it at those positions.
    take_path = tmp_path / "take.csv"
    facesynth.write_arkit_take(take_path, take)
    out = tmp_path / "maps"
    made = subprocess.run([CLI, "animate", str(model_path), str(take_path), "-o", str(out), "--frames", "2:4"],
                          capture_output=True, text=True)
    assert made.returncode == 0, made.stderr
    assert sorted(p.name for p in out.iterdir()) == ["frame_00002.exr", "frame_00003.exr", "frame_00004.exr"]
    np.testing.assert_allclose(facesynth.read_image(out / "frame_00003.exr"), model.synthesize(moved[3]), atol=1e-6)
    # Bad input: a video output, a row range past the take, a rig of no ARKit shape (named, with its expressions).
    video = subprocess.run([CLI, "animate", str(model_path), str(take_path), "-o", str(tmp_path / "a.mp4")],
                           capture_output=True, text=True)
    assert video.returncode == 2 and "frame_NNNNN.exr into a folder" in video.stderr, video.stderr
    past = subprocess.run([CLI, "animate", str(model_path), str(take_path), "-o", str(out), "--frames", "5:9"],
                          capture_output=True, text=True)
    assert past.returncode == 1 and "take.csv: rows 5:9 are not within the take's rows 0:6" in past.stderr, past.stderr


def test_a_take_is_refused_by_a_uv_model_of_no_arkit_shape(uv_set, tmp_path):
    folder, _, _ = uv_set
    model = facesynth.Model.analyze(folder, grid=16)
    take = dict(time=np.zeros(1), weights=np.zeros((1, 52)))
    with pytest.raises(ValueError, match=r"none of the model's expressions is named after an ARKit shape \(.*left_weak"):
        model.take_positions(take)
    model_path = tmp_path / "plain.fsm"
    model.save(model_path)
    take_path = tmp_path / "take.csv"
    facesynth.write_arkit_take(take_path, take)
    refused = subprocess.run([CLI, "animate", str(model_path), str(take_path), "-o", str(tmp_path / "maps")],
                             capture_output=True, text=True)
    assert refused.returncode == 1 and "plain.fsm: none of the model's expressions" in refused.stderr, refused.stderr
    assert not (tmp_path / "maps").exists()
