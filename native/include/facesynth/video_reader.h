// Reading a video's frames in order, for tracking a performance (face_tracking.h). Decoding is FFmpeg's, in a
// plugin loaded on first use: one per FFmpeg release (libfacesynth_video_avformat<MAJOR>.so, found in the
// directories the loader searches for the loading program or module: its RUNPATH first), the newest whose
// libraries load. Where none loads, the ffmpeg and ffprobe programs on PATH decode instead (same pixels, over a
// pipe). Everything else in facesynth works where FFmpeg is missing altogether.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <opencv2/core.hpp>

namespace facesynth {

struct VideoInfo {
  int width = 0, height = 0;
  double fps = 0.0;
  // The container's frame count or an estimate from its duration (0: unknown); for progress only, since only
  // decoding to the end tells the true count.
  std::int64_t frame_count_estimate = 0;
};

class VideoReader {
 public:
  // Opens `video`. Throws FileError naming it when it is missing, not a video, or has no video stream, and
  // when no plugin loads and no ffmpeg program is on PATH (each plugin's loader reason and each way out in the
  // message).
  explicit VideoReader(const std::filesystem::path& video);
  ~VideoReader();
  VideoReader(VideoReader&&) noexcept;
  VideoReader& operator=(VideoReader&&) noexcept;

  const VideoInfo& info() const;
  const std::filesystem::path& path() const;

  // Decodes the next frame into `rgb` (height by width by 3, CV_8U, R G B; reallocated when needed) and its
  // presentation time in seconds from the first frame. Returns false at the end of the video. Throws FileError
  // naming the file and the frame when the stream is damaged.
  bool read(cv::Mat& rgb, double& time);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace facesynth
