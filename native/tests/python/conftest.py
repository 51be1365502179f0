import os
import pathlib

import pytest

import facesynth


@pytest.fixture(scope="session")
def sample_faces():
    """The 11 franck_*.jpg stills that scripts/install-deps fetches (a missing folder fails loudly)."""
    folder = pathlib.Path(os.environ.get("FACESYNTH_SAMPLE_FACES", ""))
    faces = sorted(folder.glob("franck_*.jpg"))
    assert len(faces) == 11, f"sample faces missing in {folder}: run scripts/install-deps"
    return faces


@pytest.fixture(scope="session")
def test_photos():
    """python3-skimage's astronaut.png (one face), coffee.png (none) and truncated.jpg, from scripts/install-deps."""
    folder = pathlib.Path(os.environ.get("FACESYNTH_TEST_PHOTOS", ""))
    for name in ("astronaut.png", "coffee.png", "truncated.jpg"):
        assert (folder / name).is_file(), f"test photo {name} missing in {folder}: run scripts/install-deps"
    return folder


@pytest.fixture(scope="session")
def small_rig(sample_faces, tmp_path_factory):
    """Four sample stills at half size (360 by 288) and their model: franck.mp4 is this man at this size."""
    folder = tmp_path_factory.mktemp("rig")
    for face in sample_faces[::3]:
        image = facesynth.read_image(face)[::2, ::2]
        facesynth.write_image(folder / (face.stem + ".png"), image)
        facesynth.write_pts(folder / (face.stem + ".pts"), facesynth.detect_landmarks(image))
    model_path = folder.parent / "rig.fsm"
    facesynth.Model.analyze(folder, grid=32).save(model_path)
    return folder, model_path
