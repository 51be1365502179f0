"""Times the native module of two builds back to back, as users call it, and compares what they make: the
add-on zip's (built in Debian 11 with gcc 10 and OpenCV 4.5) against this machine's (gcc 12, OpenCV 4.6).

Each run, in a process of its own with one module on its path: the sample stills analysed (grid 32), then
one frame synthesised 40 times at the points halfway between the neutral and the 5th prototype (median ms),
each method; the frames are saved so the two builds' are compared pixel for pixel.

Usage: /usr/bin/python3 scripts/compare_modules.py SAMPLE_FACES OUT_DIR NAME=PACKAGE_PARENT...
       (run it under `taskset -c 1` for one core)
"""
import json
import os
import pathlib
import statistics
import subprocess
import sys
import time

RUN = r"""
import json, sys, time, statistics, numpy as np, facesynth
faces, out = sys.argv[1], sys.argv[2]
start = time.perf_counter()
model = facesynth.Model.analyze(faces, grid=32)
analysis = time.perf_counter() - start
points = (model.neutral_points + model.prototype_points[5]) / 2
result = {"module": facesynth.__file__, "analysis_s": analysis}
for method in ("multilayer", "blendshape"):
    frame = model.synthesize(points, method=method)
    times = []
    for _ in range(40):
        start = time.perf_counter()
        model.synthesize(points, method=method)
        times.append(time.perf_counter() - start)
    result[method + "_ms"] = 1000 * statistics.median(times)
    np.save(f"{out}/{method}.npy", frame)
print(json.dumps(result))
"""


def main(faces, out, *builds):
    out = pathlib.Path(out)
    figures = {}
    for repeat in range(3):  # alternated, so both see the same machine load
        for build in builds:
            name, path = build.split("=", 1)
            (out / name).mkdir(parents=True, exist_ok=True)
            text = subprocess.run([sys.executable, "-c", RUN, faces, str(out / name)], check=True, text=True,
                                  capture_output=True, env=dict(os.environ, PYTHONPATH=path)).stdout
            figures.setdefault(name, []).append(json.loads(text.strip().splitlines()[-1]))
    import numpy as np
    names = list(figures)
    for name in names:
        runs = figures[name]
        print(f"{name}: {runs[0]['module']}")
        print("  analysis {:.2f} s, multilayer {:.2f} ms, blendshape {:.2f} ms (medians of 3 runs)".format(
            *(statistics.median(run[key] for run in runs) for key in ("analysis_s", "multilayer_ms", "blendshape_ms"))))
    for method in ("multilayer", "blendshape"):
        a, b = (np.load(out / name / f"{method}.npy") for name in names[:2])
        difference = np.abs(a.astype(np.float64) - b)
        print(f"{method}: {names[0]} vs {names[1]}: max |difference| {difference.max():.2e}, mean {difference.mean():.2e}"
              f" ({'bit-identical' if difference.max() == 0 else 'not bit-identical'})")


if __name__ == "__main__":
    if len(sys.argv) < 5:
        raise SystemExit(__doc__)
    main(*sys.argv[1:])
