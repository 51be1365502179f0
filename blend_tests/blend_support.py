"""Helpers for tests that run inside background Blender: find the built module and the sample photos."""
import os
import pathlib
import sys

BUILD = pathlib.Path(os.environ["FACESYNTH_BUILD_DIR"])
SAMPLE_FACES = sorted(pathlib.Path(os.environ["FACESYNTH_SAMPLE_FACES"]).glob("franck_*.jpg"))
sys.path.insert(0, str(BUILD / "python"))


def check(condition, message):
    """Fails the test (Blender exits non-zero through --python-exit-code) with a clear message."""
    if not condition:
        raise AssertionError(message)
