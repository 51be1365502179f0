// A prototype set: a folder of photos of one face, each with its feature points (paper §3.1).
//
//   folder/
//     <stem>.png|.jpg|.jpeg|.tif|.tiff|.exr   the prototype images (8/16-bit or float, gray or RGB)
//     <stem>.pts                              iBUG .pts beside each image (optional: see below)
//     prototypes.json                         optional, all keys optional:
//       { "neutral": "<stem>",                      default: the first image in sorted order
//         "point_names": ["jaw_0", ...],            N names
//         "symmetric_pairs": [[0, 16], ...],        mirror pairs (default for 68 points: dlib's)
//         "feature_lines": [[17, 18, 19], ...] }    point chains (default for 68 points: dlib's contours)
//
// Images without a .pts get dlib's 68 points (landmark_detector.h) when `detect_missing_landmarks` is set;
// the folder itself is never written to.
#pragma once

#include <facesynth/points.h>

#include <filesystem>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace facesynth {

struct Prototype {
  std::string name;                   // the file stem
  std::filesystem::path image_path;
  cv::Mat image;                      // H by W by C, CV_32F (image_io.h)
  int source_depth = CV_8U;           // what the file held
  Points points;                      // N by 2
  bool points_detected = false;       // true when the points came from dlib, not a .pts file
};

struct PrototypeSetMetadata {
  std::optional<std::string> neutral;
  std::vector<std::string> point_names;
  std::vector<std::pair<int, int>> symmetric_pairs;
  std::vector<std::vector<int>> feature_lines;
};

struct PrototypeSet {
  std::filesystem::path folder;       // where it was loaded from (named in later errors); may be empty
  std::vector<Prototype> prototypes;  // sorted by name
  size_t neutral_index = 0;
  std::string neutral_reason;         // which face is the neutral and why (neutral_choice.h), one line
  PrototypeSetMetadata metadata;      // with the 68-point defaults filled in

  const Prototype& neutral() const { return prototypes.at(neutral_index); }
  int point_count() const { return prototypes.empty() ? 0 : static_cast<int>(prototypes.front().points.rows()); }
};

struct PrototypeSetOptions {
  std::optional<std::string> neutral;          // overrides prototypes.json; neither: choose_neutral
  bool detect_missing_landmarks = true;
  std::filesystem::path shape_predictor;       // empty: default_shape_predictor_path()
};

// Parses prototypes.json text; `point_count` bounds the indices (FileError naming `source` on any problem).
PrototypeSetMetadata parse_prototype_metadata(const std::string& text, int point_count,
                                              const std::filesystem::path& source);

// Loads and validates a prototype set. Throws FileError (missing or empty folder, unreadable image or .pts,
// bad prototypes.json) or InvalidArgument (fewer than 2 prototypes, point counts or channel counts that
// differ, unknown neutral, points outside their image, non-finite, duplicated or collinear points), each
// message naming the file.
PrototypeSet load_prototype_set(const std::filesystem::path& folder, const PrototypeSetOptions& options = {});

// Prototypes whose head is turned left-right from the neutral's by more than `degrees` (head_turn_degrees,
// face_layout.h; 68-point sets only): alignment's 2-D warp moves their points onto the neutral's but cannot
// turn the head back in depth, so their silhouette, far cheek, ears and hair outline stay where the turn put
// them (README: what a 2-D warp cannot do). Each: its name and the turn relative to the neutral, in degrees.
constexpr double kLargeHeadTurnDegrees = 20.0;  // frontal sets (yalefaces) read within ±10°
struct HeadTurn {
  std::string name;
  double degrees;
};
std::vector<HeadTurn> large_head_turns(const PrototypeSet& set, double degrees = kLargeHeadTurnDegrees);

}  // namespace facesynth
