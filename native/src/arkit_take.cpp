#include <facesynth/arkit_take.h>
#include <facesynth/errors.h>
#include <facesynth/file_io.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>

#include "lower_case.h"
#include "number_text.h"

namespace facesynth {
namespace {

namespace fs = std::filesystem;

constexpr int kRotationColumns = 9;  // head yaw, pitch, roll; each eye's yaw, pitch, roll
constexpr std::array<int, 8> kTimecodeRates = {24, 25, 30, 48, 50, 60, 100, 120};
constexpr int kMaxTimecodeRate = 240;

std::string trimmed(const std::string& text) {
  const auto first = text.find_first_not_of(" \t");
  if (first == std::string::npos) return "";
  return text.substr(first, text.find_last_not_of(" \t") - first + 1);
}

std::vector<std::string> cells_of(const std::string& line) {
  std::vector<std::string> cells;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    cells.push_back(trimmed(line.substr(start, comma - start)));
    if (comma == std::string::npos) return cells;
    start = comma + 1;
  }
}

// What a column holds: the timecode, the shape count, shape k (0-51), or rotation r (52-60).
enum class Column { timecode, shape_count, value };

struct Layout {
  std::vector<Column> kinds;
  std::vector<int> values;  // per column: the index in live_link_face_columns() for a value column
  bool has_head = false;
};

Layout layout_of(const std::vector<std::string>& header, const fs::path& source) {
  const std::vector<std::string>& names = live_link_face_columns();
  Layout layout;
  std::vector<bool> seen(names.size() + 2, false);
  int shapes = 0;
  for (std::size_t c = 0; c < header.size(); ++c) {
    const std::string where = "row 1, column " + std::to_string(c + 1) + " (\"" + header[c] + "\"): ";
    const std::string name = detail::lower_case(header[c]);
    int slot = -1;
    if (name == "timecode") {
      slot = static_cast<int>(names.size());
      layout.kinds.push_back(Column::timecode);
    } else if (name == "blendshapecount") {
      slot = static_cast<int>(names.size()) + 1;
      layout.kinds.push_back(Column::shape_count);
    } else {
      slot = arkit_shape_index(header[c]);
      for (int r = 0; slot < 0 && r < kRotationColumns; ++r)
        if (name == detail::lower_case(names[kArkitShapeCount + r])) slot = kArkitShapeCount + r;
      if (slot < 0)
        throw FileError(source, where + "not a Live Link Face column (an ARKit shape, Timecode, BlendShapeCount, or "
                                        "a head or eye rotation)");
      layout.kinds.push_back(Column::value);
      shapes += slot < kArkitShapeCount;
      layout.has_head |= slot >= kArkitShapeCount && slot < kArkitShapeCount + 3;
    }
    if (seen[slot]) throw FileError(source, where + "the column appears twice");
    seen[slot] = true;
    layout.values.push_back(slot);
  }
  if (!seen[names.size()]) throw FileError(source, "row 1: no Timecode column: not a Live Link Face take");
  if (shapes == 0) throw FileError(source, "row 1: no ARKit shape column (EyeBlinkLeft, JawOpen, ...): not a take");
  return layout;
}

// HH:MM:SS:FF or HH:MM:SS:FF.fff as thousandths of a frame since midnight, and FF.
bool parse_timecode(const std::string& text, int rate, long long& thousandths, int& frame) {
  int hours, minutes, seconds, consumed = 0;
  if (std::sscanf(text.c_str(), "%2d:%2d:%2d:%3d%n", &hours, &minutes, &seconds, &frame, &consumed) != 4)
    return false;
  if (!std::isdigit(static_cast<unsigned char>(text[0])) || text.size() < 11) return false;
  int fraction = 0;
  if (static_cast<std::size_t>(consumed) != text.size()) {
    const std::string rest = text.substr(consumed);
    if (rest.size() < 2 || rest.size() > 4 || rest[0] != '.' ||
        !std::all_of(rest.begin() + 1, rest.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); }))
      return false;
    fraction = std::stoi(rest.substr(1));
    for (std::size_t digits = rest.size() - 1; digits < 3; ++digits) fraction *= 10;
  }
  if (hours < 0 || minutes < 0 || minutes > 59 || seconds < 0 || seconds > 59 || frame < 0) return false;
  thousandths = ((hours * 3600LL + minutes * 60 + seconds) * rate + frame) * 1000 + fraction;
  return true;
}

