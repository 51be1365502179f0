"""Operators (bpy.ops.facesynth.*). Each turns the native module's exceptions into an operator report naming
the file and the problem, and is unavailable (poll() False) when the native module did not load."""
import pathlib
import threading

import bpy
from bpy.props import BoolProperty, EnumProperty, IntProperty, StringProperty

from . import (arkit_keys, bake, cache, mesh_prototypes, mesh_rig, native, option_properties, performance, rig, runtime,
               viewport)
from . import performance_controls as controls
from .modal_progress import ModalProgress



class Cancelled(Exception):
    pass


class _Analysis:
    """Setup's shared state with its worker thread (the module calls `progress` from there, GIL held)."""

    def __init__(self):
        self.fraction, self.stage = 0.0, "starting"
        self.doing = "analysing"
        self.cancel = False
        self.model = None
        self.error = None

    def progress(self, fraction, stage):
        self.fraction, self.stage = fraction, stage
        if self.cancel:
            raise Cancelled("cancelled")


progress_of_setup = None  # the running Set up's _Analysis, for the panel


def _reporting(execute):
    """An operator's execute() whose exceptions become an ERROR report (the module's own message, naming the
    file and the problem) and CANCELLED, as glTF-Blender-IO's operators do."""
    def wrapped(self, context):
        try:
            return execute(self, context)
        except Exception as exception:
            self.report({"ERROR"}, str(exception))
            return {"CANCELLED"}
    wrapped.__doc__ = execute.__doc__
    return wrapped


def _analysis_options(operator):
    # 0 regions is "auto" either way; spelt "auto", as the model cache's keys were made with it (rig_maths.folder_key).
    return {"grid": operator.grid, "regions": operator.regions or "auto"}


def _native_ready(cls, context):
    if native.core is None:
        cls.poll_message_set(f"FaceSynth's native module did not load: {native.error}")
        return False
    return True


def _rig_ready(cls, context):
    if not _native_ready(cls, context):
        return False
    if not rig.has_rig(context.scene):
        cls.poll_message_set("No FaceSynth rig in this scene: press Set up")
        return False
    problem = rig.problem(context.scene)
    if problem:
        cls.poll_message_set(problem)
        return False
    return True


def _load_or_analyse(path, folder, progress, **options):
    """The cached model at `path` when there is one, else a new analysis of `folder` (saved atomically)."""
    if path.is_file():
        try:
            return native.core.Model.load(path)
        except OSError as error:  # a damaged cache file: analyse again
            print(f"FaceSynth: {error}; analysing again")
    model = native.core.Model.analyze(folder, progress=progress, **options)
    path.parent.mkdir(parents=True, exist_ok=True)
    model.save(path)
    return model


class _AnalysingOperator:
    """A set-up operator: `_prepare` (main thread: reads the scene, returns a name for messages), `_analyse`
    (the long part, in a worker thread in the UI: the module releases the GIL), `_finish` (main thread:
    builds the rig), `_release` (always, at the end). In scripts and background mode all run in place,
    printing progress; in the UI progress shows in the panel and the status bar, and Esc cancels."""
    _doing = "analysing"  # what the long part does, for the progress messages

    def _release(self):
        pass

    @_reporting
    def execute(self, context):
        """In place (scripts, background mode), printing progress."""
        name = self._prepare(context)
        last = [None]

        def progress(fraction, stage):
            if stage != last[0]:
                last[0] = stage
                print(f"FaceSynth: {self._doing} {name}: {100 * fraction:3.0f}% {stage}", flush=True)

        try:
            self._finish(context, self._analyse(progress))
        finally:
            self._release()
        return {"FINISHED"}

    def invoke(self, context, event):
        if bpy.app.background:
            return self.execute(context)
        return self._start(context)

    def _start(self, context):
        """The long part in a worker thread, this operator modal until it ends."""
        global progress_of_setup
        try:
            self._name = self._prepare(context)
        except Exception as exception:
            self.report({"ERROR"}, str(exception))
            return {"CANCELLED"}
        self._state = progress_of_setup = _Analysis()
        self._state.doing = self._doing

        def work():
            try:
                self._state.model = self._analyse(self._state.progress)
            except Exception as exception:
                self._state.error = exception

        self._thread = threading.Thread(target=work, name="facesynth-setup", daemon=True)
        self._thread.start()
        self._progress = ModalProgress(self, context, 0.1)
        return {"RUNNING_MODAL"}

    def _end(self, context):
        global progress_of_setup
        progress_of_setup = None
        self._release()
        self._progress.end(context)

    def modal(self, context, event):
        state = self._state
        if ModalProgress.cancelling(event):
            state.cancel = True  # the worker stops at its next progress call
        if not ModalProgress.ticking(event):
            return {"RUNNING_MODAL"}
        if self._thread.is_alive():
            self._progress.show(context, int(100 * state.fraction),
                                f"FaceSynth: {self._doing} {self._name}: {100 * state.fraction:.0f}% {state.stage} "
                                f"(Esc cancels)")
            return {"RUNNING_MODAL"}
        self._end(context)
        if isinstance(state.error, Cancelled):
            self.report({"WARNING"}, f"FaceSynth: {self.bl_label} cancelled")
            return {"CANCELLED"}
        if state.error is not None:
            self.report({"ERROR"}, str(state.error))
            return {"CANCELLED"}
        try:
            self._finish(context, state.model)
        except Exception as exception:
            self.report({"ERROR"}, str(exception))
            return {"CANCELLED"}
        return {"FINISHED"}


