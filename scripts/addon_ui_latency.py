"""The live rig in Blender's real UI (run by scripts/bench-addon-ui under Xvfb): a simulated drag of two
empties at SIZE² (a move every 1/60 s, as often as the UI loop allows, for 3 s), with live update on and
then off: what the UI thread spends per move (with live update on, the handler reading the points and
handing them to the worker), how many moves the UI loop processed per second (the viewport's redraws set
that pace), and how many new frames per second reached the image."""
import os
import pathlib
import statistics
import sys
import time
import traceback

import bpy

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from blender_script_support import empty_scene, install_addon  # noqa: E402

zip_path, folder = pathlib.Path(sys.argv[-2]), pathlib.Path(sys.argv[-1])
addon = install_addon(zip_path)
empty_scene()
state = {"step": "setup", "moves": [], "i": 0}
applied = []
original_write = addon.runtime._write


def counting_write(image, rgba):  # counts frames that reach the image, and when
    applied.append(time.perf_counter())
    original_write(image, rgba)


addon.runtime._write = counting_write


def step():
    try:
        settings = bpy.context.scene.facesynth
        if state["step"] == "setup":
            bpy.ops.facesynth.setup(directory=str(folder))
            state["empties"] = addon.rig.point_empties(settings)
            state["base"] = [e.location.x for e in state["empties"]]
            state["pixel"] = settings.plane.dimensions.y / settings.height
            addon.runtime.forget()
            addon.runtime.update(bpy.context.scene, force=True)  # a first frame: sets the measured cost
            state["step"], state["start"] = "drag", time.perf_counter()
            applied.clear()
            return 0.1
        if state["step"] == "drag":
            i = state["i"] = state["i"] + 1
            empties = state["empties"]
            empties[48].location.x = state["base"][48] - state["pixel"] * (2 + i % 30)
            empties[54].location.x = state["base"][54] + state["pixel"] * (2 + i % 30)
            begin = time.perf_counter()
            bpy.context.view_layer.update()
            state["moves"].append(time.perf_counter() - begin)
            if time.perf_counter() - state["start"] < 3.0:
                return 1 / 60
            state["step"], state["end"] = "drain", time.perf_counter()
            return 0.5
        if state["step"] == "drain":
            if addon.runtime._worker.busy():
                return 0.1
            live = "on" if settings.live_update else "off"
            rate = len([t for t in applied if t <= state["end"]]) / (state["end"] - state["start"])
            print(f"UI: {settings.width}², live update {live}: {len(state['moves']) / 3:.1f} moves per second; "
                  f"the UI thread spends {1e3 * statistics.median(state['moves']):.2f} ms per move (median; slowest "
                  f"{1e3 * max(state['moves']):.1f} ms); {rate:.1f} new frames per second reach the image", flush=True)
            if not settings.live_update:
                os._exit(0)
            settings.live_update = False
            state.update(step="drag", moves=[], i=0, start=time.perf_counter())
            applied.clear()
            return 0.1
    except Exception:
        traceback.print_exc()
        os._exit(1)
    return None


bpy.app.timers.register(step, first_interval=1.0)