double number_in(const std::string& cell, const fs::path& source, const std::string& where) {
  double value = 0.0;
  const char* end = cell.empty() ? nullptr : detail::parse_double(cell.data(), cell.data() + cell.size(), value);
  if (!end || end != cell.data() + cell.size())
    throw FileError(source, where + "\"" + cell + "\" is not a number");
  if (!std::isfinite(value)) throw FileError(source, where + "\"" + cell + "\" is not finite");
  return value;
}

void set_value(ArkitTakeRow& row, int slot, double value) {
  if (slot < kArkitShapeCount)
    row.weights[slot] = value;
  else if (slot < kArkitShapeCount + 3)
    row.head[slot - kArkitShapeCount] = value;
  else
    row.eyes[slot - kArkitShapeCount - 3] = value;
}

void check_rate(int rate) {
  if (rate < 1 || rate > kMaxTimecodeRate)
    throw InvalidArgument("a take's timecode rate must be in [1, " + std::to_string(kMaxTimecodeRate) + "], got " +
                          std::to_string(rate));
}

}  // namespace

const std::vector<std::string>& live_link_face_columns() {
  static const std::vector<std::string> columns = [] {
    std::vector<std::string> names;
    for (std::string name : arkit_basis().names) {
      name[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(name[0])));
      names.push_back(name);
    }
    for (const char* rotation : {"HeadYaw", "HeadPitch", "HeadRoll", "LeftEyeYaw", "LeftEyePitch", "LeftEyeRoll",
                                 "RightEyeYaw", "RightEyePitch", "RightEyeRoll"})
      names.push_back(rotation);
    return names;
  }();
  return columns;
}

std::string format_arkit_take(const ArkitTake& take) {
  check_rate(take.timecode_rate);
  std::string text = "Timecode,BlendShapeCount";
  for (const std::string& name : live_link_face_columns()) text += "," + name;
  text += "\n";
  long long previous = -1;
  for (std::size_t r = 0; r < take.rows.size(); ++r) {
    const ArkitTakeRow& row = take.rows[r];
    const std::string where = "row " + std::to_string(r) + ": ";
    if (!std::isfinite(row.time) || row.time < 0 || row.time >= 86400.0)
      throw InvalidArgument(where + "time must be in [0, 86400) s, got " + std::to_string(row.time));
    const long long thousandths = std::llround(row.time * take.timecode_rate * 1000.0);
    if (thousandths <= previous) throw InvalidArgument(where + "times must increase by 1/1000 frame or more");
    previous = thousandths;
    const long long frames = thousandths / 1000, seconds = frames / take.timecode_rate;
    char timecode[40];
    std::snprintf(timecode, sizeof timecode, "%02lld:%02lld:%02lld:%02lld.%03lld", seconds / 3600, seconds / 60 % 60,
                  seconds % 60, frames % take.timecode_rate, thousandths % 1000);
    text += timecode;
    text += ",61";
    Eigen::Matrix<double, kArkitShapeCount + kRotationColumns, 1> values;
    values << row.weights, row.head, row.eyes;
    for (int v = 0; v < values.size(); ++v) {
      if (!std::isfinite(values[v]))
        throw InvalidArgument(where + live_link_face_columns()[v] + " is not finite");
      text += "," + detail::shortest_text(values[v]);
    }
    text += "\n";
  }
  return text;
}

