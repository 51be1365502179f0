// A program run beside the core with one pipe to it (its stdin or its stdout) and its stderr in a log file:
// ffmpeg to encode (video_writer.cpp), ffprobe and ffmpeg to decode where no decoder plugin loads
// (ffmpeg_program_decoder.cpp). Internal to the core.
#pragma once

#include <sys/types.h>

#include <filesystem>
#include <string>
#include <vector>

namespace facesynth::detail {

enum class PipeTo { child_stdin, child_stdout };

class ChildProcess {
 public:
  ChildProcess() = default;
  // Starts arguments[0], searched on PATH, with stdin or stdout (`pipe`) a pipe to this process, the other
  // /dev/null, and stderr written to `log`. Returns posix_spawnp's error (ENOENT: no such program), 0 if
  // started.
  int start(const std::vector<std::string>& arguments, PipeTo pipe, const std::filesystem::path& log);
  ~ChildProcess() { stop(); }
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  // Reads up to `size` bytes, retrying on EINTR and short reads; returns how many (less at the end).
  std::size_t read(void* bytes, std::size_t size);
  // Writes all of `bytes`; false when the child has gone (SIGPIPE is blocked meanwhile, so a dead child gives
  // EPIPE here instead of killing the host, and a pending SIGPIPE is consumed).
  bool write(const void* bytes, std::size_t size);
  // Closes the pipe and waits; the wait status (0 after a clean exit).
  int wait();
  // Stops a child still running (SIGTERM) and reaps it.
  void stop();
  // Whether the child ran to an exit with status 0 (after wait()).
  static bool succeeded(int status);

 private:
  pid_t pid_ = -1;
  int pipe_ = -1;
};

// The last non-empty line of `log` ("no message" when there is none).
std::string last_line(const std::filesystem::path& log);

// A file name in the temporary folder for one child's stderr, unique in this process.
std::filesystem::path temporary_log(const std::string& purpose);

}  // namespace facesynth::detail