def _build_photo_rig(context, model, stored_model_path, folder):
    """The photo rig for `model` in place of the scene's, synthesized once and, in the UI, framed in the viewports."""
    rig.build_photo(context, model, stored_model_path, folder)
    runtime.forget(context.scene)
    runtime.update(context.scene, context.evaluated_depsgraph_get(), force=True)
    if not bpy.app.background:
        viewport.frame_in_viewports(context, context.scene.facesynth.plane)


@option_properties.with_rows(("analysis", "grid"), ("analysis", "regions"))
class FACESYNTH_OT_setup(_AnalysingOperator, bpy.types.Operator):
    """Analyse a prototype folder (or reuse its cached model) and build the rig: image plane, feature point empties, camera"""
    bl_idname = "facesynth.setup"
    bl_label = "Set up"
    bl_options = {"REGISTER", "UNDO"}

    directory: StringProperty(name="Prototypes", subtype="DIR_PATH",
                              description="Prototype folder (default: the panel's)")
    use_sample: BoolProperty(name="Use sample face", default=False)

    @classmethod
    def poll(cls, context):
        return _native_ready(cls, context)

    def _folder(self, context):
        settings = context.scene.facesynth
        if self.use_sample or (not self.directory and settings.use_sample):
            if not rig.SAMPLE_FACES.is_dir():
                raise RuntimeError(f"{rig.SAMPLE_FACES}: the sample face set is not installed with the add-on")
            return rig.SAMPLE_FACES
        folder = bpy.path.abspath(self.directory or settings.directory)
        if not folder:
            raise RuntimeError("choose a prototype folder, or Use sample face")
        folder = pathlib.Path(folder)
        if not folder.is_dir():
            raise RuntimeError(f"{folder}: no such folder")
        return folder

    def _prepare(self, context):
        self._folder_path = self._folder(context)
        self._path, self._stored = cache.model_path(self._folder_path, _analysis_options(self),
                                                    native.core.__version__)
        return self._folder_path.name

    def _analyse(self, progress):
        return _load_or_analyse(self._path, self._folder_path, progress, **_analysis_options(self))

    def _finish(self, context, model):
        _build_photo_rig(context, model, self._stored, self._folder_path)
        self.report({"INFO"}, f"FaceSynth: {len(model.prototype_names)} prototypes, "
                              f"{model.shape[1]}x{model.shape[0]}, {len(model.region_points)} regions")


class _FileOperator(_AnalysingOperator):
    """A long operator on one file (`filepath`): the file browser first when none is given, then the analysis
    as _AnalysingOperator runs it. `_before_browsing` may fill the browser's options."""

    def _before_browsing(self, context):
        pass

    def invoke(self, context, event):
        self._before_browsing(context)
        if not self.filepath:
            self._browsed = True
            context.window_manager.fileselect_add(self)
            return {"RUNNING_MODAL"}
        return super().invoke(context, event)

    def execute(self, context):
        if getattr(self, "_browsed", False) and not bpy.app.background:  # back from the file browser
            return self._start(context)
        return super().execute(context)

    def _chosen_file(self, choose):
        """`filepath` as an absolute path; RuntimeError saying what to choose when it names no file."""
        path = pathlib.Path(bpy.path.abspath(self.filepath))
        if not self.filepath or not path.is_file():
            raise RuntimeError(f"{path}: no such file (choose {choose})")
        return path


