"""The live rig's state outside Blender's data: loaded models, frame buffers, each scene's last frame, the
panel's messages, and the worker that keeps the UI responsive when synthesis is slower than a drag (newer
points replace pending ones: no queue of stale frames)."""
import os
import threading
import time

import bpy
import numpy as np

from . import cache, native, rig, synthesis_options

_models = {}      # absolute model path -> ((mtime, size), Model)
_last = {}        # scene name -> key of the frame its image holds
_messages = {}    # scene name -> the problem the panel shows
_logged = set()   # messages printed once already
_seconds = {}     # scene name -> how long its last synthesis took
_bent = {}        # scene name -> whether its plane is bent (unknown: flattened once)
suspended = False  # while a bake sets frames itself
ASYNC_AFTER = 0.025  # s: slower frames are made off the main thread while the UI runs


def message(scene):
    return _messages.get(scene.name)


def report_problem(scene, text):
    """Remembers a problem for the panel and prints it once (a handler that fails on every frame must not
    flood the console)."""
    _messages[scene.name] = text
    if text not in _logged:
        _logged.add(text)
        print(f"FaceSynth: {text}")


def forget(scene=None):
    """Drops what is remembered of frames (after undo, a file load, a new rig), so the next update synthesizes."""
    for memory in (_last, _messages, _bent):
        if scene is None:
            memory.clear()
        else:
            memory.pop(scene.name, None)


def load_model(settings):
    if not settings.model_path:
        raise RuntimeError("no model: press Set up")
    path = bpy.path.abspath(settings.model_path)
    beside = cache.beside_blend(path)
    if not os.path.isfile(path) and beside is not None and beside.is_file():
        path = str(beside)  # set up before the file was first saved: its copy beside the .blend
    try:
        stat = os.stat(path)
    except OSError:
        raise RuntimeError(f"{path}: the model file is missing; press Set up to analyse the prototypes again") from None
    stamp = (stat.st_mtime_ns, stat.st_size)
    cached = _models.get(path)
    if cached is None or cached[0] != stamp:
        cached = (stamp, native.core.Model.load(path))
        _models[path] = cached
    return cached[1]


def pose_points(model, name):
    """A prototype's points (photos: (N, 2) as given; UV maps: the feature vertices' (N, 3) positions)."""
    names = model.prototype_names
    if name not in names:
        raise RuntimeError(f"no prototype '{name}' in the model (it has: {', '.join(names)})")
    points = model.prototype_positions if model.kind == "uv_map" else model.prototype_points
    return points[names.index(name)]


def _bend(current, scene_name, vertices):
    """The plane's mesh for a frame: `vertices` (the post-warp's forward map of the rest grid, the Plane post-warp), or
    flat (None: PIXELS mode, and mesh rigs; flattened once after a mode switch or a load, then left alone)."""
    if vertices is not None:
        current.deform(vertices)
        _bent[scene_name] = True
    elif _bent.get(scene_name, True):
        current.flatten()
        _bent[scene_name] = False


def flatten(scene):
    """The plane back at its rest grid (before showing baked frames, which are post-warped already); a mesh
    rig has no plane (the Displace modifier moves its mesh)."""
    rig.of(scene).flatten()
    _bent[scene.name] = False


def _show(current, rgba):
    """A frame into the rig's image, then what the rig's kind needs to show it (rig refresh)."""
    image = current.settings.image
    if tuple(image.size) != (rgba.shape[1], rgba.shape[0]):
        image.scale(rgba.shape[1], rgba.shape[0])
    image.pixels.foreach_set(rgba.ravel())
    image.update()
    if not bpy.app.background:
        image.update_tag()  # 3.4's viewport keeps the old texture without it when set from a timer
        for window in bpy.context.window_manager.windows:
            for area in window.screen.areas:
                if area.type in {"VIEW_3D", "IMAGE_EDITOR"}:
                    area.tag_redraw()
    current.refresh()


class _Buffers:
    """Frame buffers (H, W, 4) kept for reuse, per shape: at most three are out at once (one being written by
    the worker, one done, one being applied). Safe from both threads."""

    def __init__(self):
        self.free = {}
        self.lock = threading.Lock()

    def take(self, shape):
        with self.lock:
            pool = self.free.setdefault(shape, [])
            if pool:
                return pool.pop()
        return np.empty((shape[0], shape[1], 4), np.float32)

    def give(self, buffer):
        with self.lock:
            self.free.setdefault(buffer.shape[:2], []).append(buffer)


