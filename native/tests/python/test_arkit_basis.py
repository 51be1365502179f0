"""The ARKit basis (native/data/arkit_basis.json, derived from ICT-FaceKit by scripts/derive_arkit_basis.py):
ARKit's 52 shapes in Live Link Face's column order, as motions of dlib's 68 points, on the face's own sides."""
import json
import pathlib

import numpy as np
import pytest

BASIS = pathlib.Path(__file__).parents[2] / "data" / "arkit_basis.json"
# The header Live Link Face writes (PascalCase), after Timecode and BlendShapeCount, before the head and eyes.
LIVE_LINK_FACE = ("EyeBlinkLeft,EyeLookDownLeft,EyeLookInLeft,EyeLookOutLeft,EyeLookUpLeft,EyeSquintLeft,EyeWideLeft,"
                  "EyeBlinkRight,EyeLookDownRight,EyeLookInRight,EyeLookOutRight,EyeLookUpRight,EyeSquintRight,"
                  "EyeWideRight,JawForward,JawRight,JawLeft,JawOpen,MouthClose,MouthFunnel,MouthPucker,MouthRight,"
                  "MouthLeft,MouthSmileLeft,MouthSmileRight,MouthFrownLeft,MouthFrownRight,MouthDimpleLeft,"
                  "MouthDimpleRight,MouthStretchLeft,MouthStretchRight,MouthRollLower,MouthRollUpper,MouthShrugLower,"
                  "MouthShrugUpper,MouthPressLeft,MouthPressRight,MouthLowerDownLeft,MouthLowerDownRight,"
                  "MouthUpperUpLeft,MouthUpperUpRight,BrowDownLeft,BrowDownRight,BrowInnerUp,BrowOuterUpLeft,"
                  "BrowOuterUpRight,CheekPuff,CheekSquintLeft,CheekSquintRight,NoseSneerLeft,NoseSneerRight,TongueOut")
# ibug 68: each point's mirror image across the face's midline.
MIRROR = (list(range(16, -1, -1)) + list(range(26, 16, -1)) + [27, 28, 29, 30, 35, 34, 33, 32, 31] +
          [45, 44, 43, 42, 47, 46, 39, 38, 37, 36, 41, 40] +
          [54, 53, 52, 51, 50, 49, 48, 59, 58, 57, 56, 55, 64, 63, 62, 61, 60, 67, 66, 65])


@pytest.fixture(scope="module")
def basis():
    table = json.loads(BASIS.read_text())
    return np.array(table["neutral"]), {name: np.array(shape["offsets"]) for name, shape in table["shapes"].items()}


def test_the_52_shapes_in_live_link_faces_order(basis):
    _, shapes = basis
    assert [name[0].upper() + name[1:] for name in shapes] == LIVE_LINK_FACE.split(",")
    assert all(offsets.shape == (68, 3) for offsets in shapes.values())
    assert not shapes["tongueOut"].any()  # ICT has none; the 68 points do not see the tongue
    assert all(np.abs(offsets).max() > 0.1 for name, offsets in shapes.items() if name != "tongueOut")


def test_the_neutral_is_dlibs_68_layout_with_the_faces_left_at_plus_x(basis):
    neutral, _ = basis
    assert sorted(MIRROR) == list(range(68))
    assert neutral[8, 1] == neutral[:, 1].min()  # the chin lowest
    assert neutral[30, 2] == neutral[:, 2].max()  # the nose tip frontmost
    assert neutral[42:48, 0].mean() > 0 > neutral[36:42, 0].mean()  # the subject's left eye at +x
    mirrored = neutral[MIRROR] * [-1, 1, 1]
    assert np.abs(mirrored - neutral).max() < 0.2  # cm: ICT's generic face is near symmetric


def test_left_shapes_move_the_faces_left_and_mirror_their_right(basis):
    _, shapes = basis
    blink = np.linalg.norm(shapes["eyeBlinkLeft"], axis=1)
    assert blink[42:48].mean() > 10 * blink[36:42].mean()
    assert shapes["eyeBlinkLeft"][[43, 44], 1].mean() < -0.3  # the upper lid comes down
    assert shapes["jawLeft"][8, 0] > 0.5 and shapes["jawOpen"][8, 1] < -2  # chin to the left; down, cm
    for name, left in shapes.items():
        if name.endswith("Left"):
            right = shapes[name[:-4] + "Right"]
            assert np.abs(left[MIRROR] * [-1, 1, 1] - right).max() < 0.05, name