@option_properties.with_rows(("prototype_pick", "count"), ("analysis", "grid"), ("analysis", "regions"))
class FACESYNTH_OT_setup_from_video(_FileOperator, bpy.types.Operator):
    """Pick prototype stills out of a video of the face (the neutral and the frames that cover its expressions best) and set up the rig from them; the clip's own performance can then be imported onto it"""
    bl_idname = "facesynth.setup_from_video"
    bl_label = "Set Up from Video"
    bl_options = {"REGISTER", "UNDO"}
    _doing = "picking prototypes from"

    filepath: StringProperty(name="Video", subtype="FILE_PATH", description="A video of the face (any format FFmpeg reads)")
    filter_glob: StringProperty(default="*.mp4;*.mov;*.mkv;*.avi;*.webm;*.m4v", options={"HIDDEN"})
    neutral_frame: IntProperty(name="Neutral Frame", default=-1, min=-1,
                               description="The clip's frame (from 0) to be the neutral (-1: near the clip's median "
                                           "shape with the mouth closed and both eyes open)")

    @classmethod
    def poll(cls, context):
        return _native_ready(cls, context)

    def _prepare(self, context):
        video = self._video = self._chosen_file("a video of the face")
        self._folder, self._stored_folder = cache.video_prototypes_path(video, self.count, self.neutral_frame)
        self._predictor = _shape_predictor(context)
        return video.name

    def _analyse(self, progress):
        if not (self._folder / "prototypes.json").is_file():  # written last: a cancelled pick is picked again
            native.core.pick_prototypes(self._video, self._folder, count=self.count,
                                        neutral_frame=None if self.neutral_frame < 0 else self.neutral_frame,
                                        shape_predictor=self._predictor, progress=progress)
        self._path, self._stored = cache.model_path(self._folder, _analysis_options(self), native.core.__version__)
        return _load_or_analyse(self._path, self._folder, progress, **_analysis_options(self))

    def _finish(self, context, model):
        settings = context.scene.facesynth
        _build_photo_rig(context, model, self._stored, self._folder)
        settings.use_sample, settings.directory = False, self._stored_folder
        settings.performance.source, settings.performance.target = str(self._video), None  # one click to import it
        self.report({"INFO"}, f"FaceSynth: {len(model.prototype_names)} prototypes from {self._video.name} "
                              f"(neutral {model.neutral}), {model.shape[1]}x{model.shape[0]}, "
                              f"{len(model.region_points)} regions")


def _shape_predictor(context):
    """dlib's model as the add-on's preferences give it (None: the module's default, Debian's libdlib-data)."""
    addon = context.preferences.addons.get(__package__)
    chosen = getattr(addon.preferences, "shape_predictor", "") if addon and addon.preferences else ""
    return bpy.path.abspath(chosen) if chosen else None


class _ImportingOperator(_FileOperator):
    """An import of a performance file (a video, a TRACK.json or an ARKit take), its file browser showing the
    scene's kept controls (performance_controls); `_prepare_source` reads what every import needs."""

    def _before_browsing(self, context):
        controls.fill_from_scene(self, context.scene)  # the file browser shows the last import's controls

    def _prepare_source(self, context):
        path = self._source = self._chosen_file("a video of a face, a TRACK.json or an ARKit take")
        self._controls = controls.resolved(self, context.scene)
        self._scene_fps = performance.scene_fps(context.scene)
        self._predictor = _shape_predictor(context)
        return path.name

    def _take(self):
        """The source's ARKit take at the scene's frame rate, resampled from its timecodes (a 60 fps take into a
        24 fps scene interpolated, not decimated)."""
        return native.core.resample_arkit_take(native.core.read_arkit_take(self._source), self._scene_fps)

    def _track(self, progress):
        """The source's track: a TRACK.json read, or the video tracked (in the worker thread)."""
        if self._source.suffix.lower() == ".json":
            return native.core.read_track(self._source)
        return native.core.track(self._source, smoothing=self._controls["smoothing"], shape_predictor=self._predictor,
                                 progress=progress)

    def _scaled_take(self, progress):
        """The source as an ARKit take at the scene's frame rate, its weights scaled by the controls' gains and
        strength: a take as _take reads it, a track or a video solved for the 52 weights."""
        core, given = native.core, self._controls
        if self._source.suffix.lower() == ".csv":
            take = self._take()
        else:
            neutral = None if given["actor_neutral_frame"] < 0 else given["actor_neutral_frame"]
            try:
                take = core.arkit_take(self._track(progress), actor_neutral_frame=neutral, fps=self._scene_fps,
                                       progress=progress)
            except ValueError as error:
                raise ValueError(f"{self._source}: {error}") from None
        gains = {group: gain * given["strength"] for group, gain in controls.gains(given).items()}
        return core.scale_arkit_take(take, gains)


