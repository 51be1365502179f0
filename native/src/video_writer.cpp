#include <facesynth/errors.h>
#include <facesynth/file_io.h>
#include <facesynth/video_writer.h>

#include "child_process.h"

#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>
#include <vector>

namespace facesynth {

namespace fs = std::filesystem;

struct VideoWriter::Impl {
  fs::path path, temporary, log;
  cv::Size size;
  detail::ChildProcess ffmpeg;
  bool finished = false;
};

VideoWriter::VideoWriter(const fs::path& path, cv::Size size, double fps, const std::optional<AudioSource>& audio)
    : impl_(std::make_unique<Impl>()) {
  if (size.width <= 0 || size.height <= 0 || !(fps > 0.0 && fps <= 1000.0))
    throw InvalidArgument("a video needs a positive frame size and a frame rate in (0, 1000]");
  check_destination(path);
  impl_->path = path;
  impl_->size = size;
  const std::string stem = "." + path.stem().string() + ".partial-" + std::to_string(::getpid());
  impl_->temporary = path.parent_path() / (stem + path.extension().string());
  impl_->log = path.parent_path() / (stem + ".log");

  char rate[32];
  std::snprintf(rate, sizeof rate, "%.6f", fps);
  std::vector<std::string> arguments = {"ffmpeg",
                                        "-nostdin",
                                        "-v",
                                        "error",
                                        "-y",
                                        "-f",
                                        "rawvideo",
                                        "-pix_fmt",
                                        "rgb24",
                                        "-s",
                                        std::to_string(size.width) + "x" + std::to_string(size.height),
                                        "-framerate",
                                        rate,
                                        "-i",
                                        "pipe:0"};
  if (audio) {
    char offset[32];
    std::snprintf(offset, sizeof offset, "%.6f", audio->offset);
    arguments.insert(arguments.end(),
                     {"-ss", offset, "-i", audio->file.string(), "-map", "1:a:0?", "-c:a", "aac", "-shortest"});
  }
  // yuv420p (what players take) needs even sides: an odd one is padded by a pixel.
  arguments.insert(arguments.end(),
                   {"-map", "0:v:0", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-c:v", "libx264", "-preset", "medium",
                    "-crf", "17", "-pix_fmt", "yuv420p", "-movflags", "+faststart", impl_->temporary.string()});
  if (const int spawned = impl_->ffmpeg.start(arguments, detail::PipeTo::child_stdin, impl_->log); spawned != 0) {
    std::error_code ignored;
    fs::remove(impl_->log, ignored);
    throw FileError(path, spawned == ENOENT ? "writing a video needs the ffmpeg program (Debian package ffmpeg), "
                                              "which is not installed; write PNG frames to a folder instead"
                                            : std::string("cannot start ffmpeg: ") + std::strerror(spawned));
  }
}

VideoWriter::~VideoWriter() {
  if (impl_->finished) return;
  impl_->ffmpeg.stop();
  std::error_code ignored;
  fs::remove(impl_->temporary, ignored);
  fs::remove(impl_->log, ignored);
}

void VideoWriter::write(const cv::Mat& frame) {
  if (frame.rows != impl_->size.height || frame.cols != impl_->size.width ||
      (frame.channels() != 1 && frame.channels() != 3) || (frame.depth() != CV_32F && frame.depth() != CV_8U))
    throw InvalidArgument("a video frame must be " + std::to_string(impl_->size.width) + " by " +
                          std::to_string(impl_->size.height) + " with 1 or 3 channels, float32 or 8-bit");
  cv::Mat bytes = frame;
  if (frame.depth() == CV_32F) frame.convertTo(bytes, CV_8U, 255.0);  // saturating, rounded: as PNGs are written
  if (bytes.channels() == 1) cv::cvtColor(bytes, bytes, cv::COLOR_GRAY2RGB);
  if (!bytes.isContinuous()) bytes = bytes.clone();
  if (!impl_->ffmpeg.write(bytes.ptr<unsigned char>(), bytes.total() * bytes.elemSize())) {
    impl_->ffmpeg.wait();
    throw FileError(impl_->path, "ffmpeg stopped: " + detail::last_line(impl_->log));
  }
}

void VideoWriter::finish() {
  if (!detail::ChildProcess::succeeded(impl_->ffmpeg.wait()))
    throw FileError(impl_->path, "ffmpeg failed: " + detail::last_line(impl_->log));
  std::error_code error;
  fs::rename(impl_->temporary, impl_->path, error);
  if (error) throw FileError(impl_->path, "cannot move the finished video into place: " + error.message());
  fs::remove(impl_->log, error);
  impl_->finished = true;
}

}  // namespace facesynth
