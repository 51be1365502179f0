// Writing frames as a video file through the ffmpeg program (H.264 in an mp4, yuv420p, CRF 17), with the
// sound of another file when asked (facesynth animate --audio). The file appears only when complete: frames
// go to a temporary beside it, renamed over it by finish().
#pragma once

#include <filesystem>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>

namespace facesynth {

struct AudioSource {
  std::filesystem::path file;  // a video or sound file; its first audio stream is used, if it has one
  double offset = 0.0;         // seconds into it where the first frame's sound starts
};

class VideoWriter {
 public:
  // Starts ffmpeg for `path` (W by H frames at fps). FileError naming `path` when its folder cannot be
  // written or the ffmpeg program is missing (the message says which Debian package has it).
  VideoWriter(const std::filesystem::path& path, cv::Size size, double fps,
              const std::optional<AudioSource>& audio = std::nullopt);
  // Without finish(): the temporary is removed and ffmpeg stopped; nothing is left at `path`.
  ~VideoWriter();
  VideoWriter(const VideoWriter&) = delete;
  VideoWriter& operator=(const VideoWriter&) = delete;

  // Appends a frame: H by W by 1 or 3, CV_32F display values in [0, 1] (clipped, rounded to 8 bits as
  // image_io.h's PNGs are) or CV_8U. FileError when ffmpeg has stopped (its last message in it).
  void write(const cv::Mat& frame);
  // Waits for ffmpeg, then moves the file into place. FileError with ffmpeg's message when it failed.
  void finish();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace facesynth
