"""The README's Python example, run as written (its .blend path moved into the test's folder, frames at a
quarter size): it sets up, poses, keyframes and renders, and the frames follow the keys."""
import os
import pathlib
import re
import sys

import bpy
import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from blend_support import check, install_addon, read_png  # noqa: E402

readme = (pathlib.Path(__file__).parent.parent / "README.md").read_text()
block = re.search(r"<!-- readme-example -->\n```python\n(.*?)```", readme, re.S)
check(block is not None, "the README's example block is missing")
work = pathlib.Path(os.environ["FACESYNTH_TEST_DIR"])
code = block.group(1).replace('"/tmp/face.blend"', repr(str(work / "face.blend")))
code = code.replace("bpy.ops.render.render(animation=True)",
                    "scene.render.resolution_percentage = 25\nbpy.ops.render.render(animation=True)")
check(code.count(str(work)) == 1 and "resolution_percentage = 25" in code, "the example changed: update this test")
install_addon()
exec(compile(code, "README.md example", "exec"), {})
frames = [read_png(work / "render" / f"face_{n:04d}.png") for n in (1, 12, 24, 30)]
changes = [np.abs(frames[i + 1] - frames[i]).mean() for i in range(3)]
print(f"README example: mean change between keyed frames {np.round(changes, 4)}")
check(min(changes) > 0.002, "the example's frames do not follow its keys")
