// The commands on recorded performances: track, prototypes, retarget, animate.
#include <facesynth/animation.h>
#include <facesynth/arkit_performance.h>
#include <facesynth/errors.h>
#include <facesynth/face_track.h>
#include <facesynth/face_tracking.h>
#include <facesynth/file_io.h>
#include <facesynth/landmark_detector.h>
#include <facesynth/model_file.h>
#include <facesynth/prototype_picking.h>
#include <facesynth/prototype_set.h>
#include <facesynth/retargeting.h>

#include <filesystem>
#include <iostream>

#include "commands.h"

namespace facesynth::cli {
namespace {

namespace fs = std::filesystem;

int run_track(const CommandLine& args) {
  TrackingOptions options;
  args.tracking.apply(options);
  check_tracking_options(options);
  const fs::path out = *args.out;
  check_destination(out);  // before minutes of tracking, not after
  const LandmarkDetector detector = landmark_detector(args);
  const FaceTrack track = track_video(args.input, detector, options, progress_printer());
  write_track(out, track);
  std::cerr << args.input << ": " << track.tracked_count() << " of " << track.frames.size() << " frames tracked -> "
            << out.string() << "\n";
  return 0;
}

int run_prototypes(const CommandLine& args) {
  PrototypePickOptions options;
  args.picking.apply(options);
  options.neutral_frame = args.neutral_frame;
  const std::optional<FaceTrack> track = args.track ? std::optional<FaceTrack>(read_track(*args.track)) : std::nullopt;
  const LandmarkDetector detector = landmark_detector(args);
  const PickedPrototypes picked = pick_prototypes(args.input, *args.out, detector, options, track, progress_printer());
  std::cerr << args.input << ": " << picked.frames.size() << " prototypes (neutral " << picked.neutral << ") -> "
            << picked.folder.string() << "\n";
  return 0;
}

// The rig's neutral points and image size, from a model file or a prototype folder.
std::pair<Points, cv::Size> rig_neutral(const fs::path& rig) {
  std::error_code error;
  if (fs::is_directory(rig, error)) {
    const PrototypeSet set = load_prototype_set(rig, {});
    return {set.neutral().points, set.neutral().image.size()};
  }
  const Model model = load_model(rig);
  if (model.kind != ModelKind::photo) throw FileError(rig, "is a UV-map model; a performance drives a photo rig");
  return {model.neutral_points, model.image_size};
}

int run_retarget(const CommandLine& args) {
  RetargetOptions options;
  options.actor_neutral_frame = args.actor_neutral_frame;
  args.retargeting.apply(options);
  try {
    if (args.gains) options.gains = parse_face_group_gains(*args.gains);
  } catch (const InvalidArgument& problem) {
    throw UsageError(std::string("--") + problem.what());
  }
  const fs::path out = *args.out;
  check_destination(out);
  const bool take = is_arkit_take_path(args.input);
  const std::optional<FaceTrack> track =
      take ? std::nullopt : std::optional<FaceTrack>(read_track(args.input));
  const std::optional<ArkitTake> arkit = take ? std::optional<ArkitTake>(read_arkit_take(args.input)) : std::nullopt;
  const auto [neutral, size] = rig_neutral(*args.to);
  if (neutral.rows() != kDlibPointCount)
    throw FileError(*args.to,
                    "has " + std::to_string(neutral.rows()) + " feature points; a tracked performance has dlib's 68");
  std::string actor_neutral;
  FaceTrack rig;
  try {
    if (take) {
      actor_neutral = options.actor_neutral_frame ? "row " + std::to_string(*options.actor_neutral_frame)
                                                  : std::string("the ARKit basis's");
      rig = retarget_arkit_take(*arkit, neutral, size, options, fs::path(args.input).filename().string());
    } else {
      options.actor_neutral_frame = options.actor_neutral_frame.value_or(median_shape_frame(*track));
      actor_neutral = "frame " + std::to_string(*options.actor_neutral_frame);
      rig = retarget_track(*track, neutral, size, options);
    }
  } catch (const InvalidArgument& problem) {
    throw FileError(args.input, problem.what());
  }
  write_track(out, rig);
  std::cerr << args.input << ": " << rig.tracked_count() << " frames retargeted onto " << *args.to
            << " (actor neutral: " << actor_neutral << ") -> " << out.string() << "\n";
  return 0;
}

int run_arkit(const CommandLine& args) {
  ArkitSolveOptions options;
  args.arkit_solving.apply(options);
  options.actor_neutral_frame = args.actor_neutral_frame;
  const fs::path out = *args.out;
  check_destination(out);
  const FaceTrack track = read_track(args.input);
  ArkitTake take;
  try {
    const int neutral = options.actor_neutral_frame.value_or(median_shape_frame(track));
    options.actor_neutral_frame = neutral;
    take = arkit_take_of_track(track, options, progress_printer());
    if (args.fps) take = resample_arkit_take(take, *args.fps);
    write_arkit_take(out, take);
    std::cerr << args.input << ": " << track.tracked_count() << " of " << track.frames.size()
              << " frames solved (actor neutral: frame " << neutral << ") -> " << take.rows.size() << " rows at "
              << (args.fps ? *args.fps : track.fps) << " fps, " << out.string() << "\n";
  } catch (const InvalidArgument& problem) {
    throw FileError(args.input, problem.what());
  }
  return 0;
}

// --frames A:B (B included), A: (to the end) or A (one frame).
FrameRange frame_range(const std::optional<std::string>& text) {
  FrameRange range;
  if (!text) return range;
  const auto colon = text->find(':');
  try {
    std::size_t used = 0;
    range.first = std::stoi(text->substr(0, colon), &used);
    if (used != colon && colon != std::string::npos) throw std::invalid_argument("");
    if (colon == std::string::npos) {
      range.last = range.first;
    } else if (colon + 1 < text->size()) {
      range.last = std::stoi(text->substr(colon + 1), &used);
      if (used != text->size() - colon - 1) throw std::invalid_argument("");
    }
  } catch (const std::exception&) {
    throw UsageError("--frames: expected A:B, A: or A (frame numbers), got '" + *text + "'");
  }
  if (range.first < 0 || (range.last >= 0 && range.last < range.first))
    throw UsageError("--frames: expected 0 <= A <= B, got '" + *text + "'");
  return range;
}

// A mesh rig's model (a UV model) driven by an ARKit take: each row's feature vertices (arkit_take_positions), its
// map written as frame_NNNNN.exr by row number (offsets in the mesh's frame, as `synthesize` writes them).
int animate_from_take(const CommandLine& args, const std::shared_ptr<const Model>& model,
                      const SynthesisOptions& options, const FrameRange& range) {
  const fs::path out = *args.out;
  if (is_video_path(out) || args.audio)
    throw UsageError("a UV model's maps are offsets, not pictures: animate writes them as frame_NNNNN.exr into a "
                     "folder (no video, no --audio)");
  ArkitTake take = read_arkit_take(args.second_input);
  if (args.fps) take = resample_arkit_take(take, *args.fps);
  std::vector<Eigen::MatrixXd> positions;
  try {
    positions = arkit_take_positions(take, *model);
  } catch (const InvalidArgument& problem) {
    throw FileError(fs::path(take.rows.empty() ? args.second_input : args.inputs[0]), problem.what());
  }
  const int rows = int(positions.size()), last = range.last < 0 ? rows - 1 : range.last;
  if (range.first > last || last >= rows)
    throw FileError(args.second_input, "rows " + std::to_string(range.first) + ":" + std::to_string(last) +
                                           " are not within the take's rows 0:" + std::to_string(rows - 1));
  const std::vector<Eigen::MatrixXd> chosen(positions.begin() + range.first, positions.begin() + last + 1);
  std::vector<int> frames(chosen.size());
  for (size_t i = 0; i < frames.size(); ++i) frames[i] = range.first + int(i);
  const Synthesizer synthesizer(model);
  animate_points(synthesizer, chosen, frames, options, frame_folder_sink(out, ".exr", CV_32F), progress_printer());
  std::cerr << args.second_input << ": " << chosen.size() << " rows animated -> " << out.string() << "\n";
  return 0;
}

int run_animate(const CommandLine& args) {
  const fs::path out = *args.out;
  const FrameRange range = frame_range(args.frames);
  if (args.audio && !is_video_path(out)) throw UsageError("--audio needs a video output (.mp4, .mov or .mkv)");
  const auto model = std::make_shared<const Model>(load_model(args.inputs[0]));
  SynthesisOptions options = recommended_synthesis_options(*model);
  args.detail.apply(options);
  if (model->kind == ModelKind::uv_map && is_arkit_take_path(args.second_input))
    return animate_from_take(args, model, options, range);
  if (args.fps) throw UsageError("--fps resamples an ARKit take driving a UV model; a track plays at its own rate");
  const FaceTrack track = read_track(args.second_input);
  const Synthesizer synthesizer(model);
  int frames = 0;
  try {
    frames = animate_to_file(synthesizer, track, options, range, out,
                             args.audio ? std::optional<fs::path>(*args.audio) : std::nullopt, progress_printer());
  } catch (const InvalidArgument& problem) {
    throw FileError(args.second_input, problem.what());
  }
  std::cerr << args.second_input << ": " << frames << " frames animated -> " << out.string() << "\n";
  return 0;
}

void add_actor_neutral_frame(CLI::App& command, CommandLine& args, const std::string& help) {
  command.add_option("--actor-neutral-frame", args.actor_neutral_frame, help)->check(in_range(0, 1e9));
}

}  // namespace

Command track_command(CLI::App& app, CommandLine& args) {
  CLI::App* command = add_command(
      app, "track", "dlib's 68 feature points on every frame of a video",
      "Writes TRACK.json: {video, fps, width, height, layout: ibug68, frames: [{frame, time, points (68 [x, y] "
      "or null where the face was lost), confidence}]} (see the README). Jitter is removed by the One Euro filter "
      "unless --smoothing none.");
  add_input_and_output(*command, args, "VIDEO", "A video of one face (any format FFmpeg reads)",
                       "The TRACK.json to write");
  args.tracking.add_to(*command);
  add_shape_predictor(*command, args);
  return {command, run_track};
}

Command prototypes_command(CLI::App& app, CommandLine& args) {
  CLI::App* command = add_command(
      app, "prototypes", "prototype stills picked out of a video of the face",
      "Writes frame_NNNNN.png, its .pts and prototypes.json (the neutral) into DIR: a prototype set analyze and "
      "Set up take as it is. The neutral: a frame near the clip's median shape with the mouth closed; then the "
      "frames that cover the clip's expressions best (farthest-point sampling), never a blurred frame, a blink, "
      "a head turned past analyze's warning, or a near-duplicate.");
  add_input_and_output(*command, args, "VIDEO", "A video of one face", "The prototype folder to write");
  args.picking.add_to(*command);
  command->add_option("--neutral-frame", args.neutral_frame, "The neutral's frame (default: chosen as above)")
      ->check(in_range(0, 1e9));
  command->add_option("--track", args.track, "The video's TRACK.json (default: tracked here)");
  add_shape_predictor(*command, args);
  return {command, run_prototypes};
}

Command retarget_command(CLI::App& app, CommandLine& args) {
  CLI::App* command = add_command(
      app, "retarget", "carry a tracked performance onto a rig's face",
      "Writes RIG_TRACK.json: the actor's expression (in the actor's neutral frame, head motion removed) carried "
      "onto the rig's neutral points by the local linear map between the two neutral shapes, head motion "
      "re-applied at the rig's scale or removed; in the rig's image, TRACK.json's format.");
  add_input_and_output(*command, args, "TRACK",
                       "A TRACK.json (facesynth track) or an ARKit take (.csv, Live Link Face's layout)",
                       "The RIG_TRACK.json to write");
  command->add_option("--to", args.to, "The rig: a model file or a prototype folder (its neutral's points)")
      ->required();
  add_actor_neutral_frame(*command, args,
                          "The actor's neutral frame (default: the frame nearest the clip's median shape); for a take, "
                          "the row whose face is the actor's rest (default: all weights 0)");
  args.retargeting.add_to(*command);
  command->add_option("--gains", args.gains,
                      "Strength per part of the face, each in [0, 10], on top of --strength: jaw=G,brows=G,eyes=G,mouth=G "
                      "(any of them; default 1)");
  return {command, run_retarget};
}

Command arkit_command(CLI::App& app, CommandLine& args) {
  CLI::App* command = add_command(
      app, "arkit", "a tracked performance as ARKit weights: a Live Link Face CSV take",
      "Writes TAKE.csv in Live Link Face's layout (Timecode, BlendShapeCount, the 52 ARKit shapes, head yaw, pitch "
      "and roll in radians, eye rotations 0): per frame, the head's 3-D pose and the 52 weights in [0, 1] fitted "
      "jointly to the tracked points, from the actor's neutral frame. A frame the tracker lost repeats the last "
      "tracked one, so every frame keeps its row.");
  add_input_and_output(*command, args, "TRACK", "A TRACK.json (facesynth track)", "The TAKE.csv to write");
  add_actor_neutral_frame(*command, args,
                          "The actor's neutral frame: weights 0, head angles 0 (default: the frame nearest the clip's "
                          "median shape)");
  command->add_option("--fps", args.fps, "Rows a second, interpolated in time (default: the track's frame rate)")
      ->check(in_range(1, 240));
  args.arkit_solving.add_to(*command);
  return {command, run_arkit};
}

Command animate_command(CLI::App& app, CommandLine& args) {
  CLI::App* command = add_command(
      app, "animate", "every frame of a retargeted performance, synthesised",
      "OUT ending in .mp4, .mov or .mkv: a video through the ffmpeg program (H.264, the track's fps; --audio adds "
      "a file's sound from the first frame's time); otherwise a folder of frame_NNNNN.png by frame number, each "
      "as 'facesynth synthesize' writes it. A frame the tracker lost holds the last tracked one. A UV model (a mesh "
      "rig) whose expressions are named after ARKit shapes takes an ARKit take instead: each row's feature "
      "vertices blended from those expressions by its weights, its map as frame_NNNNN.exr by row.");
  add_one_input(*command, args, "MODEL", "A model file (analyze)");
  command->add_option("RIG_TRACK", args.second_input,
                      "A track in the model's image (facesynth retarget onto it), or for a UV model a TAKE.csv")
      ->required();
  command->add_option("--fps", args.fps, "A take's rows a second, interpolated in time (default: its own rows)")
      ->check(in_range(1, 240));
  command->add_option("-o", args.out, "The video or the folder of frames to write")->required();
  command->add_option("--frames", args.frames, "the frames to animate: A:B (A to B, B included), A: (A to the end) or A (frame A alone); default: all");
  command->add_option("--audio", args.audio, "A video or sound file whose sound the video gets");
  args.detail.add_to(*command);
  return {command, run_animate};
}

}  // namespace facesynth::cli
