#include <facesynth/face_track.h>
#include <facesynth/face_tracking.h>
#include <facesynth/landmark_detector.h>
#include <facesynth/prototype_picking.h>
#include <facesynth/retargeting.h>
#include <facesynth/prototype_set.h>
#include <facesynth/video_evaluation.h>
#include <facesynth/video_evaluation_report.h>

#include <algorithm>
#include <optional>

#include "performance_binding.h"
#include "option_tables_binding.h"

namespace facesynth::python {

py::dict track_to_dict(const FaceTrack& track) {
  py::list frames;
  for (const TrackedFrame& frame : track.frames) {
    py::dict entry;
    entry["frame"] = frame.frame;
    entry["time"] = frame.time;
    entry["points"] = frame.points ? py::object(to_array(*frame.points)) : py::object(py::none());
    entry["confidence"] = frame.confidence;
    frames.append(entry);
  }
  py::dict result;
  result["video"] = track.video;
  result["fps"] = track.fps;
  result["width"] = track.width;
  result["height"] = track.height;
  result["layout"] = "ibug68";
  result["frames"] = frames;
  return result;
}

FaceTrack track_from_dict(const py::dict& track) {
  for (const char* key : {"video", "fps", "width", "height", "frames"})
    if (!track.contains(key)) throw InvalidArgument(std::string("track has no \"") + key + "\"");
  if (track.contains("layout") && track["layout"].cast<std::string>() != "ibug68")
    throw InvalidArgument("track's layout must be \"ibug68\"");
  FaceTrack result;
  result.video = track["video"].cast<std::string>();
  result.fps = track["fps"].cast<double>();
  result.width = track["width"].cast<int>();
  result.height = track["height"].cast<int>();
  for (const py::handle item : track["frames"].cast<py::list>()) {
    const py::dict entry = item.cast<py::dict>();
    TrackedFrame frame;
    frame.frame = entry["frame"].cast<int>();
    frame.time = entry["time"].cast<double>();
    frame.confidence = entry["confidence"].cast<double>();
    if (!entry["points"].is_none()) frame.points = points_from(entry["points"].cast<DoubleArray>(), "a frame's points");
    result.frames.push_back(std::move(frame));
  }
  return result;
}

FaceGroupGains gains_from(const py::object& gains) {
  FaceGroupGains result;
  if (gains.is_none()) return result;
  for (const auto& [key, value] : gains.cast<py::dict>()) {
    face_group_gain(result, key.cast<std::string>()) = value.cast<double>();
  }
  check_face_group_gains(result);
  return result;
}

RetargetOptions retarget_options(std::optional<int> actor_neutral_frame, const py::object& gains,
                                 const py::kwargs& keywords) {
  RetargetOptions options;
  options.actor_neutral_frame = actor_neutral_frame;
  apply_keywords(retarget_option_fields(), keywords, options);
  options.gains = gains_from(gains);
  return options;
}

std::string retarget_docstring(const std::string& text) {
  return text + "Keyword options (retarget_options(); native/include/facesynth/retargeting.h):\n" +
         option_doc_lines(retarget_option_fields());
}

void bind_performance(py::module_& m) {
  static const std::string track_doc =
      "dlib's 68 feature points on every frame of `video` (facesynth track): a dict with TRACK.json's fields\n"
      "(video, fps, width, height, layout, frames: [{frame, time, points: (68, 2) float64 or None where the\n"
      "face was lost, confidence}]). progress: optional callable(fraction, stage) from the tracking thread; an\n"
      "exception from it cancels. OSError when the video cannot be read or shows no face dlib can follow;\n"
      "ValueError for an option out of its range.\n"
      "Keyword options (tracking_options(); native/include/facesynth/face_tracking.h):\n" +
      option_doc_lines(tracking_option_fields());
  m.def(
      "track",
      [](const std::filesystem::path& video, std::optional<std::filesystem::path> shape_predictor, py::object progress,
         const py::kwargs& keywords) {
        TrackingOptions options;
        apply_keywords(tracking_option_fields(), keywords, options);
        check_tracking_options(options);  // before the GIL is released and the model is read
        const ProgressCallback callback = progress_from(progress);
        FaceTrack track;
        {
          py::gil_scoped_release release;
          if (callback) callback(0.0, "loading dlib's model");  // a second or two for its 100 MB
          const LandmarkDetector detector(shape_predictor.value_or(default_shape_predictor_path()));
          track = track_video(video, detector, options, callback);
        }
        return track_to_dict(track);
      },
      py::arg("video"), py::kw_only(), py::arg("shape_predictor") = py::none(), py::arg("progress") = py::none(),
      track_doc.c_str());
  m.def(
      "read_track",
      [](const std::filesystem::path& path) {
        FaceTrack track;
        {
          py::gil_scoped_release release;
          track = read_track(path);
        }
        return track_to_dict(track);
      },
      py::arg("path"), "Reads a TRACK.json (as track() returns it); OSError naming the file and the problem.");
  m.def(
      "write_track",
      [](const std::filesystem::path& path, const py::dict& track) {
        const FaceTrack converted = track_from_dict(track);
        py::gil_scoped_release release;
        write_track(path, converted);
      },
      py::arg("path"), py::arg("track"), "Writes a track (as track() returns it) as TRACK.json, atomically.");
  static const std::string pick_doc =
      "Prototype stills picked out of a video of the face (facesynth prototypes): frame_NNNNN.png, .pts and\n"
      "prototypes.json into `folder`, a set Model.analyze takes as it is: the neutral and count - 1 expressions\n"
      "(fewer when the clip has too little variety); track: the video's track, else tracked here.\n"
      "Returns {frames: [neutral first, then in picking order], neutral: its stem, folder}.\n"
      "Keyword options (native/include/facesynth/prototype_picking.h):\n" +
      option_doc_lines(prototype_pick_option_fields());
  m.def(
      "pick_prototypes",
      [](const std::filesystem::path& video, const std::filesystem::path& folder, std::optional<int> neutral_frame,
         std::optional<py::dict> track, std::optional<std::filesystem::path> shape_predictor, py::object progress,
         const py::kwargs& keywords) {
        PrototypePickOptions options;
        apply_keywords(prototype_pick_option_fields(), keywords, options);
        options.neutral_frame = neutral_frame;
        const std::optional<FaceTrack> given = track ? std::optional<FaceTrack>(track_from_dict(*track)) : std::nullopt;
        const ProgressCallback callback = progress_from(progress);
        PickedPrototypes picked;
        {
          py::gil_scoped_release release;
          const LandmarkDetector detector(shape_predictor.value_or(default_shape_predictor_path()));
          picked = pick_prototypes(video, folder, detector, options, given, callback);
        }
        py::dict result;
        result["frames"] = picked.frames;
        result["neutral"] = picked.neutral;
        result["folder"] = picked.folder;
        return result;
      },
      py::arg("video"), py::arg("folder"), py::kw_only(), py::arg("neutral_frame") = py::none(),
      py::arg("track") = py::none(), py::arg("shape_predictor") = py::none(), py::arg("progress") = py::none(),
      pick_doc.c_str());
  m.def(
      "evaluate_video",
      [](const std::filesystem::path& prototypes, const std::filesystem::path& video, const std::filesystem::path& out,
         std::optional<std::filesystem::path> shape_predictor, py::object progress, const py::kwargs& keywords) {
        VideoEvaluationOptions options;
        py::kwargs synthesis_keywords;  // the rest: the video evaluation's own rows go to its table
        py::kwargs own_keywords;
        for (const auto& [key, value] : keywords) {
          const std::string name = py::str(key);
          const bool own = std::any_of(video_evaluation_option_fields().begin(), video_evaluation_option_fields().end(),
                                       [&](const OptionDescription& field) { return field.name == name; });
          (own ? own_keywords : synthesis_keywords)[key] = value;
        }
        apply_keywords(video_evaluation_option_fields(), own_keywords, options);
        apply_keywords(synthesis_option_fields(), synthesis_keywords, options.evaluation.synthesis);
        const ProgressCallback callback = progress_from(progress);
        VideoEvaluation evaluation;
        {
          py::gil_scoped_release release;
          const PrototypeSet set = load_prototype_set(prototypes);
          const LandmarkDetector detector(shape_predictor.value_or(default_shape_predictor_path()));
          evaluation = evaluate_on_video(set, video, detector, options, out / "side_by_side.mp4", callback);
          write_video_evaluation_report(evaluation, out);
        }
        py::dict mean;
        for (const auto& [name, scores] :
             {std::pair<const char*, const ImageScores&>{"multilayer", evaluation.mean_multilayer},
              {"blendshape", evaluation.mean_blendshape}})
          mean[name] = py::dict(py::arg("ssim") = scores.ssim, py::arg("blurred_ssim") = scores.blurred_ssim,
                                py::arg("detail_ratio") = scores.detail_ratio,
                                py::arg("finest_band_ratio") = scores.finest_band_ratio);
        py::dict result;
        result["frames"] = evaluation.frames.size();
        result["prototype_frames"] = evaluation.prototype_frames;
        result["mean"] = mean;
        return result;
      },
      py::arg("prototypes"), py::arg("video"), py::arg("out"), py::kw_only(),
      py::arg("shape_predictor") = py::none(), py::arg("progress") = py::none(),
      "Evaluation on a clip of the same person (facesynth evaluate PROTOTYPE_DIR --video): every N-th frame\n"
      "re-synthesised from the prototypes at its tracked points by both methods and scored against itself;\n"
      "report.json, report.md, report.html and side_by_side.mp4 into `out`. Keywords: every (video_evaluation.h:\n"
      "video_evaluation_option_fields) and the synthesis options.\n"
      "Returns {frames: scored count, prototype_frames, mean: {multilayer, blendshape: {ssim, ...}}}.");
  m.def(
      "median_shape_frame", [](const py::dict& track) { return median_shape_frame(track_from_dict(track)); },
      py::arg("track"),
      "The tracked frame nearest the clip's median shape (head motion removed): retarget's default actor neutral.");
  static const std::string retarget_doc = retarget_docstring(
      "The performance `track` carried onto a rig whose neutral has `neutral_points` ((68, 2), e.g.\n"
      "model.neutral_points) in an image of `size` (width, height) (facesynth retarget): the actor's\n"
      "expression, head motion removed, through the local linear map between the two neutral shapes; head\n"
      "motion re-applied at the rig's scale unless head_motion=False; gains ({'jaw', 'brows', 'eyes', 'mouth'}:\n"
      "a factor each in [0, 10], default 1) scale each part of the face's on top of strength.\n"
      "actor_neutral_frame: default median_shape_frame(track). Returns a track in the rig's image.\n");
  m.def(
      "retarget",
      [](const py::dict& track, const DoubleArray& neutral_points, std::pair<int, int> size,
         std::optional<int> actor_neutral_frame, const py::object& gains, const py::kwargs& keywords) {
        const FaceTrack actor = track_from_dict(track);
        const RetargetOptions options = retarget_options(actor_neutral_frame, gains, keywords);
        const Points neutral = points_from(neutral_points, "neutral_points");
        FaceTrack rig;
        {
          py::gil_scoped_release release;
          rig = retarget_track(actor, neutral, cv::Size(size.first, size.second), options);
        }
        return track_to_dict(rig);
      },
      py::arg("track"), py::arg("neutral_points"), py::arg("size"), py::kw_only(),
      py::arg("actor_neutral_frame") = py::none(), py::arg("gains") = py::none(), retarget_doc.c_str());
}

}  // namespace facesynth::python
