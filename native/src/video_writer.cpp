#include <facesynth/errors.h>
#include <facesynth/file_io.h>
#include <facesynth/video_writer.h>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>
#include <vector>

extern char** environ;

namespace facesynth {

namespace fs = std::filesystem;

struct VideoWriter::Impl {
  fs::path path, temporary, log;
  cv::Size size;
  pid_t ffmpeg = -1;
  int pipe = -1;
  bool finished = false;

  std::string ffmpeg_says() const {
    std::ifstream in(log);
    std::string line, last;
    while (std::getline(in, line))
      if (!line.empty()) last = line;
    return last.empty() ? "no message" : last;
  }

  // Writes all of `bytes` to ffmpeg's stdin. SIGPIPE is blocked on this thread while writing, so a dead
  // ffmpeg gives EPIPE here rather than killing the host (Blender); a SIGPIPE left pending is consumed.
  bool send(const unsigned char* bytes, std::size_t size) {
    sigset_t pipe_signal, previous;
    sigemptyset(&pipe_signal);
    sigaddset(&pipe_signal, SIGPIPE);
    pthread_sigmask(SIG_BLOCK, &pipe_signal, &previous);
    bool ok = true;
    while (size > 0) {
      const ssize_t written = ::write(pipe, bytes, size);
      if (written < 0 && errno == EINTR) continue;
      if (written <= 0) {
        ok = false;
        break;
      }
      bytes += written;
      size -= static_cast<std::size_t>(written);
    }
    if (!ok) {
      const timespec zero{0, 0};
      while (sigtimedwait(&pipe_signal, nullptr, &zero) > 0) {
      }
    }
    pthread_sigmask(SIG_SETMASK, &previous, nullptr);
    return ok;
  }

  int wait_for_ffmpeg() {
    if (pipe >= 0) ::close(pipe), pipe = -1;
    int status = 0;
    if (ffmpeg > 0) {
      while (waitpid(ffmpeg, &status, 0) < 0 && errno == EINTR) {
      }
      ffmpeg = -1;
    }
    return status;
  }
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
  std::vector<char*> argv;
  for (std::string& argument : arguments) argv.push_back(argument.data());
  argv.push_back(nullptr);

  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) throw FileError(path, std::string("cannot make a pipe: ") + std::strerror(errno));
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, fds[0], STDIN_FILENO);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, impl_->log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  const int spawned = posix_spawnp(&impl_->ffmpeg, "ffmpeg", &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(fds[0]);
  if (spawned != 0) {
    ::close(fds[1]);
    impl_->ffmpeg = -1;
    fs::remove(impl_->log);
    throw FileError(path, spawned == ENOENT ? "writing a video needs the ffmpeg program (Debian package ffmpeg), "
                                              "which is not installed; write PNG frames to a folder instead"
                                            : std::string("cannot start ffmpeg: ") + std::strerror(spawned));
  }
  impl_->pipe = fds[1];
}

VideoWriter::~VideoWriter() {
  if (impl_->finished) return;
  if (impl_->ffmpeg > 0) ::kill(impl_->ffmpeg, SIGTERM);
  impl_->wait_for_ffmpeg();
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
  if (!impl_->send(bytes.ptr<unsigned char>(), bytes.total() * bytes.elemSize())) {
    impl_->wait_for_ffmpeg();
    throw FileError(impl_->path, "ffmpeg stopped: " + impl_->ffmpeg_says());
  }
}

void VideoWriter::finish() {
  const int status = impl_->wait_for_ffmpeg();
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw FileError(impl_->path, "ffmpeg failed: " + impl_->ffmpeg_says());
  std::error_code error;
  fs::rename(impl_->temporary, impl_->path, error);
  if (error) throw FileError(impl_->path, "cannot move the finished video into place: " + error.message());
  fs::remove(impl_->log, error);
  impl_->finished = true;
}

}  // namespace facesynth
