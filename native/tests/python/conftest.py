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
