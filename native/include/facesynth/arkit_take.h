// A take of ARKit weights in Live Link Face's CSV layout, the one Faceit, FaceBuilder, MetaHuman, Unreal and
// Unity import:
//
//   Timecode,BlendShapeCount,EyeBlinkLeft,EyeLookDownLeft,...,TongueOut,HeadYaw,HeadPitch,HeadRoll,
//   LeftEyeYaw,LeftEyePitch,LeftEyeRoll,RightEyeYaw,RightEyePitch,RightEyeRoll
//   00:00:00:00.000,61,0.0312,0.1184,...
//
// Timecode `HH:MM:SS:FF.fff`: FF the frame within the second at the take's timecode rate, .fff thousandths of a
// frame; BlendShapeCount 61 (52 shapes + 9 rotations). Head and eye rotations in radians, about ARKit's face
// axes (arkit_solver.h head_angles). Rows are frames in time order.
//
// Reading accepts the columns in any order and names without case (`jawOpen`, `JawOpen`, `jawopen`); shapes a
// take lacks read as 0, missing head or eye columns as 0 (`has_head` says whether the head was there). The
// timecode rate is the smallest of 24, 25, 30, 48, 50, 60, 100, 120 above every FF of the take, unless given.
#pragma once

#include <facesynth/arkit_basis.h>

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace facesynth {

struct ArkitTakeRow {
  double time = 0.0;  // seconds: the row's timecode (HH:MM:SS:FF.fff) as a time of day
  ArkitWeights weights = ArkitWeights::Zero();
  Eigen::Vector3d head = Eigen::Vector3d::Zero();               // yaw, pitch, roll (radians)
  Eigen::Matrix<double, 6, 1> eyes = Eigen::Matrix<double, 6, 1>::Zero();  // left yaw, pitch, roll; right ...
};

struct ArkitTake {
  int timecode_rate = 30;  // frames a second of the timecode's FF field
  bool has_head = true;
  std::vector<ArkitTakeRow> rows;
};

// The 61 value columns' names after Timecode and BlendShapeCount, as Live Link Face writes them.
const std::vector<std::string>& live_link_face_columns();

// Largest take read (an hour at 60 fps is about 200 MB).
constexpr std::uintmax_t kMaxTakeFileBytes = 1ull << 30;

// The CSV text (values in the shortest text that reads back the same; the timecode to 1/1000 frame).
// InvalidArgument for a timecode rate outside [1, 240], a non-finite value or times not increasing.
std::string format_arkit_take(const ArkitTake& take);

// Parses CSV text; FileError naming `source`, the row (1: the header) and column for an empty file, a header
// without Timecode or without any ARKit shape, an unknown or repeated column, a row with another cell count, a
// non-numeric or non-finite cell, a malformed timecode, or a timecode not after the row before.
ArkitTake parse_arkit_take(const std::string& text, const std::filesystem::path& source,
                           std::optional<int> timecode_rate = std::nullopt);

// Whether `path` names a take: its extension is .csv, in any case.
bool is_arkit_take_path(const std::filesystem::path& path);

ArkitTake read_arkit_take(const std::filesystem::path& path, std::optional<int> timecode_rate = std::nullopt);
void write_arkit_take(const std::filesystem::path& path, const ArkitTake& take);

// The take with each shape's weights multiplied by its face group's gain (arkit_shape_group), clamped to [0, 1]
// (what a rig of ARKit shape keys is keyed with). InvalidArgument for a gain outside [0, 10].
ArkitTake scale_arkit_take(const ArkitTake& take, const FaceGroupGains& gains);

// The take sampled at `fps` from its first row to its last: weights and rotations interpolated linearly in
// time (a 60 fps take into a 24 fps scene keeps what happens between its frames' neighbours, where dropping
// rows would not); timecode rate round(fps). InvalidArgument for fps outside [1, 240] or an empty take.
ArkitTake resample_arkit_take(const ArkitTake& take, double fps);

}  // namespace facesynth
