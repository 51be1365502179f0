#include "ffmpeg_program_decoder.h"

#include "child_process.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <nlohmann/json.hpp>
#include <vector>

namespace facesynth::detail {
namespace {

namespace fs = std::filesystem;

// "30000/1001" -> 29.97; 0 when it is not a positive ratio.
double rate_of(const nlohmann::json& text) {
  if (!text.is_string()) return 0.0;
  const std::string rate = text.get<std::string>();
  const auto slash = rate.find('/');
  try {
    const double num = std::stod(rate.substr(0, slash));
    const double den = slash == std::string::npos ? 1.0 : std::stod(rate.substr(slash + 1));
    return num > 0 && den > 0 ? num / den : 0.0;
  } catch (const std::exception&) {
    return 0.0;
  }
}

double number_of(const nlohmann::json& value) {
  try {
    return value.is_string() ? std::stod(value.get<std::string>()) : value.is_number() ? value.get<double>() : 0.0;
  } catch (const std::exception&) {
    return 0.0;
  }
}

// Why `program` did not start (posix_spawnp's error); `missing` when it is not on PATH.
std::string start_failure(const char* program, int error, bool& missing) {
  missing = error == ENOENT;
  return missing ? "no ffmpeg program on PATH (nor its ffprobe)"
                 : std::string("cannot start ") + program + ": " + std::strerror(error);
}

class ProgramDecoder final : public video_plugin::Decoder {
 public:
  ~ProgramDecoder() override {
    ffmpeg_.stop();
    std::error_code ignored;
    fs::remove(log_, ignored);
  }

  // ffprobe's view of the first video stream: size, rate, the frames' presentation times.
  bool probe(const fs::path& video, std::string& reason, bool& missing) {
    const fs::path log = temporary_log("ffprobe");
    ChildProcess ffprobe;
    const int spawned = ffprobe.start({"ffprobe", "-v", "error", "-select_streams", "v:0", "-show_entries",
                                       "stream=width,height,avg_frame_rate,r_frame_rate,nb_frames:packet=pts_time",
                                       "-of", "json", video.string()},
                                      PipeTo::child_stdout, log);
    if (spawned != 0) {
      reason = start_failure("ffprobe", spawned, missing);
      return false;
    }
    std::string text;
    char chunk[65536];
    while (std::size_t got = ffprobe.read(chunk, sizeof chunk)) text.append(chunk, got);
    const bool ok = ChildProcess::succeeded(ffprobe.wait());
    const std::string says = last_line(log);
    std::error_code ignored;
    fs::remove(log, ignored);
    if (!ok) {
      reason = "not a video ffprobe can read (" + says + ")";
      return false;
    }
    const auto info = nlohmann::json::parse(text, nullptr, false);
    if (info.is_discarded() || !info.contains("streams") || !info["streams"].is_array() || info["streams"].empty()) {
      reason = "no video stream in the file";
      return false;
    }
    const auto& stream = info["streams"][0];
    width_ = stream.value("width", 0);
    height_ = stream.value("height", 0);
    if (width_ <= 0 || height_ <= 0) {
      reason = "the video stream has no frame size";
      return false;
    }
    fps_ = rate_of(stream.value("avg_frame_rate", nlohmann::json()));
    if (!(fps_ > 0.0)) fps_ = rate_of(stream.value("r_frame_rate", nlohmann::json()));
    if (!(fps_ > 0.0) || !std::isfinite(fps_)) {
      reason = "the video stream has no frame rate";
      return false;
    }
    if (info.contains("packets") && info["packets"].is_array())
      for (const auto& packet : info["packets"])
        if (packet.contains("pts_time")) times_.push_back(number_of(packet["pts_time"]));
    std::sort(times_.begin(), times_.end());  // packets come in decoding order, frames in presentation order
    frames_ = !times_.empty() ? static_cast<std::int64_t>(times_.size())
                              : static_cast<std::int64_t>(number_of(stream.value("nb_frames", nlohmann::json())));
    return true;
  }

  bool start(const fs::path& video, std::string& reason, bool& missing) {
    log_ = temporary_log("ffmpeg");
    const int spawned = ffmpeg_.start({"ffmpeg", "-nostdin", "-v", "error", "-noautorotate", "-i", video.string(),
                                       "-map", "0:v:0", "-vsync", "passthrough", "-vf",
                                       "scale=flags=bicubic+accurate_rnd:in_color_matrix=bt601", "-f", "rawvideo",
                                       "-pix_fmt", "rgb24", "pipe:1"},
                                      PipeTo::child_stdout, log_);
    if (spawned != 0) reason = start_failure("ffmpeg", spawned, missing);
    return spawned == 0;
  }

  int width() const override { return width_; }
  int height() const override { return height_; }
  double fps() const override { return fps_; }
  std::int64_t frame_count_estimate() const override { return frames_; }
  const char* error() const override { return error_.c_str(); }

  int next(std::uint8_t* rgb, std::ptrdiff_t stride, double* time) override {
    if (ended_) return 0;
    const std::size_t row = static_cast<std::size_t>(width_) * 3;
    for (int y = 0; y < height_; ++y) {
      const std::size_t got = ffmpeg_.read(rgb + y * stride, row);
      if (got == row) continue;
      ended_ = true;
      const int status = ffmpeg_.wait();
      if (y == 0 && got == 0 && ChildProcess::succeeded(status)) return 0;
      error_ = ChildProcess::succeeded(status) ? "the stream ends within a frame"
                                               : "ffmpeg cannot decode it (" + last_line(log_) + ")";
      return -1;
    }
    const std::size_t index = static_cast<std::size_t>(decoded_++);
    *time = index < times_.size() ? times_[index] - times_.front() : static_cast<double>(index) / fps_;
    return 1;
  }

 private:
  ChildProcess ffmpeg_;
  fs::path log_;
  int width_ = 0, height_ = 0;
  double fps_ = 0.0;
  std::int64_t frames_ = 0, decoded_ = 0;
  std::vector<double> times_;
  bool ended_ = false;
  std::string error_;
};

}  // namespace

std::unique_ptr<video_plugin::Decoder> open_with_ffmpeg_program(const fs::path& video, std::string& reason,
                                                                bool& missing) {
  missing = false;
  auto decoder = std::make_unique<ProgramDecoder>();
  if (!decoder->probe(video, reason, missing) || !decoder->start(video, reason, missing)) return nullptr;
  return decoder;
}

}  // namespace facesynth::detail