@controls.add_controls
class FACESYNTH_OT_import_performance(_ImportingOperator, bpy.types.Operator):
    """Track a video of a face (or read a TRACK.json or an ARKit take), carry the performance onto the rig's face and keyframe every feature point on every frame"""
    bl_idname = "facesynth.import_performance"
    bl_label = "Import Performance"
    bl_options = {"REGISTER", "UNDO"}
    _doing = "tracking"

    filepath: StringProperty(name="Performance", subtype="FILE_PATH",
                             description="A video of a face (any format FFmpeg reads), a TRACK.json (facesynth track) or an "
                                         "ARKit take (.csv in Live Link Face's layout)")
    filter_glob: StringProperty(default="*.mp4;*.mov;*.mkv;*.avi;*.webm;*.m4v;*.json;*.csv", options={"HIDDEN"})
    add_sound: BoolProperty(name="Add Sound", default=True,
                            description="Put the clip's sound in the sequencer (playback syncs to it)")
    show_video: BoolProperty(name="Show Video", default=True,
                             description="The actor's video on a plane beside the rig, outside the camera's view")

    @classmethod
    def poll(cls, context):
        if not _rig_ready(cls, context):
            return False
        problem = rig.of(context.scene).performance_problem()
        if problem:
            cls.poll_message_set(problem)
            return False
        return True

    def _prepare(self, context):
        name = self._prepare_source(context)
        model = self._model = runtime.load_model(context.scene.facesynth)
        self._onto_mesh = rig.of(context.scene).synthesizes_offsets  # a mesh rig: its feature vertices, from a take
        self._neutral, self._size = model.neutral_points, (model.shape[1], model.shape[0])
        return name

    def _analyse(self, progress):
        if self._onto_mesh:  # its expressions are ARKit shapes (MeshRig.performance_problem): a take drives them
            take = self._scaled_take(progress)  # its own errors name the source already
            try:
                return None, self._model.take_positions(take)
            except ValueError as error:
                raise ValueError(f"{self._source}: {error}") from None
        given = self._controls
        neutral = None if given["actor_neutral_frame"] < 0 else given["actor_neutral_frame"]
        retargeting = dict(actor_neutral_frame=neutral, head_motion=given["head_motion"],
                           strength=given["strength"], gains=controls.gains(given))
        if self._source.suffix.lower() == ".csv":
            take = self._take()
            try:
                rig_track = native.core.retarget_take(take, self._neutral, self._size, name=self._source.name,
                                                      **retargeting)
            except ValueError as error:
                raise ValueError(f"{self._source}: {error}") from None
            return rig_track, rig_track
        track = self._track(progress)
        try:
            rig_track = native.core.retarget(track, self._neutral, self._size, **retargeting)
        except ValueError as error:
            raise ValueError(f"{self._source}: {error}") from None
        return track, rig_track

    def _finish(self, context, result):
        track, rig_track = result
        if self._onto_mesh:
            summary = performance.import_mesh_positions(context, rig_track, self._scene_fps, self._source,
                                                        self._controls["frame_start"], self.add_sound)
        else:
            summary = performance.import_track(context, rig_track, (track["width"], track["height"]), self._source,
                                               self._controls["frame_start"], self.add_sound, self.show_video)
        controls.remember(context.scene, self._controls, self._source)
        runtime.forget(context.scene)
        runtime.update(context.scene, context.evaluated_depsgraph_get(), force=True)
        self.report({"INFO"}, f"FaceSynth: {summary}")


