// The commands on recorded performances: track.
#include <facesynth/face_track.h>
#include <facesynth/face_tracking.h>
#include <facesynth/file_io.h>
#include <facesynth/landmark_detector.h>

#include <filesystem>
#include <iostream>

#include "commands.h"

namespace facesynth::cli {
namespace {

namespace fs = std::filesystem;

int run_track(const CommandLine& args) {
  TrackingOptions options;
  options.smoothing = args.smoothing == "one-euro";
  if (args.min_cutoff) options.one_euro.min_cutoff = *args.min_cutoff;
  if (args.beta) options.one_euro.beta = *args.beta;
  check_tracking_options(options);
  const fs::path out = *args.out;
  check_destination(out);  // before minutes of tracking, not after
  const LandmarkDetector detector(args.shape_predictor.value_or(default_shape_predictor_path().string()));
  const FaceTrack track = track_video(args.input, detector, options, progress_printer());
  write_track(out, track);
  std::cerr << args.input << ": " << track.tracked_count() << " of " << track.frames.size() << " frames tracked -> "
            << out.string() << "\n";
  return 0;
}

}  // namespace

Command track_command(CLI::App& app, CommandLine& args) {
  const TrackingOptions defaults;
  CLI::App* command = add_command(
      app, "track", "dlib's 68 feature points on every frame of a video",
      "Writes TRACK.json: {video, fps, width, height, layout: ibug68, frames: [{frame, time, points (68 [x, y] "
      "or null where the face was lost), confidence}]} (see the README). Jitter is removed by the One Euro filter "
      "unless --smoothing none.");
  add_input_and_output(*command, args, "VIDEO", "A video of one face (any format FFmpeg reads)",
                       "The TRACK.json to write");
  command->add_option("--smoothing", args.smoothing, "Jitter filter: one-euro (default) or none")
      ->check(CLI::IsMember({"one-euro", "none"}));
  command
      ->add_option("--min-cutoff", args.min_cutoff,
                   "One Euro filter: cutoff at rest in Hz (default " + std::to_string(defaults.one_euro.min_cutoff) +
                       "; lower: less jitter, more lag)")
      ->check(in_range(1e-6));
  command
      ->add_option("--beta", args.beta,
                   "One Euro filter: cutoff rise with speed, per eye distance per second (default " +
                       std::to_string(defaults.one_euro.beta) + "; higher: less lag in fast moves)")
      ->check(in_range(0.0));
  command->add_option("--shape-predictor", args.shape_predictor,
                      "dlib's 68-point model file (default: " + default_shape_predictor_path().string() + ")");
  return {command, run_track};
}

}  // namespace facesynth::cli