ArkitTake parse_arkit_take(const std::string& text, const fs::path& source, std::optional<int> timecode_rate) {
  if (timecode_rate) check_rate(*timecode_rate);
  std::vector<std::string> lines;
  for (std::size_t start = 0; start < text.size();) {
    std::size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    std::string line = text.substr(start, end - start);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    lines.push_back(std::move(line));
    start = end + 1;
  }
  while (!lines.empty() && trimmed(lines.back()).empty()) lines.pop_back();
  if (lines.empty()) throw FileError(source, "is empty: not a Live Link Face take");
  if (lines[0].size() >= 3 && lines[0].compare(0, 3, "\xEF\xBB\xBF") == 0) lines[0].erase(0, 3);  // a UTF-8 BOM
  const std::vector<std::string> header = cells_of(lines[0]);
  const Layout layout = layout_of(header, source);
  if (lines.size() == 1) throw FileError(source, "has a header and no rows");
  const std::size_t timecode_column =
      std::find(layout.kinds.begin(), layout.kinds.end(), Column::timecode) - layout.kinds.begin();

  // The timecode rate: given, or the smallest standard rate above every FF.
  std::vector<std::vector<std::string>> rows;
  int largest_frame = 0;
  for (std::size_t r = 1; r < lines.size(); ++r) {
    const std::string where = "row " + std::to_string(r + 1) + ": ";
    rows.push_back(cells_of(lines[r]));
    if (rows.back().size() != header.size())
      throw FileError(source, where + std::to_string(rows.back().size()) + " cells, the header has " +
                                  std::to_string(header.size()));
    long long thousandths;
    int frame;
    if (!parse_timecode(rows.back()[timecode_column], 1, thousandths, frame))
      throw FileError(source, where + "column " + std::to_string(timecode_column + 1) + ": \"" +
                                  rows.back()[timecode_column] + "\" is not a timecode HH:MM:SS:FF.fff");
    largest_frame = std::max(largest_frame, frame);
  }
  int rate = timecode_rate.value_or(0);
  if (!timecode_rate) {
    for (int candidate : kTimecodeRates)
      if (candidate > largest_frame) {
        rate = candidate;
        break;
      }
    if (rate == 0)
      throw FileError(source, "a timecode's frame field reaches " + std::to_string(largest_frame) +
                                  ": no timecode rate up to 120 frames a second has it");
  } else if (largest_frame >= rate) {
    throw FileError(source, "a timecode's frame field reaches " + std::to_string(largest_frame) +
                                ", beyond the timecode rate of " + std::to_string(rate));
  }

  ArkitTake take;
  take.timecode_rate = rate;
  take.has_head = layout.has_head;
  long long previous = -1;
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const std::string where = "row " + std::to_string(r + 2) + ", column ";
    ArkitTakeRow row;
    for (std::size_t c = 0; c < header.size(); ++c) {
      const std::string at = where + std::to_string(c + 1) + " (" + header[c] + "): ";
      if (layout.kinds[c] == Column::timecode) {
        long long thousandths;
        int frame;
        parse_timecode(rows[r][c], rate, thousandths, frame);
        if (thousandths <= previous)
          throw FileError(source, at + rows[r][c] + " is not after the row before's " + rows[r - 1][c]);
        previous = thousandths;
        row.time = thousandths / (rate * 1000.0);
      } else {
        const double value = number_in(rows[r][c], source, at);
        if (layout.kinds[c] == Column::value) set_value(row, layout.values[c], value);
      }
    }
    take.rows.push_back(row);
  }
  return take;
}

bool is_arkit_take_path(const fs::path& path) { return detail::lower_case(path.extension().string()) == ".csv"; }

ArkitTake read_arkit_take(const fs::path& path, std::optional<int> timecode_rate) {
  return parse_arkit_take(read_file(path, kMaxTakeFileBytes), path, timecode_rate);
}

void write_arkit_take(const fs::path& path, const ArkitTake& take) {
  std::string text;
  try {
    text = format_arkit_take(take);
  } catch (const InvalidArgument& problem) {
    throw FileError(path, problem.what());
  }
  write_file_atomically(path, text);
}

ArkitTake scale_arkit_take(const ArkitTake& take, const FaceGroupGains& gains) {
  check_face_group_gains(gains);
  ArkitWeights scale;
  for (int k = 0; k < kArkitShapeCount; ++k) scale[k] = gains[arkit_shape_group(k)];
  ArkitTake result = take;
  for (ArkitTakeRow& row : result.rows) row.weights = row.weights.cwiseProduct(scale).cwiseMax(0.0).cwiseMin(1.0);
  return result;
}

ArkitTake resample_arkit_take(const ArkitTake& take, double fps) {
  if (!(fps >= 1.0 && fps <= kMaxTimecodeRate))
    throw InvalidArgument("fps must be in [1, " + std::to_string(kMaxTimecodeRate) + "], got " + std::to_string(fps));
  if (take.rows.empty()) throw InvalidArgument("the take has no rows to resample");
  ArkitTake result;
  result.timecode_rate = static_cast<int>(std::lround(fps));
  result.has_head = take.has_head;
  const double start = take.rows.front().time, duration = take.rows.back().time - start;
  const long long count = static_cast<long long>(std::floor(duration * fps + 1e-9)) + 1;
  std::size_t after = 0;
  for (long long n = 0; n < count; ++n) {
    const double time = start + n / fps;
    while (after + 1 < take.rows.size() && take.rows[after].time < time) ++after;
    const ArkitTakeRow& next = take.rows[after];
    const ArkitTakeRow& before = take.rows[after == 0 ? 0 : after - 1];
    const double span = next.time - before.time;
    const double t = span > 0 ? std::clamp((time - before.time) / span, 0.0, 1.0) : 1.0;
    ArkitTakeRow row;
    row.time = time;
    row.weights = (1 - t) * before.weights + t * next.weights;
    row.head = (1 - t) * before.head + t * next.head;
    row.eyes = (1 - t) * before.eyes + t * next.eyes;
    result.rows.push_back(row);
  }
  return result;
}

}  // namespace facesynth
