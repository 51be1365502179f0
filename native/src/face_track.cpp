#include <facesynth/errors.h>
#include <facesynth/face_layout.h>
#include <facesynth/face_track.h>
#include <facesynth/file_io.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>

namespace facesynth {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

const json& field(const json& object, const char* key, json::value_t type, const fs::path& source,
                  const std::string& where) {
  const auto found = object.find(key);
  if (found == object.end()) throw FileError(source, where + "has no \"" + key + "\"");
  const bool number = type == json::value_t::number_float;
  if (number ? !found->is_number() : found->type() != type)
    throw FileError(source, where + "\"" + key + "\" is not " +
                                (number                          ? "a number"
                                 : type == json::value_t::string ? "a string"
                                                                 : "an array"));
  return *found;
}

// Problems shared by the parser and the writer: one place states the limits.
void check_frame(const TrackedFrame& frame, const FaceTrack& track, int previous, const fs::path& source) {
  const std::string where = "frame " + std::to_string(frame.frame) + ": ";
  if (frame.frame <= previous)
    throw FileError(
        source, where + "frames must be numbered upwards from 0 (the one before is " + std::to_string(previous) + ")");
  if (!std::isfinite(frame.time)) throw FileError(source, where + "time is not finite");
  if (!(frame.confidence >= 0.0 && frame.confidence <= 1.0))
    throw FileError(source, where + "confidence must be in [0, 1], got " + std::to_string(frame.confidence));
  if (!frame.points) return;
  if (frame.points->rows() != kDlibPointCount)
    throw FileError(source, where + "has " + std::to_string(frame.points->rows()) + " points; the ibug68 layout has " +
                                std::to_string(kDlibPointCount));
  const double margin_x = kOutsideFrameTolerance * track.width, margin_y = kOutsideFrameTolerance * track.height;
  for (int i = 0; i < frame.points->rows(); ++i) {
    const double x = (*frame.points)(i, 0), y = (*frame.points)(i, 1);
    if (!std::isfinite(x) || !std::isfinite(y))
      throw FileError(source, where + "point " + std::to_string(i) + " is not finite");
    if (x < -margin_x || x > track.width - 1 + margin_x || y < -margin_y || y > track.height - 1 + margin_y)
      throw FileError(source, where + "point " + std::to_string(i) + " lies far outside the " +
                                  std::to_string(track.width) + " by " + std::to_string(track.height) + " frame");
  }
}

void check_header(const FaceTrack& track, const fs::path& source) {
  if (!(track.fps > 0.0 && track.fps <= 1000.0))
    throw FileError(source, "fps must be in (0, 1000], got " + std::to_string(track.fps));
  if (track.width <= 0 || track.height <= 0 || track.width > 65535 || track.height > 65535)
    throw FileError(source, "width and height must be in [1, 65535], got " + std::to_string(track.width) + " by " +
                                std::to_string(track.height));
  if (track.frames.empty()) throw FileError(source, "has no frames");
}

void check_track(const FaceTrack& track, const fs::path& source) {
  check_header(track, source);
  int previous = -1;
  for (const TrackedFrame& frame : track.frames) {
    check_frame(frame, track, previous, source);
    previous = frame.frame;
  }
}

Points parse_points(const json& value, const fs::path& source, const std::string& where) {
  if (!value.is_array()) throw FileError(source, where + "\"points\" is neither null nor an array");
  Points points(value.size(), 2);
  for (std::size_t i = 0; i < value.size(); ++i) {
    const json& point = value[i];
    if (!point.is_array() || point.size() != 2 || !point[0].is_number() || !point[1].is_number())
      throw FileError(source, where + "point " + std::to_string(i) + " is not [x, y]");
    points(i, 0) = point[0].get<double>();
    points(i, 1) = point[1].get<double>();
  }
  return points;
}

std::string rounded(double value, const char* format) {
  char text[64];
  std::snprintf(text, sizeof text, format, value);
  return text;
}

}  // namespace