@controls.add_controls
class FACESYNTH_OT_import_arkit_performance(_ImportingOperator, bpy.types.Operator):
    """Key the active mesh's ARKit-named shape keys from a video of a face, a TRACK.json or an ARKit take (.csv): one key per frame per shape key, at the scene's frame rate"""
    bl_idname = "facesynth.import_arkit_performance"
    bl_label = "Import Performance onto Shape Keys"
    bl_options = {"REGISTER", "UNDO"}
    _doing = "solving"

    filepath: StringProperty(name="Performance", subtype="FILE_PATH",
                             description="A video of a face, a TRACK.json (facesynth track) or an ARKit take (.csv)")
    filter_glob: StringProperty(default="*.mp4;*.mov;*.mkv;*.avi;*.webm;*.m4v;*.json;*.csv", options={"HIDDEN"})
    add_sound: BoolProperty(name="Add Sound", default=True,
                            description="The video's sound, or the take's (the .mov, .mp4 or .wav beside it)")

    @classmethod
    def poll(cls, context):
        if not _native_ready(cls, context):
            return False
        if not arkit_keys.matched_keys(context.active_object)[0]:
            cls.poll_message_set("Select a mesh with ARKit-named shape keys (jawOpen, eyeBlinkLeft, ...)")
            return False
        return True

    def _prepare(self, context):
        self._object = context.active_object
        return self._prepare_source(context)

    def _analyse(self, progress):
        return self._scaled_take(progress)

    def _finish(self, context, take):
        scene, obj = context.scene, self._object
        frame_start = self._controls["frame_start"]
        matched, unmatched = arkit_keys.keyframe_shape_keys(obj, take["weights"], frame_start)
        frames = len(take["time"])
        performance.set_timing(scene, self._scene_fps, frame_start, frames)
        words = [f"{frames} frames onto {len(matched)} shape keys of {obj.name}"]
        if unmatched:
            words.append(f"not ARKit: {', '.join(unmatched)}")
        words += performance.sound_words(scene, self._source, frame_start, self.add_sound)
        controls.remember(scene, self._controls, self._source, obj)
        self.report({"INFO"}, "FaceSynth: " + "; ".join(words) + f" at {self._scene_fps:g} fps")


class FACESYNTH_OT_update(bpy.types.Operator):
    """Synthesize the texture for the empties' current positions now"""
    bl_idname = "facesynth.update"
    bl_label = "Update"

    @classmethod
    def poll(cls, context):
        return _rig_ready(cls, context)

    @_reporting
    def execute(self, context):
        runtime.update(context.scene, context.evaluated_depsgraph_get(), force=True)
        return {"FINISHED"}


def _pose(operator, context, points):
    settings = context.scene.facesynth
    frame = context.scene.frame_current if operator.keyframe else None
    rig.set_points(settings, points, keyframe_frame=frame)
    context.view_layer.update()  # live update synthesizes here
    if not settings.live_update:
        runtime.update(context.scene, context.evaluated_depsgraph_get())


class _PoseOperator:
    """Moves the empties to a set of points, keyframed at the current frame when asked."""
    bl_options = {"REGISTER", "UNDO"}

    keyframe: BoolProperty(name="Keyframe", default=False, description="Insert location keys at the current frame")

    @classmethod
    def poll(cls, context):
        return _rig_ready(cls, context)


class FACESYNTH_OT_apply_pose(_PoseOperator, bpy.types.Operator):
    """Move the feature points to a prototype's pose (and keyframe them)"""
    bl_idname = "facesynth.apply_pose"
    bl_label = "Apply Pose"

    prototype: StringProperty(name="Prototype", description="A prototype's name (its file stem)")

    @_reporting
    def execute(self, context):
        model = runtime.load_model(context.scene.facesynth)
        _pose(self, context, runtime.pose_points(model, self.prototype))
        return {"FINISHED"}


class FACESYNTH_OT_reset(_PoseOperator, bpy.types.Operator):
    """Move the feature points back to the neutral face (and keyframe them)"""
    bl_idname = "facesynth.reset"
    bl_label = "Reset to Neutral"

    @_reporting
    def execute(self, context):
        model = runtime.load_model(context.scene.facesynth)
        _pose(self, context, runtime.pose_points(model, model.neutral))
        return {"FINISHED"}


class FACESYNTH_OT_keyframe_points(bpy.types.Operator):
    """Insert location keys for every feature point at the current frame"""
    bl_idname = "facesynth.keyframe_points"
    bl_label = "Keyframe Points"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return _rig_ready(cls, context)

    def execute(self, context):
        for obj in rig.point_empties(context.scene.facesynth):
            obj.keyframe_insert("location", frame=context.scene.frame_current)
        return {"FINISHED"}


