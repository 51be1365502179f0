"""Derives facesynth's ARKit basis from ICT-FaceKit (USC Institute for Creative Technologies, MIT licence): the
ARKit blend shapes as motions of the 68 feature points, in 3-D. For issue 35's solver (video -> ARKit curves)
and for driving the rigs from ARKit takes.

Reads, from a checkout of ICT-FaceKit: FaceXModel/generic_neutral_mesh.obj and the 53 expression meshes named in
FaceXModel/vertex_indices.json ("expressions"), each at the 68 Multi-PIE landmark vertices that file lists
("idx_to_landmark_verts", the ibug/dlib 68 layout, in its order). Writes one JSON file: the neutral's 68 points
and, per ARKit shape (Live Link Face's CSV order), the 68 offsets of the shape at weight 1 from the neutral.

ICT's names map onto ARKit's by case ("eyeBlink_L" -> "eyeBlinkLeft"). ICT splits two of ARKit's shapes in
halves, browInnerUp_L/_R and cheekPuff_L/_R: ARKit's browInnerUp and cheekPuff are the sums of the halves. ICT has
no tongueOut: its offsets are 0 (the 68 points do not see the tongue). "Left" is the face's own left in both
(ICT's _L shapes move the ibug points 42-47 and 22-26, the subject's left eye and brow; checked here).
Axes as ICT's: x towards the face's own left, y up, z out of the face; units ICT's (centimetres).

Usage: /usr/bin/python3 scripts/derive_arkit_basis.py ICT_FACEKIT_CHECKOUT native/data/arkit_basis.json
"""
import json
import pathlib
import sys

import numpy as np

# Apple's ARFaceAnchor.BlendShapeLocation in the order of Live Link Face's CSV columns.
ARKIT = ["eyeBlinkLeft", "eyeLookDownLeft", "eyeLookInLeft", "eyeLookOutLeft", "eyeLookUpLeft", "eyeSquintLeft",
         "eyeWideLeft", "eyeBlinkRight", "eyeLookDownRight", "eyeLookInRight", "eyeLookOutRight", "eyeLookUpRight",
         "eyeSquintRight", "eyeWideRight", "jawForward", "jawRight", "jawLeft", "jawOpen", "mouthClose",
         "mouthFunnel", "mouthPucker", "mouthRight", "mouthLeft", "mouthSmileLeft", "mouthSmileRight",
         "mouthFrownLeft", "mouthFrownRight", "mouthDimpleLeft", "mouthDimpleRight", "mouthStretchLeft",
         "mouthStretchRight", "mouthRollLower", "mouthRollUpper", "mouthShrugLower", "mouthShrugUpper",
         "mouthPressLeft", "mouthPressRight", "mouthLowerDownLeft", "mouthLowerDownRight", "mouthUpperUpLeft",
         "mouthUpperUpRight", "browDownLeft", "browDownRight", "browInnerUp", "browOuterUpLeft", "browOuterUpRight",
         "cheekPuff", "cheekSquintLeft", "cheekSquintRight", "noseSneerLeft", "noseSneerRight", "tongueOut"]
SPLIT = {"browInnerUp": ["browInnerUp_L", "browInnerUp_R"], "cheekPuff": ["cheekPuff_L", "cheekPuff_R"]}
MISSING = {"tongueOut"}


def arkit_name(ict):
    return ict[:-2] + "Left" if ict.endswith("_L") else ict[:-2] + "Right" if ict.endswith("_R") else ict


def landmarks(obj, indices):
    """The vertices `indices` (0-based, OBJ order) of one OBJ file, 68 by 3."""
    vertices = [line.split()[1:4] for line in obj.read_text().splitlines() if line.startswith("v ")]
    if max(indices) >= len(vertices):
        raise SystemExit(f"derive_arkit_basis: {obj} has {len(vertices)} vertices, fewer than the landmarks need")
    return np.array([[float(value) for value in vertices[i]] for i in indices])


def main(checkout, out):
    model = pathlib.Path(checkout) / "FaceXModel"
    layout = json.loads((model / "vertex_indices.json").read_text())
    indices = layout["idx_to_landmark_verts"]
    if len(indices) != 68:
        raise SystemExit(f"derive_arkit_basis: {model / 'vertex_indices.json'} lists {len(indices)} landmarks, not 68")
    neutral = landmarks(model / "generic_neutral_mesh.obj", indices)
    ict = {name: landmarks(model / f"{name}.obj", indices) - neutral for name in layout["expressions"]}

    # The face's own left is +x, and ICT's _L moves that side (the subject's left eye: ibug 42-47).
    assert neutral[42:48, 0].mean() > 0 > neutral[36:42, 0].mean(), "ibug 42-47 are not at +x"
    blink = np.linalg.norm(ict["eyeBlink_L"], axis=1)
    assert blink[42:48].mean() > 10 * blink[36:42].mean(), "eyeBlink_L does not close the face's left eye"

    shapes = {}
    for name in ARKIT:
        sources = SPLIT.get(name) or ([] if name in MISSING else
                                      [next(ict_name for ict_name in ict if arkit_name(ict_name) == name)])
        offsets = sum((ict[source] for source in sources), np.zeros((68, 3)))
        shapes[name] = {"from": sources, "offsets": np.round(offsets, 6).tolist()}
    used = {source for shape in shapes.values() for source in shape["from"]}
    unused = sorted(set(ict) - used)
    if unused:
        raise SystemExit(f"derive_arkit_basis: ICT shapes mapped to no ARKit shape: {', '.join(unused)}")
    table = {
        "source": "ICT-FaceKit (USC Institute for Creative Technologies, MIT licence: LICENSE-ICT-FaceKit), "
                  "FaceXModel/*.obj at vertex_indices.json's idx_to_landmark_verts; made by "
                  "scripts/derive_arkit_basis.py",
        "layout": "ibug68",
        "units": "centimetres (ICT's)",
        "axes": "x towards the face's own left, y up, z out of the face",
        "neutral": np.round(neutral, 6).tolist(),
        "shapes": shapes,
    }
    pathlib.Path(out).write_text(json.dumps(table, indent=1) + "\n")
    print(f"{out}: {len(shapes)} ARKit shapes from {len(used)} of ICT's {len(ict)} expressions "
          f"(tongueOut zero); neutral {np.ptp(neutral, axis=0).round(2).tolist()} cm across")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        raise SystemExit(__doc__)
    main(*sys.argv[1:])