int FaceTrack::tracked_count() const {
  int count = 0;
  for (const TrackedFrame& frame : frames) count += frame.points.has_value();
  return count;
}

FaceTrack parse_track(const std::string& text, const fs::path& source) {
  json root;
  try {
    root = json::parse(text);
  } catch (const json::exception& failure) {
    throw FileError(source, std::string("not a TRACK.json (") + failure.what() + ")");
  }
  if (!root.is_object()) throw FileError(source, "not a TRACK.json (not a JSON object)");
  FaceTrack track;
  track.video = field(root, "video", json::value_t::string, source, "").get<std::string>();
  track.fps = field(root, "fps", json::value_t::number_float, source, "").get<double>();
  const json& width = field(root, "width", json::value_t::number_float, source, "");
  const json& height = field(root, "height", json::value_t::number_float, source, "");
  if (!width.is_number_integer() || !height.is_number_integer())
    throw FileError(source, "width and height must be whole numbers");
  track.width = width.get<int>();
  track.height = height.get<int>();
  const std::string layout = field(root, "layout", json::value_t::string, source, "").get<std::string>();
  if (layout != "ibug68") throw FileError(source, "layout \"" + layout + "\" is not ibug68 (dlib's 68 points)");
  const json& frames = field(root, "frames", json::value_t::array, source, "");
  track.frames.reserve(frames.size());
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const json& entry = frames[i];
    const std::string where = "frames[" + std::to_string(i) + "]: ";
    if (!entry.is_object()) throw FileError(source, where + "is not an object");
    const json& number = field(entry, "frame", json::value_t::number_float, source, where);
    if (!number.is_number_integer()) throw FileError(source, where + "\"frame\" is not a whole number");
    TrackedFrame frame;
    frame.frame = number.get<int>();
    frame.time = field(entry, "time", json::value_t::number_float, source, where).get<double>();
    frame.confidence = field(entry, "confidence", json::value_t::number_float, source, where).get<double>();
    const auto points = entry.find("points");
    if (points == entry.end()) throw FileError(source, where + "has no \"points\"");
    if (!points->is_null()) frame.points = parse_points(*points, source, where);
    track.frames.push_back(std::move(frame));
  }
  check_track(track, source);
  return track;
}

FaceTrack read_track(const fs::path& path) { return parse_track(read_file(path, kMaxTrackFileBytes), path); }

std::string format_track(const FaceTrack& track) {
  // Written by hand rather than through json::dump: fixed decimals keep a 4800-frame track at 3 MB.
  std::string text = "{\"video\": " + json(track.video).dump() + ", \"fps\": " + json(track.fps).dump() +
                     ", \"width\": " + std::to_string(track.width) + ", \"height\": " + std::to_string(track.height) +
                     ", \"layout\": \"ibug68\",\n \"frames\": [";
  for (std::size_t i = 0; i < track.frames.size(); ++i) {
    const TrackedFrame& frame = track.frames[i];
    text += i ? ",\n  " : "\n  ";
    text += "{\"frame\": " + std::to_string(frame.frame) + ", \"time\": " + rounded(frame.time, "%.6f") +
            ", \"confidence\": " + rounded(frame.confidence, "%.4f") + ", \"points\": ";
    if (!frame.points) {
      text += "null}";
      continue;
    }
    text += "[";
    for (int p = 0; p < frame.points->rows(); ++p) {
      text += p ? ", [" : "[";
      text += rounded((*frame.points)(p, 0), "%.3f") + ", " + rounded((*frame.points)(p, 1), "%.3f") + "]";
    }
    text += "]}";
  }
  text += "\n]}\n";
  return text;
}

void write_track(const fs::path& path, const FaceTrack& track) {
  check_track(track, path);
  write_file_atomically(path, format_track(track));
}

}  // namespace facesynth