class FACESYNTH_OT_bake(bpy.types.Operator):
    """Write the rig's synthesized frames as an image sequence (EXR float or PNG) and optionally show them on the plane"""
    bl_idname = "facesynth.bake"
    bl_label = "Bake"
    bl_options = {"REGISTER"}

    filepath: StringProperty(name="File path", subtype="FILE_PATH", default="",
                             description="Frames to write (default: the panel's): .exr or .png, #### the frame")
    frame_start: IntProperty(name="Start", default=-1, description="First frame (-1: the scene's)")
    frame_end: IntProperty(name="End", default=-1, description="Last frame (-1: the scene's)")
    png_bits: IntProperty(name="PNG bits", default=8, min=8, max=16, description="8 or 16 (PNG only)")
    use_result: BoolProperty(name="Use baked sequence", default=False,
                             description="Show the baked frames on the plane (renders then need no add-on)")

    @classmethod
    def poll(cls, context):
        return _rig_ready(cls, context)

    def _prepare(self, context):
        scene = context.scene
        self._path = self.filepath or scene.facesynth.bake_filepath
        bake.check_filepath(self._path)
        if self.png_bits not in (8, 16):
            raise RuntimeError(f"png_bits must be 8 or 16, got {self.png_bits}")
        self._first = scene.frame_start if self.frame_start < 0 else self.frame_start
        self._last = scene.frame_end if self.frame_end < 0 else self.frame_end
        if self._last < self._first:
            raise RuntimeError(f"frame_end {self._last} is before frame_start {self._first}")
        if rig.of(scene).synthesizes_offsets:
            if bake.check_filepath(self._path) != ".exr":
                raise RuntimeError(f"{self._path}: a mesh rig bakes its displacement maps to .exr (float offsets)")
        if scene.facesynth.baked_sequence is not None:
            bake.use_live_image(scene)  # bake what the empties say, not the old sequence
        self._frames = list(range(self._first, self._last + 1))
        self._written = []
        self._writer = bake.Writer()
        self._frame_before = scene.frame_current

    def _finish(self, context):
        scene = context.scene
        self._writer.wait()
        scene.frame_set(self._frame_before)
        if self.use_result:
            bake.use_baked_sequence(scene, self._written[0], self._first, len(self._written))
        self.report({"INFO"}, f"FaceSynth: baked {len(self._written)} frames to "
                              f"{bake.frame_path(self._path, self._first).parent}")
        return {"FINISHED"}

    @_reporting
    def execute(self, context):
        self._prepare(context)
        try:
            for frame in self._frames:
                self._written.append(bake.bake_frame(context.scene, self._path, frame, self.png_bits, self._writer))
                print(f"FaceSynth: baked {self._written[-1]}", flush=True)
        except BaseException:
            self._writer.wait()  # the files handed over are complete before the error is reported
            raise
        return self._finish(context)

    def invoke(self, context, event):
        """In the UI: one frame per timer tick on the main thread (frame_set is main-thread only; modal_progress),
        progress in the status bar, Esc cancels (files already written stay, each complete)."""
        if bpy.app.background:
            return self.execute(context)
        try:
            self._prepare(context)
        except Exception as exception:
            self.report({"ERROR"}, str(exception))
            return {"CANCELLED"}
        self._progress = ModalProgress(self, context, 0.01, total=len(self._frames))
        return {"RUNNING_MODAL"}

    def _end(self, context):
        try:
            self._writer.wait()
        finally:
            self._progress.end(context)

    def modal(self, context, event):
        if ModalProgress.cancelling(event):
            self._end(context)
            context.scene.frame_set(self._frame_before)
            self.report({"WARNING"}, f"FaceSynth: bake cancelled after {len(self._written)} frames")
            return {"CANCELLED"}
        if not ModalProgress.ticking(event):
            return {"RUNNING_MODAL"}
        try:
            frame = self._frames[len(self._written)]
            self._written.append(bake.bake_frame(context.scene, self._path, frame, self.png_bits, self._writer))
        except Exception as exception:
            self._end(context)
            self.report({"ERROR"}, str(exception))
            return {"CANCELLED"}
        self._progress.show(context, len(self._written),
                            f"FaceSynth: baked frame {frame} ({len(self._written)}/{len(self._frames)}; Esc cancels)")
        if len(self._written) < len(self._frames):
            return {"RUNNING_MODAL"}
        try:
            self._end(context)
        except Exception as exception:
            self.report({"ERROR"}, str(exception))
            return {"CANCELLED"}
        return self._finish(context)


