// Evaluation on video (facesynth evaluate PROTOTYPE_DIR --video VIDEO): the same person's clip re-synthesised
// from the prototypes at its tracked points, every N-th frame scored against the frame itself by both methods
// (evaluation.h's figures, inside the face mask of the frame's points).
//
// The prototypes are brought to the video's size first (images resized, points scaled) when theirs differs.
// Each prototype's own frame is found in the clip (the least mean absolute difference of the two at a
// quarter of the video's size, gray) and the frames within `margin` of it are left out: there the model
// would only reproduce a prototype. The truth is the video frame as decoded: colour equalisation, if the
// prototypes differ in colour from the clip, lowers both methods' scores alike.
#pragma once

#include <facesynth/evaluation.h>
#include <facesynth/landmark_detector.h>
#include <facesynth/option_table.h>

#include <filesystem>
#include <string>
#include <vector>

namespace facesynth {

struct VideoEvaluationOptions {
  EvaluationOptions evaluation;
  int every = 10;   // score every N-th frame (range: the table)
  int margin = 12;  // frames either side of a prototype's own frame left out, in [0, 10000]
};

// The table of VideoEvaluationOptions (option_table.h): every. The CLI's evaluate --every, evaluate_video()'s
// keyword and the stub are made from it.
const OptionTable<VideoEvaluationOptions>& video_evaluation_option_fields();

struct ScoredFrame {
  int frame = 0;
  ImageScores multilayer, blendshape;
};

struct VideoEvaluation {
  std::string video;  // the clip's file name
  double fps = 0.0;
  int frame_count = 0;
  std::vector<std::string> prototype_names;
  std::vector<int> prototype_frames;    // each prototype's own frame in the clip, as found
  std::vector<double> prototype_match;  // and how well: the mean absolute difference there, in [0, 1]
  std::vector<ScoredFrame> frames;
  ImageScores mean_multilayer, mean_blendshape;
  int lost = 0, left_out = 0;  // frames the tracker lost, and those near a prototype's own frame
};

// Evaluates `set` on `video`; with `side_by_side` non-empty, also writes the scored frames there as a video
// (truth | blend shape | multi-layer, at fps / every: video_writer.h). FileError naming the video when it
// cannot be read or tracked, InvalidArgument for options out of range or when no frame is left to score.
VideoEvaluation evaluate_on_video(const PrototypeSet& set, const std::filesystem::path& video,
                                  const LandmarkDetector& detector, const VideoEvaluationOptions& options = {},
                                  const std::filesystem::path& side_by_side = {},
                                  const ProgressCallback& progress = {});

}  // namespace facesynth
