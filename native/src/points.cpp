#include <facesynth/errors.h>
#include <facesynth/file_io.h>
#include <facesynth/points.h>

#include "number_text.h"

#include <charconv>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

namespace facesynth {
namespace {

std::string_view trim(std::string_view text) {
  const auto begin = text.find_first_not_of(" \t\r");
  if (begin == std::string_view::npos) return {};
  const auto end = text.find_last_not_of(" \t\r");
  return text.substr(begin, end - begin + 1);
}

// Non-blank lines with their 1-based line numbers.
std::vector<std::pair<int, std::string_view>> content_lines(std::string_view text) {
  std::vector<std::pair<int, std::string_view>> lines;
  int number = 0;
  while (!text.empty()) {
    ++number;
    const auto end = text.find('\n');
    const std::string_view line = trim(text.substr(0, end));
    if (!line.empty()) lines.emplace_back(number, line);
    if (end == std::string_view::npos) break;
    text.remove_prefix(end + 1);
  }
  return lines;
}

// One number at the front of `text` (locale-independent: Blender may run under any LC_NUMERIC).
bool parse_double(std::string_view& text, double& value) {
  text = trim(text);
  const char* begin = text.data();
  const char* end = begin + text.size();
  if (begin != end && *begin == '+') ++begin;
  const char* stop = detail::parse_double(begin, end, value);
  if (!stop || (stop != end && *stop != ' ' && *stop != '\t')) return false;
  text.remove_prefix(static_cast<size_t>(stop - text.data()));
  return true;
}

}  // namespace

Points parse_pts(std::string_view text, const std::filesystem::path& source) {
  const auto lines = content_lines(text);
  auto fail = [&](int line, const std::string& problem) -> Points {
    throw FileError(source, (line > 0 ? "line " + std::to_string(line) + ": " : std::string()) + problem);
  };
  if (lines.size() < 3 || lines[0].second.substr(0, 8) != "version:") return fail(1, "expected 'version: 1'");
  if (trim(lines[0].second.substr(8)) != "1") return fail(lines[0].first, "unsupported .pts version (expected 1)");
  if (lines[1].second.substr(0, 9) != "n_points:") return fail(lines[1].first, "expected 'n_points: N'");
  const std::string_view count_text = trim(lines[1].second.substr(9));
  long long count = -1;
  const auto [end, error] = std::from_chars(count_text.data(), count_text.data() + count_text.size(), count);
  if (error != std::errc() || end != count_text.data() + count_text.size() || count < 1 || count > kMaxPointCount)
    return fail(lines[1].first, "n_points must be a whole number in [1, " + std::to_string(kMaxPointCount) + "]");
  if (lines[2].second != "{") return fail(lines[2].first, "expected '{'");
  if (lines.size() != static_cast<size_t>(count) + 4)
    return fail(0, "n_points says " + std::to_string(count) + " but the file holds " +
                       std::to_string(static_cast<long long>(lines.size()) - 4) + " point lines");
  if (lines.back().second != "}") return fail(lines.back().first, "expected '}'");
  Points points(count, 2);
  for (long long i = 0; i < count; ++i) {
    const auto& [number, line] = lines[static_cast<size_t>(i) + 3];
    std::string_view rest = line;
    double x = 0, y = 0;
    if (!parse_double(rest, x) || !parse_double(rest, y) || !trim(rest).empty())
      return fail(number, "expected two numbers 'x y', got '" + std::string(line.substr(0, 80)) + "'");
    if (!std::isfinite(x) || !std::isfinite(y)) return fail(number, "coordinates must be finite");
    points(i, 0) = x;
    points(i, 1) = y;
  }
  return points;
}

Points read_pts(const std::filesystem::path& path) {
  // 64 bytes a line is generous for 'x y'; the bound stops a huge file from being slurped.
  return parse_pts(read_file(path, 64ull * kMaxPointCount + 4096), path);
}

std::string format_pts(const Points& points) {
  std::string text = "version: 1\nn_points: " + std::to_string(points.rows()) + "\n{\n";
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    for (int c = 0; c < 2; ++c) {
      text += detail::shortest_text(points(i, c));  // reads back to the same double
      text += c == 0 ? ' ' : '\n';
    }
  }
  return text + "}\n";
}

void write_pts(const std::filesystem::path& path, const Points& points) {
  check_finite(points, path.string());
  write_file_atomically(path, format_pts(points));
}

Points mirror_points(const Points& points, int image_width, const std::vector<std::pair<int, int>>& symmetric_pairs) {
  Points mirrored = points;
  mirrored.col(0) = (image_width - 1.0) - points.col(0).array();
  for (const auto& [i, j] : symmetric_pairs) {
    if (i < 0 || j < 0 || i >= points.rows() || j >= points.rows())
      throw InvalidArgument("mirror_points: symmetric pair (" + std::to_string(i) + ", " + std::to_string(j) +
                            ") out of range for " + std::to_string(points.rows()) + " points");
    mirrored.row(i).swap(mirrored.row(j));
  }
  return mirrored;
}

void check_finite(const Eigen::Ref<const Eigen::MatrixXd>& points, const std::string& what) {
  for (Eigen::Index i = 0; i < points.rows(); ++i)
    if (!points.row(i).allFinite())
      throw InvalidArgument(what + ": point " + std::to_string(i) + " has a non-finite coordinate");
}

void check_near_frame(const Eigen::Ref<const Eigen::MatrixXd>& points, int frame_width, int frame_height,
                      const std::string& what) {
  const double w = frame_width, h = frame_height, t = kOutsideFrameTolerance;
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    const double x = points(i, 0), y = points(i, 1);
    if (x >= -t * w && x <= (1 + t) * w && y >= -t * h && y <= (1 + t) * h) continue;
    std::ostringstream message;
    message << what << ": point " << i << " (" << x << ", " << y << ") lies far outside the " << frame_width
            << " by " << frame_height << " image (more than half its size beyond an edge: x in [" << -t * w
            << ", " << (1 + t) * w << "], y in [" << -t * h << ", " << (1 + t) * h << "])";
    throw InvalidArgument(message.str());
  }
}

}  // namespace facesynth