class FACESYNTH_OT_use_live(bpy.types.Operator):
    """Show the live synthesized image on the plane again, instead of a baked sequence"""
    bl_idname = "facesynth.use_live"
    bl_label = "Use Live Image"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return _rig_ready(cls, context) and context.scene.facesynth.baked_sequence is not None

    @_reporting
    def execute(self, context):
        bake.use_live_image(context.scene)
        return {"FINISHED"}


class FACESYNTH_OT_setup_mesh(_AnalysingOperator, bpy.types.Operator):
    """Rig the active mesh: its shape keys (or the other selected meshes of the same topology) become vector
    displacement maps, a Displace modifier shows the synthesized map, and empties sit at the feature vertices"""
    bl_idname = "facesynth.setup_mesh"
    bl_label = "Set Up from Mesh"
    bl_options = {"REGISTER", "UNDO"}

    resolution: IntProperty(name="Map size", default=1024, min=64, max=8192,
                            description="Width and height of the displacement map, in texels")
    uv_layout: EnumProperty(name="UVs", items=mesh_prototypes.UV_LAYOUTS, default="UV_MAP",
                            description="The UV layout the maps live in: the mesh's own, or one made first")
    subdivision_levels: IntProperty(name="Subdivisions", default=0, min=0, max=4,
                                    description="Simple subdivisions before the Displace modifier (0: none: maps "
                                                "baked from the mesh's shapes are linear within each face, so "
                                                "subdividing adds facets, not detail)")

    @classmethod
    def poll(cls, context):
        if not _native_ready(cls, context):
            return False
        obj = context.active_object
        if obj is None or obj.type != "MESH":
            cls.poll_message_set("Select the neutral mesh (active) first")
            return False
        if obj == context.scene.facesynth.plane:
            cls.poll_message_set("The active object is the photo rig's image plane: select a mesh to rig")
            return False
        return True

    def _prepare(self, context):
        self._mesh = context.active_object
        self._set = mesh_prototypes.PrototypeSet(context, self._mesh, self.resolution, self.uv_layout)
        return self._mesh.name

    def _analyse(self, progress):
        return _load_or_analyse(self._set.model_path, self._set.folder, progress)

    def _release(self):
        if getattr(self, "_set", None) is not None:
            self._set.remove()

    def _finish(self, context, model):
        obj = self._mesh
        rig.build_mesh(context, obj, model, self._set.stored_path, self._set.chosen, self.subdivision_levels)
        runtime.forget(context.scene)
        runtime.update(context.scene, context.evaluated_depsgraph_get(), force=True)
        if not bpy.app.background:
            viewport.frame_in_viewports(context, obj, texture=False)
        self.report({"INFO"}, f"FaceSynth: rigged '{obj.name}' with {len(self._set.chosen)} feature vertices and "
                              f"{len(model.prototype_names)} expressions")


class FACESYNTH_OT_bake_shape_key(bpy.types.Operator):
    """Add the displaced mesh at the current frame as a shape key (to go on sculpting from it)"""
    bl_idname = "facesynth.bake_shape_key"
    bl_label = "Bake to Shape Key"
    bl_options = {"REGISTER", "UNDO"}

    name: StringProperty(name="Name", default="", description="The shape key's name (default: FaceSynth frame N)")

    @classmethod
    def poll(cls, context):
        if not _rig_ready(cls, context):
            return False
        if not rig.of(context.scene).synthesizes_offsets:
            cls.poll_message_set("The scene's rig is a photo rig: bake it to images")
            return False
        return True

    @_reporting
    def execute(self, context):
        runtime.update(context.scene, context.evaluated_depsgraph_get())
        key = mesh_rig.bake_shape_key(context, self.name or f"FaceSynth frame {context.scene.frame_current}")
        self.report({"INFO"}, f"FaceSynth: added shape key '{key.name}'")
        return {"FINISHED"}


classes = (FACESYNTH_OT_setup, FACESYNTH_OT_setup_from_video, FACESYNTH_OT_import_performance, FACESYNTH_OT_import_arkit_performance, FACESYNTH_OT_update, FACESYNTH_OT_apply_pose, FACESYNTH_OT_reset,
           FACESYNTH_OT_keyframe_points, FACESYNTH_OT_bake, FACESYNTH_OT_use_live, FACESYNTH_OT_setup_mesh,
           FACESYNTH_OT_bake_shape_key)