_buffers = _Buffers()
_lock = threading.Lock()


class _Worker:
    """One thread; `submit` replaces any job not yet started; results are applied on the main thread by a timer."""

    def __init__(self):
        self.pending = None
        self.done = None
        # Set and cleared under the lock: a thread that has decided to exit still reports is_alive() for a
        # moment, and a job given to it then would be lost.
        self.running = False

    def submit(self, job):
        with _lock:
            self.pending = job
            if not self.running:
                self.running = True
                threading.Thread(target=self._run, name="facesynth-live", daemon=True).start()
        if not bpy.app.timers.is_registered(_apply_done):
            bpy.app.timers.register(_apply_done, first_interval=0.005)

    def _run(self):
        while True:
            with _lock:
                job, self.pending = self.pending, None
                if job is None:
                    self.running = False
                    return
            buffer = _buffers.take(job["shape"])
            try:
                start = time.perf_counter()
                job["model"].synthesize(job["points"], out=buffer, layout="blender", **job["options"])
                job["vertices"] = None if job["rest"] is None else job["model"].warp_positions(job["points"], job["rest"])
                job["seconds"] = time.perf_counter() - start
                result = (job, buffer, None)
            except Exception as exception:  # reported on the main thread
                result = (job, buffer, exception)
            with _lock:
                if self.done is not None:
                    _buffers.give(self.done[1])  # superseded before it was shown
                self.done = result

    def busy(self):
        with _lock:
            return self.pending is not None or self.done is not None or self.running


_worker = _Worker()


def _apply_done():
    with _lock:
        result, _worker.done = _worker.done, None
    if result is not None:
        job, buffer, exception = result
        scene = bpy.data.scenes.get(job["scene"])
        current = rig.of(scene) if scene is not None else None
        try:
            if current is None or current.problem(scene) or scene.facesynth.image is None:
                pass
            elif exception is not None:
                report_problem(scene, str(exception))
            else:
                _bend(current, scene.name, job["vertices"])
                _show(current, buffer)
                _last[scene.name] = job["key"]
                _seconds[scene.name] = job["seconds"]
                _messages.pop(scene.name, None)
        finally:
            _buffers.give(buffer)
    return 0.005 if _worker.busy() else None


def update(scene, depsgraph=None, allow_async=False, force=False):
    """Synthesizes the scene's image for its empties' current points (from `depsgraph` when given). Returns
    True when a frame was made (or handed to the worker). Problems are remembered for the panel and raised."""
    settings = scene.facesynth
    if native.core is None:
        raise RuntimeError(native.error)
    current = rig.of(scene)  # the one call into the rig's front: the rest goes to the rig's kind
    text = current.problem(scene)
    if text:
        report_problem(scene, text)
        raise RuntimeError(text)
    if settings.baked_sequence is not None:
        return False  # the plane shows baked frames: nothing live to make
    model = load_model(settings)
    if model.n_points != settings.point_count:
        raise RuntimeError(f"{settings.model_path}: the model has {model.n_points} points, the rig "
                           f"{settings.point_count}; press Set up again")
    points = current.read_points(depsgraph)
    options = synthesis_options.keywords(settings)
    key = (id(model), points.tobytes(), tuple(sorted(options.items())), settings.image.name)
    if not force and _last.get(scene.name) == key:
        return False
    height, width, _ = model.shape
    rest = current.bent_positions()
    if allow_async and not bpy.app.background and _seconds.get(scene.name, 0.0) > ASYNC_AFTER:
        _worker.submit(dict(scene=scene.name, model=model, points=points, options=options, key=key,
                            shape=(height, width), rest=rest))
        return True
    buffer = _buffers.take((height, width))
    try:
        start = time.perf_counter()
        model.synthesize(points, out=buffer, layout="blender", **options)
        vertices = model.warp_positions(points, rest) if rest is not None else None
        _seconds[scene.name] = time.perf_counter() - start
        _bend(current, scene.name, vertices)
        _show(current, buffer)
    finally:
        _buffers.give(buffer)
    _last[scene.name] = key
    _messages.pop(scene.name, None)
    return True


def request(scene):
    """A setting changed: synthesize again now (errors go to the panel, not to the property's caller)."""
    if scene is None or not rig.has_rig(scene) or native.core is None or not scene.facesynth.live_update:
        return
    try:
        update(scene, bpy.context.evaluated_depsgraph_get() if scene == bpy.context.scene else None,
               allow_async=True)
    except Exception as exception:
        report_problem(scene, str(exception))
