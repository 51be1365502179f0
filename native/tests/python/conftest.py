import os
import pathlib

import pytest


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
